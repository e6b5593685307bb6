//! Algorithm 1, "Strategy selection process within an IIBT node", line by
//! line (line numbers in comments).

use std::borrow::Cow;
use std::collections::BTreeSet;

use super::task::{Amount, Literal, Predicate, TaskModel};
use super::{IibtEnv, Intention, Meaning};
use crate::bt::{Leaf, LeafCtx, Status};
use crate::infer::{Belief, Inputs, Model, Policy, Workspace};

/// What a decision led to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The chosen policy's first step was executed (line 32).
    Execute,
    /// A peer is missing: the wait policy was executed (line 35).
    Wait,
    /// pi_stop was chosen, or promoted last tick (lines 13-15).
    Stop,
    /// No candidate meets its preconditions yet, and `timeout_ms` has not
    /// passed since the first tick that found none: the wait policy was
    /// executed and the loop of lines 17-30 goes on at the next tick (the
    /// loop across ticks, so that the peers and the world can change).
    Hold,
    /// No candidate met its preconditions in time (lines 26-28).
    Timeout,
}

/// A vector given by its entries other than 0.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sparse {
    /// Its length.
    pub len: usize,
    /// (index, value) of the entries other than 0, ascending.
    pub entries: Vec<(usize, f64)>,
}

impl Sparse {
    /// The entries of `v` other than 0.
    pub fn from_dense(v: &[f64]) -> Sparse {
        Sparse {
            len: v.len(),
            entries: v.iter().enumerate().filter(|(_, x)| **x != 0.0).map(|(k, x)| (k, *x)).collect(),
        }
    }

    /// The entries of `v` other than 0, at most `k` of them: the largest
    /// (ties to the lower index), in index order.
    pub fn largest(v: &[f64], k: usize) -> Sparse {
        if k == 0 {
            return Sparse { len: v.len(), entries: Vec::new() };
        }
        // one pass: the candidates gather in a buffer; each time it holds
        // 2k, the k best stay (linear selection) and the k-th's value
        // becomes the floor no later entry below or at it passes (of equal
        // values the lower index wins, and later entries have higher ones)
        let mut kept: Vec<(usize, f64)> = Vec::with_capacity((2 * k).min(v.len()));
        let mut floor: Option<f64> = None;
        for (i, &x) in v.iter().enumerate() {
            if x == 0.0 || floor.is_some_and(|f| x.total_cmp(&f).is_le()) {
                continue;
            }
            kept.push((i, x));
            if kept.len() == 2 * k {
                best(&mut kept, k);
                floor = Some(kept[k - 1].1);
            }
        }
        best(&mut kept, k);
        kept.sort_unstable_by_key(|e| e.0);
        // a trace is kept (a run's report holds them all): no more room
        // than its entries
        kept.shrink_to_fit();
        Sparse { len: v.len(), entries: kept }
    }

    /// Keeps at most `k` entries: the largest (ties to the lower index),
    /// in index order.
    pub fn keep_largest(&mut self, k: usize) {
        if self.entries.len() <= k {
            return;
        }
        if k == 0 {
            self.entries.clear();
            return;
        }
        best(&mut self.entries, k);
        self.entries.sort_unstable_by_key(|e| e.0);
    }

    /// Every entry.
    pub fn to_dense(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.len];
        for &(k, x) in &self.entries {
            if let Some(slot) = v.get_mut(k) {
                *slot = x;
            }
        }
        v
    }
}

