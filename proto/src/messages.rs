//! The messages of the swarm, each carried in an [`Envelope`](crate::Envelope).
//! Plain data: cells are indices (`y * width + x`), actions are names, so
//! that the wire does not change when the engine's types do; the daemons
//! convert to and from `iibt`'s types at the edge.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

/// A robot's announced policy (Algorithm 1, line 32), published on
/// `robot/<id>/intention` every tick it decides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intention {
    /// The announcing robot.
    pub robot: String,
    /// The world step it was decided for.
    pub tick: u64,
    /// The chosen policy's name.
    pub policy: String,
    /// The factor (robot) each action of a step belongs to.
    pub factors: Vec<String>,
    /// `steps[t][k]`: the action of `factors[k]` at step t, from `tick` on.
    pub steps: Vec<Vec<String>>,
    /// The largest Q(pi) of the decision, `(policy, Q)`, largest first.
    pub top: Vec<(String, f64)>,
    /// The goal cell the policy takes this robot to, if any.
    pub goal: Option<u32>,
    /// What each factor's part is for (`parts[k]` for `factors[k]`);
    /// empty when the task says nothing.
    pub parts: Vec<Meaning>,
    /// The goal cell the robot holds as its own in a large team (the
    /// scenario's assignment after target swaps), if its task has one.
    pub assigned: Option<u32>,
}

/// What one robot's part of a policy is for (the engine's
/// `iibt::meaning::Meaning`; cells as on the wire).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Meaning {
    /// Nothing said.
    Unknown,
    /// To `goal` along the `rank`-th shortest path, `waits` waits inserted,
    /// through the waypoint `via` first.
    Goal {
        /// The goal.
        goal: u32,
        /// Which of the k shortest paths.
        rank: u32,
        /// Waits inserted.
        waits: u32,
        /// A waypoint on the way.
        via: Option<u32>,
    },
    /// To a waypoint.
    Waypoint(u32),
    /// To its charger.
    Charger(u32),
    /// A step aside to `cell` for `hold` steps, and back.
    Aside {
        /// Where.
        cell: u32,
        /// How long.
        hold: u32,
    },
    /// It stays.
    Wait,
    /// Its task is done.
    Stop,
}

/// What a node of the behavior tree returned last.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NodeStatus {
    /// Not ticked (or halted).
    Idle,
    /// Running.
    Running,
    /// Succeeded.
    Success,
    /// Failed.
    Failure,
    /// Skipped by a precondition.
    Skipped,
}

/// A robot's joint-observation summary, published on `robot/<id>/summary`
/// each tick, for whoever watches the run (`iibt run`'s record and
/// report); its peers get the part they need, [`Ticked`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The robot.
    pub robot: String,
    /// The world step.
    pub tick: u64,
    /// The cell its own sensor reported this step.
    pub observed: u32,
    /// Its belief marginals: for every robot (itself first), the most
    /// probable cells and their probabilities, most probable first.
    pub beliefs: Vec<(String, Vec<(u32, f64)>)>,
    /// Battery level.
    pub battery: f64,
    /// Away charging (out of the team).
    pub charging: bool,
    /// The tree's root status (SUCCESS: done, it stays where it is).
    pub status: NodeStatus,
    /// Whether it published an intention for this tick (sent before this
    /// summary, so a peer that has the summary waits for it).
    pub announced: bool,
    /// The IIBT nodes' decisions of this tick.
    pub decisions: Vec<Decision>,
    /// Why nodes failed in this tick.
    pub log: Vec<String>,
    /// Peers' intentions it received since its last summary.
    pub heard: u64,
    /// The goal its announced policies head for, the last one named (its
    /// claim), if any: what a failed run's reason reads.
    pub goal: Option<u32>,
}

