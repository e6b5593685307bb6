//! The IIBT engine: active inference for behavior-tree nodes, pure and
//! deterministic. This crate does no I/O, reads no clock and knows nothing
//! of tokio or zenoh: callers hand it text, numbers and time.
//!
//! - [`infer`]: the generative model ([`infer::Model`]: factors with their
//!   transitions B, modalities with their likelihoods A) and
//!   [`infer::Model::infer_policies`], the paper's Algorithm 2.
//! - [`bt`]: behavior trees in BehaviorTree.CPP v4 XML with BT.CPP's
//!   semantics; [`node`]: the IIBT node (Algorithm 1).
//! - [`world`], [`plan`], [`scenario`]: the world (its map a grid or a
//!   roadmap of stations), the planners and scenario files; [`robot`]: a
//!   robot of a scenario (its tree and what its leaves see) as a state
//!   machine; [`meaning`]: what a robot's part of a policy is for;
//!   [`coord`]: the coordination benchmark.
//!
//! The swarm protocol that the daemons and `iibt sim` drive is the crate
//! `iibt-swarm`.
#![deny(missing_docs)]

pub mod bt;
pub mod coord;
pub mod infer;
pub mod meaning;
pub mod node;
pub mod plan;
pub mod robot;
pub mod scenario;
mod serde_text;
pub mod world;
