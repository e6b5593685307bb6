//! InteractiveInfer, the paper's Algorithm 2: expected free energy G of every
//! candidate policy, the variational free energy F of the current belief, and
//! the posterior `Q(pi) = softmax(ln E - F - gamma G)`.
//!
//! Policies usually share structure: a joint policy is a product of per-robot
//! paths, and paths with inserted waits share prefixes. A factor's rolled-out
//! belief depends only on that factor's own actions so far, so rollouts are
//! kept in one prefix trie per factor (each distinct prefix rolled out once),
//! and the cost of a modality at a step is memoised on the trie node of its
//! factor (or on a joint trie over its factors' actions when it spans
//! several). The result is the same sum as the plain per-policy loop.

use super::belief::{Accumulator, Belief};
use super::error::Error;
use super::likelihood::Prediction;
use super::maths::{argmax, ln_clip, log_sum_exp};
use super::model::{Efe, Inputs, Model};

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

/// A rolled-out prefix of one factor's action sequence.
#[derive(Debug)]
struct FactorNode {
    children: Vec<(usize, u32)>,
    belief: Belief,
}

/// A prefix of the joint action sequence restricted to a set of factors.
#[derive(Debug)]
struct JointNode {
    children: Vec<(u64, u32)>,
    /// The factor-trie node of each factor in the set.
    members: Vec<u32>,
}

/// Scratch memory for decisions, reused across calls to avoid reallocation.
#[derive(Debug, Default)]
pub struct Workspace {
    acc: Accumulator,
    prediction: Prediction,
    ln_p: Vec<Vec<f64>>,
    factor_tries: Vec<Vec<FactorNode>>,
    joint_tries: Vec<Vec<JointNode>>,
    memo: Vec<Vec<f64>>,
    cursor_f: Vec<u32>,
    cursor_j: Vec<u32>,
}

fn child_factor(
    nodes: &mut Vec<FactorNode>,
    parent: u32,
    action: usize,
    model: &Model,
    f: usize,
    acc: &mut Accumulator,
) -> u32 {
    if let Some(&(_, id)) = nodes[parent as usize].children.iter().find(|(a, _)| *a == action) {
        return id;
    }
    let belief = model.factors[f].b[action].apply(&nodes[parent as usize].belief, acc);
    let id = nodes.len() as u32;
    nodes.push(FactorNode { children: Vec::new(), belief });
    nodes[parent as usize].children.push((action, id));
    id
}

fn child_joint(nodes: &mut Vec<JointNode>, parent: u32, key: u64, members: impl Fn() -> Vec<u32>) -> u32 {
    if let Some(&(_, id)) = nodes[parent as usize].children.iter().find(|(k, _)| *k == key) {
        return id;
    }
    let id = nodes.len() as u32;
    nodes.push(JointNode { children: Vec::new(), members: members() });
    nodes[parent as usize].children.push((key, id));
    id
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
        let g = self.expected_free_energy(d, ws);
        // the roots of the factor tries hold the current beliefs
        let f = self.free_energy_with(|k| &ws.factor_tries[k][0].belief, &d.observations);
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
    fn expected_free_energy(&self, d: &Inputs, ws: &mut Workspace) -> Vec<f64> {
        let nf = self.factors.len();
        ws.ln_p.resize_with(d.c.len(), Vec::new);
        for (lp, c) in ws.ln_p.iter_mut().zip(&d.c) {
            let lse = log_sum_exp(c);
            lp.clear();
            lp.extend(c.iter().map(|&x| x - lse));
        }
        let with_ambiguity = d.efe == Efe::Standard;
        let sets = &self.joint_sets;

        ws.factor_tries.resize_with(nf, Vec::new);
        for (f, nodes) in ws.factor_tries.iter_mut().enumerate() {
            nodes.clear();
            nodes.push(FactorNode { children: Vec::new(), belief: Belief::from_dense(&d.beliefs[f]) });
        }
        ws.joint_tries.resize_with(sets.len(), Vec::new);
        for (s, nodes) in ws.joint_tries.iter_mut().enumerate() {
            nodes.clear();
            nodes.push(JointNode { children: Vec::new(), members: vec![0; sets[s].len()] });
        }
        ws.memo.resize_with(self.modalities.len(), Vec::new);
        for memo in &mut ws.memo {
            memo.clear();
        }

        let mut g = vec![0.0; d.policies.len()];
        for (p, policy) in d.policies.iter().enumerate() {
            ws.cursor_f.clear();
            ws.cursor_f.resize(nf, 0);
            ws.cursor_j.clear();
            ws.cursor_j.resize(sets.len(), 0);
            for step in &policy.steps {
                for (f, &action) in step.iter().enumerate() {
                    ws.cursor_f[f] =
                        child_factor(&mut ws.factor_tries[f], ws.cursor_f[f], action, self, f, &mut ws.acc);
                }
                for (s, set) in sets.iter().enumerate() {
                    let key = set.iter().fold(0u64, |k, &f| {
                        k.wrapping_mul(self.factors[f].actions.len() as u64).wrapping_add(step[f] as u64)
                    });
                    let cursor = &ws.cursor_f;
                    ws.cursor_j[s] = child_joint(&mut ws.joint_tries[s], ws.cursor_j[s], key, || {
                        set.iter().map(|&f| cursor[f]).collect()
                    });
                }
                for (m, modality) in self.modalities.iter().enumerate() {
                    let node = match modality.joint {
                        None => ws.cursor_f[modality.factors[0]],
                        Some(s) => ws.cursor_j[s],
                    } as usize;
                    let memo = &mut ws.memo[m];
                    if memo.len() <= node {
                        memo.resize(node + 1, f64::NAN);
                    }
                    if memo[node].is_nan() {
                        let (lp, scratch) = (&ws.ln_p[m], &mut ws.prediction);
                        memo[node] = match modality.joint {
                            None => {
                                let b = &ws.factor_tries[modality.factors[0]][node].belief;
                                modality.a.step_cost(std::slice::from_ref(&b), lp, with_ambiguity, scratch)
                            }
                            Some(s) => {
                                let members = &ws.joint_tries[s][node].members;
                                let beliefs: Vec<&Belief> = modality
                                    .factors
                                    .iter()
                                    .zip(members)
                                    .map(|(&f, &id)| &ws.factor_tries[f][id as usize].belief)
                                    .collect();
                                modality.a.step_cost(&beliefs, lp, with_ambiguity, scratch)
                            }
                        };
                    }
                    g[p] += memo[node];
                }
            }
        }
        g
    }
}
