//! Repeat: ticks the child again after a success, `num_cycles` times (-1:
//! forever).
//!
//! - child FAILURE: FAILURE; child RUNNING: RUNNING; child SKIPPED: SKIPPED;
//! - child SUCCESS: another cycle. If the child succeeded within this tick
//!   (it was IDLE before), the node yields (RUNNING) and the next cycle is on
//!   the next tick; after a child that had been RUNNING it is at once;
//! - cycles done: SUCCESS (`num_cycles="0"`: SUCCESS without a tick).
//!
//! State: `count` the cycles done.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let cycles = match t.input_i64(id, "num_cycles") {
        Ok(v) => v,
        Err(e) => return t.fail(id, e),
    };
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    while t.state(id).count < cycles || cycles == -1 {
        let before = t.status_of(c);
        match t.tick_only_child(id, env) {
            Status::Success => {
                t.state(id).count += 1;
                let more = t.state(id).count < cycles || cycles == -1;
                if before == Status::Idle && more {
                    t.wake_up = true;
                    return Status::Running;
                }
            }
            Status::Failure => {
                t.state(id).count = 0;
                return Status::Failure;
            }
            Status::Skipped => {
                t.set_status(c, Status::Idle);
                return Status::Skipped;
            }
            s => return s,
        }
    }
    t.state(id).count = 0;
    Status::Success
}
