//! What a user adds to every robot without editing this crate: leaves
//! (conditions and actions in the trees), predicates (logical variables
//! for preconditions, Algorithm 1 line 6) and task models (what an
//! `<IIBT task="...">` node decides with: M, C, candidates, f_L, pi_stop,
//! pi_wait; from code or from a task file, docs/TASK_FILE.md).
//! docs/EMBEDDING.md walks through one.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::RobotEnv;
use crate::bt::Registry;
use crate::node::TaskModel;
use crate::world::{Action, Move};

type Leaves = Arc<dyn Fn(&mut Registry<RobotEnv>) + Send + Sync>;
type PredicateFn = Arc<dyn Fn(&RobotEnv) -> bool + Send + Sync>;
/// What a task's builder may fail with: any error (a `String` converts).
pub type BuildError = Box<dyn std::error::Error + Send + Sync>;
type BuildFn = Arc<dyn Fn(&RobotEnv) -> Result<TaskModel, BuildError> + Send + Sync>;
type ObserveFn = Arc<dyn Fn(&RobotEnv) -> Vec<Option<usize>> + Send + Sync>;
type ActFn = Arc<dyn Fn(&RobotEnv, &str) -> Option<Action> + Send + Sync>;

/// A task model of the user's, for the IIBT nodes that name it.
#[derive(Clone)]
pub struct Task {
    build: BuildFn,
    observe: Option<ObserveFn>,
    act: Option<ActFn>,
}

impl Task {
    /// A task whose model is built from the robot's view at each tick
    /// (its own factor first, candidates from where it stands, say).
    pub fn new(build: impl Fn(&RobotEnv) -> Result<TaskModel, BuildError> + Send + Sync + 'static) -> Task {
        Task { build: Arc::new(build), observe: None, act: None }
    }

    /// A task whose model is the same at every tick: its factor named like
    /// the robot is its own (else the model's `own_factor` stays).
    pub fn fixed(model: TaskModel) -> Task {
        Task::new(move |env| {
            let mut m = model.clone();
            if let Some(f) = (0..m.model.factor_count()).find(|&f| m.model.factor_name(f) == env.team()[0]) {
                m.own_factor = f;
            }
            Ok(m)
        })
    }

    /// What the robot observes for this task (O^i_tau, Algorithm 1 line
    /// 5): the outcome of each of its model's modalities, `None` where
    /// nothing is seen. Without it nothing is observed and the belief
    /// follows B alone.
    pub fn observe(mut self, observe: impl Fn(&RobotEnv) -> Vec<Option<usize>> + Send + Sync + 'static) -> Task {
        self.observe = Some(Arc::new(observe));
        self
    }

    /// What the world is asked to do for an action of the robot's own
    /// factor (Execute, Algorithm 1 line 32); `None`: nothing this step.
    /// Without it an action named like a move (`up`, `down`, `left`,
    /// `right`, `wait`) moves if the way is free, `charge` charges, and
    /// any other does nothing.
    pub fn act(mut self, act: impl Fn(&RobotEnv, &str) -> Option<Action> + Send + Sync + 'static) -> Task {
        self.act = Some(Arc::new(act));
        self
    }

    pub(super) fn build(&self, env: &RobotEnv) -> Result<TaskModel, BuildError> {
        (self.build)(env)
    }

    pub(super) fn observed(&self, env: &RobotEnv, modalities: usize) -> Vec<Option<usize>> {
        let mut o = self.observe.as_ref().map_or_else(Vec::new, |f| f(env));
        o.resize(modalities, None);
        o
    }

    pub(super) fn action(&self, env: &RobotEnv, name: &str) -> Option<Action> {
        match &self.act {
            Some(f) => f(env, name),
            None => match name {
                "charge" => Some(Action::Charge),
                _ => {
                    let m = Move::from_name(name)?;
                    Some(Action::Move(if env.free_move(m) { m } else { Move::Wait }))
                }
            },
        }
    }
}

/// Everything a user adds to a robot: pass it to
/// [`super::Robot::with`] (and to `iibt_swarm::sim` / `iibt_daemon` for
/// whole teams). Cloning shares the closures.
#[derive(Clone, Default)]
pub struct Extensions {
    leaves: Vec<Leaves>,
    predicates: BTreeMap<String, PredicateFn>,
    tasks: BTreeMap<String, Task>,
}

impl Extensions {
    /// Nothing added.
    pub fn new() -> Extensions {
        Extensions::default()
    }

    /// Leaves of the user's, registered on every robot's registry after
    /// the built-in ones (`Registry::register`, leaves on [`RobotEnv`]).
    pub fn leaves(mut self, register: impl Fn(&mut Registry<RobotEnv>) + Send + Sync + 'static) -> Extensions {
        self.leaves.push(Arc::new(register));
        self
    }

    /// A logical variable for preconditions: a task model's
    /// `Predicate::External` of this name reads it at every belief update.
    pub fn predicate(mut self, name: &str, holds: impl Fn(&RobotEnv) -> bool + Send + Sync + 'static) -> Extensions {
        self.predicates.insert(name.to_string(), Arc::new(holds));
        self
    }

    /// A task model for the IIBT nodes whose `task` port names it.
    pub fn task(mut self, name: &str, task: Task) -> Extensions {
        self.tasks.insert(name.to_string(), task);
        self
    }

    /// The names of the user's tasks.
    pub fn task_names(&self) -> Vec<&str> {
        self.tasks.keys().map(String::as_str).collect()
    }

    pub(super) fn register(&self, registry: &mut Registry<RobotEnv>) {
        for r in &self.leaves {
            r(registry);
        }
    }

    pub(super) fn find_task(&self, name: &str) -> Option<&Task> {
        self.tasks.get(name)
    }

    pub(super) fn holds(&self, name: &str, env: &RobotEnv) -> Option<bool> {
        self.predicates.get(name).map(|p| p(env))
    }
}

impl std::fmt::Debug for Extensions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Extensions")
            .field("leaves", &self.leaves.len())
            .field("predicates", &self.predicates.keys().collect::<Vec<_>>())
            .field("tasks", &self.tasks.keys().collect::<Vec<_>>())
            .finish()
    }
}
