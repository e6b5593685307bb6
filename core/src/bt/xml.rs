//! BehaviorTree.CPP v4 XML: documents with several `<BehaviorTree ID>`,
//! `<include path>`, `<TreeNodesModel>`, compact (`<Sequence>`) and explicit
//! (`<Control ID="Sequence">`) notation, read as leniently as tinyxml2 reads
//! them (raw `&&` and `<` in attribute values), and instantiated into a
//! [`Tree`] against a [`Registry`]. Every error names the file, line and
//! column.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::sync::Arc;

use super::blackboard::{Blackboards, BoardId};
use super::lenient::{escape, line_col};
use super::ports::{blackboard_key, Binding, Ports};
use super::registry::{Builtin, Category, Direction, Maker, PortSpec, Registry};
use super::script::Script;
use super::status::Status;
use super::tree::{Kind, NodeState, Slot, Tree, POST_NAMES, PRE_NAMES};
use super::value::{Value, ValueType};

/// A load error: file, 1-based line and column, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    /// The file (as named by the caller or the `include`).
    pub file: String,
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: {}", self.file, self.line, self.column, self.message)
    }
}

impl std::error::Error for LoadError {}

/// Where an element stands.
#[derive(Clone, Debug)]
struct Pos {
    file: Arc<str>,
    line: u32,
    column: u32,
}

impl Pos {
    fn error(&self, message: impl Into<String>) -> LoadError {
        LoadError { file: self.file.to_string(), line: self.line, column: self.column, message: message.into() }
    }
}

/// One element of a tree definition.
#[derive(Clone, Debug)]
struct Elem {
    /// Element name as written.
    tag: String,
    /// Registered type (or, for `<SubTree>`, the tree ID).
    type_id: String,
    attrs: Vec<(String, String)>,
    children: Vec<Elem>,
    pos: Pos,
}

#[derive(Clone, Debug)]
struct TreeDef {
    root: Elem,
    pos: Pos,
}

/// Parsed XML documents: tree definitions by ID, the main tree, and the
/// ports declared for SubTrees in `<TreeNodesModel>`.
#[derive(Clone, Debug, Default)]
pub struct Forest {
    trees: Vec<(String, TreeDef)>,
    main: Option<String>,
    subtree_ports: HashMap<String, Vec<PortSpec>>,
    declared: Vec<(String, Category, Vec<PortSpec>)>,
}

/// Reads an included file: given the `path` attribute and the including
/// file's name, returns the included file's name and text.
pub type IncludeFn<'a> = dyn FnMut(&str, &str) -> Result<(String, String), String> + 'a;

const EXPLICIT: [&str; 5] = ["Action", "Condition", "Control", "Decorator", "SubTree"];

fn is_reserved(attr: &str) -> bool {
    attr == "name" || attr == "ID" || attr == "_autoremap" || PRE_NAMES.contains(&attr) || POST_NAMES.contains(&attr)
}

impl Forest {
    /// Parses one document (and, through `include`, those it includes).
    pub fn parse(text: &str, file: &str, include: &mut IncludeFn<'_>) -> Result<Forest, LoadError> {
        let mut forest = Forest::default();
        let mut seen = HashSet::new();
        forest.add_document(text, file, include, &mut seen, true)?;
        Ok(forest)
    }

