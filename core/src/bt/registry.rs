//! The registry of node types, keyed by their BT.CPP XML name: built-in
//! controls, decorators and actions, plus the actions and conditions a
//! program registers from Rust with their declared ports.

use std::collections::BTreeMap;

use super::leaf::Leaf;
use super::value::ValueType;

/// What kind of node a type is (BT.CPP's NodeType).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Category {
    /// A leaf that acts.
    Action,
    /// A leaf that checks.
    Condition,
    /// A node with one or more children.
    Control,
    /// A node with exactly one child.
    Decorator,
    /// A reference to another tree.
    SubTree,
}

impl Category {
    /// BT.CPP's element name for the category.
    pub fn as_str(self) -> &'static str {
        match self {
            Category::Action => "Action",
            Category::Condition => "Condition",
            Category::Control => "Control",
            Category::Decorator => "Decorator",
            Category::SubTree => "SubTree",
        }
    }
}

/// Direction of a port.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Read by the node.
    Input,
    /// Written by the node.
    Output,
    /// Both.
    InOut,
}

/// A declared port: name, direction, type, default and what it means.
#[derive(Clone, Debug, PartialEq)]
pub struct PortSpec {
    /// The attribute name.
    pub name: String,
    /// Input, output or both.
    pub direction: Direction,
    /// The type a literal must convert to.
    pub ty: ValueType,
    /// Used when the XML does not give the port (a literal or `{key}`).
    pub default: Option<String>,
    /// Shown in the TreeNodesModel.
    pub description: String,
}

impl PortSpec {
    /// An input port without a default: the XML must give it.
    pub fn input(name: &str, ty: ValueType, description: &str) -> Self {
        PortSpec { name: name.into(), direction: Direction::Input, ty, default: None, description: description.into() }
    }

    /// An output port.
    pub fn output(name: &str, ty: ValueType, description: &str) -> Self {
        PortSpec { name: name.into(), direction: Direction::Output, ty, default: None, description: description.into() }
    }

    /// An input-output port.
    pub fn inout(name: &str, ty: ValueType, description: &str) -> Self {
        PortSpec { name: name.into(), direction: Direction::InOut, ty, default: None, description: description.into() }
    }

    /// The same port with a default.
    pub fn with_default(mut self, default: &str) -> Self {
        self.default = Some(default.into());
        self
    }
}

/// Which built-in node a registration is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Builtin {
    Sequence,
    ReactiveSequence,
    SequenceWithMemory,
    Fallback,
    ReactiveFallback,
    Parallel,
    ParallelAll,
    IfThenElse,
    WhileDoElse,
    Switch(u8),
    Inverter,
    ForceSuccess,
    ForceFailure,
    RetryUntilSuccessful,
    Repeat,
    Timeout,
    Delay,
    RunOnce,
    KeepRunningUntilFailure,
    Precondition,
    AlwaysSuccess,
    AlwaysFailure,
    Sleep,
    SetBlackboard,
    Script,
    ScriptCondition,
    SubTree,
}

/// How a registered type makes its nodes.
pub(crate) enum Maker<E> {
    Builtin(Builtin),
    Leaf(Box<dyn Fn() -> Box<dyn Leaf<E>>>),
    /// Known by name and ports only (a `<TreeNodesModel>` entry, or a node
    /// implemented elsewhere): enough to count, draw and list it; ticking
    /// it fails with a logged reason: what it needs to run, if known.
    Declared(Option<String>),
}

/// One registered node type.
pub struct Registration<E> {
    /// The XML name.
    pub id: String,
    /// Its category.
    pub category: Category,
    /// Its declared ports.
    pub ports: Vec<PortSpec>,
    /// One line on what it does.
    pub description: String,
    pub(crate) maker: Maker<E>,
}

/// Node types by XML name.
pub struct Registry<E> {
    types: BTreeMap<String, Registration<E>>,
}

