//! State inference: the posterior over hidden states from the observations
//! and a prior (Algorithm 1 line 6, "update belief state").
//!
//! Exact Bayes when every observed modality depends on one factor; otherwise
//! mean-field fixed-point iteration as pymdp's `run_vanilla_fpi`: start flat,
//! update every factor from the others' previous marginals, stop after 10
//! iterations or when F changes by less than 1e-3.

use super::belief::Belief;
use super::error::Error;
use super::maths::{ln_clip, softmax};
use super::model::Model;

/// At most this many fixed-point iterations.
pub const MAX_ITERATIONS: usize = 10;
/// Stop iterating when F changes by less than this.
pub const F_TOLERANCE: f64 = 1e-3;

/// The result of state inference.
#[derive(Clone, Debug, PartialEq)]
pub struct StatePosterior {
    /// Posterior marginal per factor.
    pub beliefs: Vec<Vec<f64>>,
    /// Fixed-point iterations run (1 for exact Bayes).
    pub iterations: usize,
    /// Variational free energy of the posterior:
    /// `sum_f q_f (ln q_f - ln prior_f) - E_q[sum_m ln A_m(o_m, s)]`.
    pub free_energy: f64,
}

impl Model {
    /// `B_a b` for every factor: the prior of the next step after taking
    /// `actions` (one action index per factor) from `beliefs`.
    pub fn predict_states(&self, beliefs: &[Vec<f64>], actions: &[usize]) -> Result<Vec<Vec<f64>>, Error> {
        self.check_beliefs(beliefs, "belief")?;
        let sparse: Vec<Belief> = beliefs.iter().map(|b| Belief::from_dense(b)).collect();
        Ok(self.predict_beliefs(&sparse, actions)?.iter().map(Belief::to_dense).collect())
    }

    /// [`Model::predict_states`] over beliefs kept sparse: the work is over
    /// the states they hold, not every state of the factor.
    pub(crate) fn predict_beliefs(&self, beliefs: &[Belief], actions: &[usize]) -> Result<Vec<Belief>, Error> {
        self.check_sizes(beliefs.iter().map(Belief::len), "belief")?;
        if actions.len() != self.factors.len() {
            return Err(Error::invalid(
                "actions",
                format!("has {} actions, expected one per factor ({})", actions.len(), self.factors.len()),
            ));
        }
        let mut acc = Default::default();
        let mut out = Vec::with_capacity(beliefs.len());
        for (f, (b, &a)) in beliefs.iter().zip(actions).enumerate() {
            let Some(t) = self.factors[f].b.get(a) else {
                return Err(Error::invalid(
                    format!("actions[{f}]"),
                    format!("action index {a} out of range for factor {:?}", self.factors[f].name),
                ));
            };
            out.push(t.apply(b, &mut acc));
        }
        Ok(out)
    }

    /// [`Model::infer_states`] over beliefs kept sparse (Algorithm 1 line
    /// 6): exact Bayes over the states the prior holds, bit for bit what
    /// the dense path gives; the mean-field case goes through it.
    pub(crate) fn infer_beliefs(
        &self,
        prior: &[Belief],
        observations: &[Option<usize>],
    ) -> Result<(Vec<Belief>, f64), Error> {
        self.check_sizes(prior.iter().map(Belief::len), "prior")?;
        let observed: Vec<(usize, usize)> =
            observations.iter().enumerate().filter_map(|(m, o)| o.map(|o| (m, o))).collect();
        let valid = observations.len() == self.modalities.len()
            && observed.iter().all(|&(m, o)| o < self.outcomes(m) && self.modalities[m].factors.len() == 1);
        if valid {
            if let Some(q) = self.bayes_sparse(prior, &observed) {
                let mut complexity = 0.0;
                for (b, p) in q.iter().zip(prior) {
                    let mut s = 0.0;
                    b.for_each(|i, x| s += x * (ln_clip(x) - ln_clip(p.get(i))));
                    complexity += s;
                }
                let f = complexity + self.free_energy_of(&q, observations);
                return Ok((q, f));
            }
        }
        let dense: Vec<Vec<f64>> = prior.iter().map(Belief::to_dense).collect();
        let post = self.infer_states(&dense, observations)?;
        Ok((post.beliefs.iter().map(|b| Belief::from_dense(b)).collect(), post.free_energy))
    }

