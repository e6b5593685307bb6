//! The IIBT engine: active inference for behavior-tree nodes, pure and
//! deterministic.
//!
//! The main type so far is [`infer::Model`] (the generative model: factors
//! with their transitions B, modalities with their likelihoods A) and its
//! [`infer::Model::infer_policies`], the paper's Algorithm 2. This crate does
//! no I/O, reads no clock and knows nothing of tokio or zenoh: callers hand it
//! text, numbers and time.
#![deny(missing_docs)]

pub mod bt;
pub mod coord;
pub mod infer;
pub mod node;
pub mod plan;
pub mod robot;
pub mod scenario;
mod serde_text;
pub mod sim;
pub mod world;
