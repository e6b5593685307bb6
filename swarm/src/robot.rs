//! A robot's side of the protocol without the network: what arrives (the
//! world's observation, peers' intentions and reports of their ticks, who
//! is alive) goes in, what to publish comes out. `iibt sim` drives this machine in
//! process (`crate::sim`), the robot daemon over Zenoh (its async loop
//! only moves bytes): the step order below exists here only, so a
//! scenario ends the same way under both drivers. Each world step:
//! 1. the intentions announced last step by the peers whose plan of that
//!    step it did not wait for (its followers, peers whose id sorts after
//!    its own, and the leaders it did not await), then the observation;
//! 2. the intentions the leaders it awaits (`Robot::awaited`: those in its
//!    joint policy space or within 3 moves) announced this step (a
//!    follower sees such a leader's plan of this step, Algorithm 1 line 32
//!    on both sides), the alive set (countConnectedRobot), the tick. Robots
//!    far apart do not wait for each other, and tick at the same time.
//!
//! Each wait is for the peers that are alive: a peer's report of the step
//! (`wire::Ticked`, its summary's part for peers) says that it ticked and
//! whether it announced. A peer that stays silent
//! past the timeout is not waited for any longer that step; a peer whose
//! liveliness token vanishes is not waited for at all.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Bound;
use std::sync::Arc;

use iibt::bt::Status;
use iibt::node::{DecisionTrace, Outcome};
use iibt::robot::Robot;
use iibt::world::Observation;
use iibt_proto::messages as wire;

use crate::decoded::Decoded;
use crate::kept::Kept;
use crate::wire::{action_out, decision_out, intention_out, observation_in};

/// How far ahead of its own step a message may be and still count: the
/// world steps only when every alive robot answered, so peers are at most
/// a step or two apart; this leaves room for steps the world took without
/// it (its action timeout).
const MAX_TICK_JUMP: u64 = 1000;

/// How long a robot waits for a silent peer's report of a step before it
/// ticks without it, unless told otherwise.
pub const DEFAULT_PEER_TIMEOUT_MS: u64 = 1000;

/// A peer whose token is up but from which nothing at all came while this
/// robot gave up waiting for it this many steps in a row: the links are
/// taken to be broken on one side only (a peer frozen past the lease, a
/// "half disconnection": its token is still seen, its messages are not),
/// and [`Outputs::relink`] asks the daemon to open its session again.
pub const RELINK_AFTER: u32 = 3;

/// The other half: a peer whose token this robot has lost while the peer's
/// reports of this many different steps still arrive. Its token is then
/// lost on this side only (chaos run 37: a robot restarted and frozen just
/// after its start came back with its token seen by all but one peer,
/// which counted it gone, waited for it for good and never gave up on a
/// peer it did not count), and [`Outputs::relink`] is asked for too. A
/// peer that rejoins declares its token before it reports, so this many
/// steps leave it time for the token to arrive.
pub const RELINK_HEARD_AFTER: usize = 5;

/// A peer's intentions of this many steps are kept (its latest ones).
const KEPT_INTENTIONS: usize = 3;

/// What to publish after an input, in this order.
#[derive(Debug, Default, PartialEq)]
pub struct Outputs {
    /// On `robot/<id>/intention`.
    pub intention: Option<wire::Intention>,
    /// On `robot/<id>/summary`, and its [`wire::Ticked`] part on
    /// `robot/<id>/ticked` (the peers subscribe to that one only).
    pub summary: Option<wire::Summary>,
    /// On `robot/<id>/action`.
    pub action: Option<wire::ActionRequest>,
    /// Open the network session again, after publishing the above: a peer
    /// it counts alive has said nothing for [`RELINK_AFTER`] steps it
    /// waited for it, or one it counts gone reported [`RELINK_HEARD_AFTER`]
    /// steps (the daemon's part; a team in one process has no links to
    /// mend).
    pub relink: bool,
}

impl Outputs {
    #[cfg(test)]
    fn is_empty(&self) -> bool {
        self.intention.is_none() && self.summary.is_none() && self.action.is_none()
    }