    /// [`Model::bayes`] over the states each prior holds.
    fn bayes_sparse(&self, prior: &[Belief], observed: &[(usize, usize)]) -> Option<Vec<Belief>> {
        prior
            .iter()
            .enumerate()
            .map(|(f, p)| {
                let mine: Vec<(usize, usize)> =
                    observed.iter().copied().filter(|&(m, _)| self.modalities[m].factors[0] == f).collect();
                let mut x: Vec<(usize, f64)> = Vec::with_capacity(p.nnz());
                p.for_each(|s, v| {
                    let v = mine.iter().fold(v, |v, &(m, o)| v * self.modalities[m].a.entry(o, s));
                    x.push((s, v));
                });
                let z: f64 = x.iter().map(|&(_, v)| v).sum();
                if !(z > 0.0 && z.is_finite()) {
                    return None;
                }
                Some(Belief::from_entries(p.len(), x.into_iter().map(|(s, v)| (s, v / z))))
            })
            .collect()
    }

    /// The posterior over states given `prior` (D, or `B_a` applied to the
    /// previous belief) and the observed outcome of each modality (`None`
    /// for a modality not observed now).
    pub fn infer_states(&self, prior: &[Vec<f64>], observations: &[Option<usize>]) -> Result<StatePosterior, Error> {
        self.check_beliefs(prior, "prior")?;
        if observations.len() != self.modalities.len() {
            return Err(Error::invalid(
                "modalities",
                format!(
                    "{} observations given, expected one per modality ({})",
                    observations.len(),
                    self.modalities.len()
                ),
            ));
        }
        for (m, o) in observations.iter().enumerate() {
            if let Some(o) = *o {
                if o >= self.outcomes(m) {
                    return Err(Error::invalid(
                        format!("modalities[{m}].observation"),
                        format!("is {o}, expected an outcome index below {}", self.outcomes(m)),
                    ));
                }
            }
        }
        let ln_prior: Vec<Vec<f64>> = prior.iter().map(|p| p.iter().map(|&x| ln_clip(x)).collect()).collect();
        let observed: Vec<(usize, usize)> =
            observations.iter().enumerate().filter_map(|(m, o)| o.map(|o| (m, o))).collect();
        let exact = observed.iter().all(|&(m, _)| self.modalities[m].factors.len() == 1);

        if exact {
            if let Some(q) = self.bayes(prior, &observed) {
                let f = self.complexity(&q, &ln_prior) + self.free_energy_of(&q, observations);
                return Ok(StatePosterior {
                    beliefs: q.iter().map(Belief::to_dense).collect(),
                    iterations: 1,
                    free_energy: f,
                });
            }
        }
        let nf = self.factors.len();
        let mut q: Vec<Belief> = if exact {
            prior.iter().map(|p| Belief::Dense(p.clone())).collect()
        } else {
            self.factors.iter().map(|f| Belief::Dense(vec![1.0 / f.states.len() as f64; f.states.len()])).collect()
        };
        let mut prev_f = self.complexity(&q, &ln_prior);
        let mut iterations = 0;
        loop {
            iterations += 1;
            let mut next = Vec::with_capacity(nf);
            for (f, lp) in ln_prior.iter().enumerate() {
                let mut x = lp.clone();
                for &(m, o) in &observed {
                    let modality = &self.modalities[m];
                    let Some(j) = modality.factors.iter().position(|&k| k == f) else { continue };
                    let bs: Vec<&Belief> = modality.factors.iter().map(|&k| &q[k]).collect();
                    for (xi, mi) in x.iter_mut().zip(modality.a.ln_row_message(o, &bs, j)) {
                        *xi += mi;
                    }
                }
                next.push(Belief::Dense(softmax(&x)));
            }
            q = next;
            let f_now = self.complexity(&q, &ln_prior) + self.free_energy_of(&q, observations);
            let df = (prev_f - f_now).abs();
            prev_f = f_now;
            if exact || iterations >= MAX_ITERATIONS || df < F_TOLERANCE {
                break;
            }
        }
        Ok(StatePosterior { beliefs: q.iter().map(Belief::to_dense).collect(), iterations, free_energy: prev_f })
    }

