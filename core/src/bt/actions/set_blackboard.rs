//! SetBlackboard: writes `value` (a literal, stored as a string, or `{key}`,
//! whose value is copied) into the entry named by `output_key`, then
//! SUCCEEDS. An existing entry holding a number or boolean receives the
//! literal converted to that type. A missing source entry, or a literal
//! that does not convert, is FAILURE with the reason logged.

use crate::bt::ports::Binding;
use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};
use crate::bt::value::{Value, ValueType};

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId) -> Status {
    let key = match t.input(id, "output_key", ValueType::Str) {
        Ok(k) => k.to_string(),
        Err(e) => return t.fail(id, e),
    };
    let value = match t.nodes[id].ports.iter().find(|(n, _)| n == "value").map(|(_, b)| b.clone()) {
        Some(Binding::Literal(text, _)) => Value::Str(text),
        Some(Binding::Key(_)) => match t.input(id, "value", ValueType::Any) {
            Ok(v) => v,
            Err(e) => return t.fail(id, e),
        },
        None => return t.fail(id, "port [value] is not given".into()),
    };
    let board = t.nodes[id].board;
    let value = match (t.boards.get(board, &key), &value) {
        (Some(old), Value::Str(_)) if !matches!(old, Value::Str(_)) => match value.convert(old.value_type()) {
            Some(v) => v,
            None => return t.fail(id, format!("cannot convert {value} to the type of [{key}], which holds {old:?}")),
        },
        _ => value,
    };
    t.boards.set(board, &key, value);
    Status::Success
}