/// What a robot's peers need of its tick, published on `robot/<id>/ticked`
/// beside its summary: that it ticked, the intention it announced with the
/// tick if it did, whether it is done or away charging. A peer's summary
/// carries its beliefs of every robot and its decisions, so that a team in
/// which every robot heard every summary moved a number of bytes that grows
/// as the cube of the team (100 robots: about 30 MB a step); and the
/// intention rides in the report rather than beside it, so that a step is
/// one message to each peer, not two.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ticked {
    /// The robot.
    pub robot: String,
    /// The world step.
    pub tick: u64,
    /// Whether it announced an intention for this tick.
    pub announced: bool,
    /// The tree's root status (SUCCESS: done, it stays where it is).
    pub status: NodeStatus,
    /// Away charging (out of the team).
    pub charging: bool,
    /// Its latest intention: the one announced for this tick when
    /// `announced`, else an earlier one sent again (to a peer that joined)
    /// or none. Also published alone on `robot/<id>/intention` for
    /// whoever watches (`iibt ctl watch`). Shared: a report delivered to
    /// every peer of a process is one intention (as postcard: the same
    /// bytes as without).
    pub intention: Option<Arc<Intention>>,
}

impl Ticked {
    /// The report of the tick `s` summarises, with `intention`.
    pub fn new(s: &Summary, intention: Option<Arc<Intention>>) -> Ticked {
        Ticked {
            robot: s.robot.clone(),
            tick: s.tick,
            announced: s.announced,
            status: s.status,
            charging: s.charging,
            intention,
        }
    }
}

/// One decision of an IIBT node (Algorithm 1), as much of its trace as the
/// report draws.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The node's task.
    pub node: String,
    /// The chosen policy.
    pub policy: String,
    /// Its probability Q(pi).
    pub p: f64,
    /// What the node did.
    pub outcome: Outcome,
    /// The most probable candidates and their Q(pi), in the candidates'
    /// order (at most [`Decision::TOP`], the chosen one always among them).
    pub top: Vec<(String, f64)>,
    /// How many candidates there were.
    pub candidates: u32,
    /// Precondition rounds (line 17).
    pub rounds: u32,
    /// The logical variables that held.
    pub holds: Vec<String>,
    /// C of the final inference, per modality, sparse: at most
    /// [`Decision::ENTRIES`] of each, the largest (a map's modality has an
    /// outcome per cell: all of them would not fit a message).
    pub c: Vec<Sparse>,
    /// L added by f_L, per modality, sparse (as `c`).
    pub l: Vec<Sparse>,
    /// F of the final inference (Algorithm 2 line 8).
    pub f: f64,
    /// What this robot's part of the chosen policy is for.
    pub own: Meaning,
}

impl Decision {
    /// Most candidates a decision carries.
    pub const TOP: usize = 24;
    /// Most entries of C (and of L) a decision or a robot's state carries
    /// per modality: every cell of a 32x32 map; on a larger one the most
    /// preferred. 1024 entries are about 13 KB.
    pub const ENTRIES: usize = 1024;
}

/// A vector of mostly zeros: its length and its other entries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sparse {
    /// Its length.
    pub len: u32,
    /// `(index, value)` of the entries that are not zero.
    pub entries: Vec<(u32, f64)>,
}

/// What an IIBT node did in a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// Executed the chosen policy's first step (line 32).
    Execute,
    /// A peer is missing: executed pi_wait (line 35).
    Wait,
    /// pi_stop (lines 13-15).
    Stop,
    /// No candidate met its preconditions in time (lines 26-28).
    Timeout,
    /// No candidate meets its preconditions yet: executed pi_wait, trying
    /// again next tick until the node's timeout.
    Hold,
}

/// A robot's action for the world's next step, sent on
/// `robot/<id>/action`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Action {
    /// `up`, `down`, `left`, `right` or `wait`.
    Move(String),
    /// Pick up the named object where it stands.
    Pick(String),
    /// Put down what it holds.
    Place,
    /// Put what it holds onto the named object.
    PlaceOn(String),
    /// Charge at its charger.
    Charge,
}

/// The action request: which step it is for, so that the world can drop a
/// late one.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActionRequest {
    /// The robot.
    pub robot: String,
    /// The world step it is for.
    pub tick: u64,
    /// The action (`None`: it stays).
    pub action: Option<Action>,
    /// Its tree is done.
    pub done: bool,
}

/// Where an object is.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Place {
    /// On a cell.
    Cell(u32),
    /// Held by the robot of this id.
    Held(String),
    /// On the named object.
    On(String),
}

