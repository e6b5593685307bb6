//! Inverter: child SUCCESS gives FAILURE and FAILURE gives SUCCESS; RUNNING
//! and SKIPPED pass through. The child is reset when it completes.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    t.set_status(id, Status::Running);
    match t.tick_only_child(id, env) {
        Status::Success => Status::Failure,
        Status::Failure => Status::Success,
        s => s,
    }
}
