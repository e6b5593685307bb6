//! SequenceWithMemory: a Sequence that does not run its finished children
//! again after a failure or a halt.
//!
//! - child RUNNING: RUNNING;
//! - child FAILURE: the children from the current one on are halted, FAILURE;
//!   the next tick starts again at the failed child;
//! - child SUCCESS: the next child; if the child finished within this tick
//!   and children remain, the node yields: RUNNING, and the next tick (or
//!   the re-tick of `tick_once`) goes on;
//! - child SKIPPED: the next child;
//! - all done: every child reset, the position back to the first; SKIPPED if
//!   every child skipped, else SUCCESS.
//!
//! A halt resets the children but keeps the position.
//! State: `idx` the current child, `count` the children skipped.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let n = t.child_count(id);
    if t.status_of(id) == Status::Idle {
        t.state(id).count = 0;
    }
    t.set_status(id, Status::Running);
    while t.state(id).idx < n {
        let idx = t.state(id).idx;
        let c = t.child(id, idx);
        let before = t.status_of(c);
        match t.execute(c, env) {
            Status::Running => return Status::Running,
            Status::Failure => {
                t.halt_children_from(id, idx, env);
                return Status::Failure;
            }
            Status::Success => {
                t.state(id).idx += 1;
                if before == Status::Idle && idx + 1 < n {
                    t.wake_up = true;
                    return Status::Running;
                }
            }
            Status::Skipped => {
                t.state(id).idx += 1;
                t.state(id).count += 1;
            }
            Status::Idle => return t.fail(id, "a child returned IDLE".into()),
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
    } else {
        Status::Success
    }
}
