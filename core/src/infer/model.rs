//! The generative model `M = {A, B, D}` (Algorithm 1 line 3), validated and
//! compiled once; C, beliefs and policies change per decision and travel in
//! a [`Inputs`].

use std::collections::HashMap;
use std::sync::Arc;

use super::belief::Belief;
use super::columns::{Columns, Table};
use super::error::{Error, ErrorKind};
use super::likelihood::Likelihood;
use super::maths::SUM_TOLERANCE;
use super::tensor::Tensor;
use super::transition::Transition;

/// What to do with columns that do not sum to 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Normalize {
    /// Reject them with an error naming the column.
    #[default]
    Reject,
    /// Divide each column (and D, belief, E) by its sum; a column summing to
    /// 0 is still an error.
    Columns,
}

/// One hidden-state factor as given: its states, prior D and one transition
/// matrix `B[next, current]` per action.
#[derive(Clone, Debug, PartialEq)]
pub struct FactorSpec {
    /// Name, unique in the model.
    pub name: String,
    /// State names, in index order.
    pub states: Vec<String>,
    /// Prior over states; uniform when `None`.
    pub d: Option<Vec<f64>>,
    /// `(action, B_action)` in action index order.
    pub b: Vec<(String, Table)>,
}

/// One observation modality as given: the factors it depends on and
/// `A[outcome, states of those factors in that order]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalitySpec {
    /// Name, unique in the model.
    pub name: String,
    /// Names of the factors A depends on, in axis order.
    pub factors: Vec<String>,
    /// The likelihood.
    pub a: Table,
}

/// B of a factor compiled from tables given by columns, and those tables
/// (kept, so that their addresses stay theirs while a model is compiled).
type SharedB = (Vec<Arc<Columns>>, Arc<Vec<Transition>>);

/// A compiled factor.
#[derive(Clone, Debug)]
pub(crate) struct Factor {
    pub(crate) name: String,
    /// Shared, as `b`.
    pub(crate) states: Arc<Vec<String>>,
    /// D, sparse when most states have no mass (a robot's start cell);
    /// shared, as `b`, until a robot sets its own (`with_prior`).
    pub(crate) d: Arc<Belief>,
    /// Shared, as `b`.
    pub(crate) actions: Arc<Vec<String>>,
    /// Shared: a model renamed for each robot of a team keeps one copy.
    pub(crate) b: Arc<Vec<Transition>>,
}

/// A compiled modality.
#[derive(Clone, Debug)]
pub(crate) struct Modality {
    pub(crate) name: String,
    pub(crate) factors: Vec<usize>,
    /// Shared, as `b`.
    pub(crate) a: Arc<Likelihood>,
}

/// The generative model: factors with B and D, modalities with A.
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) factors: Vec<Factor>,
    pub(crate) modalities: Vec<Modality>,
}

/// Which expected free energy to score policies with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Efe {
    /// Risk plus ambiguity (Algorithm 2 line 7).
    #[default]
    Standard,
    /// Risk only: `KL(q(o) || softmax(C))`.
    Risk,
}

/// A policy: a sequence of steps, each one action index per factor.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Policy {
    /// Display name, such as `pi3`.
    pub name: String,
    /// `steps[t][f]`: the action of factor `f` at step `t`.
    pub steps: Vec<Vec<usize>>,
    /// What each factor's part is for (`parts[f]`), for the code that acts
    /// on a decision; empty when the task says nothing. Algorithm 2 does
    /// not read it.
    pub parts: Vec<crate::meaning::Meaning>,
}

/// Everything one decision needs besides the model: the inputs of
/// Algorithm 2 (what changes from tick to tick).
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    /// Current belief `s_tau` per factor.
    pub beliefs: Vec<Vec<f64>>,
    /// Log-preferences C per modality (used as `softmax(C)`).
    pub c: Vec<Vec<f64>>,
    /// Outcome observed now per modality, if any (enters F).
    pub observations: Vec<Option<usize>>,
    /// The candidate set Pi.
    pub policies: Vec<Policy>,
    /// Prior over policies, normalised; empty means uniform.
    pub e: Vec<f64>,
    /// Precision gamma.
    pub gamma: f64,
    /// Which G.
    pub efe: Efe,
}