fn ports_of(b: Builtin) -> Vec<PortSpec> {
    use ValueType::*;
    match b {
        Builtin::Parallel => vec![
            PortSpec::input("success_count", Int, "children that must succeed; -1 means all").with_default("-1"),
            PortSpec::input("failure_count", Int, "children that must fail; -1 means all").with_default("1"),
        ],
        Builtin::ParallelAll => {
            vec![PortSpec::input("max_failures", Int, "failures that make the node fail; -1 means all")
                .with_default("1")]
        }
        Builtin::Switch(n) => {
            let mut p = vec![PortSpec::input("variable", Str, "the value to match")];
            for k in 1..=n {
                p.push(PortSpec::input(&format!("case_{k}"), Str, &format!("value of case {k}")));
            }
            p
        }
        Builtin::RetryUntilSuccessful => {
            vec![PortSpec::input("num_attempts", Int, "attempts before failing; -1 means forever")]
        }
        Builtin::Repeat => vec![PortSpec::input("num_cycles", Int, "successes before succeeding; -1 means forever")],
        Builtin::Timeout => vec![PortSpec::input("msec", Int, "milliseconds after which the child is halted")],
        Builtin::Delay => vec![PortSpec::input("delay_msec", Int, "milliseconds to wait before ticking the child")],
        Builtin::RunOnce => {
            vec![PortSpec::input("then_skip", Bool, "after the first run, SKIPPED (true) or the first result (false)")
                .with_default("true")]
        }
        Builtin::Precondition => vec![
            PortSpec::input("if", Str, "script condition under which the child runs"),
            PortSpec::input("else", Str, "status returned when the condition is false").with_default("FAILURE"),
        ],
        Builtin::Sleep => vec![PortSpec::input("msec", Int, "milliseconds to stay RUNNING")],
        Builtin::SetBlackboard => vec![
            PortSpec::input("value", Any, "value to write: a literal or {key}"),
            PortSpec::inout("output_key", Any, "name of the entry to write"),
        ],
        Builtin::Script => vec![PortSpec::input("code", Str, "script to run")],
        Builtin::ScriptCondition => vec![PortSpec::input("code", Any, "script whose value is the result")],
        _ => Vec::new(),
    }
}

const BUILTINS: &[(&str, Category, Builtin, &str)] = &[
    (
        "Sequence",
        Category::Control,
        Builtin::Sequence,
        "ticks children in order until one fails; resumes at a RUNNING child",
    ),
    (
        "ReactiveSequence",
        Category::Control,
        Builtin::ReactiveSequence,
        "ticks children from the first every tick; a RUNNING child halts the others",
    ),
    (
        "SequenceWithMemory",
        Category::Control,
        Builtin::SequenceWithMemory,
        "as Sequence, but a failure or halt does not restart the finished children",
    ),
    ("Fallback", Category::Control, Builtin::Fallback, "ticks children in order until one succeeds"),
    (
        "ReactiveFallback",
        Category::Control,
        Builtin::ReactiveFallback,
        "ticks children from the first every tick until one succeeds",
    ),
    ("Parallel", Category::Control, Builtin::Parallel, "ticks every child; succeeds or fails on thresholds"),
    ("ParallelAll", Category::Control, Builtin::ParallelAll, "runs every child to completion; fails on max_failures"),
    (
        "IfThenElse",
        Category::Control,
        Builtin::IfThenElse,
        "first child is the condition, second the then branch, third the else branch",
    ),
    ("WhileDoElse", Category::Control, Builtin::WhileDoElse, "as IfThenElse, re-checking the condition every tick"),
    (
        "Switch2",
        Category::Control,
        Builtin::Switch(2),
        "ticks the child whose case matches the variable, else the last",
    ),
    (
        "Switch3",
        Category::Control,
        Builtin::Switch(3),
        "ticks the child whose case matches the variable, else the last",
    ),
    (
        "Switch4",
        Category::Control,
        Builtin::Switch(4),
        "ticks the child whose case matches the variable, else the last",
    ),
    (
        "Switch5",
        Category::Control,
        Builtin::Switch(5),
        "ticks the child whose case matches the variable, else the last",
    ),
    (
        "Switch6",
        Category::Control,
        Builtin::Switch(6),
        "ticks the child whose case matches the variable, else the last",
    ),
    ("Inverter", Category::Decorator, Builtin::Inverter, "swaps SUCCESS and FAILURE"),
    ("ForceSuccess", Category::Decorator, Builtin::ForceSuccess, "SUCCESS when the child completes"),
    ("ForceFailure", Category::Decorator, Builtin::ForceFailure, "FAILURE when the child completes"),
    (
        "RetryUntilSuccessful",
        Category::Decorator,
        Builtin::RetryUntilSuccessful,
        "ticks the child again after a failure, num_attempts times",
    ),
    ("Repeat", Category::Decorator, Builtin::Repeat, "ticks the child again after a success, num_cycles times"),
    ("Timeout", Category::Decorator, Builtin::Timeout, "halts the child and fails after msec"),
    ("Delay", Category::Decorator, Builtin::Delay, "waits delay_msec before ticking the child"),
    ("RunOnce", Category::Decorator, Builtin::RunOnce, "runs the child to completion once"),
    (
        "KeepRunningUntilFailure",
        Category::Decorator,
        Builtin::KeepRunningUntilFailure,
        "RUNNING while the child succeeds",
    ),
    ("Precondition", Category::Decorator, Builtin::Precondition, "ticks the child only if the script `if` holds"),
    ("AlwaysSuccess", Category::Action, Builtin::AlwaysSuccess, "SUCCESS"),
    ("AlwaysFailure", Category::Action, Builtin::AlwaysFailure, "FAILURE"),
    ("Sleep", Category::Action, Builtin::Sleep, "RUNNING for msec, then SUCCESS"),
    ("SetBlackboard", Category::Action, Builtin::SetBlackboard, "writes value into output_key"),
    ("Script", Category::Action, Builtin::Script, "runs a script; SUCCESS"),
    ("ScriptCondition", Category::Condition, Builtin::ScriptCondition, "SUCCESS if the script's value is true"),
];

