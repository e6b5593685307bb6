//! Actions and conditions written in Rust: the [`Leaf`] trait, its
//! stateful form [`Stateful`] (BT.CPP's StatefulActionNode), and the
//! [`LeafCtx`] through which a leaf reads ports, writes outputs, sees the
//! injected time and reaches the program's environment `E`.

use super::blackboard::{Blackboards, BoardId};
use super::ports::{read_port, write_port, Ports};
use super::status::Status;
use super::tree::{LogEntry, NodeId};
use super::value::{Value, ValueType};

/// What a leaf sees during a tick or a halt.
pub struct LeafCtx<'a, E> {
    pub(crate) now_ms: u64,
    pub(crate) env: &'a mut E,
    pub(crate) boards: &'a mut Blackboards,
    pub(crate) board: BoardId,
    pub(crate) ports: &'a Ports,
    pub(crate) status: Status,
    pub(crate) node: NodeId,
    pub(crate) log: &'a mut Vec<LogEntry>,
}

impl<'a, E> LeafCtx<'a, E> {
    /// The time of this tick, in milliseconds (virtual in the simulator,
    /// real in daemons).
    pub fn now_ms(&self) -> u64 {
        self.now_ms
    }

    /// The program's environment.
    pub fn env(&mut self) -> &mut E {
        self.env
    }

    /// The node's status before this tick: IDLE on a first tick, RUNNING
    /// while it runs.
    pub fn status(&self) -> Status {
        self.status
    }

    /// Reads input port `name` as `ty`: a literal from the XML or default,
    /// or the blackboard entry it is remapped to. Errors say which.
    pub fn input(&self, name: &str, ty: ValueType) -> Result<Value, PortError> {
        read_port(self.ports, self.boards, self.board, name, ty).map_err(|message| PortError::new(name, message))
    }

    /// Reads an integer input.
    pub fn input_i64(&self, name: &str) -> Result<i64, PortError> {
        self.input(name, ValueType::Int)?
            .as_i64()
            .ok_or_else(|| PortError::new(name, format!("port [{name}] is not an integer")))
    }

    /// Reads a double input.
    pub fn input_f64(&self, name: &str) -> Result<f64, PortError> {
        self.input(name, ValueType::Double)?
            .as_f64()
            .ok_or_else(|| PortError::new(name, format!("port [{name}] is not a number")))
    }

    /// Reads a string input.
    pub fn input_str(&self, name: &str) -> Result<String, PortError> {
        self.input(name, ValueType::Str).map(|v| v.to_string())
    }

    /// Writes output port `name` (remapped to a blackboard key).
    pub fn output(&mut self, name: &str, value: Value) -> Result<(), PortError> {
        write_port(self.ports, self.boards, self.board, name, value).map_err(|message| PortError::new(name, message))
    }

    /// Adds a line to the tree's log (a reason for a failure, say).
    pub fn log(&mut self, message: impl Into<String>) {
        self.log.push(LogEntry { node: self.node, at_ms: self.now_ms, message: message.into() });
    }
}

/// Why a leaf could not read or write one of its ports: the port, and
/// what was wrong (not declared, not set, not of the type, a blackboard
/// entry missing). Its text is what BT.CPP would say.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct PortError {
    /// The port.
    pub port: String,
    /// What was wrong.
    pub message: String,
}

impl PortError {
    fn new(port: &str, message: String) -> PortError {
        PortError { port: port.to_string(), message }
    }
}

impl From<PortError> for String {
    fn from(e: PortError) -> String {
        e.message
    }
}

/// An action or condition implemented in Rust.
///
/// Tick contract: return SUCCESS or FAILURE when done, RUNNING to be ticked
/// again; a condition should not return RUNNING. `halt` is called when a
/// parent halts the node while it is RUNNING.
pub trait Leaf<E>: Send {
    /// One tick.
    fn tick(&mut self, ctx: &mut LeafCtx<'_, E>) -> Status;
    /// The node was halted while RUNNING.
    fn halt(&mut self, _ctx: &mut LeafCtx<'_, E>) {}
}

/// BT.CPP's StatefulActionNode: `on_start` on the first tick, `on_running`
/// on the following ones while RUNNING, `on_halted` when halted.
pub trait Stateful<E> {
    /// First tick (the node was IDLE).
    fn on_start(&mut self, ctx: &mut LeafCtx<'_, E>) -> Status;
    /// Later ticks (the node is RUNNING).
    fn on_running(&mut self, ctx: &mut LeafCtx<'_, E>) -> Status;
    /// Halted while RUNNING.
    fn on_halted(&mut self, _ctx: &mut LeafCtx<'_, E>) {}
}

/// Wraps a [`Stateful`] as a [`Leaf`].
pub struct StatefulLeaf<S>(pub S);

impl<E, S: Stateful<E> + Send> Leaf<E> for StatefulLeaf<S> {
    fn tick(&mut self, ctx: &mut LeafCtx<'_, E>) -> Status {
        match ctx.status() {
            Status::Running => self.0.on_running(ctx),
            Status::Idle | Status::Skipped => self.0.on_start(ctx),
            // completed and not reset by its parent: as BT.CPP, the result stands
            done => done,
        }
    }

    fn halt(&mut self, ctx: &mut LeafCtx<'_, E>) {
        self.0.on_halted(ctx)
    }
}

/// A leaf from a closure (BT.CPP's SimpleActionNode / SimpleConditionNode).
pub struct FnLeaf<F>(pub F);

impl<E, F: FnMut(&mut LeafCtx<'_, E>) -> Status + Send> Leaf<E> for FnLeaf<F> {
    fn tick(&mut self, ctx: &mut LeafCtx<'_, E>) -> Status {
        (self.0)(ctx)
    }
}
