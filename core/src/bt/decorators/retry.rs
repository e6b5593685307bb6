//! RetryUntilSuccessful: ticks the child again after a failure, up to
//! `num_attempts` times (-1: forever).
//!
//! - child SUCCESS: SUCCESS; child RUNNING: RUNNING; child SKIPPED: SKIPPED;
//! - child FAILURE: another attempt. If the child failed within this tick
//!   (it was IDLE before), the node yields (RUNNING) and the next attempt is
//!   on the next tick; after a child that had been RUNNING it is at once;
//! - attempts used up: FAILURE (`num_attempts="0"`: FAILURE without a tick);
//!   `num_attempts` is read again after each failure.
//!
//! State: `count` the failed attempts.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let mut max = match t.input_i64(id, "num_attempts") {
        Ok(v) => v,
        Err(e) => return t.fail(id, e),
    };
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    while t.state(id).count < max || max == -1 {
        let before = t.status_of(c);
        match t.tick_only_child(id, env) {
            Status::Success => {
                t.state(id).count = 0;
                return Status::Success;
            }
            Status::Failure => {
                t.state(id).count += 1;
                // as BT.CPP, the number of attempts is read again after each failure
                max = match t.input_i64(id, "num_attempts") {
                    Ok(v) => v,
                    Err(e) => return t.fail(id, e),
                };
                let more = t.state(id).count < max || max == -1;
                if before == Status::Idle && more {
                    t.wake_up = true;
                    return Status::Running;
                }
            }
            Status::Skipped => {
                t.set_status(c, Status::Idle);
                return Status::Skipped;
            }
            s => return s,
        }
    }
    t.state(id).count = 0;
    Status::Failure
}