/// What the world tells one robot after a step, on `world/obs/<id>`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// The world step.
    pub tick: u64,
    /// Its own cell, through its own sensor.
    pub own: u32,
    /// Each peer's cell through the peer sensor, by id.
    pub peers: Vec<(String, u32)>,
    /// Cells blocked by events.
    pub obstacles: Vec<u32>,
    /// Battery level.
    pub battery: f64,
    /// The object it holds.
    pub holding: Option<String>,
    /// Where every object is.
    pub objects: Vec<(String, Place)>,
    /// Every robot's remaining waypoints, by id.
    pub waypoints: Vec<(String, Vec<u32>)>,
}

/// A change to the world, on its timeline or by command (`world/cmd`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// Block a cell.
    AddObstacle(u32),
    /// Free a cell.
    RemoveObstacle(u32),
    /// Set a robot's battery level.
    SetBattery {
        /// The robot.
        robot: String,
        /// The level.
        level: f64,
    },
    /// Add a waypoint for a robot.
    AddWaypoint {
        /// The robot.
        robot: String,
        /// The cell.
        cell: u32,
    },
    /// Stop stepping.
    Pause,
    /// Step again.
    Resume,
}

/// The world's answer to a command sent as a query on `world/cmd`: what it
/// did, or why it did not.
pub type CommandReply = Result<WorldEvent, String>;

/// What the world did, on `world/event`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldEvent {
    /// The world step (the steps done when it happened).
    pub tick: u64,
    /// In words, as `iibt sim` prints it ("obstacle added at p30").
    pub text: String,
    /// What it was.
    pub kind: EventKind,
}

/// The kinds of world events.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum EventKind {
    /// A cell was blocked.
    ObstacleAdded(u32),
    /// A cell was freed.
    ObstacleRemoved(u32),
    /// A robot's battery was set.
    BatterySet {
        /// The robot.
        robot: String,
        /// The level.
        level: f64,
    },
    /// A robot was given a waypoint.
    WaypointAdded {
        /// The robot.
        robot: String,
        /// The cell.
        cell: u32,
    },
    /// An object was moved to a cell.
    ObjectMoved {
        /// The object.
        object: String,
        /// The cell.
        cell: u32,
    },
    /// A robot's action was rejected.
    Rejected {
        /// The robot.
        robot: String,
        /// Why: `OffGrid`, `Obstacle`, `Vertex`, `Edge` or `Invalid`.
        why: String,
    },
    /// A robot's battery went low.
    BatteryLow(String),
    /// A robot reached a waypoint.
    WaypointReached {
        /// The robot.
        robot: String,
        /// The cell.
        cell: u32,
    },
    /// Stepping paused by command.
    Paused,
    /// Stepping resumed by command.
    Resumed,
}

/// The reply of `robot/<id>/state`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// The robot.
    pub robot: String,
    /// The world step of its last tick.
    pub tick: u64,
    /// Every node of its tree: path and last status.
    pub nodes: Vec<(String, NodeStatus)>,
    /// The preferences C of its last decision, per modality, sparse (at
    /// most [`Decision::ENTRIES`] of each, the largest).
    pub c: Vec<Sparse>,
    /// Its belief of every robot's cell (most probable cells), by id.
    pub beliefs: Vec<(String, Vec<(u32, f64)>)>,
    /// Q(pi) of its last decision, `(policy, Q)`.
    pub posterior: Vec<(String, f64)>,
    /// The peers it counts as connected.
    pub alive: Vec<String>,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that executed pi_wait.
    pub waits: u64,
    /// Steps on which it stopped waiting for a silent peer.
    pub timeouts: u64,
    /// What it dropped of what reached it, by why.
    pub dropped: Dropped,
    /// Its goal, if its plan has one.
    pub goal: Option<u32>,
    /// Battery level.
    pub battery: f64,
    /// Away charging (out of the team).
    pub charging: bool,
    /// Its tree is done.
    pub done: bool,
    /// The tree's root status.
    pub status: NodeStatus,
    /// The policy it executes, if it announced one.
    pub policy: Option<String>,
    /// Whether it hears the world (its liveliness token).
    pub world_alive: bool,
}

