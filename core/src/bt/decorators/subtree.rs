//! SubTree: ticks the root of the referenced tree (with its own blackboard,
//! see `blackboard.rs` for remapping) and returns its status.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    if t.status_of(id) == Status::Idle {
        t.set_status(id, Status::Running);
    }
    t.tick_only_child(id, env)
}
