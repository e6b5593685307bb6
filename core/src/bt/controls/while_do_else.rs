//! WhileDoElse: two or three children; the first, the condition, is ticked
//! on every tick.
//!
//! - condition RUNNING: RUNNING;
//! - condition SUCCESS: the third child (if any) is halted, the second
//!   ticked; FAILURE: the second child is halted and the third ticked, or
//!   with two children FAILURE;
//! - a branch RUNNING gives RUNNING; otherwise every child is reset and the
//!   branch's status returned.
//!
//! A condition that returns SKIPPED is an error (FAILURE, logged).

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let n = t.child_count(id);
    if n != 2 && n != 3 {
        return t.fail(id, format!("has {n} children, expected 2 or 3"));
    }
    t.set_status(id, Status::Running);
    let condition = t.child(id, 0);
    let s = match t.execute(condition, env) {
        Status::Running => return Status::Running,
        Status::Success => {
            if n == 3 {
                let other = t.child(id, 2);
                t.halt_child(other, env);
            }
            let branch = t.child(id, 1);
            t.execute(branch, env)
        }
        Status::Failure if n == 3 => {
            let other = t.child(id, 1);
            t.halt_child(other, env);
            let branch = t.child(id, 2);
            t.execute(branch, env)
        }
        Status::Failure => Status::Failure,
        s => return t.fail(id, format!("the condition returned {s}, expected SUCCESS, FAILURE or RUNNING")),
    };
    if s != Status::Running {
        t.reset_children(id, env);
    }
    s
}
