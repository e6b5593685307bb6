//! Precondition: evaluates the script `if`; true ticks the child, false
//! returns the status named by `else` (default FAILURE) without ticking it.
//! While the child runs the condition is not evaluated again; as in BT.CPP
//! that latch survives a halt.
//!
//! State: `flag` the condition held and the child has not completed.

use crate::bt::script::condition;
use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};
use crate::bt::value::ValueType;

/// A status named as BT.CPP writes it.
pub(crate) fn parse_status(s: &str) -> Option<Status> {
    Some(match s.trim() {
        "IDLE" => Status::Idle,
        "RUNNING" => Status::Running,
        "SUCCESS" => Status::Success,
        "FAILURE" => Status::Failure,
        "SKIPPED" => Status::Skipped,
        _ => return None,
    })
}

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E) -> Status {
    if !t.state(id).flag {
        let holds = match t.run_script(id).and_then(|v| v.map_or(Ok(false), |v| condition(&v))) {
            Ok(b) => b,
            Err(e) => return t.fail(id, format!("if: {e}")),
        };
        if !holds {
            let other = t.input(id, "else", ValueType::Str).map(|v| v.to_string());
            return match other.as_deref().map(parse_status) {
                Ok(Some(Status::Idle)) | Ok(None) => {
                    t.fail(id, format!("else is {:?}, expected RUNNING, SUCCESS, FAILURE or SKIPPED", other.ok()))
                }
                Ok(Some(s)) => s,
                Err(e) => t.fail(id, e.clone()),
            };
        }
        t.state(id).flag = true;
    }
    let s = t.tick_only_child(id, env);
    if s.is_completed() {
        t.state(id).flag = false;
    }
    s
}
