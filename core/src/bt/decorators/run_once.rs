//! RunOnce: ticks the child until it completes once; from then on SKIPPED
//! (`then_skip`, default true) or the first result again, without ticking
//! the child. A halt while the child runs does not count as a run.
//!
//! State: `flag` the child has completed, `remembered` its status.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};
use crate::bt::value::ValueType;

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    // as BT.CPP: a `then_skip` that cannot be read means the default, true
    let then_skip = t.input(id, "then_skip", ValueType::Bool).ok().and_then(|v| v.as_bool()).unwrap_or(true);
    if t.state(id).flag {
        return if then_skip { Status::Skipped } else { t.state(id).remembered.unwrap_or(Status::Success) };
    }
    let s = t.tick_only_child(id, env);
    if s.is_completed() {
        t.state(id).flag = true;
        t.state(id).remembered = Some(s);
    }
    s
}