    /// What goes to every peer (on `robot/<id>/ticked`): the summary's part
    /// for peers with the intention in it, one message a step. An
    /// intention comes out only beside a summary.
    pub fn ticked(&self) -> Option<wire::Ticked> {
        self.summary.as_ref().map(|s| wire::Ticked::new(s, self.intention.clone().map(Arc::new)))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Waiting for the followers' reports of the last step.
    Before,
    /// The observation is in; waiting for the leaders' of this one.
    After,
}

struct Pending {
    tick: u64,
    obs: Observation,
    phase: Phase,
}

/// A peer as this robot hears it.
#[derive(Default)]
struct Peer {
    /// Its report of its latest tick.
    ticked: Option<wire::Ticked>,
    /// Its latest intentions by step ([`KEPT_INTENTIONS`] at most), each
    /// until the Robot has it (then `None`): a leader this robot does not
    /// wait for may announce its next step's before this robot took its
    /// last one.
    intentions: Kept,
    /// Told to the Robot that it stopped.
    stopped: bool,
    /// The first step of its latest run of SUCCESS reports (its tree done
    /// since then): a report of a later step may come before this robot
    /// hands over an earlier one, and the stop counts from its own step.
    done_since: Option<u64>,
}

fn node_status(s: Status) -> wire::NodeStatus {
    match s {
        Status::Idle => wire::NodeStatus::Idle,
        Status::Running => wire::NodeStatus::Running,
        Status::Success => wire::NodeStatus::Success,
        Status::Failure => wire::NodeStatus::Failure,
        Status::Skipped => wire::NodeStatus::Skipped,
    }
}

/// One robot daemon's state.
pub struct Driver {
    robot: Robot,
    id: String,
    /// The scenario's robot ids, scenario order (the wire's robot indices).
    ids: Vec<String>,
    cells: usize,
    tick_ms: u64,
    peers: BTreeMap<String, Peer>,
    /// Peers whose liveliness token is up.
    alive: BTreeSet<String>,
    world_alive: bool,
    pending: Option<Pending>,
    last_tick: Option<u64>,
    last_request: Option<wire::ActionRequest>,
    /// The peers counted at the last tick: those are waited for.
    counted: BTreeSet<String>,
    /// The leaders whose plan of the step it works on (or ticked last) it
    /// waits for (`Robot::awaited`); the plans of the last step of every
    /// other peer it waits for before it takes the observation.
    awaited: BTreeSet<String>,
    status: Status,
    last_trace: Option<DecisionTrace>,
    policy: Option<String>,
    goal: Option<u32>,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose IIBT node executed pi_wait for a missing peer.
    pub waits: u64,
    /// Steps on which it stopped waiting for a silent peer.
    pub timeouts: u64,
    /// Peers' intentions received since its last summary.
    heard: u64,
    /// The cell its own sensor reported last.
    observed: usize,
    /// Peers not waited for any longer this step (they timed out).
    given_up: BTreeSet<String>,
    /// The peer it found missing when it last asked whether it waits
    /// ([`Driver::waits`]).
    missing_hint: String,
    /// Per peer: the steps in a row it was given up on with nothing heard
    /// from it in between ([`RELINK_AFTER`]).
    unheard: BTreeMap<String, u32>,
    /// Per peer counted gone: the steps it reported all the same
    /// ([`RELINK_HEARD_AFTER`]).
    heard_gone: BTreeMap<String, BTreeSet<u64>>,
    /// How often it asked for its session to be opened again.
    pub relinks: u64,
    /// Bumped whenever what it waits for changes (a new step or phase),
    /// so that a fresh timeout starts.
    wait_epoch: u64,
    /// How long a wait for silent peers lasts, milliseconds.
    peer_timeout_ms: u64,
    /// When the wait in force gives up (the caller's clock), and which
    /// wait (`wait_epoch`) that is.
    deadline: Option<(u64, u64)>,
    /// How often the world came back after being gone.
    world_epoch: u64,
    /// It has seen the world's token once.
    world_was_up: bool,
    /// `world_epoch` when it last ticked.
    ticked_in_epoch: u64,
    /// Start the filters over from the next observation.
    resync: bool,
    /// What it published last, for a peer that (re)joins.
    last_intention: Option<wire::Intention>,
    last_summary: Option<wire::Summary>,
    /// Messages that did not fit the swarm (a robot it does not know, a
    /// cell off the map), dropped.
    pub mismatches: u64,
    /// The scenario's step limit (0: unknown), for [`Driver::on_step`].
    step_limit: u64,
    /// The full traces of the decisions since the last
    /// [`Driver::take_traces`], when asked to keep them.
    kept: Option<Vec<DecisionTrace>>,
    /// Decodes the peers' intentions (shared with the other robots of
    /// the process: [`Driver::share_decoded`]).
    decoded: Decoded,
}

impl Driver {
    /// A driver for `robot` of a scenario whose robots are `ids`, on a map
    /// of `cells` cells, ticking every `tick_ms`.
    pub fn new(robot: Robot, ids: Vec<String>, cells: usize, tick_ms: u64) -> Driver {
        let id = robot.id().to_string();
        let peers = ids.iter().filter(|p| **p != id).map(|p| (p.clone(), Peer::default())).collect();
        Driver {
            robot,
            id,
            ids,
            cells,
            tick_ms,
            peers,
            alive: BTreeSet::new(),
            world_alive: false,
            pending: None,
            last_tick: None,
            last_request: None,
            counted: BTreeSet::new(),
            awaited: BTreeSet::new(),
            status: Status::Idle,
            last_trace: None,
            policy: None,
            goal: None,
            ticks: 0,
            waits: 0,
            timeouts: 0,
            mismatches: 0,
            step_limit: 0,
            heard: 0,
            observed: 0,
            given_up: BTreeSet::new(),
            missing_hint: String::new(),
            unheard: BTreeMap::new(),
            heard_gone: BTreeMap::new(),
            relinks: 0,
            wait_epoch: 0,
            peer_timeout_ms: DEFAULT_PEER_TIMEOUT_MS,
            deadline: None,
            world_epoch: 0,
            world_was_up: false,
            ticked_in_epoch: 0,
            resync: false,
            last_intention: None,
            last_summary: None,
            kept: None,
            decoded: Decoded::default(),
        }
    }

    /// Keeps the full trace of every decision for [`Driver::take_traces`]
    /// (an in-process run's report; the wire's summary carries only the
    /// top candidates). They are handed over rather than kept for
    /// [`Driver::state`], whose posterior is then empty.
    pub fn keep_traces(&mut self) {
        self.kept.get_or_insert_with(Vec::new);
    }

    /// Decodes the peers' intentions with `decoded`, which other robots
    /// of this process share: one engine-side intention per message for
    /// all of them, not one each (the result is the same).
    pub fn share_decoded(&mut self, decoded: Decoded) {
        self.decoded = decoded;
    }

