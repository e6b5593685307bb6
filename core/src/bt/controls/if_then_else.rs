//! IfThenElse: two or three children. The first is the condition, ticked
//! until it completes (it is not ticked again while a branch runs).
//!
//! - condition SUCCESS: the second child; FAILURE: the third, or with two
//!   children FAILURE (the condition child is left FAILURE, as BT.CPP);
//! - the branch's status is returned; when it completes every child is
//!   reset.
//!
//! A condition that returns SKIPPED is an error (FAILURE, logged).
//! State: `idx` 0 while evaluating the condition, else the branch child.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let n = t.child_count(id);
    if n != 2 && n != 3 {
        return t.fail(id, format!("has {n} children, expected 2 or 3"));
    }
    t.set_status(id, Status::Running);
    if t.state(id).idx == 0 {
        let c = t.child(id, 0);
        match t.execute(c, env) {
            Status::Running => return Status::Running,
            Status::Success => t.state(id).idx = 1,
            Status::Failure if n == 3 => t.state(id).idx = 2,
            Status::Failure => return Status::Failure,
            s => return t.fail(id, format!("the condition returned {s}, expected SUCCESS, FAILURE or RUNNING")),
        }
    }
    let idx = t.state(id).idx;
    let branch = t.child(id, idx);
    let s = t.execute(branch, env);
    if s != Status::Running {
        t.reset_children(id, env);
        t.state(id).idx = 0;
    }
    s
}
