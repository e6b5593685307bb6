//! The structured engine (prefix tries, sparse beliefs, background-plus-
//! exceptions A) against a plain dense implementation of Algorithm 2 written
//! straight from the formulas, on random models with shared factors, sparse
//! B, zero beliefs and shared policy prefixes.

use iibt::infer::maths::{entropy, ln_clip, log_softmax, softmax};
use iibt::infer::{Columns, Efe, FactorSpec, Inputs, ModalitySpec, Model, Normalize, Policy, Table, Tensor};
use proptest::prelude::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A distribution over `n` entries; sometimes one-hot, sometimes with zeros.
    fn dist(&mut self, n: usize) -> Vec<f64> {
        let mut p: Vec<f64> = match self.below(4) {
            0 => {
                let mut p = vec![0.0; n];
                p[self.below(n)] = 1.0;
                p
            }
            1 => (0..n).map(|_| if self.below(2) == 0 { 0.0 } else { self.unit() + 0.01 }).collect(),
            _ => (0..n).map(|_| self.unit() + 0.01).collect(),
        };
        if p.iter().all(|&x| x == 0.0) {
            p[0] = 1.0;
        }
        let s: f64 = p.iter().sum();
        p.iter_mut().for_each(|x| *x /= s);
        p
    }
}

struct Case {
    factors: Vec<FactorSpec>,
    modalities: Vec<ModalitySpec>,
    inputs: Inputs,
}

fn columns_tensor(rng: &mut Rng, rows: usize, dims: &[usize], background: bool) -> Tensor {
    let mut shape = vec![rows];
    shape.extend_from_slice(dims);
    let mut t = Tensor::filled(shape, 0.0);
    let cols = t.columns();
    let shared = rng.dist(rows);
    for c in 0..cols {
        let col = if background && rng.below(3) > 0 { shared.clone() } else { rng.dist(rows) };
        for (r, x) in col.into_iter().enumerate() {
            t.set(r, c, x);
        }
    }
    t
}

fn case(seed: u64) -> Case {
    let mut rng = Rng(seed | 1);
    let nf = 1 + rng.below(3);
    let mut factors = Vec::new();
    for f in 0..nf {
        let n = 2 + rng.below(5);
        let na = 1 + rng.below(3);
        let b = (0..na).map(|a| (format!("a{a}"), columns_tensor(&mut rng, n, &[n], false).into())).collect();
        factors.push(FactorSpec {
            name: format!("f{f}"),
            states: (0..n).map(|s| format!("s{s}")).collect(),
            d: None,
            b,
        });
    }
    let nm = 1 + rng.below(4);
    let mut modalities = Vec::new();
    for m in 0..nm {
        let first = rng.below(nf);
        let mut fs = vec![first];
        if nf > 1 && rng.below(2) == 0 {
            let second = (first + 1 + rng.below(nf - 1)) % nf;
            fs.push(second);
        }
        let dims: Vec<usize> = fs.iter().map(|&f| factors[f].states.len()).collect();
        let outcomes = 2 + rng.below(4);
        let background = rng.below(2) == 0;
        let a = columns_tensor(&mut rng, outcomes, &dims, background);
        modalities.push(ModalitySpec {
            name: format!("m{m}"),
            factors: fs.iter().map(|&f| format!("f{f}")).collect(),
            a: a.into(),
        });
    }
    let beliefs = factors.iter().map(|f| rng.dist(f.states.len())).collect();
    let c = modalities.iter().map(|m| (0..m.a.shape()[0]).map(|_| rng.unit() * 4.0 - 2.0).collect()).collect();
    let observations = modalities.iter().map(|m| (rng.below(2) == 0).then(|| rng.below(m.a.shape()[0]))).collect();
    let np = 1 + rng.below(6);
    let steps = 1 + rng.below(4);
    let mut policies: Vec<Policy> = Vec::new();
    for p in 0..np {
        let mut s: Vec<Vec<usize>> =
            (0..steps).map(|_| factors.iter().map(|f| rng.below(f.b.len())).collect()).collect();
        if p > 0 && rng.below(2) == 0 {
            // share a prefix with an earlier policy
            let other = &policies[rng.below(p)].steps;
            let k = rng.below(steps);
            s[..k].clone_from_slice(&other[..k]);
        }
        policies.push(Policy { name: format!("p{p}"), steps: s, parts: Vec::new() });
    }
    let e = if rng.below(2) == 0 { Vec::new() } else { rng.dist(np) };
    let efe = if rng.below(4) == 0 { Efe::Risk } else { Efe::Standard };
    let gamma = rng.unit() * 3.0;
    Case { factors, modalities, inputs: Inputs { beliefs, c, observations, policies, e, gamma, efe } }
}