    /// The traces kept since the last call, oldest first.
    pub fn take_traces(&mut self) -> Vec<DecisionTrace> {
        self.kept.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Its id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// Whether it waits for peers before it can tick.
    pub fn is_waiting(&self) -> bool {
        self.pending.is_some()
    }

    /// The world's observation for step `w.tick`.
    pub fn on_observation(&mut self, w: wire::Observation) -> Outputs {
        let tick = w.tick;
        if let Some(last) = self.last_tick {
            if tick < last && self.world_epoch != self.ticked_in_epoch {
                // a world that came back without its state: it is the truth
                // now, and so is where it says everyone stands
                tracing::warn!(
                    "{}: the world is back at step {tick}, after step {last}: starting over from it",
                    self.id
                );
                self.last_tick = None;
                self.last_request = None;
                self.resync = true;
            } else if tick < last || tick > last.saturating_add(MAX_TICK_JUMP) {
                self.mismatches += u64::from(tick > last);
                return Outputs::default();
            }
        }
        if self.last_tick == Some(tick) {
            // the world asks again (it restarted, or the robot rejoined):
            // the same answer
            return Outputs { action: self.last_request.clone(), ..Outputs::default() };
        }
        if self.pending.as_ref().is_some_and(|p| tick <= p.tick) {
            // the step it is working on, sent again, or an older one
            return Outputs::default();
        }
        let obs = match observation_in(w, &self.ids, self.cells) {
            Ok(o) => o,
            Err(e) => {
                self.mismatches += 1;
                tracing::warn!("{}: dropped an observation: {e}", self.id);
                return Outputs::default();
            }
        };
        self.pending = Some(Pending { tick, obs, phase: Phase::Before });
        self.given_up.clear();
        self.wait_epoch += 1;
        self.progress()
    }

    /// Whether a peer's message for `tick` is for a step near the one it
    /// is at (a message far ahead could only come from a broken or hostile
    /// sender, and would make it wait for nothing).
    fn plausible(&self, tick: u64) -> bool {
        // before its first observation it cannot tell (it may join a long run)
        let Some(now) = self.pending.as_ref().map(|p| p.tick).or(self.last_tick) else { return true };
        tick <= now.saturating_add(MAX_TICK_JUMP)
    }

    /// A peer's intention on its own (peers send theirs inside their
    /// reports, [`Driver::on_ticked`]).
    pub fn on_intention(&mut self, w: wire::Intention) -> Outputs {
        let relink = self.take_intention(Arc::new(w));
        Outputs { relink, ..self.progress() }
    }

    /// Keeps a peer's intention until its step is handed over; whether
    /// the peer, counted gone, asks for a relink ([`RELINK_HEARD_AFTER`]).
    fn take_intention(&mut self, w: Arc<wire::Intention>) -> bool {
        let Some(peer) = self.peers.get_mut(&w.robot) else {
            if w.robot != self.id {
                self.mismatches += 1;
            }
            return false;
        };
        let fresh = !peer.intentions.contains(w.tick);
        if !self.plausible(w.tick) {
            self.mismatches += 1;
            return false;
        }
        self.heard += 1;
        self.unheard.remove(&w.robot);
        let relink = self.heard_while_gone(&w.robot, w.tick);
        if let (true, Some(peer)) = (fresh, self.peers.get_mut(&w.robot)) {
            peer.intentions.insert(w.tick, Some(w), KEPT_INTENTIONS);
        }
        relink
    }

    /// Counts a report of step `tick` from `robot`; whether the robot,
    /// counted gone, has now reported [`RELINK_HEARD_AFTER`] steps (its
    /// token lost on this side only: open the session again).
    fn heard_while_gone(&mut self, robot: &str, tick: u64) -> bool {
        if self.alive.contains(robot) {
            return false;
        }
        let steps = self.heard_gone.entry(robot.to_string()).or_default();
        steps.insert(tick);
        if steps.len() < RELINK_HEARD_AFTER {
            return false;
        }
        tracing::warn!(
            "{}: {robot}, counted gone, reported {RELINK_HEARD_AFTER} steps: opening the session again",
            self.id
        );
        self.heard_gone.clear();
        self.relinks += 1;
        true
    }

    /// A peer's report of a tick (its summary's part for peers), and the
    /// intention in it, which counts as heard first.
    pub fn on_ticked(&mut self, mut w: wire::Ticked) -> Outputs {
        if !self.peers.contains_key(&w.robot) {
            if w.robot != self.id {
                self.mismatches += 1;
            }
            return Outputs::default();
        }
        if !self.plausible(w.tick) {
            self.mismatches += 1;
            return Outputs::default();
        }
        let mut relink = false;
        match w.intention.take() {
            Some(i) if i.robot == w.robot => relink = self.take_intention(i),
            // a report carrying another robot's plan is not believed
            Some(_) => self.mismatches += 1,
            None => {}
        }
        self.unheard.remove(&w.robot);
        relink |= self.heard_while_gone(&w.robot, w.tick);
        let Some(peer) = self.peers.get_mut(&w.robot) else { return Outputs::default() };
        if peer.ticked.as_ref().is_none_or(|s| w.tick >= s.tick) {
            // a stopped peer that runs again (its daemon restarted) moves again
            if peer.stopped && w.status != wire::NodeStatus::Success {
                peer.stopped = false;
                self.robot.handle_peer_resumed(&w.robot);
            }
            peer.done_since = match w.status {
                wire::NodeStatus::Success => Some(peer.done_since.unwrap_or(w.tick)),
                _ => None,
            };
            peer.ticked = Some(w);
        }
        Outputs { relink, ..self.progress() }
    }

    /// A liveliness token appeared (`up`) or vanished; ids outside the
    /// team (its own among them) are ignored. A peer that (re)joins gets
    /// this robot's last intention and summary again, so that it need not
    /// wait for this step's.
    pub fn on_alive(&mut self, robot: &str, up: bool) -> Outputs {
        if !self.peers.contains_key(robot) {
            return Outputs::default();
        }
        let mut out = if up {
            self.alive.insert(robot.to_string());
            self.heard_gone.remove(robot);
            Outputs { intention: self.last_intention.clone(), summary: self.last_summary.clone(), ..Outputs::default() }
        } else {
            self.alive.remove(robot);
            Outputs::default()
        };
        let progressed = self.progress();
        if progressed.summary.is_some() {
            out = progressed;
        }
        out
    }

    /// The world's liveliness token.
    pub fn on_world_alive(&mut self, up: bool) {
        // a world that comes back after it was seen gone (not the first
        // sight of it) is another world daemon
        if up && !self.world_alive && self.world_was_up {
            self.world_epoch += 1;
        }
        self.world_was_up |= up;
        self.world_alive = up;
    }

    /// How long a wait for silent peers lasts (at least 1 ms).
    pub fn set_peer_timeout(&mut self, ms: u64) {
        self.peer_timeout_ms = ms.max(1);
    }

    /// The scenario's step limit, which [`Driver::on_step`] holds a failed
    /// end to (by default unknown: any failed end is believed).
    pub fn set_step_limit(&mut self, steps: u64) {
        self.step_limit = steps;
    }

    /// A step of the world (`world/step`): how the run ended, when the
    /// step says it did and that agrees with what this robot saw
    /// ([`crate::end::by_robot`]: its tree done for a success, the step
    /// limit reached for a failure, no step back); why not, for the caller
    /// to count and say (`Dropped::false_ends`).
    pub fn on_step(&self, step: &wire::Step) -> Result<Option<wire::Finished>, String> {
        crate::end::by_robot(step, self.step_limit, self.last_tick, self.robot.is_done())
    }

    /// When to call [`Driver::handle_timeout`] next, on the caller's clock
    /// (milliseconds, `now` being the time of this call): every new thing
    /// it waits for (a step, a phase) gets a fresh timeout; `None` when it
    /// waits for nothing.
    pub fn poll_timeout(&mut self, now: u64) -> Option<u64> {
        if !self.is_waiting() {
            self.deadline = None;
            return None;
        }
        match self.deadline {
            Some((at, epoch)) if epoch == self.wait_epoch => Some(at),
            _ => {
                let at = now.saturating_add(self.peer_timeout_ms);
                self.deadline = Some((at, self.wait_epoch));
                Some(at)
            }
        }
    }

    /// The clock reached `now`: a wait past its deadline gives up on the
    /// peers still silent ([`Driver::on_timeout`]).
    pub fn handle_timeout(&mut self, now: u64) -> Outputs {
        match self.deadline {
            Some((at, epoch)) if now >= at && epoch == self.wait_epoch => {
                self.deadline = None;
                self.on_timeout()
            }
            _ => Outputs::default(),
        }
    }

    /// The peers did not answer in time: stop waiting for those missing now
    /// (this step only); the others are still waited for.
    pub fn on_timeout(&mut self) -> Outputs {
        let missing = self.missing();
        if missing.is_empty() {
            return Outputs::default();
        }
        self.timeouts += 1;
        tracing::warn!("{}: peers {missing:?} are silent; not waiting for them this step", self.id);
        let mut relink = false;
        for p in &missing {
            let n = self.unheard.entry(p.clone()).or_insert(0);
            *n += 1;
            relink |= *n >= RELINK_AFTER && self.alive.contains(p);
        }
        self.given_up.extend(missing);
        self.wait_epoch += 1;
        let mut out = self.progress();
        if relink {
            tracing::warn!(
                "{}: a peer counted alive has said nothing for {RELINK_AFTER} steps: opening the session again",
                self.id
            );
            self.unheard.clear();
            self.relinks += 1;
            out.relink = true;
        }
        out
    }

    /// The peers it waits for now.
    pub fn missing(&self) -> Vec<String> {
        match &self.pending {
            None => Vec::new(),
            Some(p) => self.waiting_for(p.tick, p.phase),
        }
    }

    fn has_reported(&self, robot: &str, tick: u64) -> bool {
        let Some(peer) = self.peers.get(robot) else { return true };
        match &peer.ticked {
            Some(s) if s.tick >= tick => {
                s.tick > tick || !s.announced || peer.intentions.last_step().is_some_and(|t| t >= tick)
            }
            _ => false,
        }
    }

    fn waiting_for(&self, tick: u64, phase: Phase) -> Vec<String> {
        self.waiting(tick, phase, "").cloned().collect()
    }

    /// Whether it still waits for a peer at `phase` of step `tick`. It asks
    /// after every message, so the search starts at the peer it found
    /// missing last time (peers report one after another; a search from
    /// the team's first peer each time cost a pass over the team per
    /// message, and a step as many passes as the team has robots).
    fn waits(&mut self, tick: u64, phase: Phase) -> bool {
        let hint = std::mem::take(&mut self.missing_hint);
        let found = self.waiting(tick, phase, &hint).next().cloned();
        let waits = found.is_some();
        self.missing_hint = found.unwrap_or_default();
        waits
    }

    /// The peers it waits for at `phase` of step `tick`, in id order from
    /// `from` on and then from the first (lazily).
    fn waiting<'a>(&'a self, tick: u64, phase: Phase, from: &'a str) -> Box<dyn Iterator<Item = &'a String> + 'a> {
        let stopped = |p: &str| self.peers.get(p).is_some_and(|x| x.stopped) || self.given_up.contains(p);
        let alive = || {
            let (after, before) = (Bound::Included(from), Bound::Excluded(from));
            self.alive
                .range::<str, _>((after, Bound::Unbounded))
                .chain(self.alive.range::<str, _>((Bound::Unbounded, before)))
        };
        match phase {
            Phase::Before if tick == 0 || self.last_tick.is_none() => Box::new(std::iter::empty()),
            Phase::Before => Box::new(
                alive()
                    .filter(move |p| self.counted.contains(*p) && !self.awaited.contains(*p) && !stopped(p))
                    .filter(move |p| !self.has_reported(p, tick - 1)),
            ),
            // the first step of a run starts with the whole team, as in
            // `iibt sim`: a peer not heard of yet is being discovered
            Phase::After if tick == 0 => Box::new(
                self.peers
                    .keys()
                    .filter(move |p| {
                        !self.alive.contains(*p) || (self.awaited.contains(*p) && !self.has_reported(p, 0))
                    })
                    .filter(|p| !self.given_up.contains(*p)),
            ),
            Phase::After => Box::new(
                alive()
                    .filter(move |p| self.awaited.contains(*p) && !stopped(p))
                    .filter(move |p| !self.has_reported(p, tick)),
            ),
        }
    }

