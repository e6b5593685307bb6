//! The IIBT node: the paper's Algorithm 1 as a behavior-tree leaf.
//!
//! The node owns its belief and its current preferences; everything else
//! comes through [`IibtEnv`], an interface the core owns: the task model,
//! the observation, peers' intentions, how many peers are connected, the
//! executor of the chosen policy's next action, and the clock. The Robot
//! implements it in the simulator and in the daemons; tests script it.

mod algorithm;
mod task;
mod task_file;

pub use crate::meaning::Meaning;
pub use algorithm::{DecisionTrace, IibtNode, Outcome, Sparse, TRACE_ENTRIES};
pub use task::{Amount, Literal, Predicate, Rule, TaskModel, TaskModelError};
pub use task_file::{TaskFile, TaskFileError};

use std::sync::Arc;

use crate::bt::{Category, PortSpec, Registry, ValueType};

/// A robot's announced policy: its name and, per step, one action name per
/// factor, the factors named (each robot orders its joint model with
/// itself first, so a peer's intention is read by factor name).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Intention {
    /// The announcing robot.
    pub robot: String,
    /// Its policy's name, for people.
    pub policy: String,
    /// The factor each action of a step belongs to.
    pub factors: Vec<String>,
    /// `steps[t][k]`: the action of factor `factors[k]` at step t.
    pub steps: Vec<Vec<String>>,
    /// What each factor's part is for (`parts[k]` for `factors[k]`);
    /// empty when the task says nothing.
    pub parts: Vec<Meaning>,
    /// The goal the announcing robot holds as its own in a large team (the
    /// scenario's assignment after the target swaps it made or heard of,
    /// `robot::local::Assignment`); `None` when its task has none.
    pub assigned: Option<usize>,
}

impl Intention {
    /// What the announcing robot's own part is for.
    pub fn own_part(&self) -> Option<&Meaning> {
        let k = self.factors.iter().position(|f| *f == self.robot)?;
        self.parts.get(k)
    }
}

/// What an IIBT node needs from the robot around it.
pub trait IibtEnv {
    /// This robot's id (it announces its intentions under it).
    fn robot(&self) -> String;
    /// The task model named by the node's `task` port.
    fn task(&self, name: &str) -> Option<Arc<TaskModel>>;
    /// The clock (ms): virtual in the simulator, real in daemons. Read
    /// again during the precondition loop, for its timeout.
    fn now_ms(&mut self) -> u64;
    /// The observation O^i_tau: the outcome of each modality of the task's
    /// model, `None` where nothing is observed.
    fn observe(&mut self, task: &str) -> Vec<Option<usize>>;
    /// The truth of an external logical variable (Exist(obstacle), ...).
    fn predicate(&mut self, name: &str) -> Option<bool>;
    /// The latest intention of each peer (Algorithm 1 lines 8-11, 21-24),
    /// from the step now on.
    fn peer_intentions(&mut self) -> Vec<Intention>;
    /// The plans the peers named `peers` (the task's factors) followed
    /// during the last step, whose first steps are the moves the belief
    /// update predicts them with (line 6); by default their latest
    /// intentions.
    fn peer_moves(&mut self, peers: &[&str]) -> Vec<Intention> {
        let mut plans = self.peer_intentions();
        plans.retain(|i| peers.contains(&i.robot.as_str()));
        plans
    }
    /// countConnectedRobot: peers alive now.
    fn connected_peers(&mut self) -> usize;
    /// N, the team size (this robot included).
    fn team_size(&self) -> usize;
    /// Whether the peer `robot` is a leader of this robot at this step: it
    /// ticks before it, and its intention of this step is known when this
    /// robot decides (Algorithm 1 line 32: the follower keeps the leader's
    /// moves). By default the peers whose ids sort before this robot's.
    fn leads(&self, robot: &str) -> bool {
        robot < self.robot().as_str()
    }
    /// Execute(pi): start this robot's action of the policy's first step.
    fn execute(&mut self, action: &str, policy: &Intention);
    /// Every decision, for reports and the daemons' state queryable.
    fn trace(&mut self, decision: DecisionTrace);
    /// Whether the action executed on the last tick is still under way (a
    /// durative action; see `TaskModel::underway`).
    fn underway(&mut self) -> bool {
        false
    }
    /// The own action the environment carried out on the last tick in
    /// place of the one `execute` was given, if it did (a robot that made
    /// way while its team waited): the belief's prediction (Algorithm 1
    /// line 5) follows the step taken, not the step chosen.
    fn replaced_action(&mut self) -> Option<String> {
        None
    }
}

/// The IIBT node's XML name.
pub const NODE_ID: &str = "IIBT";

const DESCRIPTION: &str = "Interactive inference: chooses a joint policy by expected free energy (Algorithm 1)";

fn ports() -> Vec<PortSpec> {
    vec![
        PortSpec::input("task", ValueType::Str, "name of the task model (M, C, candidate policies, f_L)"),
        PortSpec::input("timeout_ms", ValueType::Int, "time allowed to find a policy whose preconditions hold")
            .with_default("1000"),
    ]
}

/// Registers the IIBT node (`<IIBT task="..." timeout_ms="..."/>`).
pub fn register<E: IibtEnv + 'static>(registry: &mut Registry<E>) {
    registry.register(NODE_ID, Category::Action, ports(), DESCRIPTION, || Box::new(IibtNode::default()));
}

/// Declares the IIBT node (name and ports, no implementation): for tools
/// that count, draw or list trees without running them.
pub fn declare<E>(registry: &mut Registry<E>) {
    registry.declare_needing(
        NODE_ID,
        Category::Action,
        ports(),
        DESCRIPTION,
        "a robot's task models (run the tree with iibt sim or iibt run; iibt infer scores one decision)",
    );
}
