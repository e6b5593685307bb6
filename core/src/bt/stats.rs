//! What a tree looks like: the node counts of the paper's complexity tables,
//! an ASCII picture, and the `<TreeNodesModel>` that Groot2 loads as a
//! palette.
//!
//! Counting (`iibt tree stats`): every node of the instantiated tree, the
//! root and the contents of SubTrees included. `sequence` counts Sequence,
//! ReactiveSequence and SequenceWithMemory; `fallback` counts Fallback and
//! ReactiveFallback; `condition` every condition (ScriptCondition and
//! registered conditions); `action` every action (registered actions such as
//! the IIBT nodes, and the built-in leaves AlwaysSuccess, Sleep, Script,
//! ...); `decorator` every decorator; `other` the rest (Parallel,
//! ParallelAll, IfThenElse, WhileDoElse, SwitchN, and each SubTree node
//! itself). `depth` is 1 for the root; a SubTree node is a level.

use std::fmt::Write;

use super::registry::{Category, Direction, Maker, Registry};
use super::tree::{NodeId, Tree};

/// Node counts and depth of a tree.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TreeStats {
    /// Sequence, ReactiveSequence, SequenceWithMemory.
    pub sequence: usize,
    /// Fallback, ReactiveFallback.
    pub fallback: usize,
    /// Conditions.
    pub condition: usize,
    /// Actions.
    pub action: usize,
    /// Decorators.
    pub decorator: usize,
    /// Every other node.
    pub other: usize,
    /// Every node.
    pub total: usize,
    /// Levels, the root being 1.
    pub depth: usize,
}

impl TreeStats {
    /// Counts the nodes of `tree`.
    pub fn of<E>(tree: &Tree<E>) -> TreeStats {
        let mut s = TreeStats::default();
        let mut stack = vec![(tree.root(), 1)];
        while let Some((id, depth)) = stack.pop() {
            let n = tree.node(id);
            s.total += 1;
            s.depth = s.depth.max(depth);
            match (n.category, n.type_id) {
                (Category::Control, "Sequence" | "ReactiveSequence" | "SequenceWithMemory") => s.sequence += 1,
                (Category::Control, "Fallback" | "ReactiveFallback") => s.fallback += 1,
                (Category::Condition, _) => s.condition += 1,
                (Category::Action, _) => s.action += 1,
                (Category::Decorator, _) => s.decorator += 1,
                _ => s.other += 1,
            }
            stack.extend(n.children.iter().map(|&c| (c, depth + 1)));
        }
        s
    }
}

/// An ASCII picture of the tree, one node per line: its name, and its type
/// when the name differs.
pub fn render<E>(tree: &Tree<E>) -> String {
    fn walk<E>(tree: &Tree<E>, id: NodeId, prefix: &str, last: bool, root: bool, out: &mut String) {
        let n = tree.node(id);
        let label = if n.category == Category::SubTree {
            if n.name == n.type_id {
                format!("{} (SubTree)", n.name)
            } else {
                format!("{} (SubTree {})", n.name, n.type_id)
            }
        } else if n.name == n.type_id {
            n.name.to_string()
        } else {
            format!("{} ({})", n.name, n.type_id)
        };
        let _ = if root {
            writeln!(out, "{label}")
        } else {
            writeln!(out, "{prefix}{}{label}", if last { "└── " } else { "├── " })
        };
        let child_prefix =
            if root { String::new() } else { format!("{prefix}{}", if last { "    " } else { "│   " }) };
        for (k, &c) in n.children.iter().enumerate() {
            walk(tree, c, &child_prefix, k + 1 == n.children.len(), false, out);
        }
    }
    let mut out = String::new();
    walk(tree, tree.root(), "", true, true, &mut out);
    out
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A `<root BTCPP_format="4"><TreeNodesModel>` of the registered node types
/// with their ports; built-in types only with `builtins` (Groot2 knows them).
pub fn nodes_model_xml<E>(registry: &Registry<E>, builtins: bool) -> String {
    let mut out =
        String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<root BTCPP_format=\"4\">\n  <TreeNodesModel>\n");
    for r in registry.iter() {
        if matches!(r.maker, Maker::Builtin(_)) && !builtins {
            continue;
        }
        let _ = writeln!(out, "    <{} ID=\"{}\">", r.category.as_str(), xml_escape(&r.id));
        for p in &r.ports {
            let tag = match p.direction {
                Direction::Input => "input_port",
                Direction::Output => "output_port",
                Direction::InOut => "inout_port",
            };
            let default = p.default.as_ref().map_or(String::new(), |d| format!(" default=\"{}\"", xml_escape(d)));
            let _ = writeln!(
                out,
                "      <{tag} name=\"{}\" type=\"{}\"{default}>{}</{tag}>",
                xml_escape(&p.name),
                p.ty.name(),
                xml_escape(&p.description)
            );
        }
        if !r.description.is_empty() {
            let _ = writeln!(
                out,
                "      <MetadataFields><Metadata description=\"{}\"/></MetadataFields>",
                xml_escape(&r.description)
            );
        }
        let _ = writeln!(out, "    </{}>", r.category.as_str());
    }
    out.push_str("  </TreeNodesModel>\n</root>\n");
    out
}