/// Checks that `p` is a probability vector (non-negative, finite, summing to
/// 1), renormalising it under `Normalize::Columns`.
pub(crate) fn check_distribution(p: &mut [f64], path: &str, normalize: Normalize) -> Result<(), Error> {
    for (i, &x) in p.iter().enumerate() {
        if !x.is_finite() || x < 0.0 {
            return Err(Error::invalid(
                format!("{path}[{i}]"),
                format!("{x} is not a probability, expected a finite number >= 0"),
            ));
        }
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > SUM_TOLERANCE {
        if normalize == Normalize::Reject || sum == 0.0 {
            return Err(Error::invalid(path, format!("sums to {sum}, expected 1 within {SUM_TOLERANCE:e}")));
        }
        p.iter_mut().for_each(|x| *x /= sum);
    }
    Ok(())
}

/// Checks every column (over the first axis) of a probability tensor.
fn check_columns(t: &mut Tensor, path: &str, normalize: Normalize) -> Result<(), Error> {
    if let Some(i) = t.data.iter().position(|x| !x.is_finite() || *x < 0.0) {
        return Err(Error::invalid(
            format!("{path}.data[{i}]"),
            format!("{} is not a probability, expected a finite number >= 0", t.data[i]),
        ));
    }
    let cols = t.columns();
    let rows = t.shape[0];
    for c in 0..cols {
        let sum: f64 = (0..rows).map(|r| t.data[r * cols + c]).sum();
        if (sum - 1.0).abs() > SUM_TOLERANCE {
            if normalize == Normalize::Reject || sum == 0.0 {
                let hint = if normalize == Normalize::Reject { " (--normalize renormalises columns)" } else { "" };
                return Err(Error::invalid(
                    path,
                    format!(
                        "column {} sums to {sum}, expected 1 within {SUM_TOLERANCE:e}{hint}",
                        column_name(&t.shape[1..], c)
                    ),
                ));
            }
            for r in 0..rows {
                t.data[r * cols + c] /= sum;
            }
        }
    }
    Ok(())
}

/// `2` for one axis, `[1, 2]` for several.
fn column_name(dims: &[usize], c: usize) -> String {
    if dims.len() <= 1 {
        return c.to_string();
    }
    let mut coords = vec![0; dims.len()];
    let mut rest = c;
    for k in (0..dims.len()).rev() {
        coords[k] = rest % dims[k];
        rest /= dims[k];
    }
    format!("{coords:?}")
}

fn check_shape(t: &Tensor, expected: &[usize], path: &str, what: &str) -> Result<(), Error> {
    if t.shape != expected {
        return Err(Error::invalid(
            format!("{path}.shape"),
            format!("is {:?}, expected {expected:?} ({what})", t.shape),
        ));
    }
    let n: usize = t.shape.iter().product();
    if t.data.len() != n {
        return Err(Error::invalid(
            format!("{path}.data"),
            format!("has {} entries, expected {n} (the product of shape {:?})", t.data.len(), t.shape),
        ));
    }
    Ok(())
}

fn check_unique<'a>(
    names: impl Iterator<Item = &'a str>,
    path: impl Fn(usize) -> String,
    what: &str,
) -> Result<(), Error> {
    let mut seen = std::collections::HashMap::new();
    for (i, n) in names.enumerate() {
        if let Some(j) = seen.insert(n, i) {
            return Err(Error::invalid(
                path(i),
                format!("{what} {n:?} is already used at index {j}, expected unique names"),
            ));
        }
    }
    Ok(())
}

