//! Active inference: the generative model, expected free energy and the
//! policy posterior (the paper's Algorithm 2), state inference, and the JSON
//! model file that `iibt infer` reads.

mod belief;
mod columns;
mod efe;
mod error;
mod likelihood;
pub mod maths;
mod model;
mod model_file;
mod states;
mod tensor;
mod transition;

pub(crate) use belief::Belief;
pub use columns::{Columns, Table};
pub use efe::{PolicyPosterior, Workspace};
pub use error::{Error, ErrorKind};
pub use maths::SUM_TOLERANCE;
pub use model::{Efe, FactorSpec, Inputs, ModalitySpec, Model, Normalize, Policy};
pub use model_file::ModelFile;
pub use states::{StatePosterior, F_TOLERANCE, MAX_ITERATIONS};
pub use tensor::Tensor;
