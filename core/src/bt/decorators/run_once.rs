//! RunOnce: ticks the child until it completes once; from then on SKIPPED
//! (`then_skip`, default true) or the first result again, without ticking
//! the child. A halt while the child runs does not count as a run.
//!
//! State: `flag` the child has completed, `remembered` its status.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};
use crate::bt::value::ValueType;

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let then_skip = match t.input(id, "then_skip", ValueType::Bool) {
        Ok(v) => v.as_bool().unwrap_or(true),
        Err(e) => return t.fail(id, e),
    };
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
