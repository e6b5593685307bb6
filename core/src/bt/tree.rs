//! A tree instance: an arena of nodes, their blackboards, the tick entry
//! points and BT.CPP's `executeTick` contract (pre-conditions, the node's
//! own tick, post-conditions), halting and the status-change record.
//!
//! Time is injected: every tick takes `now_ms` (virtual in the simulator,
//! real in daemons); no node reads a clock or sleeps the thread.

use super::blackboard::{Blackboards, BoardId};
use super::leaf::{Leaf, LeafCtx};
use super::ports::{read_port, Ports};
use super::registry::{Builtin, Category};
use super::script::{Script, Vars};
use super::status::Status;
use super::value::{Value, ValueType};
use super::{actions, controls, decorators};

/// Index of a node in its tree.
pub type NodeId = usize;

/// Most re-ticks one [`Tree::tick_once`] makes for nodes that yield (a
/// `Repeat` of a synchronous child asks to be ticked again at once). Bounds
/// `Repeat num_cycles="-1"` over an always-succeeding child, which BT.CPP
/// would loop on forever.
pub const MAX_TICKS_PER_TICK_ONCE: usize = 10_000;

pub(crate) enum Kind<E> {
    Builtin(Builtin),
    Leaf(Box<dyn Leaf<E>>),
}

/// Index of each pre-condition script in `Slot::pre`, in evaluation order.
pub(crate) const PRE_NAMES: [&str; 4] = ["_failureIf", "_successIf", "_skipIf", "_while"];
/// Index of each post-condition script in `Slot::post`.
pub(crate) const POST_NAMES: [&str; 4] = ["_onHalted", "_onFailure", "_onSuccess", "_post"];

/// Per-node scratch state of the built-in nodes (meaning per node type is
/// documented in each node's file).
#[derive(Clone, Debug, Default)]
pub(crate) struct NodeState {
    pub(crate) idx: usize,
    pub(crate) count: i64,
    pub(crate) other: i64,
    pub(crate) flag: bool,
    pub(crate) since_ms: Option<u64>,
    pub(crate) done: Vec<bool>,
    pub(crate) remembered: Option<Status>,
}

pub(crate) struct Slot<E> {
    pub(crate) type_id: String,
    pub(crate) name: String,
    pub(crate) category: Category,
    pub(crate) kind: Kind<E>,
    pub(crate) children: Vec<NodeId>,
    pub(crate) board: BoardId,
    pub(crate) ports: Ports,
    pub(crate) pre: [Option<Script>; 4],
    pub(crate) post: [Option<Script>; 4],
    /// The `code` of Script / ScriptCondition, the `if` of Precondition.
    pub(crate) script: Option<Script>,
    pub(crate) status: Status,
    pub(crate) state: NodeState,
    pub(crate) path: String,
    pub(crate) file: std::sync::Arc<str>,
    pub(crate) line: u32,
}

/// A line of the tree's log: why a node failed that would otherwise be
/// silent (a missing blackboard entry, a script error).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogEntry {
    /// The node.
    pub node: NodeId,
    /// The tick's time.
    pub at_ms: u64,
    /// What happened.
    pub message: String,
}

/// One status change of one node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusChange {
    /// The node.
    pub node: NodeId,
    /// Its status before.
    pub from: Status,
    /// Its status after.
    pub to: Status,
    /// The tick's time.
    pub at_ms: u64,
}

/// What a caller can see of a node.
#[derive(Clone, Copy, Debug)]
pub struct NodeInfo<'a> {
    /// Registered type (`Sequence`, `MoveTo`, ...).
    pub type_id: &'a str,
    /// Instance name (the `name` attribute, else the type).
    pub name: &'a str,
    /// Category.
    pub category: Category,
    /// Children in order.
    pub children: &'a [NodeId],
    /// Current status.
    pub status: Status,
    /// Path from the root, `/`-separated, SubTrees included.
    pub path: &'a str,
    /// Its XML file (as the caller or the include named it).
    pub file: &'a str,
    /// Line in its XML file.
    pub line: u32,
}

