//! The behavior-tree runtime, with BehaviorTree.CPP 4.x semantics: statuses,
//! the built-in controls, decorators and actions, blackboards with SubTree
//! remapping, the script language, the XML format, and Rust leaves
//! registered with their ports.
//!
//! Load with [`Forest::parse`] and [`Forest::instantiate`], tick with
//! [`Tree::tick_exactly_once`] or [`Tree::tick_once`], giving the time.

mod actions;
mod blackboard;
mod controls;
mod decorators;
mod leaf;
mod lenient;
mod ports;
mod registry;
pub mod script;
mod stats;
mod status;
mod tree;
mod value;
mod xml;

pub use blackboard::{Blackboards, BoardId};
pub use leaf::{FnLeaf, Leaf, LeafCtx, PortError, Stateful, StatefulLeaf};
pub use registry::{Builtin, Category, Direction, PortSpec, Registration, Registry};
pub use stats::{nodes_model_xml, render, TreeStats};
pub use status::Status;
pub use tree::{LogEntry, NodeId, NodeInfo, StatusChange, Tree, MAX_TICKS_PER_TICK_ONCE};
pub use value::{Value, ValueType};
pub use xml::{Forest, IncludeFn, LoadError};