impl Model {
    /// Validates and compiles a model. Errors name the path of the offending
    /// value the way the model file spells it (`factors[0].B.move`,
    /// `modalities[1].A`).
    pub fn new(factors: Vec<FactorSpec>, modalities: Vec<ModalitySpec>, normalize: Normalize) -> Result<Model, Error> {
        if factors.is_empty() {
            return Err(Error::invalid("factors", "is empty, expected at least one hidden-state factor"));
        }
        if modalities.is_empty() {
            return Err(Error::invalid("modalities", "is empty, expected at least one modality"));
        }
        check_unique(factors.iter().map(|f| f.name.as_str()), |i| format!("factors[{i}].name"), "factor")?;
        check_unique(modalities.iter().map(|m| m.name.as_str()), |i| format!("modalities[{i}].name"), "modality")?;
        let mut compiled = Vec::with_capacity(factors.len());
        // tables given by columns are compiled once however many factors
        // or modalities share them (kept here, so that no address is reused)
        let mut shared_b: HashMap<Vec<usize>, SharedB> = HashMap::new();
        let mut shared_a: HashMap<usize, (Arc<Columns>, Arc<Likelihood>)> = HashMap::new();
        for (i, f) in factors.into_iter().enumerate() {
            let path = format!("factors[{i}]");
            let n = f.states.len();
            if n == 0 {
                return Err(Error::invalid(format!("{path}.states"), "is empty, expected at least one state"));
            }
            check_unique(f.states.iter().map(String::as_str), |k| format!("{path}.states[{k}]"), "state")?;
            if f.b.is_empty() {
                return Err(Error::invalid(format!("{path}.B"), "is empty, expected one matrix per action"));
            }
            check_unique(f.b.iter().map(|(a, _)| a.as_str()), |k| format!("{path}.B[{k}]"), "action")?;
            let d = match f.d {
                Some(mut d) => {
                    if d.len() != n {
                        return Err(Error::invalid(
                            format!("{path}.D"),
                            format!("has {} entries, expected {n} (one per state)", d.len()),
                        ));
                    }
                    check_distribution(&mut d, &format!("{path}.D"), normalize)?;
                    d
                }
                None => vec![1.0 / n as f64; n],
            };
            let d = Arc::new(Belief::from_dense(&d));
            let mut actions = Vec::with_capacity(f.b.len());
            let columns: Option<Vec<Arc<Columns>>> =
                f.b.iter()
                    .map(|(_, t)| match t {
                        Table::Columns(c) => Some(c.clone()),
                        Table::Dense(_) => None,
                    })
                    .collect();
            let key = columns.as_ref().map(|cs| cs.iter().map(|c| Arc::as_ptr(c) as usize).collect::<Vec<_>>());
            if let Some((_, b)) = key.as_ref().and_then(|k| shared_b.get(k)) {
                if f.b.iter().all(|(_, t)| t.shape() == [n, n]) {
                    let b = b.clone();
                    compiled.push(Factor {
                        name: f.name,
                        states: Arc::new(f.states),
                        d,
                        actions: Arc::new(f.b.into_iter().map(|(a, _)| a).collect()),
                        b,
                    });
                    continue;
                }
            }
            let mut b = Vec::with_capacity(f.b.len());
            for (a, t) in f.b {
                let bpath = format!("{path}.B.{a}");
                let what = "[next, current] over the factor's states";
                b.push(match t {
                    Table::Dense(mut t) => {
                        check_shape(&t, &[n, n], &bpath, what)?;
                        check_columns(&mut t, &bpath, normalize)?;
                        Transition::from_tensor(&t)
                    }
                    Table::Columns(t) => {
                        t.check(&[n, n], &bpath, what)?;
                        Transition::from_columns(&t)
                    }
                });
                actions.push(a);
            }
            let b = Arc::new(b);
            if let (Some(k), Some(cs)) = (key, columns) {
                shared_b.insert(k, (cs, b.clone()));
            }
            compiled.push(Factor { name: f.name, states: Arc::new(f.states), d, actions: Arc::new(actions), b });
        }
        let mut mods = Vec::with_capacity(modalities.len());
        for (i, m) in modalities.into_iter().enumerate() {
            let path = format!("modalities[{i}]");
            if m.factors.is_empty() {
                return Err(Error::invalid(
                    format!("{path}.factors"),
                    "is empty, expected the names of one or more factors",
                ));
            }
            let mut idx = Vec::with_capacity(m.factors.len());
            for (k, name) in m.factors.iter().enumerate() {
                let Some(f) = compiled.iter().position(|f| &f.name == name) else {
                    let known: Vec<&str> = compiled.iter().map(|f| f.name.as_str()).collect();
                    return Err(Error::invalid(
                        format!("{path}.factors[{k}]"),
                        format!("unknown factor {name:?}, expected one of {known:?}"),
                    ));
                };
                if idx.contains(&f) {
                    return Err(Error::invalid(
                        format!("{path}.factors[{k}]"),
                        format!("factor {name:?} is listed twice"),
                    ));
                }
                idx.push(f);
            }
            let outcomes = m.a.shape().first().copied().unwrap_or(0);
            if outcomes == 0 {
                return Err(Error::invalid(
                    format!("{path}.A.shape"),
                    format!("is {:?}, expected [outcomes, states...] with outcomes >= 1", m.a.shape()),
                ));
            }
            let mut expected = vec![outcomes];
            expected.extend(idx.iter().map(|&f| compiled[f].states.len()));
            let (apath, what) = (format!("{path}.A"), "[outcomes, states of each listed factor]");
            let a = match m.a {
                Table::Dense(mut a) => {
                    check_shape(&a, &expected, &apath, what)?;
                    check_columns(&mut a, &apath, normalize)?;
                    Arc::new(Likelihood::from_columns(&Columns::from_tensor(&a)))
                }
                Table::Columns(a) => match shared_a.get(&(Arc::as_ptr(&a) as usize)) {
                    Some((_, l)) if a.shape == expected => l.clone(),
                    _ => {
                        a.check(&expected, &apath, what)?;
                        let l = Arc::new(Likelihood::from_columns(&a));
                        shared_a.insert(Arc::as_ptr(&a) as usize, (a, l.clone()));
                        l
                    }
                },
            };
            mods.push(Modality { name: m.name, factors: idx, a });
        }
        Ok(Model { factors: compiled, modalities: mods })
    }

