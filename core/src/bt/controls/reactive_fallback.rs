//! ReactiveFallback: ticks its children from the first on every tick until
//! one succeeds.
//!
//! - child RUNNING: every other child halted and reset, RUNNING;
//! - child SUCCESS: every child reset, SUCCESS;
//! - child FAILURE: the next child; child SKIPPED: it is reset, the next;
//! - all done: every child reset; SKIPPED if every child skipped this tick,
//!   else FAILURE.

use super::reactive_sequence::reactive;
use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    reactive(t, id, env, Status::Success)
}