/// Keeps the `k` (at least 1) largest of `entries` (of equal values the
/// lower index) in linear time, the least of them last, the rest in no
/// order.
fn best(entries: &mut Vec<(usize, f64)>, k: usize) {
    if entries.len() > k {
        entries.select_nth_unstable_by(k - 1, |a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        entries.truncate(k);
    }
}

/// Entries of C and of L a decision trace keeps at most a modality, the
/// largest ([`Sparse::largest`]): every one of the paper's modalities and
/// of a 32x32 map's, the preferred places of a warehouse's 55,760 (as the
/// wire's `Decision::ENTRIES`).
pub const TRACE_ENTRIES: usize = 1024;

/// One decision of an IIBT node: the raw material of the paper's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionTrace {
    /// The task model's name.
    pub task: String,
    /// The clock at the decision.
    pub at_ms: u64,
    /// C^i used for the final inference (baseline plus L), per modality:
    /// its outcomes other than 0, at most [`TRACE_ENTRIES`], the largest (a
    /// modality of a map's places has one outcome a place, and a run keeps
    /// every decision's trace).
    pub c: Vec<Sparse>,
    /// L^i added by f_L, per modality and outcome, as `c`.
    pub l: Vec<Sparse>,
    /// The logical variables that held.
    pub holds: Vec<String>,
    /// Names of the candidate set Pi^i.
    pub candidates: Vec<String>,
    /// Q(pi) over the candidates.
    pub q: Vec<f64>,
    /// The chosen policy.
    pub chosen: String,
    /// What this robot's part of the chosen policy is for.
    pub own: Meaning,
    /// Precondition rounds (line 17 loop iterations).
    pub rounds: usize,
    /// F of the final inference: the variational free energy of the
    /// belief given the observation O^i_tau (Algorithm 2 line 8).
    pub f: f64,
    /// What happened.
    pub outcome: Outcome,
}

/// The IIBT node. State across ticks: the belief s^i, the last executed
/// step (the prior of the next belief update is B of that step), and
/// whether the last tick promoted to pi_stop.
#[derive(Debug, Default)]
pub struct IibtNode {
    /// Sparse where few states hold mass: a robot's cell on a large map.
    belief: Option<Vec<Belief>>,
    /// The factors the belief is over, by name.
    factors: Vec<String>,
    /// O^i_tau of this tick, for F (Algorithm 2 line 8).
    observation: Vec<Option<usize>>,
    last_step: Option<Vec<usize>>,
    promoted: bool,
    /// Set by a halt: the belief may be stale (`TaskModel::fresh_after_halt`).
    halted: bool,
    /// When the ticks that find no candidate whose preconditions hold
    /// began (the clock of lines 26-28), if this tick is one of them.
    unmet_since: Option<u64>,
    ws: Workspace,
}

fn intention(task: &TaskModel, robot: &str, p: &Policy) -> Intention {
    let m = &task.model;
    Intention {
        robot: robot.to_string(),
        policy: p.name.clone(),
        factors: (0..m.factor_count()).map(|f| m.factor_name(f).to_string()).collect(),
        steps: p.steps.iter().map(|s| s.iter().enumerate().map(|(f, &a)| m.actions(f)[a].clone()).collect()).collect(),
        parts: p.parts.clone(),
        assigned: None,
    }
}

/// A peer's intention as a policy of this model: every factor of the model
/// must be among the intention's (matched by name) with a known action.
fn as_policy(model: &Model, i: &Intention) -> Option<Policy> {
    let column: Vec<usize> = (0..model.factor_count())
        .map(|f| i.factors.iter().position(|n| n == model.factor_name(f)))
        .collect::<Option<Vec<_>>>()?;
    let steps = i
        .steps
        .iter()
        .map(|s| {
            if s.len() != i.factors.len() {
                return None;
            }
            column.iter().enumerate().map(|(f, &k)| model.action_index(f, &s[k])).collect::<Option<Vec<usize>>>()
        })
        .collect::<Option<Vec<_>>>()?;
    // what each part is for, in this model's factor order
    let parts = if i.parts.len() == i.factors.len() {
        column.iter().map(|&k| i.parts[k].clone()).collect()
    } else {
        Vec::new()
    };
    (!steps.is_empty()).then(|| Policy { name: format!("{}:{}", i.robot, i.policy), steps, parts })
}

/// The leaders (peers that tick before this robot, `IibtEnv::leads`, given
/// per intention in `leads`, whose factor is in the model and whose
/// intention names its actions): each one's factor and the actions it
/// announced for itself, step by step.
fn leader_steps(model: &Model, intentions: &[Intention], leads: &[bool]) -> Vec<(usize, Vec<usize>)> {
    let mut leaders: Vec<&Intention> = intentions.iter().zip(leads).filter(|(_, &l)| l).map(|(i, _)| i).collect();
    leaders.sort_by(|a, b| a.robot.cmp(&b.robot));
    leaders
        .into_iter()
        .filter_map(|i| {
            let f = (0..model.factor_count()).find(|&f| model.factor_name(f) == i.robot)?;
            let k = i.factors.iter().position(|n| *n == i.robot)?;
            let steps =
                i.steps.iter().map(|s| s.get(k).and_then(|a| model.action_index(f, a))).collect::<Option<Vec<_>>>()?;
            Some((f, steps))
        })
        .collect()
}

