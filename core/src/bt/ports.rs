//! A node instance's ports: each declared port bound to a literal (from the
//! XML or the declared default) or to a blackboard key (`{key}`, `{=}` for
//! the port's own name, `{@key}` for the root blackboard).

use super::blackboard::{Blackboards, BoardId};
use super::value::{Value, ValueType};

/// What a port is bound to.
#[derive(Clone, Debug, PartialEq)]
pub enum Binding {
    /// A literal string, and its value already converted to the port's type.
    Literal(String, Value),
    /// A blackboard key.
    Key(String),
}

/// The ports of one node, in declaration order.
pub type Ports = Vec<(String, Binding)>;

/// `{key}` (spaces around allowed) gives `key`; `{=}` gives the port name.
pub fn blackboard_key<'a>(text: &'a str, port: &'a str) -> Option<&'a str> {
    let t = text.trim();
    let inner = t.strip_prefix('{')?.strip_suffix('}')?;
    if inner == "=" {
        return Some(port);
    }
    (!inner.is_empty()).then_some(inner)
}

/// Reads port `name` of `ports` as `ty`.
pub fn read_port(
    ports: &Ports,
    boards: &Blackboards,
    board: BoardId,
    name: &str,
    ty: ValueType,
) -> Result<Value, String> {
    let Some((_, binding)) = ports.iter().find(|(n, _)| n == name) else {
        return Err(format!("port [{name}] is not given and has no default"));
    };
    match binding {
        Binding::Literal(_, v) => v.convert(ty).ok_or_else(|| format!("port [{name}]: {v} is not a {}", ty.name())),
        Binding::Key(key) => {
            let Some(v) = boards.get(board, key) else {
                return Err(format!("port [{name}] is remapped to blackboard entry [{key}], which does not exist"));
            };
            v.convert(ty)
                .ok_or_else(|| format!("port [{name}]: blackboard entry [{key}] holds {v:?}, not a {}", ty.name()))
        }
    }
}

/// Writes port `name` of `ports`, which must be remapped to a key.
pub fn write_port(
    ports: &Ports,
    boards: &mut Blackboards,
    board: BoardId,
    name: &str,
    value: Value,
) -> Result<(), String> {
    match ports.iter().find(|(n, _)| n == name) {
        Some((_, Binding::Key(key))) => {
            boards.set(board, key, value);
            Ok(())
        }
        Some((_, Binding::Literal(text, _))) => {
            Err(format!("output port [{name}] is the literal {text:?}, expected a blackboard key such as {{{name}}}"))
        }
        None => Err(format!("output port [{name}] is not given")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys() {
        assert_eq!(blackboard_key("{goal}", "p"), Some("goal"));
        assert_eq!(blackboard_key(" {goal} ", "p"), Some("goal"));
        assert_eq!(blackboard_key("{=}", "p"), Some("p"));
        assert_eq!(blackboard_key("{@g}", "p"), Some("@g"));
        assert_eq!(blackboard_key("goal", "p"), None);
        assert_eq!(blackboard_key("{}", "p"), None);
    }
}
