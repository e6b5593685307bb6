//! What one robot's part of a policy is for, typed: the code that acts on
//! a decision (a claimed goal, a replan, the wait candidate) reads these
//! fields; the policies' names are for people (reports, logs) and are
//! never parsed back.

use serde::{Deserialize, Serialize};

/// One robot's part of a candidate or joint policy.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Meaning {
    /// Nothing said (a task model of matrices, such as the manipulation
    /// task's pi1..pi16).
    #[default]
    Unknown,
    /// To a goal along the `rank`-th shortest path (0: the shortest), with
    /// `waits` waits inserted (at the start, or held before the goal so
    /// that the team arrives together), through the waypoint `via` first.
    Goal {
        /// The goal (a cell of the grid world).
        goal: usize,
        /// Which of the k shortest paths.
        rank: usize,
        /// Waits inserted.
        waits: usize,
        /// A waypoint visited on the way.
        via: Option<usize>,
    },
    /// To a waypoint.
    Waypoint {
        /// The waypoint.
        waypoint: usize,
    },
    /// To its charger.
    Charger {
        /// The charger.
        charger: usize,
    },
    /// A step aside to `cell`, held for `hold` steps, and back (a robot on
    /// a goal in another's way).
    Aside {
        /// Where it steps.
        cell: usize,
        /// How long it stays there.
        hold: usize,
    },
    /// It stays where it is (pi_wait's part).
    Wait,
    /// pi_stop's part: its task is done.
    Stop,
}

impl Meaning {
    /// The goal it heads for, if any.
    pub fn goal(&self) -> Option<usize> {
        match self {
            Meaning::Goal { goal, .. } => Some(*goal),
            _ => None,
        }
    }

    /// The rank of its path among the k shortest, if it is a goal's.
    pub fn rank(&self) -> Option<usize> {
        match self {
            Meaning::Goal { rank, .. } => Some(*rank),
            _ => None,
        }
    }

    /// Whether it is the wait.
    pub fn is_wait(&self) -> bool {
        *self == Meaning::Wait
    }
}
