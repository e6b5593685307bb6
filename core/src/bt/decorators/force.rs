//! ForceSuccess and ForceFailure: once the child completes, the forced
//! status; RUNNING and SKIPPED pass through. The child is reset when it
//! completes.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E, forced: Status) -> Status {
    t.set_status(id, Status::Running);
    match t.tick_only_child(id, env) {
        Status::Success | Status::Failure => forced,
        s => s,
    }
}
