//! A team of robots with their own leaves, predicate and task model,
//! built on the IIBT library without editing it (docs/EMBEDDING.md walks
//! through this file):
//! - the task model `dock` is read from a task file (`dock.task.json`,
//!   docs/TASK_FILE.md): where the robot stands relative to its dock, go
//!   or rest, a preference for the dock;
//! - what the robot observes for it, and what its actions do in the grid
//!   world, are Rust closures ([`iibt::robot::Task::observe`] and
//!   [`iibt::robot::Task::act`]);
//! - the predicate `WayClear`, a precondition of `go`, is a closure too;
//! - the leaves `AtDock` (a condition) and `Beacon` (an action that logs
//!   where it docked) are registered on every robot's registry.
//!
//! `src/main.rs` hands these to `iibt_daemon::main_with`: the `docking`
//! binary is a whole `iibt` command (`sim`, `run`, `robot`, `world`,
//! `ctl`) whose robots have them.

use iibt::bt::{Category, FnLeaf, LeafCtx, PortSpec, Status, ValueType};
use iibt::node::{TaskFile, TaskFileError};
use iibt::plan::shortest_path;
use iibt::robot::{Extensions, RobotEnv, Task};
use iibt::world::{Action, Move};

/// The task file, built into the binary.
pub const TASK_FILE: &str = include_str!("../dock.task.json");

/// Where the robot's dock is: its charger.
fn dock(env: &RobotEnv) -> Option<usize> {
    env.charger()
}

/// The dock's distance as the task's observation: 3 cells or more (`far`),
/// 1 or 2 (`near`), 0 (`dock`).
fn distance_state(env: &RobotEnv) -> Option<usize> {
    let to = dock(env)?;
    let cells = shortest_path(env.map(), env.here(), to)?.len() - 1;
    Some(match cells {
        0 => 2,
        1 | 2 => 1,
        _ => 0,
    })
}

/// The next move towards the dock, around the peers.
fn towards_dock(env: &RobotEnv) -> Option<Move> {
    env.step_towards(dock(env)?)
}

/// This example's leaves, predicate and task model.
pub fn extensions() -> Result<Extensions, TaskFileError> {
    let model = TaskFile::parse(TASK_FILE, "dock.task.json")?;
    let task = Task::fixed(model).observe(|env| vec![distance_state(env)]).act(|env, action| match action {
        // a move only when the way is free of peers and their plans
        "go" => Some(Action::Move(towards_dock(env).filter(|&m| env.free_move(m)).unwrap_or(Move::Wait))),
        _ => Some(Action::Move(Move::Wait)),
    });
    Ok(Extensions::new()
        .task("dock", task)
        .predicate("WayClear", |env| towards_dock(env).is_some_and(|m| env.free_move(m)))
        .leaves(|registry| {
            registry.register("AtDock", Category::Condition, vec![], "the robot stands on its dock", || {
                Box::new(FnLeaf(|ctx: &mut LeafCtx<'_, RobotEnv>| {
                    let env = ctx.env();
                    if dock(env) == Some(env.here()) {
                        Status::Success
                    } else {
                        Status::Failure
                    }
                }))
            });
            let message = PortSpec::input("message", ValueType::Str, "what to say");
            registry.register("Beacon", Category::Action, vec![message], "logs where the robot is", || {
                Box::new(FnLeaf(|ctx: &mut LeafCtx<'_, RobotEnv>| {
                    let Ok(message) = ctx.input_str("message") else { return Status::Failure };
                    let here = ctx.env().here();
                    ctx.log(format!("Beacon: {message} at p{here}"));
                    Status::Success
                }))
            });
        }))
}