    /// Exact Bayes when each observed modality depends on one factor:
    /// `q_f(s) = prior_f(s) prod_m A_m(o_m, s) / Z`. A state the prior or
    /// an observation rules out keeps probability 0 (through the logs,
    /// `softmax(ln prior + ln A)`, it would keep the floor's e^-37 or
    /// e^-74 of every state, and every rollout of Algorithm 2 would walk
    /// the whole map). `None` when an observation rules out every state the
    /// prior allows (the caller then goes through the logs, whose floor
    /// lets the observation win).
    fn bayes(&self, prior: &[Vec<f64>], observed: &[(usize, usize)]) -> Option<Vec<Belief>> {
        prior
            .iter()
            .enumerate()
            .map(|(f, p)| {
                let mut x = p.clone();
                for &(m, o) in observed.iter().filter(|&&(m, _)| self.modalities[m].factors[0] == f) {
                    x.iter_mut().zip(self.modalities[m].a.row(o)).for_each(|(xi, a)| *xi *= a);
                }
                let z: f64 = x.iter().sum();
                if !(z > 0.0 && z.is_finite()) {
                    return None;
                }
                x.iter_mut().for_each(|xi| *xi /= z);
                Some(Belief::from_dense(&x))
            })
            .collect()
    }

    /// `sum_f q_f (ln q_f - ln prior_f)`, the complexity part of F.
    fn complexity(&self, q: &[Belief], ln_prior: &[Vec<f64>]) -> f64 {
        q.iter()
            .zip(ln_prior)
            .map(|(b, lp)| {
                let mut s = 0.0;
                b.for_each(|i, x| s += x * (ln_clip(x) - lp[i]));
                s
            })
            .sum()
    }

    fn check_beliefs(&self, beliefs: &[Vec<f64>], what: &str) -> Result<(), Error> {
        self.check_sizes(beliefs.iter().map(Vec::len), what)
    }

    /// That there is one belief per factor, each of `sizes` the factor's
    /// number of states.
    fn check_sizes(&self, sizes: impl ExactSizeIterator<Item = usize>, what: &str) -> Result<(), Error> {
        if sizes.len() != self.factors.len() {
            return Err(Error::invalid(
                what,
                format!("{} vectors given, expected one per factor ({})", sizes.len(), self.factors.len()),
            ));
        }
        for (f, len) in sizes.enumerate() {
            if len != self.factors[f].states.len() {
                return Err(Error::invalid(
                    format!("{what}[{f}]"),
                    format!(
                        "has {len} entries, expected {} (one per state of {:?})",
                        self.factors[f].states.len(),
                        self.factors[f].name
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::navigation::{Arrival, Navigation};
    use crate::world::{Map, Sensors};

    /// The sparse path is the dense one, bit for bit: the IIBT node keeps
    /// its beliefs sparse, and every golden was made by the dense path.
    #[test]
    fn sparse_and_dense_state_inference_agree_bit_for_bit() {
        let map = Map::from_rows(&["....@...", "..@.....", "........", "...@..@."]).unwrap();
        let nav = Navigation {
            map: &map,
            robots: vec!["r1".into(), "r2".into()],
            goals: vec![5, 20],
            obstacles: vec![],
            waypoints: vec![],
            sensors: Sensors { own: 0.9952, peer: 0.904 },
            arrival: Arrival::Any,
        };
        let model = nav.build().unwrap().model;
        let n = map.cells();
        let mut prior = vec![vec![0.0; n], vec![0.0; n]];
        (prior[0][9], prior[0][10], prior[0][17]) = (0.5, 0.3, 0.2);
        (prior[1][22], prior[1][30]) = (0.75, 0.25);
        let sparse: Vec<Belief> = prior.iter().map(|p| Belief::from_dense(p)).collect();
        for actions in [[0, 1], [2, 4], [4, 3]] {
            let dense_next = model.predict_states(&prior, &actions).unwrap();
            let sparse_next = model.predict_beliefs(&sparse, &actions).unwrap();
            for obs in [vec![Some(10), Some(22), None], vec![Some(18), None, None], vec![None, Some(0), None]] {
                let want = model.infer_states(&dense_next, &obs).unwrap();
                let (got, f) = model.infer_beliefs(&sparse_next, &obs).unwrap();
                assert_eq!(f.to_bits(), want.free_energy.to_bits(), "F, {actions:?} {obs:?}");
                for (g, w) in got.iter().zip(&want.beliefs) {
                    assert!(g.bit_equal(&Belief::from_dense(w)), "{actions:?} {obs:?}: {g:?} against {w:?}");
                }
            }
        }
        // an observation the prior rules out goes through the logs, as the
        // dense path does
        let (got, _) = model.infer_beliefs(&sparse, &[Some(0), None, None]).unwrap();
        let want = model.infer_states(&prior, &[Some(0), None, None]).unwrap();
        assert!(got[0].bit_equal(&Belief::from_dense(&want.beliefs[0])));
    }
}
