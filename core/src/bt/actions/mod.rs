//! Built-in leaves.

pub(crate) mod script;
pub(crate) mod set_blackboard;
pub(crate) mod sleep;
