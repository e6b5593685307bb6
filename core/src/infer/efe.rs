//! InteractiveInfer, the paper's Algorithm 2: expected free energy G of every
//! candidate policy, the variational free energy F of the current belief, and
//! the posterior `Q(pi) = softmax(ln E - F - gamma G)`.
//!
//! Policies usually share structure: a joint policy is a product of per-robot
//! paths, paths with inserted waits share prefixes, and paths that end on
//! one goal hold the same belief there however they came. A factor's
//! rolled-out belief depends only on that factor's own actions so far, and
//! a modality's cost at a step only on the beliefs of its factors (C is the
//! same at every step), so each factor's distinct beliefs are interned
//! (`Rollouts`: bit-equal beliefs are one, each rolled out once per action)
//! and a modality's cost is memoised on the interned beliefs of its factors.
//! The result is the same sum, bit for bit, as the plain per-policy loop.

use rustc_hash::FxHashMap;

use super::belief::{Accumulator, Belief};
use super::error::Error;
use super::likelihood::Prediction;
use super::maths::{argmax, ln_clip, log_sum_exp};
use super::model::{Efe, Inputs, Model};
use super::transition::Transition;

/// The outcome of one decision (Algorithm 2's output).
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyPosterior {
    /// Expected free energy per policy, summed over steps and modalities.
    pub g: Vec<f64>,
    /// Variational free energy of the current belief (policy independent).
    pub f: f64,
    /// `Q(pi)`.
    pub q: Vec<f64>,
    /// Index of the MAP policy (lowest index on ties).
    pub map: usize,
}

/// The distinct beliefs one factor's rollouts reach in a decision (the
/// current belief first), each stored once, and the moves between them.
#[derive(Debug, Default)]
struct Rollouts {
    beliefs: Vec<Belief>,
    /// Interned beliefs by fingerprint.
    by_print: FxHashMap<u64, Vec<u32>>,
    /// `next[id * actions + a]`: the belief after action `a` from belief
    /// `id`, `UNSEEN` until rolled out.
    next: Vec<u32>,
    actions: usize,
}

const UNSEEN: u32 = u32::MAX;

impl Rollouts {
    /// Starts over from the current belief `root` (id 0).
    fn reset(&mut self, root: Belief, actions: usize) {
        self.beliefs.clear();
        self.by_print.clear();
        self.next.clear();
        self.actions = actions;
        self.intern(root);
    }

    /// The id of belief `b`: that of a bit-equal one seen before, or a new
    /// one.
    fn intern(&mut self, b: Belief) -> u32 {
        let same = self.by_print.entry(b.fingerprint()).or_default();
        if let Some(&id) = same.iter().find(|&&id| self.beliefs[id as usize].bit_equal(&b)) {
            return id;
        }
        let id = self.beliefs.len() as u32;
        same.push(id);
        self.beliefs.push(b);
        self.next.resize(self.next.len() + self.actions, UNSEEN);
        id
    }

    /// The belief after `action` from belief `from`: `b' = B_a b`
    /// (Algorithm 2 line 3), rolled out the first time only.
    fn step(&mut self, from: u32, action: usize, b: &[Transition], acc: &mut Accumulator) -> u32 {
        let k = from as usize * self.actions + action;
        if self.next[k] == UNSEEN {
            let next = b[action].apply(&self.beliefs[from as usize], acc);
            self.next[k] = self.intern(next);
        }
        self.next[k]
    }
}

/// Scratch memory for decisions, reused across calls to avoid reallocation.
#[derive(Debug, Default)]
pub struct Workspace {
    acc: Accumulator,
    prediction: Prediction,
    ln_p: Vec<Vec<f64>>,
    /// The C each of `ln_p` is `ln softmax` of.
    ln_p_of: Vec<Vec<f64>>,
    rollouts: Vec<Rollouts>,
    /// A one-factor modality's cost by its factor's belief id (NaN: not yet).
    memo: Vec<Vec<f64>>,
    /// A modality over several factors: its cost by their belief ids.
    memo_joint: Vec<FxHashMap<Box<[u32]>, f64>>,
    cursor: Vec<u32>,
    key: Vec<u32>,
}