    /// Hands the Robot what it has not seen of the peers' intentions up to
    /// step `upto` (of the peers `which` selects), and who stopped.
    fn deliver(&mut self, upto: u64, which: impl Fn(&str) -> bool) {
        for (id, peer) in self.peers.iter_mut().filter(|(id, _)| which(id)) {
            for (t, kept) in peer.intentions.iter_mut() {
                if t < upto {
                    // too late: its first step is not the move made now
                    *kept = None;
                } else if let Some(w) = kept.take_if(|_| t == upto) {
                    match self.decoded.intention(&w, self.cells) {
                        Ok(i) => self.robot.handle_intention(i),
                        Err(e) => {
                            self.mismatches += 1;
                            tracing::warn!("{}: dropped an intention: {e}", self.id);
                        }
                    }
                }
            }
            let done = peer.done_since.is_some_and(|t| t <= upto);
            if done && !peer.stopped {
                peer.stopped = true;
                self.robot.handle_peer_stopped(id);
            }
        }
    }

    fn progress(&mut self) -> Outputs {
        loop {
            let Some(p) = &self.pending else { return Outputs::default() };
            let (tick, phase) = (p.tick, p.phase);
            if self.robot.is_done() {
                return self.answer_done(tick);
            }
            if self.waits(tick, phase) {
                return Outputs::default();
            }
            match phase {
                Phase::Before => {
                    // the plans of the last step it did not wait for (its
                    // followers', and those of the leaders too far to
                    // matter) explain this observation
                    let awaited = std::mem::take(&mut self.awaited);
                    if let Some(last) = tick.checked_sub(1) {
                        // (at step 0 there is none: a plan of step 0 that
                        // came early is for the move made now, not the last)
                        self.deliver(last, |p| !awaited.contains(p));
                    }
                    let Some(p) = self.pending.as_mut() else { return Outputs::default() };
                    p.phase = Phase::After;
                    self.wait_epoch += 1;
                    if self.last_tick.is_none() && (tick > 0 || self.resync) {
                        // joining a run under way: start from what it sees
                        self.robot.resync(&p.obs);
                        self.resync = false;
                    }
                    self.observed = p.obs.own;
                    self.robot.handle_observation(p.obs.clone());
                    // the leaders near enough to matter this step
                    self.awaited = self.robot.awaited().into_iter().filter(|p| self.peers.contains_key(p)).collect();
                }
                Phase::After => {
                    let awaited = std::mem::take(&mut self.awaited);
                    self.deliver(tick, |p| awaited.contains(p));
                    // a leader given up on whose plan of this step is not
                    // here: its older plan does not say where it goes now
                    for id in self.given_up.iter().filter(|p| awaited.contains(*p)) {
                        let heard = self.peers.get(id).is_some_and(|p| p.intentions.contains(tick));
                        if !heard {
                            self.robot.handle_plan_missing(id);
                        }
                    }
                    self.awaited = awaited;
                    self.pending = None;
                    self.wait_epoch += 1;
                    let out = self.tick(tick);
                    self.ticked_in_epoch = self.world_epoch;
                    self.last_intention = out.intention.clone().or(self.last_intention.take());
                    self.last_summary = out.summary.clone();
                    return out;
                }
            }
        }
    }

