//! Delay: RUNNING without ticking the child for `delay_msec` milliseconds
//! from the node's first tick (the first tick is always RUNNING, as in
//! BT.CPP even for 0), then ticks the child every tick and returns its
//! status.
//!
//! State: `since_ms` when the node started, `flag` the delay has passed.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    let delay = match t.input_ms(id, "delay_msec") {
        Ok(v) => v,
        Err(e) => return t.fail(id, e),
    };
    let now = t.now_ms;
    let Some(since) = t.state(id).since_ms else {
        t.state(id).since_ms = Some(now);
        t.set_status(id, Status::Running);
        return Status::Running;
    };
    if !t.state(id).flag {
        if now.saturating_sub(since) < delay {
            return Status::Running;
        }
        t.state(id).flag = true;
    }
    let s = t.tick_only_child(id, env);
    // as BT.CPP, a SKIPPED child keeps the clock running
    if s.is_completed() {
        *t.state(id) = Default::default();
    }
    s
}