/// Most states of scratch a workspace keeps between decisions
/// ([`Workspace::trim`]): every one of a 32x32 map, many times over.
const KEEP_STATES: usize = 1 << 16;

impl Workspace {
    /// Frees the scratch of a model larger than a small map's (above
    /// [`KEEP_STATES`] states of a factor or outcomes of a modality), so
    /// that what a robot keeps between decisions does not grow with the
    /// map; a small model's stays for the next decision.
    pub fn trim(&mut self) {
        let large = self.ln_p.iter().map(Vec::len).sum::<usize>() > KEEP_STATES
            || self.acc.len() > KEEP_STATES
            || self.prediction.len() > KEEP_STATES;
        if large {
            *self = Workspace::default();
        }
    }
}

impl Model {
    /// Algorithm 2 over the decision's candidate set, with fresh scratch
    /// memory. See [`Model::infer_policies_with`].
    pub fn infer_policies(&self, d: &Inputs) -> Result<PolicyPosterior, Error> {
        self.infer_policies_with(d, &mut Workspace::default())
    }

    /// Algorithm 2: for each policy roll the beliefs forward (`b' = B_a b`,
    /// line 3), predict outcomes (`q = A b'`, line 4), add risk
    /// `KL(q || softmax(C))` (line 5) and ambiguity `sum_s b'(s) H(A(:,s))`
    /// (line 6) over modalities and steps into G (line 7); F as in line 8;
    /// `score = ln E - F - gamma G` (line 9); `Q = softmax(score)` (line 11);
    /// the MAP policy (line 12).
    pub fn infer_policies_with(&self, d: &Inputs, ws: &mut Workspace) -> Result<PolicyPosterior, Error> {
        self.check_inputs(d)?;
        let beliefs: Vec<Belief> = d.beliefs.iter().map(|b| Belief::from_dense(b)).collect();
        self.posterior(&beliefs, &d.c, d, ws)
    }

    /// [`Model::infer_policies_with`] from beliefs kept sparse (the IIBT
    /// node's) and a borrowed C; `d.beliefs` and `d.c` are not read.
    pub(crate) fn infer_policies_over(
        &self,
        beliefs: &[Belief],
        c: &[Vec<f64>],
        d: &Inputs,
        ws: &mut Workspace,
    ) -> Result<PolicyPosterior, Error> {
        self.check_inputs_over(beliefs.iter().map(Belief::len), c, d)?;
        self.posterior(beliefs, c, d, ws)
    }

    /// Lines 2-12 once the inputs are checked.
    fn posterior(
        &self,
        beliefs: &[Belief],
        c: &[Vec<f64>],
        d: &Inputs,
        ws: &mut Workspace,
    ) -> Result<PolicyPosterior, Error> {
        let g = self.expected_free_energy(beliefs, c, d, ws);
        // belief 0 of each factor's rollouts is the current one
        let f = self.free_energy_with(|k| &ws.rollouts[k].beliefs[0], &d.observations);
        let n = d.policies.len();
        let e_sum: f64 = d.e.iter().sum();
        let mut q: Vec<f64> = (0..n)
            .map(|p| {
                let ln_e = if d.e.is_empty() { -(n as f64).ln() } else { ln_clip(d.e[p] / e_sum) };
                ln_e - f - d.gamma * g[p]
            })
            .collect();
        let lse = log_sum_exp(&q);
        q.iter_mut().for_each(|x| *x = (*x - lse).exp());
        let map = argmax(&q);
        Ok(PolicyPosterior { g, f, q, map })
    }

    /// Variational free energy of the beliefs given the observations,
    /// Algorithm 2 line 8: `F = - sum_m sum_s b(s) ln A_m(o_m, s)` over the
    /// modalities with an observation (`b` the outer product of the beliefs
    /// of the modality's factors).
    pub fn free_energy(&self, beliefs: &[Vec<f64>], observations: &[Option<usize>]) -> f64 {
        let beliefs: Vec<Belief> = beliefs.iter().map(|b| Belief::from_dense(b)).collect();
        self.free_energy_of(&beliefs, observations)
    }

