//! Model builders for the paper's tasks (and, later, scenario files).

mod file;
pub mod navigation;

pub use file::{Bus, RobotSpec, Scenario, ScenarioError, TaskKind, Trees, Trigger};