/// Outer product of the beliefs of `fs`, row-major.
fn joint(beliefs: &[Vec<f64>], fs: &[usize]) -> Vec<f64> {
    let mut j = vec![1.0];
    for &f in fs {
        j = j.iter().flat_map(|&x| beliefs[f].iter().map(move |&y| x * y)).collect();
    }
    j
}

fn factor_index(c: &Case, name: &str) -> usize {
    c.factors.iter().position(|f| f.name == name).unwrap()
}

fn dense_g(c: &Case) -> Vec<f64> {
    let d = &c.inputs;
    d.policies
        .iter()
        .map(|pol| {
            let mut b = d.beliefs.clone();
            let mut g = 0.0;
            for step in &pol.steps {
                for (f, &a) in step.iter().enumerate() {
                    let t = &c.factors[f].b[a].1;
                    let n = b[f].len();
                    b[f] = (0..n).map(|i| (0..n).map(|j| t.at(i, j) * b[f][j]).sum()).collect();
                }
                for (m, spec) in c.modalities.iter().enumerate() {
                    let fs: Vec<usize> = spec.factors.iter().map(|n| factor_index(c, n)).collect();
                    let w = joint(&b, &fs);
                    let (rows, cols) = (spec.a.shape()[0], spec.a.columns());
                    let q: Vec<f64> = (0..rows).map(|o| (0..cols).map(|s| spec.a.at(o, s) * w[s]).sum()).collect();
                    let lp = log_softmax(&d.c[m]);
                    g += q.iter().zip(&lp).map(|(&x, &l)| x * (ln_clip(x) - l)).sum::<f64>();
                    if d.efe == Efe::Standard {
                        g += (0..cols)
                            .map(|s| w[s] * entropy(&(0..rows).map(|o| spec.a.at(o, s)).collect::<Vec<_>>()))
                            .sum::<f64>();
                    }
                }
            }
            g
        })
        .collect()
}

