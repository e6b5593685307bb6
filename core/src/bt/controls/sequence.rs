//! Sequence: ticks its children in order.
//!
//! - child RUNNING: RUNNING; the next tick resumes at that child (earlier
//!   children are not ticked again);
//! - child FAILURE: every child reset, FAILURE;
//! - child SUCCESS or SKIPPED: the next child, in the same tick;
//! - all done: every child reset; SKIPPED if every child skipped, else
//!   SUCCESS.
//!
//! State: `idx` the current child, `count` the children skipped in this run.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    sequence_like(t, id, env, Status::Failure)
}

/// Sequence (`stop_on` FAILURE) and Fallback (`stop_on` SUCCESS).
pub(crate) fn sequence_like<E>(t: &mut Tree<E>, id: NodeId, env: &mut E, stop_on: Status) -> Status {
    let n = t.child_count(id);
    if t.status_of(id) == Status::Idle {
        t.state(id).count = 0;
    }
    t.set_status(id, Status::Running);
    while t.state(id).idx < n {
        let idx = t.state(id).idx;
        let c = t.child(id, idx);
        match t.execute(c, env) {
            Status::Running => return Status::Running,
            Status::Skipped => {
                t.state(id).idx += 1;
                t.state(id).count += 1;
            }
            Status::Idle => return t.fail(id, "a child returned IDLE".into()),
            s if s == stop_on => {
                t.reset_children(id, env);
                t.state(id).idx = 0;
                return s;
            }
            _ => t.state(id).idx += 1,
        }
    }
    let all_skipped = t.state(id).count as usize == n;
    t.reset_children(id, env);
    t.state(id).idx = 0;
    // a finished run counts its skipped children from zero next time, as
    // in BT.CPP: returning SKIPPED leaves the node RUNNING, so the reset
    // above (at IDLE) would not come
    t.state(id).count = 0;
    if all_skipped {
        Status::Skipped
    } else if stop_on == Status::Failure {
        Status::Success
    } else {
        Status::Failure
    }
}
