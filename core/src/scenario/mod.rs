//! Scenario files (`file.rs`, docs/SCENARIO_FILE.md) and the model
//! builder of the paper's navigation task (`navigation.rs`, section 5.1).

mod file;
pub mod navigation;

pub use file::{Bus, RobotSpec, Scenario, ScenarioError, TaskKind, Trees, Trigger};