/// A behavior tree ready to tick, over an environment `E` that its Rust
/// leaves reach through [`LeafCtx::env`].
pub struct Tree<E> {
    pub(crate) nodes: Vec<Slot<E>>,
    pub(crate) root: NodeId,
    pub(crate) boards: Blackboards,
    pub(crate) log: Vec<LogEntry>,
    pub(crate) changes: Option<Vec<StatusChange>>,
    pub(crate) wake_up: bool,
    pub(crate) now_ms: u64,
}

struct BoardVars<'a> {
    boards: &'a mut Blackboards,
    board: BoardId,
}

impl Vars for BoardVars<'_> {
    fn get(&self, key: &str) -> Option<Value> {
        self.boards.get(self.board, key).cloned()
    }
    fn set(&mut self, key: &str, value: Value) {
        self.boards.set(self.board, key, value)
    }
}

impl<E> Tree<E> {
    /// Ticks the root once, as BT.CPP's `tickExactlyOnce`: a node that
    /// yields after a synchronous child (Repeat, RetryUntilSuccessful,
    /// SequenceWithMemory) returns RUNNING and continues on the next tick.
    /// A completed root is reset, so the next tick starts over.
    pub fn tick_exactly_once(&mut self, now_ms: u64, env: &mut E) -> Status {
        self.now_ms = now_ms;
        self.wake_up = false;
        let root = self.root;
        let status = self.execute(root, env);
        if status.is_completed() {
            self.set_status(root, Status::Idle);
        }
        status
    }

    /// Ticks the root as BT.CPP's `tickOnce`: again at once while it is
    /// RUNNING and a node asked to be woken up, at most
    /// [`MAX_TICKS_PER_TICK_ONCE`] times.
    pub fn tick_once(&mut self, now_ms: u64, env: &mut E) -> Status {
        let mut status = self.tick_exactly_once(now_ms, env);
        let mut n = 1;
        while status == Status::Running && self.wake_up && n < MAX_TICKS_PER_TICK_ONCE {
            status = self.tick_exactly_once(now_ms, env);
            n += 1;
        }
        status
    }

    /// Halts the tree as BT.CPP's `haltTree`: the running nodes are halted
    /// from the root down, then every other node is halted too (its
    /// `_onHalted` runs, a completed child left by its parent goes IDLE).
    pub fn halt(&mut self, now_ms: u64, env: &mut E) {
        self.now_ms = now_ms;
        let before: Vec<Status> = self.nodes.iter().map(|n| n.status).collect();
        let root = self.root;
        self.halt_child(root, env);
        for (id, status) in before.into_iter().enumerate() {
            if status != Status::Running {
                self.halt_node(id, env);
            }
        }
    }

    /// The root node.
    pub fn root(&self) -> NodeId {
        self.root
    }

