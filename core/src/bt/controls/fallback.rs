//! Fallback: ticks its children in order until one succeeds.
//!
//! - child RUNNING: RUNNING; the next tick resumes at that child;
//! - child SUCCESS: every child reset, SUCCESS;
//! - child FAILURE or SKIPPED: the next child, in the same tick;
//! - all done: every child reset; SKIPPED if every child skipped, else
//!   FAILURE.
//!
//! State as Sequence's.

use super::sequence::sequence_like;
use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    sequence_like(t, id, env, Status::Success)
}
