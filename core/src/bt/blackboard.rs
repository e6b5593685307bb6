//! Blackboards: one per tree and one per SubTree instance, with BT.CPP's
//! remapping rules. A key `@k` is the root blackboard's `k`; a SubTree's key
//! remapped to a parent key (`target="{goal}"`) lives in the parent; with
//! `_autoremap` every key not starting with `_` lives in the parent.

use std::collections::HashMap;

use super::value::Value;

/// Index of a blackboard in a tree's [`Blackboards`].
pub type BoardId = usize;

#[derive(Clone, Debug, Default)]
struct Board {
    entries: HashMap<String, Value>,
    parent: Option<BoardId>,
    remap: HashMap<String, String>,
    autoremap: bool,
}

/// The blackboards of one tree; board 0 is the root.
#[derive(Clone, Debug)]
pub struct Blackboards {
    boards: Vec<Board>,
}

impl Default for Blackboards {
    fn default() -> Self {
        Blackboards { boards: vec![Board::default()] }
    }
}

impl Blackboards {
    /// The root blackboard.
    pub const ROOT: BoardId = 0;

    /// Adds a SubTree's blackboard under `parent`, with its remapping
    /// (internal key to parent key) and `_autoremap`.
    pub fn add_child(&mut self, parent: BoardId, remap: HashMap<String, String>, autoremap: bool) -> BoardId {
        self.boards.push(Board { entries: HashMap::new(), parent: Some(parent), remap, autoremap });
        self.boards.len() - 1
    }

    /// Where `key` of board `b` lives: the board and the key there.
    pub fn resolve(&self, mut b: BoardId, key: &str) -> (BoardId, String) {
        let mut key = key.to_string();
        loop {
            if let Some(rest) = key.strip_prefix('@') {
                key = rest.to_string();
                b = Self::ROOT;
                continue;
            }
            let board = &self.boards[b];
            let Some(parent) = board.parent else { return (b, key) };
            if let Some(to) = board.remap.get(&key) {
                key = to.clone();
                b = parent;
            } else if board.autoremap && !key.starts_with('_') && !board.entries.contains_key(&key) {
                b = parent;
            } else {
                return (b, key);
            }
        }
    }

    /// The value of `key` as seen from board `b`.
    pub fn get(&self, b: BoardId, key: &str) -> Option<&Value> {
        if self.boards[b].parent.is_none() && !key.starts_with('@') {
            return self.boards[b].entries.get(key);
        }
        let (b, k) = self.resolve(b, key);
        self.boards[b].entries.get(&k)
    }

    /// Sets `key` as seen from board `b`, creating the entry.
    pub fn set(&mut self, b: BoardId, key: &str, value: Value) {
        let (b, k) = self.resolve(b, key);
        self.boards[b].entries.insert(k, value);
    }

    /// Sets a key local to board `b`, ignoring remapping (a SubTree port
    /// given a literal value).
    pub fn set_local(&mut self, b: BoardId, key: &str, value: Value) {
        self.boards[b].entries.insert(key.to_string(), value);
    }

    /// The entries of board `b` itself, sorted by key.
    pub fn entries(&self, b: BoardId) -> Vec<(&str, &Value)> {
        let mut v: Vec<(&str, &Value)> = self.boards[b].entries.iter().map(|(k, v)| (k.as_str(), v)).collect();
        v.sort_by(|a, b| a.0.cmp(b.0));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remapping_and_root_access() {
        let mut bb = Blackboards::default();
        let sub = bb.add_child(Blackboards::ROOT, HashMap::from([("target".into(), "goal".into())]), false);
        bb.set(Blackboards::ROOT, "goal", Value::Int(3));
        assert_eq!(bb.get(sub, "target"), Some(&Value::Int(3)));
        bb.set(sub, "target", Value::Int(4));
        assert_eq!(bb.get(Blackboards::ROOT, "goal"), Some(&Value::Int(4)));
        bb.set(sub, "local", Value::Int(1));
        assert_eq!(bb.get(Blackboards::ROOT, "local"), None);
        bb.set(sub, "@shared", Value::Int(9));
        assert_eq!(bb.get(Blackboards::ROOT, "shared"), Some(&Value::Int(9)));
        let auto = bb.add_child(sub, HashMap::new(), true);
        assert_eq!(bb.get(auto, "local"), Some(&Value::Int(1)));
        bb.set(auto, "_private", Value::Int(5));
        assert_eq!(bb.get(sub, "_private"), None);
        bb.set(auto, "fresh", Value::Int(6));
        assert_eq!(bb.get(sub, "fresh"), Some(&Value::Int(6)));
    }
}