/// Whether policy `p` has every leader do what it announced.
fn obeys(p: &Policy, leaders: &[(usize, Vec<usize>)]) -> bool {
    leaders.iter().all(|(f, steps)| p.steps.iter().zip(steps).all(|(s, &a)| s[*f] == a))
}

impl IibtNode {
    /// Keeps the belief (and the last step) of each factor across a change
    /// of the model's factors, matched by name: a robot's local model
    /// (`robot::local`) holds the peers nearest now, so a peer can enter
    /// or leave it between two ticks. A factor new to the belief starts
    /// from the model's D (for a peer, what the robot knows of its place);
    /// its last step is the task's `unknown_action` (else none is kept).
    fn follow_factors(&mut self, task: &TaskModel) {
        let m = &task.model;
        let names: Vec<String> = (0..m.factor_count()).map(|f| m.factor_name(f).to_string()).collect();
        if names == self.factors {
            return;
        }
        let old = std::mem::replace(&mut self.factors, names);
        let Some(belief) = self.belief.take() else { return };
        let from = |f: usize| old.iter().position(|n| n == m.factor_name(f));
        self.belief = Some(
            (0..m.factor_count())
                .map(|f| match from(f) {
                    Some(k) if belief[k].len() == m.states(f).len() => belief[k].clone(),
                    _ => m.prior_belief(f).clone(),
                })
                .collect(),
        );
        self.last_step = self.last_step.take().and_then(|step| {
            (0..m.factor_count())
                .map(|f| match from(f) {
                    Some(k) => step.get(k).copied().filter(|&a| a < m.actions(f).len()),
                    None => task.unknown_action.get(f).copied().flatten(),
                })
                .collect()
        });
    }

    /// Line 6: update the belief from the observation (prior: B of the
    /// last executed step applied to the belief, or D) and evaluate L^i.
    fn update_belief<E: IibtEnv>(
        &mut self,
        task: &TaskModel,
        name: &str,
        env: &mut E,
    ) -> Result<BTreeSet<String>, String> {
        if std::mem::take(&mut self.halted) && task.fresh_after_halt {
            self.belief = None;
        }
        let m = &task.model;
        // over the states the beliefs hold, not every state of a factor
        // (a robot on a warehouse map holds a few of 55,760 places)
        let prior = match (&self.belief, &self.last_step) {
            (Some(b), Some(step)) => {
                let taken = Self::taken_step(task, step, env);
                m.predict_beliefs(b, &taken).map_err(|e| e.to_string())?
            }
            (Some(b), None) => b.clone(),
            _ => (0..m.factor_count()).map(|f| m.prior_belief(f).clone()).collect(),
        };
        let obs = env.observe(name);
        let (post, _) = m.infer_beliefs(&prior, &obs).map_err(|e| format!("observation: {e}"))?;
        self.observation = obs;
        let mut holds = BTreeSet::new();
        for (pname, p) in &task.predicates {
            let truth = match p {
                Predicate::Belief { factor, states, threshold } => {
                    states.iter().map(|&s| post[*factor].get(s)).sum::<f64>() > *threshold
                }
                Predicate::External => env.predicate(pname).unwrap_or(false),
            };
            if truth {
                holds.insert(pname.clone());
            }
        }
        self.belief = Some(post);
        Ok(holds)
    }

