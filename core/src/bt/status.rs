//! Node statuses, as BehaviorTree.CPP 4.x names them.

use std::fmt;

/// The status of a node after a tick, or IDLE when it is not running.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Not started, or halted, or finished and reset by its parent.
    Idle,
    /// Started and not finished: tick it again.
    Running,
    /// Finished and succeeded.
    Success,
    /// Finished and failed.
    Failure,
    /// Not executed: a `_skipIf` or `_while` said so, or every child skipped.
    Skipped,
}

impl Status {
    /// SUCCESS or FAILURE.
    pub fn is_completed(self) -> bool {
        matches!(self, Status::Success | Status::Failure)
    }

    /// BT.CPP's spelling: `IDLE`, `RUNNING`, `SUCCESS`, `FAILURE`, `SKIPPED`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Idle => "IDLE",
            Status::Running => "RUNNING",
            Status::Success => "SUCCESS",
            Status::Failure => "FAILURE",
            Status::Skipped => "SKIPPED",
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
