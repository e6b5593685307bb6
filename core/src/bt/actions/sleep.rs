//! Sleep: RUNNING until `msec` milliseconds (by the injected clock) have
//! passed since its first tick, then SUCCESS; `msec="0"` succeeds at once.
//! Nothing sleeps the thread.
//!
//! State: `since_ms` the first tick.

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId) -> Status {
    let msec = match t.input_ms(id, "msec") {
        Ok(v) => v,
        Err(e) => return t.fail(id, e),
    };
    let now = t.now_ms;
    match t.state(id).since_ms {
        None if msec == 0 => Status::Success,
        None => {
            t.state(id).since_ms = Some(now);
            Status::Running
        }
        Some(since) if now.saturating_sub(since) >= msec => {
            t.state(id).since_ms = None;
            Status::Success
        }
        Some(_) => Status::Running,
    }
}
