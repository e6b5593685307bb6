//! ReactiveSequence: ticks its children from the first on every tick, so
//! conditions before a RUNNING action are checked again each time.
//!
//! - child RUNNING: every other child halted and reset (a later child that
//!   was RUNNING from an earlier tick is halted), RUNNING;
//! - child FAILURE: every child reset, FAILURE;
//! - child SUCCESS: the next child; child SKIPPED: it is reset, the next;
//! - all done: every child reset; SKIPPED if every child skipped this tick,
//!   else SUCCESS.
//!
//! As BT.CPP by default, two children that alternate in RUNNING are not an
//! error: the newly RUNNING one halts the other.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    reactive(t, id, env, Status::Failure)
}

/// ReactiveSequence (`stop_on` FAILURE) and ReactiveFallback (SUCCESS).
pub(crate) fn reactive<E>(t: &mut Tree<E>, id: NodeId, env: &mut E, stop_on: Status) -> Status {
    let n = t.child_count(id);
    let mut skipped = 0;
    t.set_status(id, Status::Running);
    for i in 0..n {
        let c = t.child(id, i);
        match t.execute(c, env) {
            Status::Running => {
                for j in (0..n).filter(|&j| j != i) {
                    let other = t.child(id, j);
                    t.halt_child(other, env);
                }
                return Status::Running;
            }
            Status::Skipped => {
                t.halt_child(c, env);
                skipped += 1;
            }
            Status::Idle => return t.fail(id, "a child returned IDLE".into()),
            s if s == stop_on => {
                t.reset_children(id, env);
                return s;
            }
            _ => {}
        }
    }
    t.reset_children(id, env);
    if skipped == n {
        Status::Skipped
    } else if stop_on == Status::Failure {
        Status::Success
    } else {
        Status::Failure
    }
}