/// The reply of `world/state`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    /// The scenario's name.
    pub scenario: String,
    /// Steps done.
    pub tick: u64,
    /// Map width.
    pub width: u32,
    /// Map height.
    pub height: u32,
    /// The map's rows (`.` free, `@` wall), obstacles included.
    pub rows: Vec<String>,
    /// Every robot's true cell and battery, by id.
    pub robots: Vec<(String, u32, f64)>,
    /// Goal cells.
    pub goals: Vec<u32>,
    /// Rejected actions so far.
    pub violations: u64,
    /// Stepping paused by command.
    pub paused: bool,
    /// The robots whose daemons it hears.
    pub alive: Vec<String>,
    /// The robots whose trees are done.
    pub done: Vec<String>,
    /// How the run ended, once it has.
    pub finished: Option<Finished>,
    /// What it dropped of what reached it, by why.
    pub dropped: Dropped,
}

/// What a daemon dropped, by why (in `RobotState` and `WorldState`, and
/// `iibt ctl status`): nothing that a daemon refuses goes unsaid.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dropped {
    /// Not a message of this protocol: undecodable, too large, or of
    /// another version.
    pub garbage: u64,
    /// Said by another sender than its key's: a body naming another robot
    /// than its key, an envelope naming another sender, a world's message
    /// on a robot's key (forged or misrouted; `trust::check_speaker`).
    pub misattributed: u64,
    /// Not newer than the last message accepted from its sender's session
    /// on that key, or of an older session: replayed or duplicated
    /// (`trust::Freshness`).
    pub replayed: u64,
    /// Well formed but not of this swarm: a robot it does not know, a cell
    /// off the map.
    pub mismatched: u64,
    /// Steps saying the run finished that disagree with what it saw (not
    /// the world's verdict; `iibt_swarm::end`).
    pub false_ends: u64,
    /// Messages the access rules denied (mutual TLS), as zenoh reported
    /// them to this daemon. Counted apart: they never reached it.
    pub denied: u64,
}