    /// The step each factor took since the last tick: this robot's own
    /// executed action; a peer's from the first step of its latest
    /// intention (the factor named like the peer); else the task's
    /// `unknown_action`; else what the executed joint step assumed.
    fn taken_step<E: IibtEnv>(task: &TaskModel, executed: &[usize], env: &mut E) -> Vec<usize> {
        let m = &task.model;
        let peers: Vec<&str> =
            (0..m.factor_count()).filter(|&f| f != task.own_factor).map(|f| m.factor_name(f)).collect();
        let intentions = env.peer_moves(&peers);
        (0..m.factor_count())
            .map(|f| {
                if f == task.own_factor {
                    // a durative action still under way has not changed the
                    // task's state yet; an action the environment carried
                    // out instead of the chosen one did
                    let replaced = env.replaced_action().and_then(|a| m.action_index(f, &a));
                    return match task.underway {
                        Some(a) if env.underway() => a,
                        _ => replaced.unwrap_or(executed[f]),
                    };
                }
                let name = m.factor_name(f);
                intentions
                    .iter()
                    .filter(|i| i.robot == name)
                    .find_map(|i| {
                        let k = i.factors.iter().position(|n| n == name)?;
                        m.action_index(f, i.steps.first()?.get(k)?)
                    })
                    .or(task.unknown_action.get(f).copied().flatten())
                    .unwrap_or(executed[f])
            })
            .collect()
    }

    /// Lines 7-11 (and 20-24): the task's candidates, then each peer's
    /// intention if it is not among them already.
    fn candidates<E: IibtEnv>(task: &TaskModel, env: &mut E) -> (Vec<Policy>, Vec<f64>) {
        let mut pols = task.policies.clone();
        let mean_e = if task.e.is_empty() { 1.0 } else { task.e.iter().sum::<f64>() / task.e.len() as f64 };
        let mut e = if task.e.is_empty() { vec![1.0; pols.len()] } else { task.e.clone() };
        let intentions = env.peer_intentions();
        let leads: Vec<bool> = intentions.iter().map(|i| env.leads(&i.robot)).collect();
        let leaders = if task.follow_leader { leader_steps(&task.model, &intentions, &leads) } else { Vec::new() };
        if !leaders.is_empty() {
            let keep: Vec<usize> = (0..pols.len()).filter(|&k| obeys(&pols[k], &leaders)).collect();
            if !keep.is_empty() {
                pols = keep.iter().map(|&k| pols[k].clone()).collect();
                e = keep.iter().map(|&k| e[k]).collect();
            }
        }
        let own = task.own_factor;
        let own_of = |p: &Policy| p.steps.iter().map(|s| s[own]).collect::<Vec<_>>();
        let own_options: Vec<Vec<usize>> = pols.iter().map(own_of).collect();
        for (i, leader) in intentions.into_iter().zip(leads) {
            // following leaders, the team acts on the leaders' plans: a
            // follower's proposals (made from its view of us) are not ours,
            // and a leader's proposal counts only if it keeps every leader's
            // announced moves and gives this robot a move of its own task
            if task.follow_leader && !leader {
                continue;
            }
            let weight = if leader { task.intention_prior } else { 1.0 };
            if let Some(p) = as_policy(&task.model, &i) {
                if task.follow_leader && (!obeys(&p, &leaders) || !own_options.contains(&own_of(&p))) {
                    continue;
                }
                match pols.iter().position(|q| q.steps == p.steps) {
                    Some(k) => e[k] *= weight,
                    None => {
                        pols.push(p);
                        e.push(mean_e * weight);
                    }
                }
            }
        }
        (pols, e)
    }

    /// The unmet preconditions of a candidate's first step.
    fn unmet(task: &TaskModel, p: &Policy, holds: &BTreeSet<String>) -> Vec<Literal> {
        let step = &p.steps[0];
        let mut out = Vec::new();
        for (f, &a) in step.iter().enumerate() {
            for lit in task.prec.get(f).and_then(|acts| acts.get(a)).map_or(&[][..], |v| v.as_slice()) {
                if holds.contains(&lit.predicate) == lit.negated {
                    out.push(lit.clone());
                }
            }
        }
        out
    }

    /// Line 18: L^i = f_L(pi.prec): the increments for the unmet literals,
    /// relative to the current C.
    fn f_l(task: &TaskModel, unmet: &[Literal], c: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let mut l: Vec<Vec<f64>> = c.iter().map(|row| vec![0.0; row.len()]).collect();
        for lit in unmet {
            for r in task.rules.iter().filter(|r| &r.literal == lit) {
                let max = c[r.modality].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                l[r.modality][r.outcome] += match r.amount {
                    Amount::AboveMax => max + 1.0,
                    Amount::BelowMax => -(max + 1.0),
                    Amount::Fixed(v) => v,
                };
            }
        }
        l
    }

