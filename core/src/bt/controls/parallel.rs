//! Parallel: ticks every child that has not finished, each tick.
//!
//! Ports `success_count` (default -1) and `failure_count` (default 1); a
//! negative value v means `n + v + 1` of the n children (-1: all). After each
//! child the thresholds are checked: SUCCESS when enough children succeeded
//! (with a negative `success_count`, skipped children count as successes);
//! FAILURE when success has become impossible or exactly `failure_count`
//! children failed. Either way every child is halted and reset. Otherwise
//! RUNNING, or SKIPPED when every child skipped. Finished children are not
//! ticked again until the node completes.
//!
//! State: `done[i]` child i finished, `count` successes, `other` failures.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

/// A threshold port value for n children.
pub(crate) fn threshold(v: i64, n: usize) -> usize {
    if v >= 0 {
        v as usize
    } else {
        (n as i64 + v + 1).max(0) as usize
    }
}

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let n = t.child_count(id);
    let (s_port, f_port) = match (t.input_i64(id, "success_count"), t.input_i64(id, "failure_count")) {
        (Ok(s), Ok(f)) => (s, f),
        (Err(e), _) | (_, Err(e)) => return t.fail(id, e),
    };
    let (s_need, f_need) = (threshold(s_port, n), threshold(f_port, n));
    if n < s_need {
        return t.fail(id, format!("{n} children are fewer than success_count {s_need}: it can never succeed"));
    }
    if n < f_need {
        return t.fail(id, format!("{n} children are fewer than failure_count {f_need}: it can never fail"));
    }
    t.set_status(id, Status::Running);
    if t.state(id).done.len() != n {
        t.state(id).done = vec![false; n];
    }
    let mut skipped = 0;
    for i in 0..n {
        if !t.state(id).done[i] {
            let c = t.child(id, i);
            match t.execute(c, env) {
                Status::Success => {
                    t.state(id).done[i] = true;
                    t.state(id).count += 1;
                }
                Status::Failure => {
                    t.state(id).done[i] = true;
                    t.state(id).other += 1;
                }
                Status::Skipped => skipped += 1,
                Status::Running => {}
                Status::Idle => return t.fail(id, "a child returned IDLE".into()),
            }
        }
        let (ok, failed) = (t.state(id).count as usize, t.state(id).other as usize);
        let outcome = if ok >= s_need || (s_port < 0 && ok + skipped >= s_need) {
            Some(Status::Success)
        } else if n - failed < s_need || failed == f_need {
            Some(Status::Failure)
        } else {
            None
        };
        if let Some(s) = outcome {
            *t.state(id) = Default::default();
            t.reset_children(id, env);
            return s;
        }
    }
    if skipped == n {
        Status::Skipped
    } else {
        Status::Running
    }
}