impl Dropped {
    /// Every message that reached the daemon and was dropped (the denied
    /// ones never reached it).
    pub fn total(&self) -> u64 {
        self.garbage + self.misattributed + self.replayed + self.mismatched + self.false_ends
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Finished {
    /// Every tree done, the task done and no violation.
    pub success: bool,
    /// Steps until the last tree finished (or the steps run).
    pub makespan: u64,
}

/// What the world did in one step, on `world/step`: every robot's true cell
/// and battery after it, and the end once it came.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Steps done.
    pub tick: u64,
    /// Every robot's cell and battery, by id.
    pub robots: Vec<(String, u32, f64)>,
    /// Rejected actions so far.
    pub violations: u64,
    /// How the run ended, if it has.
    pub finished: Option<Finished>,
}

/// Decodes `bytes` as every kind of message the swarm sends (the payload
/// of each key); how many kinds accept them. For fuzzing and diagnostics:
/// whatever the bytes, each decode returns, never panics.
pub fn decode_as_every_kind(bytes: &[u8]) -> usize {
    use crate::decode;
    [
        decode::<Intention>(bytes).is_ok(),
        decode::<Summary>(bytes).is_ok(),
        decode::<Ticked>(bytes).is_ok(),
        decode::<ActionRequest>(bytes).is_ok(),
        decode::<Observation>(bytes).is_ok(),
        decode::<WorldEvent>(bytes).is_ok(),
        decode::<Command>(bytes).is_ok(),
        decode::<CommandReply>(bytes).is_ok(),
        decode::<Step>(bytes).is_ok(),
        decode::<RobotState>(bytes).is_ok(),
        decode::<WorldState>(bytes).is_ok(),
    ]
    .into_iter()
    .filter(|&ok| ok)
    .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{decode, encode, Envelope, ErrorKind, PROTOCOL_VERSION};

    fn envelope<T>(body: T) -> Envelope<T> {
        Envelope { version: PROTOCOL_VERSION, sender: "r1".into(), session: 1, seq: 7, timestamp_ms: 1_000, body }
    }

    fn roundtrip<T: Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug + Clone>(body: T) {
        let bytes = encode(&envelope(body.clone())).unwrap();
        let back: Envelope<T> = decode(&bytes).unwrap();
        assert_eq!(back.body, body);
        // every prefix is truncated, never a panic
        for n in 0..bytes.len() {
            assert!(decode::<T>(&bytes[..n]).is_err(), "a prefix of {n} bytes decoded");
        }
    }

    fn sample_intention(robot: &str, tick: u64) -> Intention {
        Intention {
            robot: robot.into(),
            tick,
            policy: "goal p24 path 0 | wait".into(),
            factors: vec![robot.into(), "r9".into()],
            steps: vec![vec!["right".into(), "wait".into()]; 6],
            top: vec![("a".into(), 0.6), ("b".into(), 0.4)],
            goal: Some(24),
            parts: vec![Meaning::Goal { goal: 24, rank: 0, waits: 0, via: None }, Meaning::Wait],
            assigned: Some(24),
        }
    }

    #[test]
    fn every_message_survives_the_wire() {
        roundtrip(sample_intention("r1", 3));
        roundtrip(Summary {
            robot: "r2".into(),
            tick: 3,
            observed: 9,
            beliefs: vec![("r2".into(), vec![(9, 0.99), (2, 0.01)])],
            battery: 88.0,
            charging: false,
            status: NodeStatus::Running,
            announced: true,
            goal: Some(24),
            decisions: vec![Decision {
                node: "navigate".into(),
                policy: "wait".into(),
                p: 1.0,
                outcome: Outcome::Wait,
                top: vec![("wait".into(), 1.0)],
                candidates: 1,
                rounds: 1,
                holds: vec![],
                c: vec![Sparse { len: 49, entries: vec![(24, 1.0)] }],
                l: vec![],
                f: 3.5,
                own: Meaning::Goal { goal: 24, rank: 1, waits: 2, via: Some(4) },
            }],
            log: vec![],
            heard: 1,
        });
        roundtrip(Ticked {
            robot: "r2".into(),
            tick: 3,
            announced: true,
            status: NodeStatus::Success,
            charging: true,
            intention: Some(Arc::new(sample_intention("r2", 3))),
        });
        roundtrip(ActionRequest {
            robot: "r1".into(),
            tick: 4,
            action: Some(Action::PlaceOn("plate".into())),
            done: false,
        });
        roundtrip(Step {
            tick: 5,
            robots: vec![("r1".into(), 3, 99.0)],
            violations: 0,
            finished: Some(Finished { success: true, makespan: 5 }),
        });
        roundtrip(Observation {
            tick: 4,
            own: 29,
            peers: vec![("r2".into(), 8)],
            obstacles: vec![30],
            battery: 15.0,
            holding: Some("bottle".into()),
            objects: vec![("bottle".into(), Place::Held("r1".into())), ("plate".into(), Place::Cell(12))],
            waypoints: vec![("r1".into(), vec![4])],
        });
        roundtrip(WorldEvent { tick: 2, text: "obstacle added at p23".into(), kind: EventKind::ObstacleAdded(23) });
        roundtrip::<CommandReply>(Err("a robot stands on p2".into()));
        roundtrip(Command::SetBattery { robot: "r3".into(), level: 15.0 });
        roundtrip(RobotState {
            robot: "r1".into(),
            tick: 9,
            nodes: vec![("Factory/ReactiveSequence".into(), NodeStatus::Running)],
            c: vec![Sparse { len: 2, entries: vec![(1, 1.0)] }],
            beliefs: vec![("r1".into(), vec![(24, 1.0)])],
            posterior: vec![("wait".into(), 1.0)],
            alive: vec!["r2".into()],
            ticks: 9,
            waits: 2,
            timeouts: 0,
            dropped: Dropped { garbage: 1, ..Dropped::default() },
            goal: Some(24),
            battery: 92.0,
            charging: false,
            done: false,
            status: NodeStatus::Running,
            policy: Some("wait".into()),
            world_alive: true,
        });
        roundtrip(WorldState {
            scenario: "factory".into(),
            tick: 9,
            width: 2,
            height: 1,
            rows: vec![".@".into()],
            robots: vec![("r1".into(), 0, 100.0)],
            goals: vec![0],
            violations: 0,
            paused: false,
            alive: vec!["r1".into()],
            done: vec![],
            finished: None,
            dropped: Dropped::default(),
        });
    }

    #[test]
    fn a_message_of_another_type_is_an_error_not_a_panic() {
        let bytes = encode(&envelope(Command::Pause)).unwrap();
        let e = decode::<Observation>(&bytes).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Truncated | ErrorKind::Garbage), "{e}");
    }
}