    fn infer(
        &mut self,
        task: &TaskModel,
        c: &[Vec<f64>],
        pols: Vec<Policy>,
        e: Vec<f64>,
    ) -> Result<(Vec<Policy>, Vec<f64>, usize, f64), String> {
        let Some(belief) = self.belief.as_deref() else { return Err("no belief".into()) };
        // line 12 infers without the observation, line 25 with it (the
        // paper's InteractiveInfer(..., O)); F is a constant of the tick,
        // the same for every policy, so Q is the same either way and both
        // pass it
        let mut observations = self.observation.clone();
        observations.resize(task.model.modality_count(), None);
        let d = Inputs {
            beliefs: Vec::new(),
            c: Vec::new(),
            observations,
            policies: pols,
            e,
            gamma: task.gamma,
            efe: task.efe,
        };
        let r = task.model.infer_policies_over(belief, c, &d, &mut self.ws).map_err(|e| e.to_string())?;
        Ok((d.policies, r.q, r.map, r.f))
    }

    /// One tick: Algorithm 1.
    fn decide<E: IibtEnv>(&mut self, ctx: &mut LeafCtx<'_, E>) -> Result<Status, String> {
        // line 2: the node is RUNNING while it decides.
        // lines 3-4: the model M^i and the preferences C^i of the task.
        let name = ctx.input_str("task")?;
        let timeout_ms = ctx.input_i64("timeout_ms")?.max(0) as u64;
        let env = ctx.env();
        let Some(task) = env.task(&name) else { return Err(format!("no task model named {name:?}")) };
        task.check().map_err(|e| format!("task model {name:?}: {e}"))?;
        // a belief of another model (the task port changed) starts over from D
        let fits = |b: &Vec<Belief>| {
            b.len() == task.model.factor_count()
                && b.iter().enumerate().all(|(f, x)| x.len() == task.model.states(f).len())
        };
        if !self.belief.as_ref().is_some_and(fits) {
            self.belief = None;
            self.last_step = None;
        }
        self.follow_factors(&task);
        let robot = env.robot();
        let now = env.now_ms();
        // lines 13-15 for a promotion made on the previous tick (line 38).
        if self.promoted {
            self.promoted = false;
            let stop = task.stop.map_or_else(|| "pi_stop".to_string(), |s| task.policies[s].name.clone());
            env.trace(DecisionTrace {
                task: name,
                at_ms: now,
                c: task.c.iter().map(|r| Sparse::from_dense(r)).collect(),
                l: task.c.iter().map(|r| Sparse { len: r.len(), entries: Vec::new() }).collect(),
                holds: Vec::new(),
                candidates: Vec::new(),
                q: Vec::new(),
                chosen: stop,
                own: Meaning::Stop,
                rounds: 0,
                f: 0.0,
                outcome: Outcome::Stop,
            });
            return Ok(Status::Success);
        }
        // lines 5-6: observe, update s^i_tau and L^i. The prior is B of the
        // step executed last tick; a tick that executes nothing leaves none.
        let holds = self.update_belief(&task, &name, env);
        self.last_step = None;
        let holds = holds?;
        // lines 7-11: Pi^i and the peers' intentions.
        let (pols, e) = Self::candidates(&task, env);
        // line 12: InteractiveInfer.
        // the task's C until f_L adds to it (a modality over a warehouse's
        // places is 55,760 numbers); L's rows made when f_L gives one
        let mut c: Cow<[Vec<f64>]> = Cow::Borrowed(&task.c);
        let mut l_total: Vec<Vec<f64>> = vec![Vec::new(); c.len()];
        let (mut pols, mut q, mut chosen, mut f) = self.infer(&task, &c, pols, e)?;
        let mut rounds = 0;
        let trace = |env: &mut E,
                     c: &[Vec<f64>],
                     l: &[Vec<f64>],
                     pols: &[Policy],
                     q: &[f64],
                     chosen: usize,
                     (rounds, f),
                     outcome| {
            let at_ms = env.now_ms();
            env.trace(DecisionTrace {
                task: name.clone(),
                at_ms,
                c: c.iter().map(|r| Sparse::largest(r, TRACE_ENTRIES)).collect(),
                l: l.iter()
                    .zip(c)
                    .map(|(r, cr)| {
                        if r.is_empty() {
                            Sparse { len: cr.len(), entries: Vec::new() }
                        } else {
                            Sparse::largest(r, TRACE_ENTRIES)
                        }
                    })
                    .collect(),
                holds: holds.iter().cloned().collect(),
                candidates: pols.iter().map(|p| p.name.clone()).collect(),
                q: q.to_vec(),
                chosen: pols[chosen].name.clone(),
                own: pols[chosen].parts.get(task.own_factor).cloned().unwrap_or_default(),
                rounds,
                f,
                outcome,
            })
        };
        // lines 13-15: pi_stop chosen (its own part: a robot stops itself;
        // what the joint policy predicts for the peers does not matter).
        let own = task.own_factor;
        let stops = |p: &Policy| {
            task.stop.is_some_and(|s| {
                let stop = &task.policies[s];
                p.steps.len() == stop.steps.len() && p.steps.iter().zip(&stop.steps).all(|(a, b)| a[own] == b[own])
            })
        };
        if stops(&pols[chosen]) {
            self.unmet_since = None;
            trace(env, &c, &l_total, &pols, &q, chosen, (rounds, f), Outcome::Stop);
            return Ok(Status::Success);
        }
        // lines 17-30: while the preconditions of pi fail. The loop's clock
        // runs from the first tick that found no candidate whose
        // preconditions hold: within a tick nothing changes once the rounds
        // are out (no rule of f_L helps further), so the loop goes on at
        // the next tick, executing pi_wait meanwhile, until timeout_ms.
        let max_rounds = pols.len() + task.rules.len() + 1;
        let mut pruned: Vec<Vec<Vec<usize>>> = Vec::new();
        let mut out_of_rounds = false;
        loop {
            let unmet = Self::unmet(&task, &pols[chosen], &holds);
            if unmet.is_empty() {
                break;
            }
            rounds += 1;
            let since = *self.unmet_since.get_or_insert(now);
            // lines 26-28: past timeout_ms, FAILURE.
            if env.now_ms().saturating_sub(since) > timeout_ms {
                self.unmet_since = None;
                trace(env, &c, &l_total, &pols, &q, chosen, (rounds, f), Outcome::Timeout);
                return Ok(Status::Failure);
            }
            if rounds > max_rounds {
                out_of_rounds = true;
                break;
            }
            // lines 18-19: L^i = f_L(pi.prec); C^i += L^i.
            let l = Self::f_l(&task, &unmet, &c);
            if task.prune && l.iter().flatten().all(|&x| x == 0.0) {
                // no row of f_L can meet these preconditions: line 20
                // rebuilds Pi^i_task without the policy
                pruned.push(pols[chosen].steps.clone());
            }
            for (m, row) in l.iter().enumerate().filter(|(_, row)| row.iter().any(|&x| x != 0.0)) {
                let cm = &mut c.to_mut()[m];
                let lm = &mut l_total[m];
                if lm.is_empty() {
                    lm.resize(row.len(), 0.0);
                }
                for (o, x) in row.iter().enumerate() {
                    cm[o] += x;
                    lm[o] += x;
                }
            }
            // lines 20-24: rebuild Pi^i_task, refresh the peers' intentions.
            let (mut p2, mut e2) = Self::candidates(&task, env);
            if !pruned.is_empty() {
                let keep: Vec<bool> = p2.iter().map(|p| !pruned.contains(&p.steps)).collect();
                let mut k = keep.iter();
                p2.retain(|_| *k.next().unwrap_or(&false));
                let mut k = keep.iter();
                e2.retain(|_| *k.next().unwrap_or(&false));
            }
            if p2.is_empty() {
                out_of_rounds = true;
                break;
            }
            // line 25: InteractiveInfer again.
            (pols, q, chosen, f) = self.infer(&task, &c, p2, e2)?;
            if stops(&pols[chosen]) {
                self.unmet_since = None;
                trace(env, &c, &l_total, &pols, &q, chosen, (rounds, f), Outcome::Stop);
                return Ok(Status::Success);
            }
        }
        if out_of_rounds {
            // no candidate can be executed now: fail once timeout_ms has
            // passed since the first such tick (lines 26-28; at once for
            // 0), else hold (pi_wait) and try again next tick
            let since = self.unmet_since.unwrap_or(now);
            if env.now_ms().saturating_sub(since) >= timeout_ms {
                self.unmet_since = None;
                trace(env, &c, &l_total, &pols, &q, chosen, (rounds, f), Outcome::Timeout);
                return Ok(Status::Failure);
            }
            let wait = &task.policies[task.wait];
            let own = &task.model.actions(task.own_factor)[wait.steps[0][task.own_factor]];
            env.execute(own, &intention(&task, &robot, wait));
            self.last_step = Some(wait.steps[0].clone());
            trace(env, &c, &l_total, &pols, &q, chosen, (rounds, f), Outcome::Hold);
            return Ok(Status::Running);
        }
        self.unmet_since = None;
        // lines 31-36: execute pi if every peer is connected, else wait.
        let everyone = env.connected_peers() + 1 >= env.team_size();
        let (policy, outcome) =
            if everyone { (&pols[chosen], Outcome::Execute) } else { (&task.policies[task.wait], Outcome::Wait) };
        let own = &task.model.actions(task.own_factor)[policy.steps[0][task.own_factor]];
        env.execute(own, &intention(&task, &robot, policy));
        self.last_step = Some(policy.steps[0].clone());
        trace(env, &c, &l_total, &pols, &q, chosen, (rounds, f), outcome);
        // line 33: C^i -= L^i (the baseline is the task's C, kept apart: the
        // rollback is also done after a wait, so C never drifts).
        // lines 37-38: the termination guard, with one condition beyond the
        // paper's line 37: the policy must have been executed (every peer
        // connected). A tick that executed pi_wait for a missing peer does
        // not promote, or the robot would stop on a plan its team never ran.
        if everyone && task.stop_prec.iter().any(|&s| task.policies[s].steps == pols[chosen].steps) {
            self.promoted = true;
        }
        // lines 40-41.
        Ok(Status::Running)
    }
}