impl<E> Default for Registry<E> {
    fn default() -> Self {
        Self::with_builtins()
    }
}

impl<E> Registry<E> {
    /// A registry holding BT.CPP's built-in nodes.
    pub fn with_builtins() -> Self {
        let mut types = BTreeMap::new();
        for &(id, category, b, description) in BUILTINS {
            types.insert(
                id.to_string(),
                Registration {
                    id: id.to_string(),
                    category,
                    ports: ports_of(b),
                    description: description.to_string(),
                    maker: Maker::Builtin(b),
                },
            );
        }
        Registry { types }
    }

    /// Registers an action or condition implemented in Rust. `make` builds
    /// one instance per node of the tree. Replaces an earlier registration
    /// of the same name.
    pub fn register(
        &mut self,
        id: &str,
        category: Category,
        ports: Vec<PortSpec>,
        description: &str,
        make: impl Fn() -> Box<dyn Leaf<E>> + 'static,
    ) {
        self.types.insert(
            id.to_string(),
            Registration {
                id: id.to_string(),
                category,
                ports,
                description: description.to_string(),
                maker: Maker::Leaf(Box::new(make)),
            },
        );
    }

    /// Declares a leaf type by its name, category and ports only, without
    /// an implementation in this program (to count, draw or list trees that
    /// use it). Does not replace an existing registration.
    pub fn declare(&mut self, id: &str, category: Category, ports: Vec<PortSpec>, description: &str) {
        self.declare_with(id, category, ports, description, None);
    }

    /// Like [`Registry::declare`], for a node implemented elsewhere that
    /// `needs` something this program lacks (`"a robot and its world: run
    /// the tree with iibt sim"`): ticking it says so.
    pub fn declare_needing(
        &mut self,
        id: &str,
        category: Category,
        ports: Vec<PortSpec>,
        description: &str,
        needs: &str,
    ) {
        self.declare_with(id, category, ports, description, Some(needs.to_string()));
    }

    fn declare_with(
        &mut self,
        id: &str,
        category: Category,
        ports: Vec<PortSpec>,
        description: &str,
        needs: Option<String>,
    ) {
        self.types.entry(id.to_string()).or_insert_with(|| Registration {
            id: id.to_string(),
            category,
            ports,
            description: description.to_string(),
            maker: Maker::Declared(needs),
        });
    }

    /// The registration of `id`.
    pub fn get(&self, id: &str) -> Option<&Registration<E>> {
        self.types.get(id)
    }

    /// Every registration, by name.
    pub fn iter(&self) -> impl Iterator<Item = &Registration<E>> {
        self.types.values()
    }
}
