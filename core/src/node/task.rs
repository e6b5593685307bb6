//! The task model of an IIBT node: the generative model M^i with its
//! baseline preferences C^i, the candidate policies Pi^i_task with the
//! preconditions of their actions, the logical variables L^i read from
//! beliefs, the logic-to-preference table f_L (the paper's tables "Action
//! specifications" and "Setting Strategy Priorities"), pi_stop and pi_wait.
//! All of it is data: nothing here is code per task.

use std::sync::Arc;

use crate::infer::{Efe, Model, Policy};

/// A logical variable, true or false after each belief update.
#[derive(Clone, Debug, PartialEq)]
pub enum Predicate {
    /// True when the belief of `factor` puts more than `threshold` on
    /// `states` (e.g. IsReached: P(r1 = loc) > 0.5).
    Belief {
        /// Factor index.
        factor: usize,
        /// State indices.
        states: Vec<usize>,
        /// Probability above which it holds.
        threshold: f64,
    },
    /// Supplied by the environment each tick (e.g. Exist(obstacle)).
    External,
}

/// A predicate or its negation, as a precondition writes it
/// (`IsReached`, `!IsHolding`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Literal {
    /// The predicate's name.
    pub predicate: String,
    /// `!` in front.
    pub negated: bool,
}

impl Literal {
    /// Parses `Name` or `!Name`.
    pub fn parse(text: &str) -> Literal {
        let t = text.trim();
        match t.strip_prefix('!') {
            Some(rest) => Literal { predicate: rest.trim().to_string(), negated: true },
            None => Literal { predicate: t.to_string(), negated: false },
        }
    }
}

/// How much f_L adds to a preference, relative to the modality's current C.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Amount {
    /// `max(C_m) + 1`: the paper's l_loc, l_hold, l_place, l_goal, l_add.
    AboveMax,
    /// `-(max(C_m) + 1)`: the paper's l_obs.
    BelowMax,
    /// A fixed value.
    Fixed(f64),
}

/// One row of f_L: when `literal` is an unmet precondition, add `amount` to
/// `C[modality][outcome]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    /// The precondition this rule helps to meet.
    pub literal: Literal,
    /// Modality index.
    pub modality: usize,
    /// Outcome index.
    pub outcome: usize,
    /// The increment.
    pub amount: Amount,
}

/// Why a task model does not hold together: an index that points nowhere
/// (a factor, action, outcome, state or policy), or C, E or a policy of
/// the wrong size.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct TaskModelError(pub String);

/// The task model of one IIBT node.
#[derive(Clone, Debug)]
pub struct TaskModel {
    /// A, B, D over the joint factors, shared: a robot compiles its model
    /// once and may hand out a new TaskModel each tick (candidates rebuilt
    /// from its position, say) without copying it.
    pub model: Arc<Model>,
    /// The factor of the robot running the node (its own actions are the
    /// ones executed).
    pub own_factor: usize,
    /// Baseline C^i per modality.
    pub c: Vec<Vec<f64>>,
    /// The candidate set Pi^i_task.
    pub policies: Vec<Policy>,
    /// Preconditions of each action, `prec[factor][action]`; a joint
    /// policy's preconditions are those of the actions of its first step.
    pub prec: Vec<Vec<Vec<Literal>>>,
    /// The logical variables L^i by name.
    pub predicates: Vec<(String, Predicate)>,
    /// f_L.
    pub rules: Vec<Rule>,
    /// Index of pi_stop in `policies`, if the task has one.
    pub stop: Option<usize>,
    /// Policies that promote to pi_stop once executed (pi_stop.prec).
    pub stop_prec: Vec<usize>,
    /// Index of pi_wait in `policies`.
    pub wait: usize,
    /// Per factor, the action whose B predicts a peer's factor when the
    /// peer's move is not known (no intention from it): a diffuse "any move"
    /// on a grid, "idle" for a manipulation robot. Empty or `None`: the
    /// executed joint step's assumption.
    pub unknown_action: Vec<Option<usize>>,
    /// Prior over the task's policies (empty: uniform); peers' intentions
    /// added to the candidate set get the mean of it.
    pub e: Vec<f64>,
    /// Weight on the prior E of a candidate that a leading peer (one whose
    /// id sorts before this robot's) announced: 1 is the paper's plain union
    /// (Algorithm 1 lines 8-11); above 1, followers lean to the leader's
    /// joint policy, so that near-ties do not split the team.
    pub intention_prior: f64,
    /// Follow the leading peer: keep only the candidates in which the
    /// leader's own factor does what the leader announced (the first peer
    /// by id that announced an intention this robot can read), so that the
    /// team acts on one plan for the leader and this robot chooses its best
    /// response; the intentions of followers (ids after this robot's) are
    /// then not added to the candidate set. Off: the paper's union.
    pub follow_leader: bool,
    /// Beyond the paper: in the precondition loop, a policy whose unmet
    /// preconditions no row of f_L can help is left out of Pi^i_task when
    /// line 20 rebuilds it (the paper's loop would choose it again until
    /// the timeout). Off: the paper's loop.
    pub prune: bool,
    /// Beyond the paper: the action whose B predicts this robot's factor
    /// after a tick whose executed action is still under way (the
    /// environment says so through `IibtEnv::underway`): a moveTo across
    /// many cells is one step of the model but many ticks of the world.
    /// `None`: the executed action's B, always.
    pub underway: Option<usize>,
    /// Beyond the paper: after a halt (the node did not tick while another
    /// branch of the tree ran: a robot away charging), the belief starts
    /// again from D instead of where the node left it, the robots having
    /// moved meanwhile without it. For a task whose D is what the robot
    /// knows now (a large team's navigation: its position filters). Off:
    /// the belief resumes.
    pub fresh_after_halt: bool,
    /// Precision gamma.
    pub gamma: f64,
    /// Which G.
    pub efe: Efe,
}

