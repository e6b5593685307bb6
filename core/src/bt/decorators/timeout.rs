//! Timeout: ticks the child; once `msec` milliseconds have passed since the
//! node started (by the injected clock) and the child is still RUNNING, the
//! child is halted and the node FAILS. `msec="0"` never times out. A child
//! that completes in time gives its status.
//!
//! State: `since_ms` when the node started.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let msec = match t.input_ms(id, "msec") {
        Ok(v) => v,
        Err(e) => return t.fail(id, e),
    };
    let now = t.now_ms;
    let since = *t.state(id).since_ms.get_or_insert(now);
    t.set_status(id, Status::Running);
    let c = t.child(id, 0);
    if msec > 0 && now.saturating_sub(since) >= msec && t.status_of(c) == Status::Running {
        t.halt_child(c, env);
        t.state(id).since_ms = None;
        return Status::Failure;
    }
    let s = t.tick_only_child(id, env);
    // as BT.CPP, a SKIPPED child keeps the clock running
    if s.is_completed() {
        t.state(id).since_ms = None;
    }
    s
}
