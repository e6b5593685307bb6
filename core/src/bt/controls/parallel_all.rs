//! ParallelAll: runs every child to completion, then SUCCESS unless at least
//! `max_failures` (default 1; negative v means `n + v + 1`) failed.
//!
//! Each tick ticks the children not yet finished; RUNNING until all are done
//! (skipped children count as done); SKIPPED when every child skipped.
//! State: `done[i]` child i finished, `other` failures.

use super::parallel::threshold;
use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let n = t.child_count(id);
    let max_failures = match t.input_i64(id, "max_failures") {
        Ok(v) => threshold(v, n),
        Err(e) => return t.fail(id, e),
    };
    if n < max_failures {
        return t.fail(id, format!("{n} children are fewer than max_failures {max_failures}: it can never fail"));
    }
    t.set_status(id, Status::Running);
    if t.state(id).done.len() != n {
        t.state(id).done = vec![false; n];
    }
    let mut skipped = 0;
    for i in 0..n {
        if t.state(id).done[i] {
            continue;
        }
        let c = t.child(id, i);
        match t.execute(c, env) {
            Status::Success => t.state(id).done[i] = true,
            Status::Failure => {
                t.state(id).done[i] = true;
                t.state(id).other += 1;
            }
            Status::Skipped => skipped += 1,
            Status::Running => {}
            Status::Idle => return t.fail(id, "a child returned IDLE".into()),
        }
    }
    if skipped == n {
        return Status::Skipped;
    }
    let finished = t.state(id).done.iter().filter(|&&d| d).count();
    if skipped + finished >= n {
        let failures = t.state(id).other as usize;
        *t.state(id) = Default::default();
        t.reset_children(id, env);
        return if failures >= max_failures { Status::Failure } else { Status::Success };
    }
    Status::Running
}