    pub(crate) fn free_energy_of(&self, beliefs: &[Belief], observations: &[Option<usize>]) -> f64 {
        self.free_energy_with(|k| &beliefs[k], observations)
    }

    fn free_energy_with<'a>(&self, belief: impl Fn(usize) -> &'a Belief, observations: &[Option<usize>]) -> f64 {
        let mut f = 0.0;
        for (m, o) in self.modalities.iter().zip(observations) {
            if let Some(o) = *o {
                f -= if let [k] = m.factors[..] {
                    m.a.expected_ln_row(o, std::slice::from_ref(&belief(k)))
                } else {
                    let bs: Vec<&Belief> = m.factors.iter().map(|&k| belief(k)).collect();
                    m.a.expected_ln_row(o, &bs)
                };
            }
        }
        f
    }

    /// G of every policy of the decision (Algorithm 2 lines 2-7), assuming
    /// [`Model::check_inputs`] passed.
    fn expected_free_energy(&self, beliefs: &[Belief], c: &[Vec<f64>], d: &Inputs, ws: &mut Workspace) -> Vec<f64> {
        let nf = self.factors.len();
        ws.ln_p.resize_with(c.len(), Vec::new);
        ws.ln_p_of.resize_with(c.len(), Vec::new);
        for ((lp, seen), c) in ws.ln_p.iter_mut().zip(&mut ws.ln_p_of).zip(c) {
            // the second inference of a tick (Algorithm 1 line 25) mostly
            // has the first's C: its ln softmax(C) as it was (a modality of
            // a warehouse's places takes 55,760 exponentials)
            if seen == c {
                continue;
            }
            let lse = log_sum_exp(c);
            lp.clear();
            lp.extend(c.iter().map(|&x| x - lse));
            seen.clone_from(c);
        }
        let with_ambiguity = d.efe == Efe::Standard;
        ws.rollouts.resize_with(nf, Rollouts::default);
        for (f, r) in ws.rollouts.iter_mut().enumerate() {
            r.reset(beliefs[f].clone(), self.factors[f].b.len());
        }
        ws.memo.resize_with(self.modalities.len(), Vec::new);
        ws.memo_joint.resize_with(self.modalities.len(), FxHashMap::default);
        for (memo, joint) in ws.memo.iter_mut().zip(&mut ws.memo_joint) {
            memo.clear();
            joint.clear();
        }

        let mut g = vec![0.0; d.policies.len()];
        for (p, policy) in d.policies.iter().enumerate() {
            ws.cursor.clear();
            ws.cursor.resize(nf, 0);
            for step in &policy.steps {
                for (f, &action) in step.iter().enumerate() {
                    ws.cursor[f] = ws.rollouts[f].step(ws.cursor[f], action, &self.factors[f].b, &mut ws.acc);
                }
                for (m, modality) in self.modalities.iter().enumerate() {
                    let (lp, scratch) = (&ws.ln_p[m], &mut ws.prediction);
                    let cost = if let [f] = modality.factors[..] {
                        let id = ws.cursor[f] as usize;
                        let memo = &mut ws.memo[m];
                        if memo.len() <= id {
                            memo.resize(id + 1, f64::NAN);
                        }
                        if memo[id].is_nan() {
                            let b = &ws.rollouts[f].beliefs[id];
                            memo[id] = modality.a.step_cost(std::slice::from_ref(&b), lp, with_ambiguity, scratch);
                        }
                        memo[id]
                    } else {
                        ws.key.clear();
                        ws.key.extend(modality.factors.iter().map(|&f| ws.cursor[f]));
                        match ws.memo_joint[m].get(&ws.key[..]) {
                            Some(&x) => x,
                            None => {
                                let beliefs: Vec<&Belief> = modality
                                    .factors
                                    .iter()
                                    .zip(&ws.key)
                                    .map(|(&f, &id)| &ws.rollouts[f].beliefs[id as usize])
                                    .collect();
                                let x = modality.a.step_cost(&beliefs, lp, with_ambiguity, scratch);
                                ws.memo_joint[m].insert(ws.key.clone().into_boxed_slice(), x);
                                x
                            }
                        }
                    };
                    g[p] += cost;
                }
            }
        }
        g
    }
}