    /// Number of nodes, SubTree contents included.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the tree has no nodes (never true for a loaded tree).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// What a caller can see of node `id`.
    pub fn node(&self, id: NodeId) -> NodeInfo<'_> {
        let s = &self.nodes[id];
        NodeInfo {
            type_id: &s.type_id,
            name: &s.name,
            category: s.category,
            children: &s.children,
            status: s.status,
            path: &s.path,
            file: &s.file,
            line: s.line,
        }
    }

    /// The text a port of node `id` is given in the XML when it is a
    /// literal, not a blackboard key (`task` of `<IIBT task="navigate"/>`).
    pub fn literal_port(&self, id: NodeId, port: &str) -> Option<&str> {
        self.nodes[id].ports.iter().find(|(name, _)| name == port).and_then(|(_, b)| match b {
            crate::bt::ports::Binding::Literal(text, _) => Some(text.as_str()),
            crate::bt::ports::Binding::Key(_) => None,
        })
    }

    /// The blackboards (board [`Blackboards::ROOT`] is the tree's own).
    pub fn blackboards(&self) -> &Blackboards {
        &self.boards
    }

    /// The blackboards, to write inputs before a tick.
    pub fn blackboards_mut(&mut self) -> &mut Blackboards {
        &mut self.boards
    }

    /// Starts or stops recording status changes.
    pub fn record_changes(&mut self, on: bool) {
        self.changes = if on { Some(self.changes.take().unwrap_or_default()) } else { None };
    }

    /// The status changes recorded since the last call.
    pub fn take_changes(&mut self) -> Vec<StatusChange> {
        self.changes.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// The log lines since the last call.
    pub fn take_log(&mut self) -> Vec<LogEntry> {
        std::mem::take(&mut self.log)
    }

    // ---- the executeTick contract -------------------------------------

    /// BT.CPP's `executeTick`: pre-conditions, else the node's own tick;
    /// post-conditions on completion; SKIPPED is returned, not stored.
    pub(crate) fn execute(&mut self, id: NodeId, env: &mut E) -> Status {
        let was_running = self.nodes[id].status == Status::Running;
        let mark = self.log.len();
        let (status, from_pre) = match self.check_pre(id, env) {
            Some(s) => (s, true),
            None => (self.tick_node(id, env), false),
        };
        // A running node that fails on an error (a script, a port that no
        // longer reads) is halted, so that nothing below it stays RUNNING.
        // A Rust leaf's own FAILURE is its own business.
        let own_error = self.log[mark..].iter().any(|e| e.node == id);
        let builtin = matches!(self.nodes[id].kind, Kind::Builtin(_));
        if status == Status::Failure && was_running && own_error && (from_pre || builtin) {
            self.halt_node(id, env);
        }
        if status.is_completed() {
            let k = if status == Status::Success { 2 } else { 1 };
            self.run_post(id, k);
            self.run_post(id, 3);
        }
        if status != Status::Skipped {
            self.set_status(id, status);
        }
        status
    }

    fn eval_condition(&mut self, id: NodeId, which: usize) -> Option<Result<bool, String>> {
        let Tree { nodes, boards, .. } = self;
        let slot = &nodes[id];
        let script = slot.pre[which].as_ref()?;
        Some(script.eval_bool(&mut BoardVars { boards, board: slot.board }))
    }

    fn check_pre(&mut self, id: NodeId, env: &mut E) -> Option<Status> {
        let status = self.nodes[id].status;
        if status == Status::Idle {
            for (k, result) in [(0, Status::Failure), (1, Status::Success), (2, Status::Skipped)] {
                match self.eval_condition(id, k) {
                    Some(Ok(true)) => return Some(result),
                    Some(Err(e)) => return Some(self.fail(id, format!("{}: {e}", PRE_NAMES[k]))),
                    _ => {}
                }
            }
        }
        if matches!(status, Status::Idle | Status::Running) {
            match self.eval_condition(id, 3) {
                Some(Ok(false)) => {
                    if status == Status::Running {
                        self.halt_node(id, env);
                    }
                    return Some(Status::Skipped);
                }
                Some(Err(e)) => return Some(self.fail(id, format!("_while: {e}"))),
                _ => {}
            }
        }
        None
    }

    fn run_post(&mut self, id: NodeId, which: usize) {
        let Tree { nodes, boards, log, now_ms, .. } = self;
        let slot = &nodes[id];
        if let Some(script) = &slot.post[which] {
            if let Err(e) = script.eval(&mut BoardVars { boards, board: slot.board }) {
                log.push(LogEntry { node: id, at_ms: *now_ms, message: format!("{}: {e}", POST_NAMES[which]) });
            }
        }
    }

    fn tick_node(&mut self, id: NodeId, env: &mut E) -> Status {
        let b = match &self.nodes[id].kind {
            Kind::Leaf(_) => return self.tick_leaf(id, env),
            Kind::Builtin(b) => *b,
        };
        match b {
            Builtin::Sequence => controls::sequence::tick(self, id, env),
            Builtin::ReactiveSequence => controls::reactive_sequence::tick(self, id, env),
            Builtin::SequenceWithMemory => controls::sequence_with_memory::tick(self, id, env),
            Builtin::Fallback => controls::fallback::tick(self, id, env),
            Builtin::ReactiveFallback => controls::reactive_fallback::tick(self, id, env),
            Builtin::Parallel => controls::parallel::tick(self, id, env),
            Builtin::ParallelAll => controls::parallel_all::tick(self, id, env),
            Builtin::IfThenElse => controls::if_then_else::tick(self, id, env),
            Builtin::WhileDoElse => controls::while_do_else::tick(self, id, env),
            Builtin::Switch(n) => controls::switch::tick(self, id, env, n as usize),
            Builtin::Inverter => decorators::inverter::tick(self, id, env),
            Builtin::ForceSuccess => decorators::force::tick(self, id, env, Status::Success),
            Builtin::ForceFailure => decorators::force::tick(self, id, env, Status::Failure),
            Builtin::RetryUntilSuccessful => decorators::retry::tick(self, id, env),
            Builtin::Repeat => decorators::repeat::tick(self, id, env),
            Builtin::Timeout => decorators::timeout::tick(self, id, env),
            Builtin::Delay => decorators::delay::tick(self, id, env),
            Builtin::RunOnce => decorators::run_once::tick(self, id, env),
            Builtin::KeepRunningUntilFailure => decorators::keep_running::tick(self, id, env),
            Builtin::Precondition => decorators::precondition::tick(self, id, env),
            Builtin::SubTree => decorators::subtree::tick(self, id, env),
            Builtin::AlwaysSuccess => Status::Success,
            Builtin::AlwaysFailure => Status::Failure,
            Builtin::Sleep => actions::sleep::tick(self, id),
            Builtin::SetBlackboard => actions::set_blackboard::tick(self, id),
            Builtin::Script => actions::script::tick(self, id, false),
            Builtin::ScriptCondition => actions::script::tick(self, id, true),
        }
    }

    fn leaf_call(&mut self, id: NodeId, env: &mut E, halt: bool) -> Status {
        let Tree { nodes, boards, log, now_ms, .. } = self;
        let slot = &mut nodes[id];
        let status = slot.status;
        let Kind::Leaf(leaf) = &mut slot.kind else { return status };
        let mut ctx =
            LeafCtx { now_ms: *now_ms, env, boards, board: slot.board, ports: &slot.ports, status, node: id, log };
        if halt {
            leaf.halt(&mut ctx);
            status
        } else {
            leaf.tick(&mut ctx)
        }
    }

    fn tick_leaf(&mut self, id: NodeId, env: &mut E) -> Status {
        match self.leaf_call(id, env, false) {
            Status::Idle => self.fail(id, "the node returned IDLE, which a tick must not".into()),
            s => s,
        }
    }

    // ---- halting and resetting ----------------------------------------

    /// BT.CPP's `haltNode`: the node's own halt (a control halts its
    /// children, a Rust leaf's `halt` runs if it was RUNNING), then the
    /// `_onHalted` script; the node ends IDLE.
    pub(crate) fn halt_node(&mut self, id: NodeId, env: &mut E) {
        match &self.nodes[id].kind {
            Kind::Leaf(_) => {
                if self.nodes[id].status == Status::Running {
                    self.leaf_call(id, env, true);
                }
            }
            Kind::Builtin(b) => {
                let keep = matches!(b, Builtin::SequenceWithMemory | Builtin::Precondition | Builtin::RunOnce);
                if !keep {
                    self.nodes[id].state = NodeState::default();
                }
                self.reset_children(id, env);
            }
        }
        self.run_post(id, 0);
        self.set_status(id, Status::Idle);
    }

    /// BT.CPP's `haltChild`: halt it if RUNNING, then set it IDLE.
    pub(crate) fn halt_child(&mut self, child: NodeId, env: &mut E) {
        if self.nodes[child].status == Status::Running {
            self.halt_node(child, env);
        }
        self.set_status(child, Status::Idle);
    }

    /// Halts (if running) and resets every child of `id`.
    pub(crate) fn reset_children(&mut self, id: NodeId, env: &mut E) {
        for k in 0..self.nodes[id].children.len() {
            let c = self.nodes[id].children[k];
            self.halt_child(c, env);
        }
    }

    /// Halts and resets the children of `id` from index `from` on.
    pub(crate) fn halt_children_from(&mut self, id: NodeId, from: usize, env: &mut E) {
        for k in from..self.nodes[id].children.len() {
            let c = self.nodes[id].children[k];
            self.halt_child(c, env);
        }
    }

    pub(crate) fn set_status(&mut self, id: NodeId, to: Status) {
        let from = self.nodes[id].status;
        if from != to {
            self.nodes[id].status = to;
            if let Some(changes) = &mut self.changes {
                changes.push(StatusChange { node: id, from, to, at_ms: self.now_ms });
            }
        }
    }

    // ---- helpers for the built-in nodes -------------------------------

    pub(crate) fn child(&self, id: NodeId, k: usize) -> NodeId {
        self.nodes[id].children[k]
    }

    pub(crate) fn child_count(&self, id: NodeId) -> usize {
        self.nodes[id].children.len()
    }

    pub(crate) fn status_of(&self, id: NodeId) -> Status {
        self.nodes[id].status
    }

    pub(crate) fn state(&mut self, id: NodeId) -> &mut NodeState {
        &mut self.nodes[id].state
    }

    /// Reads an input port of a built-in node.
    pub(crate) fn input(&self, id: NodeId, name: &str, ty: ValueType) -> Result<Value, String> {
        let slot = &self.nodes[id];
        read_port(&slot.ports, &self.boards, slot.board, name, ty)
    }

    /// Reads an integer input port of a built-in node.
    pub(crate) fn input_i64(&self, id: NodeId, name: &str) -> Result<i64, String> {
        let v = self.input(id, name, ValueType::Int)?;
        v.as_i64().ok_or_else(|| format!("port [{name}] is not an integer"))
    }

    /// Reads a duration port (milliseconds, not negative).
    pub(crate) fn input_ms(&self, id: NodeId, name: &str) -> Result<u64, String> {
        let v = self.input_i64(id, name)?;
        u64::try_from(v).map_err(|_| format!("{name} is {v}, expected >= 0"))
    }

    /// Logs `message` for node `id` and returns FAILURE.
    pub(crate) fn fail(&mut self, id: NodeId, message: String) -> Status {
        let slot = &self.nodes[id];
        let message = format!("{} ({}, line {}): {message}", slot.name, slot.type_id, slot.line);
        self.log.push(LogEntry { node: id, at_ms: self.now_ms, message });
        Status::Failure
    }

    /// Ticks the only child of decorator `id` and resets it when it
    /// completes (BT.CPP's `DecoratorNode::executeTick`).
    pub(crate) fn tick_only_child(&mut self, id: NodeId, env: &mut E) -> Status {
        let c = self.child(id, 0);
        let s = self.execute(c, env);
        if s.is_completed() {
            self.set_status(c, Status::Idle);
        }
        s
    }

    /// Runs the node's `script` (Script, ScriptCondition, Precondition).
    pub(crate) fn run_script(&mut self, id: NodeId) -> Result<Option<Value>, String> {
        let Tree { nodes, boards, .. } = self;
        let slot = &nodes[id];
        match &slot.script {
            Some(s) => s.eval(&mut BoardVars { boards, board: slot.board }),
            None => Ok(None),
        }
    }
}