impl<E: IibtEnv> Leaf<E> for IibtNode {
    fn tick(&mut self, ctx: &mut LeafCtx<'_, E>) -> Status {
        let decided = self.decide(ctx);
        // a large model's scratch is not kept between ticks (a robot
        // among hundreds on a warehouse would hold megabytes of it)
        self.ws.trim();
        match decided {
            Ok(s) => s,
            Err(e) => {
                ctx.log(format!("IIBT: {e}"));
                Status::Failure
            }
        }
    }

    fn halt(&mut self, _ctx: &mut LeafCtx<'_, E>) {
        self.promoted = false;
        self.halted = true;
        self.last_step = None;
        self.unmet_since = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trace_keeps_the_largest_entries_ties_to_the_lower_index() {
        // a pull towards two goals over a long row: many equal values
        let v: Vec<f64> =
            (0..5000).map(|i| if i % 7 == 0 { 0.0 } else { -0.5 * ((i % 300) as f64 - 150.0).abs() }).collect();
        for k in [0, 1, 2, 100, 1024, 4270, 4271, 6000] {
            let mut want = Sparse::from_dense(&v);
            want.keep_largest(k);
            assert_eq!(Sparse::largest(&v, k), want, "k = {k}");
            assert_eq!(want.entries.len(), k.min(4270), "k = {k}");
        }
        let small = [0.0, 2.0, -1.0, 2.0];
        assert_eq!(Sparse::largest(&small, 1).entries, vec![(1, 2.0)], "the lower index of a tie");
        // -0 is 0; NaN is an entry, ordered as f64::total_cmp orders it
        let odd = [-0.0, f64::NAN, 1.0, -f64::NAN, 3.0];
        let got = Sparse::largest(&odd, 2).entries;
        assert_eq!((got.len(), got[0].0, got[1]), (2, 1, (4, 3.0)));
        assert!(got[0].1.is_nan());
        assert_eq!(Sparse::largest(&odd, 9).entries.len(), 4);
    }
}