fn dense_f(c: &Case) -> f64 {
    let d = &c.inputs;
    let mut f = 0.0;
    for (m, spec) in c.modalities.iter().enumerate() {
        if let Some(o) = d.observations[m] {
            let fs: Vec<usize> = spec.factors.iter().map(|n| factor_index(c, n)).collect();
            let w = joint(&d.beliefs, &fs);
            f -= (0..spec.a.columns()).map(|s| w[s] * ln_clip(spec.a.at(o, s))).sum::<f64>();
        }
    }
    f
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn engine_matches_dense_reference(seed in any::<u64>()) {
        let c = case(seed);
        let model = Model::new(c.factors.clone(), c.modalities.clone(), Normalize::Reject).unwrap();
        let r = model.infer_policies(&c.inputs).unwrap();
        let g = dense_g(&c);
        let f = dense_f(&c);
        for (p, (&x, &y)) in r.g.iter().zip(&g).enumerate() {
            prop_assert!((x - y).abs() < 1e-9 * (1.0 + y.abs()), "G[{}]: {} vs {}", p, x, y);
        }
        prop_assert!((r.f - f).abs() < 1e-9 * (1.0 + f.abs()), "F: {} vs {}", r.f, f);
        let n = g.len();
        let e_sum: f64 = c.inputs.e.iter().sum();
        let score: Vec<f64> = (0..n).map(|p| {
            let ln_e = if c.inputs.e.is_empty() { -(n as f64).ln() } else { ln_clip(c.inputs.e[p] / e_sum) };
            ln_e - f - c.inputs.gamma * g[p]
        }).collect();
        let q = softmax(&score);
        for (&x, &y) in r.q.iter().zip(&q) {
            prop_assert!((x - y).abs() < 1e-9);
        }
    }

    #[test]
    fn a_model_given_by_columns_decides_as_the_dense_one(seed in any::<u64>()) {
        let c = case(seed);
        let by_columns = |t: &Table| Table::from(Columns::from_tensor(&t.to_tensor()));
        let factors: Vec<FactorSpec> = c.factors.iter().map(|f| FactorSpec {
            b: f.b.iter().map(|(a, t)| (a.clone(), by_columns(t))).collect(),
            ..f.clone()
        }).collect();
        let modalities: Vec<ModalitySpec> =
            c.modalities.iter().map(|m| ModalitySpec { a: by_columns(&m.a), ..m.clone() }).collect();
        let dense = Model::new(c.factors.clone(), c.modalities.clone(), Normalize::Reject).unwrap();
        let sparse = Model::new(factors, modalities, Normalize::Reject).unwrap();
        let (x, y) = (dense.infer_policies(&c.inputs).unwrap(), sparse.infer_policies(&c.inputs).unwrap());
        prop_assert_eq!((x.g, x.f, x.q), (y.g, y.f, y.q));
    }

    #[test]
    fn exact_bayes_matches_normalised_product(seed in any::<u64>()) {
        let c = case(seed);
        // keep single-factor modalities only, every one observed
        let modalities: Vec<ModalitySpec> = c.modalities.iter().filter(|m| m.factors.len() == 1).cloned().collect();
        prop_assume!(!modalities.is_empty());
        let model = Model::new(c.factors.clone(), modalities.clone(), Normalize::Reject).unwrap();
        let obs: Vec<Option<usize>> = modalities.iter().enumerate().map(|(i, m)| Some(i % m.a.shape()[0])).collect();
        let post = model.infer_states(&c.inputs.beliefs, &obs).unwrap();
        prop_assert_eq!(post.iterations, 1);
        // the plain product, or through the logs' floor (1e-16) where an
        // observation rules out every state the prior allows
        let product = |floor: f64| -> Vec<Vec<f64>> {
            c.inputs.beliefs.iter().enumerate().map(|(f, prior)| {
                let mut p: Vec<f64> = prior.iter().map(|&x| x.max(floor)).collect();
                for (m, spec) in modalities.iter().enumerate() {
                    if factor_index(&c, &spec.factors[0]) == f {
                        let o = obs[m].unwrap();
                        for (s, x) in p.iter_mut().enumerate() {
                            *x *= spec.a.at(o, s).max(floor);
                        }
                    }
                }
                p
            }).collect()
        };
        let plain = product(0.0);
        let exact = plain.iter().all(|p| p.iter().sum::<f64>() > 0.0);
        let want = if exact { plain } else { product(1e-16) };
        for (f, p) in want.iter().enumerate() {
            let sum: f64 = p.iter().sum();
            for (s, x) in p.iter().enumerate() {
                prop_assert!((post.beliefs[f][s] - x / sum).abs() < 1e-9, "factor {} state {}", f, s);
                // a state the prior or an observation rules out stays out
                prop_assert!(!exact || *x != 0.0 || post.beliefs[f][s] == 0.0, "factor {} state {}", f, s);
            }
        }
    }
}

#[test]
fn mean_field_recovers_a_coupled_state() {
    // Two binary factors seen only through their XOR-like joint outcome plus
    // a weak direct view of the first: mean field must settle on the
    // consistent corner, within the iteration cap.
    let b = vec![("stay".to_string(), Tensor::identity(2).into())];
    let factors = vec![
        FactorSpec { name: "x".into(), states: vec!["0".into(), "1".into()], d: None, b: b.clone() },
        FactorSpec { name: "y".into(), states: vec!["0".into(), "1".into()], d: None, b },
    ];
    let same = Tensor { shape: vec![2, 2, 2], data: vec![0.95, 0.05, 0.05, 0.95, 0.05, 0.95, 0.95, 0.05] };
    let view = Tensor { shape: vec![2, 2], data: vec![0.7, 0.3, 0.3, 0.7] };
    let model = Model::new(
        factors,
        vec![
            ModalitySpec { name: "same".into(), factors: vec!["x".into(), "y".into()], a: same.into() },
            ModalitySpec { name: "vx".into(), factors: vec!["x".into()], a: view.into() },
        ],
        Normalize::Reject,
    )
    .unwrap();
    let post = model.infer_states(&[vec![0.5, 0.5], vec![0.5, 0.5]], &[Some(0), Some(1)]).unwrap();
    assert!(post.iterations > 1 && post.iterations <= 10);
    assert!(post.beliefs[0][1] > 0.6, "x leans to 1: {:?}", post.beliefs);
    assert!(post.beliefs[1][1] > 0.5, "y agrees with x: {:?}", post.beliefs);
}