    fn add_document(
        &mut self,
        text: &str,
        file: &str,
        include: &mut IncludeFn<'_>,
        seen: &mut HashSet<String>,
        first: bool,
    ) -> Result<(), LoadError> {
        seen.insert(file.to_string());
        let file_rc: Arc<str> = Arc::from(file);
        let escaped = escape(text);
        let pos_of = |offset: usize| {
            let (line, column) = line_col(text, escaped.original_offset(offset));
            Pos { file: file_rc.clone(), line, column }
        };
        let doc = roxmltree::Document::parse(&escaped.text).map_err(|e| {
            let p = e.pos();
            // roxmltree counts rows and columns in the escaped text
            let offset = escaped.text.split_inclusive('\n').take(p.row as usize - 1).map(str::len).sum::<usize>()
                + escaped
                    .text
                    .lines()
                    .nth(p.row as usize - 1)
                    .map_or(0, |l| l.char_indices().nth(p.col as usize - 1).map_or(l.len(), |(i, _)| i));
            pos_of(offset).error(format!("not well-formed XML: {e}"))
        })?;
        let root = doc.root_element();
        let root_pos = pos_of(root.range().start);
        if root.tag_name().name() != "root" {
            return Err(
                root_pos.error(format!("the document element is <{}>, expected <root>", root.tag_name().name()))
            );
        }
        if let Some(v) = root.attribute("BTCPP_format") {
            if v.trim() != "4" {
                return Err(root_pos.error(format!("BTCPP_format is {v:?}; this reads version 4 trees")));
            }
        }
        if first {
            self.main = root.attribute("main_tree_to_execute").map(str::to_string);
        }
        let element_children: Vec<roxmltree::Node> = root.children().filter(|n| n.is_element()).collect();
        for node in &element_children {
            let pos = pos_of(node.range().start);
            match node.tag_name().name() {
                "include" => {
                    let Some(path) = node.attribute("path") else {
                        return Err(pos.error("<include> needs a path attribute"));
                    };
                    if node.attribute("ros_pkg").is_some() {
                        return Err(pos.error("<include ros_pkg=...> needs ROS; give a path relative to this file"));
                    }
                    let (name, text) = include(path, file).map_err(|e| pos.error(format!("include {path:?}: {e}")))?;
                    if seen.contains(&name) {
                        return Err(pos.error(format!("include {path:?}: {name} is already included (a cycle?)")));
                    }
                    self.add_document(&text, &name, include, seen, false)?;
                }
                "TreeNodesModel" => {
                    for model in node.children().filter(|n| n.is_element()) {
                        let mpos = pos_of(model.range().start);
                        let Some(id) = model.attribute("ID") else {
                            return Err(
                                mpos.error(format!("<{}> in <TreeNodesModel> needs an ID", model.tag_name().name()))
                            );
                        };
                        let ports = model_ports(&model, &mpos)?;
                        let category = match model.tag_name().name() {
                            "SubTree" => {
                                self.subtree_ports.insert(id.to_string(), ports);
                                continue;
                            }
                            "Action" => Category::Action,
                            "Condition" => Category::Condition,
                            "Control" | "Decorator" => continue,
                            other => {
                                return Err(mpos.error(format!(
                                    "<{other}> in <TreeNodesModel>, expected Action, Condition, Control, Decorator or SubTree"
                                )))
                            }
                        };
                        self.declared.push((id.to_string(), category, ports));
                    }
                }
                "BehaviorTree" => {
                    let id = match node.attribute("ID") {
                        Some(id) => id.to_string(),
                        None if element_children.len() == 1 => "MainTree".to_string(),
                        None => return Err(pos.error("<BehaviorTree> needs an ID when the file holds other elements")),
                    };
                    if self.trees.iter().any(|(t, _)| *t == id) {
                        return Err(pos.error(format!("a tree with ID {id:?} is already defined")));
                    }
                    let kids: Vec<roxmltree::Node> = node.children().filter(|n| n.is_element()).collect();
                    if kids.len() != 1 {
                        return Err(pos.error(format!(
                            "<BehaviorTree ID={id:?}> has {} child elements, expected exactly one",
                            kids.len()
                        )));
                    }
                    let root = elem(&kids[0], &pos_of, 1)?;
                    self.trees.push((id, TreeDef { root, pos }));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The actions and conditions that the documents' `<TreeNodesModel>`
    /// declare: to register with [`Registry::declare`] when a program wants
    /// to count or draw trees whose leaves it does not implement.
    pub fn declared(&self) -> &[(String, Category, Vec<PortSpec>)] {
        &self.declared
    }

    /// The IDs of the trees, in document order.
    pub fn tree_ids(&self) -> Vec<&str> {
        self.trees.iter().map(|(id, _)| id.as_str()).collect()
    }

    /// The tree that runs when none is named: `main_tree_to_execute`, else
    /// the only tree.
    pub fn main_tree(&self) -> Option<&str> {
        match &self.main {
            Some(m) => Some(m.as_str()),
            None if self.trees.len() == 1 => Some(self.trees[0].0.as_str()),
            None => None,
        }
    }

    fn tree(&self, id: &str) -> Option<&TreeDef> {
        self.trees.iter().find(|(t, _)| t == id).map(|(_, d)| d)
    }

    /// Builds tree `id` (or the main tree) with the node types of `registry`.
    pub fn instantiate<E>(&self, registry: &Registry<E>, id: Option<&str>) -> Result<Tree<E>, LoadError> {
        let no_pos = || Pos { file: Arc::from(""), line: 1, column: 1 };
        let id = match id.or(self.main_tree()) {
            Some(id) => id,
            None => {
                let p = self.trees.first().map_or_else(no_pos, |(_, d)| d.pos.clone());
                return Err(p.error(format!(
                    "several trees ({}) and no main_tree_to_execute: name one with --id",
                    self.tree_ids().join(", ")
                )));
            }
        };
        let Some(def) = self.tree(id) else {
            let p = self.trees.first().map_or_else(no_pos, |(_, d)| d.pos.clone());
            return Err(p.error(format!("no tree with ID {id:?}; the trees are: {}", self.tree_ids().join(", "))));
        };
        for (tid, d) in &self.trees {
            if registry.get(tid).is_some() {
                return Err(d.pos.error(format!("tree ID {tid:?} is also the name of a node type")));
            }
        }
        let mut b = Builder {
            forest: self,
            registry,
            nodes: Vec::new(),
            boards: Blackboards::default(),
            stack: vec![id.to_string()],
        };
        let root = b.build(&def.root, Blackboards::ROOT, "")?;
        Ok(Tree { nodes: b.nodes, root, boards: b.boards, log: Vec::new(), changes: None, wake_up: false, now_ms: 0 })
    }
}

fn model_ports(model: &roxmltree::Node, pos: &Pos) -> Result<Vec<PortSpec>, LoadError> {
    let mut ports = Vec::new();
    for p in model.children().filter(|n| n.is_element()) {
        let direction = match p.tag_name().name() {
            "input_port" => Direction::Input,
            "output_port" => Direction::Output,
            "inout_port" => Direction::InOut,
            other => {
                return Err(
                    pos.error(format!("<{other}> in a node model, expected input_port, output_port or inout_port"))
                )
            }
        };
        let Some(name) = p.attribute("name") else {
            return Err(pos.error("a port in <TreeNodesModel> needs a name"));
        };
        ports.push(PortSpec {
            name: name.to_string(),
            direction,
            ty: ValueType::Any,
            default: p.attribute("default").map(str::to_string),
            description: p.text().unwrap_or("").trim().to_string(),
        });
    }
    Ok(ports)
}

/// Deepest element nesting accepted (BT.CPP 4.10's limit).
const MAX_DEPTH: usize = 256;

fn elem(node: &roxmltree::Node, pos_of: &dyn Fn(usize) -> Pos, depth: usize) -> Result<Elem, LoadError> {
    let pos = pos_of(node.range().start);
    if depth > MAX_DEPTH {
        return Err(pos.error(format!("the tree is nested deeper than {MAX_DEPTH} levels")));
    }
    let tag = node.tag_name().name().to_string();
    let attrs: Vec<(String, String)> =
        node.attributes().map(|a| (a.name().to_string(), a.value().to_string())).collect();
    let id_attr = attrs.iter().find(|(k, _)| k == "ID").map(|(_, v)| v.clone());
    let type_id = if EXPLICIT.contains(&tag.as_str()) {
        match id_attr {
            Some(id) => id,
            None => return Err(pos.error(format!("<{tag}> needs the attribute ID naming the node type"))),
        }
    } else {
        if id_attr.is_some() {
            return Err(pos.error(format!(
                "the attribute ID is not allowed in <{tag}> (write <Action ID=\"{tag}\"> or <{tag}>)"
            )));
        }
        tag.clone()
    };
    let children =
        node.children().filter(|n| n.is_element()).map(|c| elem(&c, pos_of, depth + 1)).collect::<Result<_, _>>()?;
    Ok(Elem { tag, type_id, attrs, children, pos })
}

/// The leaf of a type that is declared but not implemented here, and what
/// it needs to run, if known.
struct Unimplemented(String, Option<String>);

impl<E> super::leaf::Leaf<E> for Unimplemented {
    fn tick(&mut self, ctx: &mut super::leaf::LeafCtx<'_, E>) -> Status {
        match &self.1 {
            Some(needs) => ctx.log(format!("{} needs {needs}; here it returns FAILURE", self.0)),
            None => ctx.log(format!("{} is declared but not implemented in this program", self.0)),
        }
        Status::Failure
    }
}

/// A literal SubTree value, typed as BT.CPP 4.9+ does: integer, double or
/// string.
fn typed_literal(text: &str) -> Value {
    if let Ok(i) = text.trim().parse::<i64>() {
        return Value::Int(i);
    }
    match text.trim().parse::<f64>() {
        Ok(d) if !text.trim().is_empty() => Value::Double(d),
        _ => Value::Str(text.to_string()),
    }
}

/// The four pre- or post-condition scripts of a node.
type Scripts = [Option<Script>; 4];

struct Builder<'a, E> {
    forest: &'a Forest,
    registry: &'a Registry<E>,
    nodes: Vec<Slot<E>>,
    boards: Blackboards,
    stack: Vec<String>,
}

impl<E> Builder<'_, E> {
    fn scripts(&self, e: &Elem) -> Result<(Scripts, Scripts), LoadError> {
        let parse = |names: [&str; 4]| -> Result<Scripts, LoadError> {
            let mut out: Scripts = Default::default();
            for (k, name) in names.iter().enumerate() {
                if let Some((_, code)) = e.attrs.iter().find(|(a, _)| a == name) {
                    let s = Script::parse(code).map_err(|err| e.pos.error(format!("{name}=\"{code}\": {err}")))?;
                    if s.is_empty() {
                        return Err(e.pos.error(format!("{name} is an empty script")));
                    }
                    out[k] = Some(s);
                }
            }
            Ok(out)
        };
        Ok((parse(PRE_NAMES)?, parse(POST_NAMES)?))
    }

    fn name_of(e: &Elem) -> String {
        e.attrs.iter().find(|(k, _)| k == "name").map_or_else(|| e.type_id.clone(), |(_, v)| v.clone())
    }

    fn build(&mut self, e: &Elem, board: BoardId, prefix: &str) -> Result<usize, LoadError> {
        if prefix.matches('/').count() > MAX_DEPTH {
            return Err(e.pos.error(format!("the tree, SubTrees included, is nested deeper than {MAX_DEPTH} levels")));
        }
        if e.tag == "SubTree" {
            return self.build_subtree(e, board, prefix);
        }
        let Some(reg) = self.registry.get(&e.type_id) else {
            let hint = if self.forest.tree(&e.type_id).is_some() {
                format!(" ({:?} is a tree: write <SubTree ID=\"{}\"/>)", e.type_id, e.type_id)
            } else {
                String::new()
            };
            return Err(e.pos.error(format!("unknown node type {:?}{hint}", e.type_id)));
        };
        let n = e.children.len();
        match reg.category {
            Category::Decorator if n != 1 => {
                return Err(e
                    .pos
                    .error(format!("{} is a decorator and has {n} children, expected exactly 1", e.type_id)))
            }
            Category::Control if n == 0 => {
                return Err(e
                    .pos
                    .error(format!("{} is a control node and has no children, expected 1 or more", e.type_id)))
            }
            Category::Action | Category::Condition if n > 0 => {
                return Err(e.pos.error(format!("{} is a leaf and has {n} children, expected none", e.type_id)))
            }
            _ => {}
        }
        let builtin = match &reg.maker {
            Maker::Builtin(b) => Some(*b),
            Maker::Leaf(_) | Maker::Declared(_) => None,
        };
        for (attr, _) in &e.attrs {
            if is_reserved(attr) || attr.starts_with('_') {
                continue;
            }
            if !reg.ports.iter().any(|p| &p.name == attr) {
                let names: Vec<&str> = reg.ports.iter().map(|p| p.name.as_str()).collect();
                return Err(e.pos.error(format!(
                    "{attr:?} is not a port of {}; its ports are: {}",
                    e.type_id,
                    if names.is_empty() { "none".to_string() } else { names.join(", ") }
                )));
            }
        }
        let mut ports: Ports = Vec::new();
        for spec in &reg.ports {
            let given = e.attrs.iter().find(|(k, _)| *k == spec.name).map(|(_, v)| v.clone());
            let Some(text) = given.or_else(|| spec.default.clone()) else {
                // Switch's variable and cases may be absent (BT.CPP: that case
                // never matches; no variable selects the default)
                let optional = matches!(builtin, Some(Builtin::Switch(_)));
                if builtin.is_some() && spec.direction != Direction::Output && !optional {
                    return Err(e
                        .pos
                        .error(format!("{} needs the port {:?} ({})", e.type_id, spec.name, spec.description)));
                }
                continue;
            };
            let binding = match blackboard_key(&text, &spec.name) {
                Some(key) => Binding::Key(key.to_string()),
                None => {
                    let raw = Value::Str(text.clone());
                    let Some(v) = raw.convert(spec.ty) else {
                        return Err(e.pos.error(format!(
                            "port {:?} is {text:?}, which is not a {}",
                            spec.name,
                            spec.ty.name()
                        )));
                    };
                    Binding::Literal(text, v)
                }
            };
            ports.push((spec.name.clone(), binding));
        }
        let script = match builtin {
            Some(Builtin::Script | Builtin::ScriptCondition | Builtin::Precondition) => {
                let port = if builtin == Some(Builtin::Precondition) { "if" } else { "code" };
                let code = match ports.iter().find(|(n, _)| n == port) {
                    Some((_, Binding::Literal(text, _))) => text.clone(),
                    _ => return Err(e.pos.error(format!("{} needs the port {port:?} as a script text", e.type_id))),
                };
                let s = Script::parse(&code).map_err(|err| e.pos.error(format!("{port}=\"{code}\": {err}")))?;
                if s.is_empty() {
                    return Err(e.pos.error(format!("{port} is an empty script")));
                }
                Some(s)
            }
            _ => None,
        };
        if builtin == Some(Builtin::Precondition) {
            if let Some((_, Binding::Literal(text, _))) = ports.iter().find(|(n, _)| n == "else") {
                if !matches!(text.trim(), "RUNNING" | "SUCCESS" | "FAILURE" | "SKIPPED") {
                    return Err(e
                        .pos
                        .error(format!("else is {text:?}, expected RUNNING, SUCCESS, FAILURE or SKIPPED")));
                }
            }
        }
        let (pre, post) = self.scripts(e)?;
        let name = Self::name_of(e);
        let path = format!("{prefix}{name}");
        let kind = match &reg.maker {
            Maker::Builtin(b) => Kind::Builtin(*b),
            Maker::Leaf(make) => Kind::Leaf(make()),
            Maker::Declared(needs) => Kind::Leaf(Box::new(Unimplemented(e.type_id.clone(), needs.clone()))),
        };
        let id = self.nodes.len();
        self.nodes.push(Slot {
            type_id: e.type_id.clone(),
            name,
            category: reg.category,
            kind,
            children: Vec::new(),
            board,
            ports,
            pre,
            post,
            script,
            status: Status::Idle,
            state: NodeState::default(),
            path: path.clone(),
            file: e.pos.file.clone(),
            line: e.pos.line,
        });
        let child_prefix = format!("{path}/");
        for c in &e.children {
            let cid = self.build(c, board, &child_prefix)?;
            self.nodes[id].children.push(cid);
        }
        Ok(id)
    }

    fn build_subtree(&mut self, e: &Elem, board: BoardId, prefix: &str) -> Result<usize, LoadError> {
        let tree_id = &e.type_id;
        if !e.children.is_empty() {
            return Err(e.pos.error("<SubTree> must not have children"));
        }
        let Some(def) = self.forest.tree(tree_id) else {
            return Err(e.pos.error(format!(
                "<SubTree ID={tree_id:?}>: no such tree; the trees are: {}",
                self.forest.tree_ids().join(", ")
            )));
        };
        if self.stack.contains(tree_id) {
            return Err(e
                .pos
                .error(format!("<SubTree ID={tree_id:?}> includes itself: {} -> {tree_id}", self.stack.join(" -> "))));
        }
        let autoremap = match e.attrs.iter().find(|(k, _)| k == "_autoremap") {
            None => false,
            Some((_, v)) => match Value::Str(v.clone()).as_bool() {
                Some(b) => b,
                None => return Err(e.pos.error(format!("_autoremap is {v:?}, expected true or false"))),
            },
        };
        let mut remap = HashMap::new();
        let mut literals = Vec::new();
        let mut given: Vec<(String, String)> =
            e.attrs.iter().filter(|(k, _)| !is_reserved(k) && !k.starts_with('_')).cloned().collect();
        if let Some(model) = self.forest.subtree_ports.get(tree_id) {
            for p in model {
                if given.iter().any(|(k, _)| *k == p.name) || autoremap {
                    continue;
                }
                match &p.default {
                    Some(d) => given.push((p.name.clone(), d.clone())),
                    None => {
                        return Err(e.pos.error(format!(
                            "the <TreeNodesModel> of SubTree {tree_id:?} declares the port {:?} without a default, and it is not given",
                            p.name
                        )))
                    }
                }
            }
        }
        for (k, v) in given {
            match blackboard_key(&v, &k).map(str::to_string) {
                Some(to) => {
                    remap.insert(k, to);
                }
                None => literals.push((k, typed_literal(&v))),
            }
        }
        let sub_board = self.boards.add_child(board, remap, autoremap);
        for (k, v) in literals {
            self.boards.set_local(sub_board, &k, v);
        }
        let (pre, post) = self.scripts(e)?;
        let name = e.attrs.iter().find(|(k, _)| k == "name").map_or_else(|| tree_id.clone(), |(_, v)| v.clone());
        let path = format!("{prefix}{name}");
        let id = self.nodes.len();
        self.nodes.push(Slot {
            type_id: tree_id.clone(),
            name,
            category: Category::SubTree,
            kind: Kind::Builtin(Builtin::SubTree),
            children: Vec::new(),
            board,
            ports: Vec::new(),
            pre,
            post,
            script: None,
            status: Status::Idle,
            state: NodeState::default(),
            path: path.clone(),
            file: e.pos.file.clone(),
            line: e.pos.line,
        });
        self.stack.push(tree_id.clone());
        let child = self.build(&def.root, sub_board, &format!("{path}/"))?;
        self.stack.pop();
        self.nodes[id].children.push(child);
        Ok(id)
    }
}
