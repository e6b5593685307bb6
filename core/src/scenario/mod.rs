//! Scenario files (`file.rs`, docs/SCENARIO_FILE.md), the model builder of
//! the paper's navigation task (`navigation.rs`, section 5.1), and the
//! world's side of a run (`timeline.rs`: the timeline of events, the
//! verdict).

mod file;
pub mod navigation;
mod timeline;

pub use file::{Bus, RobotSpec, Scenario, ScenarioError, TaskKind, Trees, Trigger, DEFAULT_INTERACT};
pub use timeline::{refresh, verdict, Timeline, Verdict};