    /// A done robot answers every step at once: it stays.
    fn answer_done(&mut self, tick: u64) -> Outputs {
        self.pending = None;
        self.wait_epoch += 1;
        self.last_tick = Some(tick);
        self.ticked_in_epoch = self.world_epoch;
        self.status = Status::Success;
        let request = wire::ActionRequest { robot: self.id.clone(), tick, action: None, done: true };
        self.last_request = Some(request.clone());
        let summary = self.summary(tick, false, Vec::new(), Vec::new());
        self.last_summary = Some(summary.clone());
        Outputs { summary: Some(summary), action: Some(request), ..Outputs::default() }
    }

    fn engaged(&self, peer: &str) -> bool {
        self.peers.get(peer).and_then(|p| p.ticked.as_ref()).is_none_or(|s| !s.charging)
    }

    fn tick(&mut self, tick: u64) -> Outputs {
        // countConnectedRobot: the peers alive and in the team now
        let (alive, away): (Vec<String>, Vec<String>) = self.alive.iter().cloned().partition(|p| self.engaged(p));
        self.robot.handle_alive(&alive);
        self.robot.handle_away(&away);
        self.counted = self.alive.clone();
        // the world's step clock: the same in `iibt sim` (virtual) and in
        // the daemons, so that time in a tree (an IIBT node's timeout_ms,
        // Delay, Timeout) counts the same steps under both drivers
        self.status = self.robot.tick(tick * self.tick_ms);
        self.ticks += 1;
        self.last_tick = Some(tick);
        let action = self.robot.poll_action();
        let mut decisions = Vec::new();
        let mut top = Vec::new();
        while let Some(t) = self.robot.poll_trace() {
            if t.outcome == Outcome::Wait {
                self.waits += 1;
            }
            let d = decision_out(&t);
            top = d.top.clone();
            top.sort_by(|a, b| b.1.total_cmp(&a.1));
            top.truncate(5);
            decisions.push(d);
            // kept traces go to the caller whole (in process); otherwise
            // the last one stays for the state queryable
            match &mut self.kept {
                Some(kept) => kept.push(t),
                None => self.last_trace = Some(t),
            }
        }
        let log = self.robot.take_log();
        let intention = self.robot.poll_intention().map(|i| {
            self.policy = Some(iibt::scenario::navigation::labelled(&i.policy, &i.factors));
            self.goal = i.own_part().and_then(|m| m.goal()).map(|g| g as u32).or(self.goal);
            intention_out(&i, tick, top, self.goal.map(|g| g as usize))
        });
        let done = self.robot.is_done();
        let request =
            wire::ActionRequest { robot: self.id.clone(), tick, action: action.as_ref().map(action_out), done };
        self.last_request = Some(request.clone());
        Outputs {
            summary: Some(self.summary(tick, intention.is_some(), decisions, log)),
            intention,
            action: Some(request),
            relink: false,
        }
    }

