//! Script runs its `code` and SUCCEEDS; ScriptCondition runs its `code` and
//! SUCCEEDS when the value is true (BT.CPP's `cast<bool>`), else FAILS. A
//! script error (an unknown entry, a type mismatch) is FAILURE with the
//! reason in the tree's log.

use crate::bt::script::condition;
use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, is_condition: bool) -> Status {
    match t.run_script(id) {
        Err(e) => t.fail(id, e),
        Ok(_) if !is_condition => Status::Success,
        Ok(None) => t.fail(id, "the script is empty".into()),
        Ok(Some(v)) => match condition(&v) {
            Ok(true) => Status::Success,
            Ok(false) => Status::Failure,
            Err(e) => t.fail(id, e),
        },
    }
}