    /// Number of hidden-state factors.
    pub fn factor_count(&self) -> usize {
        self.factors.len()
    }

    /// Number of modalities.
    pub fn modality_count(&self) -> usize {
        self.modalities.len()
    }

    /// Name of factor `f`.
    pub fn factor_name(&self, f: usize) -> &str {
        &self.factors[f].name
    }

    /// The same model with its factors and modalities named anew (in index
    /// order): compiling a large model once and handing it to robots that
    /// name the same structure differently costs the names and the priors,
    /// not a second compilation nor a copy: A and B stay shared.
    pub fn renamed(&self, factors: Vec<String>, modalities: Vec<String>) -> Result<Model, Error> {
        if factors.len() != self.factors.len() || modalities.len() != self.modalities.len() {
            return Err(Error::new(
                ErrorKind::Invalid,
                "renamed",
                format!(
                    "{} factor and {} modality names for a model of {} and {}",
                    factors.len(),
                    modalities.len(),
                    self.factors.len(),
                    self.modalities.len()
                ),
            ));
        }
        for names in [&factors, &modalities] {
            let mut sorted: Vec<&String> = names.iter().collect();
            sorted.sort();
            if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                return Err(Error::new(ErrorKind::Invalid, "renamed", format!("the name {:?} is given twice", w[0])));
            }
        }
        let mut m = self.clone();
        for (f, name) in m.factors.iter_mut().zip(factors) {
            f.name = name;
        }
        for (x, name) in m.modalities.iter_mut().zip(modalities) {
            x.name = name;
        }
        Ok(m)
    }

    /// State names of factor `f`.
    pub fn states(&self, f: usize) -> &[String] {
        &self.factors[f].states
    }

    /// Action names of factor `f`, in index order.
    pub fn actions(&self, f: usize) -> &[String] {
        &self.factors[f].actions
    }

    /// Index of action `name` of factor `f`.
    pub fn action_index(&self, f: usize, name: &str) -> Option<usize> {
        self.factors[f].actions.iter().position(|a| a == name)
    }

    /// The prior D of factor `f`, every state's.
    pub fn prior(&self, f: usize) -> Vec<f64> {
        self.factors[f].d.to_dense()
    }

    /// D of factor `f` as it is kept (sparse where it holds few states).
    pub(crate) fn prior_belief(&self, f: usize) -> &Belief {
        &self.factors[f].d
    }

    /// The same model with D of factor `f` set to `d` (a robot's local
    /// model: the prior of a peer that enters it is what the robot knows of
    /// the peer's place). `d` must have one entry per state, none negative,
    /// summing to 1.
    pub fn with_prior(mut self, f: usize, d: Vec<f64>) -> Result<Model, Error> {
        let Some(fac) = self.factors.get_mut(f) else {
            return Err(Error::new(ErrorKind::Invalid, "with_prior", format!("there is no factor {f}")));
        };
        let sum: f64 = d.iter().sum();
        if d.len() != fac.states.len() || d.iter().any(|&x| x < 0.0) || (sum - 1.0).abs() > SUM_TOLERANCE {
            return Err(Error::new(
                ErrorKind::Invalid,
                format!("{}.D", fac.name),
                format!(
                    "has {} entries summing to {sum}, expected {} non-negative ones summing to 1",
                    d.len(),
                    fac.states.len()
                ),
            ));
        }
        fac.d = Arc::new(Belief::from_dense(&d));
        Ok(self)
    }

    /// [`Model::with_prior`] from the entries of D other than 0, ascending
    /// by state (a robot's filter holds a few places of the map): the same
    /// model, without a vector over every state.
    pub(crate) fn with_prior_entries(mut self, f: usize, entries: &[(usize, f64)]) -> Result<Model, Error> {
        let Some(fac) = self.factors.get_mut(f) else {
            return Err(Error::new(ErrorKind::Invalid, "with_prior", format!("there is no factor {f}")));
        };
        let n = fac.states.len();
        let sum: f64 = entries.iter().map(|&(_, x)| x).sum();
        let ascending = entries.windows(2).all(|w| w[0].0 < w[1].0);
        let fits = entries.iter().all(|&(s, x)| s < n && x >= 0.0);
        if !ascending || !fits || (sum - 1.0).abs() > SUM_TOLERANCE {
            return Err(Error::new(
                ErrorKind::Invalid,
                format!("{}.D", fac.name),
                format!(
                    "has {} entries summing to {sum}, expected non-negative ones of {n} states, ascending, summing to 1",
                    entries.len()
                ),
            ));
        }
        fac.d = Arc::new(Belief::from_entries(n, entries.iter().copied()));
        Ok(self)
    }

    /// Name of modality `m`.
    pub fn modality_name(&self, m: usize) -> &str {
        &self.modalities[m].name
    }

    /// Number of outcomes of modality `m`.
    pub fn outcomes(&self, m: usize) -> usize {
        self.modalities[m].a.outcomes()
    }

    /// Factor indices modality `m` depends on, in A's axis order.
    pub fn modality_factors(&self, m: usize) -> &[usize] {
        &self.modalities[m].factors
    }

    /// Checks a decision's dimensions against the model: one belief per
    /// factor of the right length, one C per modality, observations in range,
    /// policies whose steps give one known action per factor, E of the right
    /// length. Paths are those of the model file.
    pub fn check_inputs(&self, d: &Inputs) -> Result<(), Error> {
        self.check_inputs_over(d.beliefs.iter().map(Vec::len), &d.c, d)
    }

    /// [`Model::check_inputs`] with the beliefs' sizes and C given apart
    /// (beliefs kept sparse and C borrowed, outside `d`).
    pub(crate) fn check_inputs_over(
        &self,
        beliefs: impl ExactSizeIterator<Item = usize>,
        c: &[Vec<f64>],
        d: &Inputs,
    ) -> Result<(), Error> {
        if beliefs.len() != self.factors.len() {
            return Err(Error::invalid(
                "factors",
                format!("{} beliefs given, expected one per factor ({})", beliefs.len(), self.factors.len()),
            ));
        }
        for (f, (len, fac)) in beliefs.zip(&self.factors).enumerate() {
            if len != fac.states.len() {
                return Err(Error::invalid(
                    format!("factors[{f}].belief"),
                    format!("has {len} entries, expected {} (one per state)", fac.states.len()),
                ));
            }
        }
        if c.len() != self.modalities.len() || d.observations.len() != self.modalities.len() {
            return Err(Error::invalid(
                "modalities",
                format!("C or observation given for {} modalities, expected {}", c.len(), self.modalities.len()),
            ));
        }
        for (m, (c, o)) in c.iter().zip(&d.observations).enumerate() {
            let n = self.outcomes(m);
            if c.len() != n {
                return Err(Error::invalid(
                    format!("modalities[{m}].C"),
                    format!("has {} entries, expected {n} (one per outcome)", c.len()),
                ));
            }
            if let Some(i) = c.iter().position(|x| !x.is_finite()) {
                return Err(Error::invalid(
                    format!("modalities[{m}].C[{i}]"),
                    "is not finite, expected a log-preference",
                ));
            }
            if let Some(o) = *o {
                if o >= n {
                    return Err(Error::invalid(
                        format!("modalities[{m}].observation"),
                        format!("is {o}, expected an outcome index below {n}"),
                    ));
                }
            }
        }
        if d.policies.is_empty() {
            return Err(Error::invalid("policies", "is empty, expected at least one policy"));
        }
        for (p, pol) in d.policies.iter().enumerate() {
            if pol.steps.is_empty() {
                return Err(Error::invalid(format!("policies[{p}].steps"), "is empty, expected one or more steps"));
            }
            for (t, step) in pol.steps.iter().enumerate() {
                if step.len() != self.factors.len() {
                    return Err(Error::invalid(
                        format!("policies[{p}].steps[{t}]"),
                        format!("has {} actions, expected one per factor ({})", step.len(), self.factors.len()),
                    ));
                }
                for (f, &a) in step.iter().enumerate() {
                    if a >= self.factors[f].actions.len() {
                        return Err(Error::invalid(
                            format!("policies[{p}].steps[{t}][{f}]"),
                            format!("action index {a} out of range for factor {:?}", self.factors[f].name),
                        ));
                    }
                }
            }
        }
        if !d.e.is_empty() && d.e.len() != d.policies.len() {
            return Err(Error::invalid(
                "E",
                format!("has {} entries, expected {} (one per policy)", d.e.len(), d.policies.len()),
            ));
        }
        if !d.gamma.is_finite() {
            return Err(Error::invalid("gamma", "is not finite, expected a number"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_given_once_are_compiled_once() {
        let b: Table = Columns::from_tensor(&Tensor::identity(2)).into();
        let a: Table = Columns::from_tensor(&Tensor { shape: vec![2, 2], data: vec![0.9, 0.1, 0.1, 0.9] }).into();
        let spec = |name: &str| FactorSpec {
            name: name.into(),
            states: vec!["x".into(), "y".into()],
            d: None,
            b: vec![("stay".into(), b.clone())],
        };
        let modality = |name: &str, f: &str| ModalitySpec { name: name.into(), factors: vec![f.into()], a: a.clone() };
        let m = Model::new(
            vec![spec("f0"), spec("f1")],
            vec![modality("o0", "f0"), modality("o1", "f1")],
            Normalize::Reject,
        )
        .unwrap();
        assert!(Arc::ptr_eq(&m.factors[0].b, &m.factors[1].b));
        assert!(Arc::ptr_eq(&m.modalities[0].a, &m.modalities[1].a));
        // a shared table of the wrong shape is still an error
        let three = FactorSpec { states: vec!["x".into(), "y".into(), "z".into()], ..spec("f2") };
        let e = Model::new(vec![spec("f0"), three], vec![modality("o0", "f0")], Normalize::Reject).unwrap_err();
        assert!(e.to_string().contains("factors[1].B.stay.shape"), "{e}");
    }

    #[test]
    fn a_renamed_model_shares_a_and_b() {
        let spec = |name: &str| FactorSpec {
            name: name.into(),
            states: vec!["x".into(), "y".into()],
            d: None,
            b: vec![("stay".into(), Tensor::identity(2).into())],
        };
        let a = Tensor { shape: vec![2, 2], data: vec![0.9, 0.1, 0.1, 0.9] };
        let m = Model::new(
            vec![spec("f0")],
            vec![ModalitySpec { name: "o".into(), factors: vec!["f0".into()], a: a.into() }],
            Normalize::Reject,
        )
        .unwrap();
        let r = m.renamed(vec!["r7".into()], vec!["pos_r7".into()]).unwrap();
        assert_eq!((r.factor_name(0), m.factor_name(0)), ("r7", "f0"));
        assert!(Arc::ptr_eq(&r.modalities[0].a, &m.modalities[0].a));
        assert!(Arc::ptr_eq(&r.factors[0].b, &m.factors[0].b));
    }
}