    fn summary(
        &mut self,
        tick: u64,
        announced: bool,
        decisions: Vec<wire::Decision>,
        log: Vec<String>,
    ) -> wire::Summary {
        wire::Summary {
            robot: self.id.clone(),
            tick,
            observed: self.observed as u32,
            beliefs: self.beliefs(),
            battery: self.robot.battery(),
            charging: !self.robot.is_engaged(),
            status: node_status(self.status),
            announced,
            decisions,
            log,
            heard: std::mem::take(&mut self.heard),
            goal: self.goal,
        }
    }

    fn beliefs(&self) -> Vec<(String, Vec<(u32, f64)>)> {
        let wire = |b: Vec<(usize, f64)>| b.into_iter().map(|(c, p)| (c as u32, p)).collect();
        self.robot.beliefs(3).into_iter().map(|(id, b)| (id, wire(b))).collect()
    }

    /// The reply of the state queryable; `dropped` what the loop dropped
    /// (the driver adds what it dropped itself).
    pub fn state(&self, dropped: &wire::Dropped) -> wire::RobotState {
        let trace = self.last_trace.as_ref();
        let mut posterior: Vec<(String, f64)> =
            trace.map(|t| t.candidates.iter().cloned().zip(t.q.iter().copied()).collect()).unwrap_or_default();
        posterior.sort_by(|a, b| b.1.total_cmp(&a.1));
        posterior.truncate(10);
        wire::RobotState {
            robot: self.id.clone(),
            tick: self.last_tick.unwrap_or(0),
            nodes: self.robot.nodes().into_iter().map(|(n, s)| (n, node_status(s))).collect(),
            c: trace.map(|t| t.c.iter().map(crate::wire::sparse).collect()).unwrap_or_default(),
            beliefs: self.beliefs(),
            posterior,
            alive: self.alive.iter().cloned().collect(),
            ticks: self.ticks,
            waits: self.waits,
            timeouts: self.timeouts,
            dropped: wire::Dropped { mismatched: dropped.mismatched + self.mismatches, ..dropped.clone() },
            goal: self.goal,
            battery: self.robot.battery(),
            charging: !self.robot.is_engaged(),
            done: self.robot.is_done(),
            status: node_status(self.status),
            policy: self.policy.clone(),
            world_alive: self.world_alive,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::observation_out;

    /// The two-robot scenario's driver for `id`, and the world's first
    /// observations.
    fn setup(id: &str) -> (Driver, Vec<wire::Observation>) {
        let (s, forest) = crate::scenarios::load("two-robot-goals.toml");
        let i = s.robots.iter().position(|r| r.id == id).unwrap();
        let robot = Robot::new(&s, i, &forest).unwrap();
        let ids: Vec<String> = s.robots.iter().map(|r| r.id.clone()).collect();
        let mut world = s.world();
        let obs = (0..ids.len()).map(|k| observation_out(&world.observe(k), &ids)).collect();
        (Driver::new(robot, ids, s.map.cells(), s.tick_ms), obs)
    }

    #[test]
    fn a_follower_ticks_after_its_leader_announced_and_a_leader_does_not_wait() {
        let (mut r1, obs) = setup("r1");
        let (mut r2, _) = setup("r2");
        let obs2 = {
            let (_, o) = setup("r2");
            o[1].clone()
        };
        assert!(r1.on_alive("r2", true).is_empty());
        assert!(r2.on_alive("r1", true).is_empty());
        let out1 = r1.on_observation(obs[0].clone());
        let (Some(mut t), Some(a)) = (out1.ticked(), out1.action) else { panic!("the leader ticks at once") };
        let i = t.intention.take().expect("its plan rides in its report");
        assert_eq!((a.tick, t.tick, i.tick, t.announced), (0, 0, 0, true));
        // the follower waits for the leader's report of step 0
        assert!(r2.on_observation(obs2).is_empty());
        assert_eq!(r2.missing(), vec!["r1".to_string()]);
        // a report that says it announced, without the plan: it waits for that too
        assert!(r2.on_ticked(t).is_empty());
        let out2 = r2.on_intention(Arc::unwrap_or_clone(i));
        assert_eq!(out2.action.map(|a| a.tick), Some(0));
        assert!(!r2.is_waiting());
        assert_eq!(r2.state(&wire::Dropped::default()).alive, vec!["r1".to_string()]);
    }

    #[test]
    fn a_leaders_plan_of_step_0_counts_for_step_0_whether_it_comes_before_or_after_the_observation() {
        let (mut r1, obs) = setup("r1");
        r1.on_alive("r2", true);
        let out1 = r1.on_observation(obs[0].clone());
        let Some(t) = out1.ticked() else { panic!("the leader ticks at once") };
        let decide = |early: bool| {
            let (mut r2, o) = setup("r2");
            r2.on_alive("r1", true);
            let out = if early {
                r2.on_ticked(t.clone());
                r2.on_observation(o[1].clone())
            } else {
                assert!(r2.on_observation(o[1].clone()).is_empty(), "it waits for its leader");
                r2.on_ticked(t.clone())
            };
            (out.action, out.intention.map(|x| (x.policy, x.steps)))
        };
        let (late, early) = (decide(false), decide(true));
        assert!(late.0.is_some(), "it ticks");
        // handed over before the observation, the plan was taken for the
        // last step's (its first move explaining the observation, aged)
        assert_eq!(early, late);
    }

    #[test]
    fn a_silent_or_vanished_leader_is_not_waited_for_and_a_repeated_step_gets_the_same_answer() {
        let (mut r2, obs) = setup("r2");
        r2.on_alive("r1", true);
        assert!(r2.on_observation(obs[1].clone()).is_empty());
        let forced = r2.on_timeout();
        assert_eq!(forced.action.as_ref().map(|a| a.tick), Some(0));
        assert_eq!((r2.timeouts, r2.state(&wire::Dropped::default()).timeouts), (1, 1));
        // the world asks again (it restarted): the same request, no new tick
        let again = r2.on_observation(obs[1].clone());
        assert_eq!(again.action, forced.action);
        assert!(again.summary.is_none());
        assert_eq!(r2.ticks, 1);
        // an older step is ignored
        let mut old = obs[1].clone();
        old.tick = 0;
        let mut next = obs[1].clone();
        next.tick = 1;
        assert!(r2.on_observation(next.clone()).is_empty(), "waits for r1 at step 1");
        // the step it works on, sent again, changes nothing; step 0 again
        // gets step 0's answer; a step from far ahead is dropped
        assert!(r2.on_observation(next).is_empty());
        assert_eq!(r2.on_observation(old).action, forced.action);
        let mut far = obs[1].clone();
        far.tick = 1 << 40;
        assert!(r2.on_observation(far).is_empty());
        assert_eq!(r2.state(&wire::Dropped::default()).dropped.total(), 1);
        // r1's token vanishes: r2 ticks without it, and its node waits (pi_wait)
        let out = r2.on_alive("r1", false);
        assert_eq!(out.action.as_ref().map(|a| a.tick), Some(1));
        let s = out.summary.unwrap();
        assert!(s.decisions.iter().any(|d| d.outcome == wire::Outcome::Wait), "{:?}", s.decisions);
        assert_eq!(r2.waits, 1);
    }

    #[test]
    fn a_peer_alive_but_unheard_for_three_waits_asks_for_a_new_session_and_one_heard_late_does_not() {
        let (mut r2, obs) = setup("r2");
        let (mut r1, obs1) = setup("r1");
        r2.on_alive("r1", true);
        r1.on_alive("r2", true);
        let step = |tick: u64| {
            let mut o = obs[1].clone();
            o.tick = tick;
            o
        };
        // r1 says nothing: r2 gives up on it three steps in a row
        let mut relinks = Vec::new();
        for tick in 0..3 {
            assert!(r2.on_observation(step(tick)).is_empty(), "waits for r1 at step {tick}");
            relinks.push(r2.on_timeout().relink);
        }
        assert_eq!(relinks, [false, false, true]);
        assert_eq!(r2.relinks, 1);
        // the count starts over; a report heard, however late, resets it
        assert!(r2.on_observation(step(3)).is_empty());
        assert!(!r2.on_timeout().relink);
        let late = r1.on_observation(obs1[0].clone());
        r2.on_ticked(late.ticked().unwrap());
        for tick in 4..6 {
            assert!(r2.on_observation(step(tick)).is_empty());
            assert!(!r2.on_timeout().relink, "heard since the last time");
        }
        // a peer counted gone is not waited for, so never a reason
        let out = r2.on_alive("r1", false);
        assert!(!out.relink);
        assert_eq!(r2.relinks, 1);
    }

    #[test]
    fn a_peer_counted_gone_that_keeps_reporting_asks_for_the_session_again() {
        let (mut r1, obs1) = setup("r1");
        let (mut r2, _) = setup("r2");
        r1.on_alive("r2", true);
        // r2 lost r1's token (on its side only): r1's reports still come
        r2.on_alive("r1", true);
        r2.on_alive("r1", false);
        let first = r1.on_observation(obs1[0].clone()).intention.expect("a leader announces at once");
        let at = |tick: u64| wire::Intention { tick, ..first.clone() };
        let mut relinks = Vec::new();
        for tick in 0..RELINK_HEARD_AFTER as u64 {
            // the same step twice counts once
            relinks.push(r2.on_intention(at(tick)).relink);
            relinks.push(r2.on_intention(at(tick)).relink);
        }
        let fired = relinks.iter().position(|&r| r);
        assert_eq!(fired, Some(2 * (RELINK_HEARD_AFTER - 1)), "{relinks:?}");
        assert_eq!(r2.relinks, 1);
        // the token seen again: nothing to mend
        r2.on_alive("r1", true);
        assert!(!r2.on_intention(at(RELINK_HEARD_AFTER as u64)).relink);
        assert_eq!(r2.relinks, 1);
    }

    #[test]
    fn the_peer_timeout_runs_on_the_callers_clock_and_starts_afresh_for_each_wait() {
        let (mut r1, obs) = setup("r1");
        let (mut r2, _) = setup("r2");
        let obs2 = setup("r2").1[1].clone();
        r2.set_peer_timeout(300);
        r2.on_alive("r1", true);
        assert_eq!(r2.poll_timeout(0), None, "waits for nothing yet");
        assert!(r2.on_observation(obs2.clone()).is_empty(), "waits for its leader r1");
        assert_eq!(r2.poll_timeout(1000), Some(1300));
        // the same wait keeps its deadline, whatever the clock says now
        assert_eq!(r2.poll_timeout(1200), Some(1300));
        assert!(r2.handle_timeout(1299).is_empty(), "not yet");
        let forced = r2.handle_timeout(1300);
        assert_eq!(forced.action.map(|a| a.tick), Some(0), "ticks without r1");
        assert_eq!(r2.timeouts, 1);
        // a new wait (step 1) gets a fresh deadline from the time it is asked
        let mut next = obs2;
        next.tick = 1;
        assert!(r2.on_observation(next).is_empty());
        assert!(r2.handle_timeout(1400).is_empty(), "the old deadline is gone with its wait");
        assert_eq!(r2.poll_timeout(2000), Some(2300));
        assert!(r2.handle_timeout(2299).is_empty());
        assert_eq!(r2.handle_timeout(2300).action.map(|a| a.tick), Some(1));
        // a robot that waits for nobody has no deadline
        r1.on_alive("r2", true);
        assert!(r1.on_observation(obs[0].clone()).action.is_some(), "the leader does not wait");
        assert_eq!(r1.poll_timeout(0), None);
    }

    #[test]
    fn a_timeout_gives_up_on_the_silent_peer_only() {
        // r1 leads r2 and r3; r3 is silent, r1 is not
        let (s, forest) = crate::scenarios::load("factory.toml");
        let ids: Vec<String> = s.robots.iter().map(|r| r.id.clone()).collect();
        let mut world = s.world();
        let obs: Vec<wire::Observation> = (0..3).map(|k| observation_out(&world.observe(k), &ids)).collect();
        let mk = |i: usize| Driver::new(Robot::new(&s, i, &forest).unwrap(), ids.clone(), s.map.cells(), s.tick_ms);
        let (mut r1, mut r2) = (mk(0), mk(1));
        for (d, peers) in [(&mut r1, ["r2", "r3"]), (&mut r2, ["r1", "r3"])] {
            for p in peers {
                d.on_alive(p, true);
            }
        }
        let out1 = r1.on_observation(obs[0].clone());
        assert!(out1.action.is_some());
        let mut next = obs[1].clone();
        assert!(r2.on_observation(next.clone()).is_empty());
        let step0 = r2.on_ticked(out1.ticked().unwrap());
        assert!(step0.action.is_some(), "r2 ticks step 0 once r1 reported");
        // step 1: r2 waits for r3's report of step 0 (a follower) and r1's of step 1
        next.tick = 1;
        assert!(r2.on_observation(next).is_empty());
        assert_eq!(r2.missing(), vec!["r3".to_string()]);
        assert!(r2.on_timeout().is_empty(), "r3 given up on, but r1 still waited for");
        assert_eq!(r2.missing(), vec!["r1".to_string()]);
    }

    #[test]
    fn a_world_back_without_its_state_is_followed_from_where_it_says() {
        let (mut r1, obs) = setup("r1");
        r1.on_alive("r2", true);
        r1.on_world_alive(true);
        let mut o = obs[0].clone();
        o.tick = 5;
        assert!(r1.on_observation(o).action.is_some());
        // the same world at step 0 again is stale; a world that came back is not
        assert!(r1.on_observation(obs[0].clone()).is_empty());
        r1.on_world_alive(false);
        r1.on_world_alive(true);
        let out = r1.on_observation(obs[0].clone());
        assert_eq!(out.action.map(|a| a.tick), Some(0));
    }

    #[test]
    fn what_does_not_fit_the_swarm_is_counted() {
        let (mut r1, obs) = setup("r1");
        let mut bad = obs[0].clone();
        bad.own = 10_000;
        assert!(r1.on_observation(bad).is_empty());
        let stranger = wire::Ticked {
            robot: "r9".into(),
            tick: 0,
            announced: false,
            status: wire::NodeStatus::Running,
            charging: false,
            intention: None,
        };
        assert!(r1.on_ticked(stranger).is_empty());
        assert_eq!(r1.state(&wire::Dropped { garbage: 3, ..wire::Dropped::default() }).dropped.total(), 5);
        // r2's report carrying a plan in r1's name: the plan is not believed
        let (mut other, obs_other) = setup("r1");
        other.on_alive("r2", true);
        let mut forged = other.on_observation(obs_other[0].clone()).ticked().expect("r1 ticks at once");
        forged.robot = "r2".into();
        r1.on_ticked(forged);
        assert_eq!(r1.state(&wire::Dropped { garbage: 3, ..wire::Dropped::default() }).dropped.total(), 6);
        assert!(r1.peers["r2"].intentions.is_empty());
    }

    #[test]
    fn goals_are_read_from_the_own_part_of_a_policy_not_its_name() {
        use iibt::node::{Intention, Meaning};
        let goal = |g| Meaning::Goal { goal: g, rank: 0, waits: 0, via: None };
        let i = Intention {
            robot: "r2".into(),
            policy: "goal p99 path 0 | wait".into(),
            factors: vec!["r1".into(), "r2".into()],
            steps: vec![vec!["wait".into(), "up".into()]],
            parts: vec![Meaning::Wait, goal(26)],
            assigned: None,
        };
        assert_eq!(i.own_part().and_then(Meaning::goal), Some(26), "r2's own part, whatever the name says");
        let untold = Intention { parts: vec![], ..i };
        assert_eq!(untold.own_part(), None);
    }
}