impl TaskModel {
    /// Checks that every index points into the model: C per modality with
    /// one entry per outcome, policies of the model's arity, `prec` per
    /// factor and action, predicates and rules in range, stop and wait.
    pub fn check(&self) -> Result<(), TaskModelError> {
        let m = &self.model;
        if self.own_factor >= m.factor_count() {
            return Err(TaskModelError(format!(
                "own_factor {} is not a factor (there are {})",
                self.own_factor,
                m.factor_count()
            )));
        }
        if self.c.len() != m.modality_count() {
            return Err(TaskModelError(format!(
                "C has {} rows, expected one per modality ({})",
                self.c.len(),
                m.modality_count()
            )));
        }
        for (k, row) in self.c.iter().enumerate() {
            if row.len() != m.outcomes(k) {
                return Err(TaskModelError(format!("C[{k}] has {} entries, expected {}", row.len(), m.outcomes(k))));
            }
        }
        if self.policies.is_empty() {
            return Err(TaskModelError("the candidate set is empty".into()));
        }
        for p in &self.policies {
            if p.steps.is_empty() || p.steps.iter().any(|s| s.len() != m.factor_count()) {
                return Err(TaskModelError(format!(
                    "policy {} must have steps of {} actions",
                    p.name,
                    m.factor_count()
                )));
            }
            for s in &p.steps {
                for (f, &a) in s.iter().enumerate() {
                    if a >= m.actions(f).len() {
                        return Err(TaskModelError(format!(
                            "policy {}: action {a} of factor {f} does not exist",
                            p.name
                        )));
                    }
                }
            }
        }
        if self.prec.len() > m.factor_count() || self.prec.iter().enumerate().any(|(f, a)| a.len() > m.actions(f).len())
        {
            return Err(TaskModelError("prec must be indexed [factor][action]".into()));
        }
        for (name, p) in &self.predicates {
            if let Predicate::Belief { factor, states, .. } = p {
                if *factor >= m.factor_count() || states.iter().any(|&s| s >= m.states(*factor).len()) {
                    return Err(TaskModelError(format!("predicate {name} names a state that does not exist")));
                }
            }
        }
        for r in &self.rules {
            if r.modality >= m.modality_count() || r.outcome >= m.outcomes(r.modality) {
                return Err(TaskModelError(format!(
                    "the f_L rule for {:?} names an outcome that does not exist",
                    r.literal.predicate
                )));
            }
        }
        let n = self.policies.len();
        if self.wait >= n || self.stop.is_some_and(|s| s >= n) || self.stop_prec.iter().any(|&s| s >= n) {
            return Err(TaskModelError("stop, stop_prec and wait must be indices of the candidate policies".into()));
        }
        if self.unknown_action.len() > m.factor_count()
            || self.unknown_action.iter().enumerate().any(|(f, a)| a.is_some_and(|a| a >= m.actions(f).len()))
        {
            return Err(TaskModelError("unknown_action must name one action per factor".into()));
        }
        if self.underway.is_some_and(|a| a >= m.actions(self.own_factor).len()) {
            return Err(TaskModelError("underway must name an action of this robot's factor".into()));
        }
        if !self.intention_prior.is_finite() || self.intention_prior <= 0.0 {
            return Err(TaskModelError(format!(
                "intention_prior is {}, expected a positive number",
                self.intention_prior
            )));
        }
        if !self.e.is_empty() && self.e.len() != n {
            return Err(TaskModelError(format!("E has {} entries, expected {n}", self.e.len())));
        }
        Ok(())
    }
}
