//! Decorators: exactly one child.

pub(crate) mod delay;
pub(crate) mod force;
pub(crate) mod inverter;
pub(crate) mod keep_running;
pub(crate) mod precondition;
pub(crate) mod repeat;
pub(crate) mod retry;
pub(crate) mod run_once;
pub(crate) mod subtree;
pub(crate) mod timeout;
