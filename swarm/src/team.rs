//! A whole team in one process: the world's and every robot's state
//! machine ([`crate::world::Driver`], [`crate::robot::Driver`]) over an
//! in-memory bus on a virtual clock, with the faults a network and an
//! operator inflict: lost and late messages, partitions between robots,
//! robots killed and restarted. The same machines the daemons drive over
//! Zenoh, deterministic for a seed, so that a test can break a team on
//! purpose and check that it still ends the task without a conflict.
//!
//! How the bus models the swarm (docs/SWARM.md):
//! - a robot's report of its tick for its peers (`wire::Ticked`, its
//!   intention in it) goes to each running peer it is linked to, the
//!   summary to the observer, and its action request to the world;
//!   the world's observation to its robot; each copy is lost with
//!   probability `drop` and takes a delay drawn from `delay_ms`;
//! - liveliness: a killed robot's token vanishes for its peers and the
//!   world after `notice_ms` (a closed TCP link), a partitioned peer's
//!   after `lease_ms` (a silent link); a robot's token appears again
//!   `notice_ms` after its restart or the end of the partition;
//! - a partition cuts robots of different groups from each other; the
//!   world still reaches everyone (a mesh whose robot-to-robot links fail).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;

use iibt::bt::Forest;
use iibt::node::DecisionTrace;
use iibt::robot::{navigation_template, Extensions, Robot, SetupError};
use iibt::scenario::navigation::NavigationModel;
use iibt::scenario::{Scenario, TaskKind};
use iibt_proto::messages as wire;

use crate::decoded::Decoded;
use crate::robot::{self, Outputs};
use crate::world::{self, Timing, Transmit};

/// Robots `groups` hear only the robots of their own group from `from_ms`
/// until `until_ms` (a robot in no group hears no peer).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Partition {
    /// Start, virtual milliseconds.
    pub from_ms: u64,
    /// End (excluded).
    pub until_ms: u64,
    /// Groups of robot ids.
    pub groups: Vec<Vec<String>>,
}

/// A robot's process killed at `at_ms` and, if `restart_after_ms`, started
/// again that much later (a fresh `Robot`, as a restarted daemon).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Kill {
    /// The robot's id.
    pub robot: String,
    /// When, virtual milliseconds.
    pub at_ms: u64,
    /// How long it stays down; `None`: for good.
    pub restart_after_ms: Option<u64>,
}

/// What the bus and the operator do to the team.
#[derive(Clone, Debug, PartialEq)]
pub struct Faults {
    /// Seed of the drops and delays.
    pub seed: u64,
    /// Probability that one copy of a message between robots (intention,
    /// summary) is lost.
    pub drop: f64,
    /// The delay of such a copy, drawn uniformly from this range
    /// (milliseconds).
    pub delay_ms: (u64, u64),
    /// Probability that a message between the world and a robot
    /// (observation, action request) is lost.
    pub world_drop: f64,
    /// The delay of such a message (milliseconds).
    pub world_delay_ms: (u64, u64),
    /// Partitions between robots.
    pub partitions: Vec<Partition>,
    /// Robots killed (and restarted).
    pub kills: Vec<Kill>,
    /// How long a killed robot's token takes to vanish.
    pub notice_ms: u64,
    /// How long a partitioned peer's token takes to vanish.
    pub lease_ms: u64,
}

impl Default for Faults {
    fn default() -> Self {
        Faults {
            seed: 0,
            drop: 0.0,
            delay_ms: (0, 0),
            world_drop: 0.0,
            world_delay_ms: (0, 0),
            partitions: Vec::new(),
            kills: Vec::new(),
            notice_ms: 5,
            lease_ms: 1000,
        }
    }
}

impl Faults {
    /// Faults drawn from `seed` for a team of `ids`: a drop rate up to
    /// 10% and delays up to 60 ms on every link, one robot killed within the first 2.2 s and
    /// restarted 0.1 to 2.1 s later, and the first robot cut from the others
    /// for 0.5 to 2.5 s starting within the first 3.2 s.
    pub fn drawn(seed: u64, ids: &[String]) -> Faults {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = |m: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % m.max(1)
        };
        let victim = ids.get(next(ids.len() as u64) as usize).cloned().unwrap_or_default();
        let kill_at = 200 + next(2_000);
        let cut_at = 200 + next(3_000);
        let split = ids.len().min(1);
        let (drop, delay_ms) = (next(11) as f64 / 100.0, (0, next(61)));
        Faults {
            seed,
            drop,
            delay_ms,
            world_drop: drop,
            world_delay_ms: delay_ms,
            partitions: vec![Partition {
                from_ms: cut_at,
                until_ms: cut_at + 500 + next(2_000),
                groups: vec![ids[..split].to_vec(), ids[split..].to_vec()],
            }],
            kills: vec![Kill { robot: victim, at_ms: kill_at, restart_after_ms: Some(100 + next(2_000)) }],
            ..Faults::default()
        }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamRun {
    /// The world's verdict, if the run ended before the time limit.
    pub finished: Option<wire::Finished>,
    /// World steps done.
    pub steps: u64,
    /// Rejected actions (vertex and edge conflicts, walls), as the world
    /// counted them.
    pub violations: u64,
    /// Virtual time at the end, milliseconds.
    pub end_ms: u64,
    /// Messages handed to a robot's machine (observations, peers'
    /// intentions and summaries, tokens).
    pub delivered: u64,
    /// Copies lost.
    pub lost: u64,
    /// Times a robot gave up waiting for a silent peer.
    pub timeouts: u64,
    /// Every step the world published (tick, each robot's cell).
    pub trace: Vec<(u64, Vec<(String, u32)>)>,
    /// What the world reported: events applied, actions rejected,
    /// batteries low, waypoints reached.
    pub events: Vec<wire::WorldEvent>,
}

/// What a run tells as it goes, for a result or a progress line (every
/// method does nothing unless overridden).
pub trait Observer {
    /// A step the world published (or the end of the run).
    fn step(&mut self, _step: &wire::Step) {}
    /// An event the world published.
    fn event(&mut self, _event: &wire::WorldEvent) {}
    /// A robot's summary of a tick, with the full traces of the decisions
    /// it lists (in the wire's summary they are cut to the top candidates).
    fn summary(&mut self, _summary: &wire::Summary, _traces: Vec<DecisionTrace>) {}
    /// The bus is about to hand one message to a robot or the world: what
    /// it publishes in return (a summary, once it ticked) comes before the
    /// next call, so that a clock can time each robot's calls.
    fn delivering(&mut self) {}
}

/// An observer that keeps nothing.
struct Quiet;

impl Observer for Quiet {}

#[derive(Clone, Debug)]
enum Msg {
    /// Boxed, as is the action: a message on the bus is two words and a
    /// tag (a team of 1000 has 10^6 reports queued a step).
    Observation(Box<wire::Observation>),
    /// One report for every peer it goes to (a team of N robots has N^2
    /// of them on the way each step: one copy each, not N).
    Ticked(Arc<wire::Ticked>),
    Action(Box<wire::ActionRequest>),
    /// A robot's liveliness token, for a peer or the world.
    Alive(usize, bool),
    /// A partitioned peer's lease ran out: its token vanishes, unless the
    /// partition healed before (a cut shorter than the lease goes
    /// unnoticed).
    Lease(usize),
    /// The world's token, for a robot.
    WorldAlive,
    Kill(usize),
    Restart(usize),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum To {
    World,
    Robot(usize),
}

/// A message on its way: delivered at `at`, in sending order (`seq`)
/// among those due at once.
struct Queued {
    at: u64,
    seq: u64,
    to: To,
    msg: Msg,
}

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        (self.at, self.seq) == (other.at, other.seq)
    }
}

impl Eq for Queued {}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (self.at, self.seq).cmp(&(other.at, other.seq))
    }
}

/// The team's state: the machines, the bus's queue, the clock.
struct Bus<'a> {
    scenario: &'a Scenario,
    forest: &'a Forest,
    /// The team's navigation model, compiled once for every robot.
    template: Option<NavigationModel>,
    /// The user's leaves, predicates and task models.
    ext: &'a Extensions,
    faults: &'a Faults,
    observer: &'a mut dyn Observer,
    ids: Vec<String>,
    world: world::Driver,
    robots: Vec<Option<robot::Driver>>,
    /// The peers' intentions, decoded once for all the robots.
    decoded: Decoded,
    /// When each robot's machine wants its timeout handled.
    deadlines: Vec<Option<u64>>,
    queue: BinaryHeap<Reverse<Queued>>,
    seq: u64,
    rng: u64,
    now: u64,
    run: TeamRun,
}

impl Bus<'_> {
    /// A number in [0, 1) from the faults' seed (splitmix64).
    fn random(&mut self) -> f64 {
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn at(&mut self, at: u64, to: To, msg: Msg) {
        self.seq += 1;
        self.queue.push(Reverse(Queued { at, seq: self.seq, to, msg }));
    }

    /// Robots `a` and `b` hear each other now.
    fn linked(&self, a: usize, b: usize) -> bool {
        let (ia, ib) = (&self.ids[a], &self.ids[b]);
        self.faults
            .partitions
            .iter()
            .filter(|p| (p.from_ms..p.until_ms).contains(&self.now))
            .all(|p| p.groups.iter().any(|g| g.contains(ia) && g.contains(ib)))
    }

    /// One copy of a message over the bus: lost, or delivered after a delay
    /// (the world's links and the robots' links each have their own).
    fn send(&mut self, to: To, msg: Msg) {
        let world_link = matches!(to, To::World) || matches!(msg, Msg::Observation(_));
        let (drop, (lo, hi)) = if world_link {
            (self.faults.world_drop, self.faults.world_delay_ms)
        } else {
            (self.faults.drop, self.faults.delay_ms)
        };
        if drop > 0.0 && self.random() < drop {
            self.run.lost += 1;
            return;
        }
        let delay = lo + (self.random() * (hi.saturating_sub(lo) + 1) as f64) as u64;
        self.at(self.now + delay.min(hi.max(lo)), to, msg);
    }

    /// What robot `from` publishes: its report of the tick (the intention
    /// in it) to its linked running peers, the summary to the observer,
    /// the action request to the world.
    fn publish(&mut self, from: usize, out: Outputs) {
        let ticked = out.ticked().map(Arc::new);
        if let Some(s) = &out.summary {
            let traces = self.robots[from].as_mut().map(robot::Driver::take_traces).unwrap_or_default();
            self.observer.summary(s, traces);
        }
        for j in 0..self.ids.len() {
            if j == from || self.robots[j].is_none() {
                continue;
            }
            if !self.linked(from, j) {
                self.run.lost += u64::from(ticked.is_some());
                continue;
            }
            if let Some(t) = &ticked {
                self.send(To::Robot(j), Msg::Ticked(t.clone()));
            }
        }
        if let Some(a) = out.action {
            self.send(To::World, Msg::Action(Box::new(a)));
        }
        self.deadlines[from] = self.robots[from].as_mut().and_then(|r| r.poll_timeout(self.now));
    }

    /// What the world publishes now.
    fn poll_world(&mut self) -> bool {
        for t in self.world.poll(self.now) {
            match t {
                Transmit::Observation(i, o) => self.send(To::Robot(i), Msg::Observation(Box::new(o))),
                Transmit::Event(e) => {
                    self.observer.event(&e);
                    self.run.events.push(e);
                }
                Transmit::Step(s) => {
                    self.observer.step(&s);
                    self.run.steps = s.tick;
                    self.run.violations = s.violations;
                    self.run.trace.push((s.tick, s.robots.iter().map(|(r, c, _)| (r.clone(), *c)).collect()));
                    if let Some(f) = s.finished {
                        self.run.finished = Some(f);
                        return true;
                    }
                }
            }
        }
        false
    }

    /// A fresh robot `i`, as a daemon started again.
    fn start(&mut self, i: usize) -> Result<(), SetupError> {
        let mut d = robot::Driver::new(
            Robot::with(self.scenario, i, self.forest, self.ext, self.template.as_ref())?,
            self.ids.clone(),
            self.scenario.map.cells(),
            self.scenario.tick_ms,
        );
        d.keep_traces();
        d.share_decoded(self.decoded.clone());
        self.robots[i] = Some(d);
        let notice = self.now + self.faults.notice_ms;
        self.at(notice, To::Robot(i), Msg::WorldAlive);
        self.at(notice, To::World, Msg::Alive(i, true));
        for j in (0..self.ids.len()).filter(|&j| j != i) {
            self.at(notice, To::Robot(j), Msg::Alive(i, true));
            self.at(notice, To::Robot(i), Msg::Alive(j, true));
        }
        Ok(())
    }

    fn deliver(&mut self, to: To, msg: Msg) -> Result<(), SetupError> {
        self.observer.delivering();
        match (to, msg) {
            (_, Msg::Kill(i)) => {
                self.run.timeouts += self.robots[i].take().map_or(0, |r| r.timeouts);
                self.deadlines[i] = None;
                let notice = self.now + self.faults.notice_ms;
                self.at(notice, To::World, Msg::Alive(i, false));
                for j in (0..self.ids.len()).filter(|&j| j != i) {
                    self.at(notice, To::Robot(j), Msg::Alive(i, false));
                }
            }
            (_, Msg::Restart(i)) => self.start(i)?,
            (To::World, Msg::Action(a)) => self.world.on_request(*a),
            (To::World, Msg::Alive(i, up)) => {
                let up = up && self.robots[i].is_some();
                if let Some((_, o)) =
                    self.world.on_alive(&self.ids[i].clone(), up).and_then(|k| self.world.observation(k))
                {
                    self.send(To::Robot(i), Msg::Observation(Box::new(o)));
                }
            }
            (To::Robot(i), msg) => {
                // a peer's token as robot i sees it now
                let token = match &msg {
                    Msg::Alive(j, up) => Some((*j, *up && self.robots[*j].is_some() && self.linked(i, *j))),
                    Msg::Lease(j) => (!self.linked(i, *j)).then_some((*j, false)),
                    _ => None,
                };
                let peer = token.map(|(j, up)| (self.ids[j].clone(), up));
                let Some(r) = self.robots[i].as_mut() else { return Ok(()) };
                let out = match (msg, peer) {
                    (_, Some((id, up))) => r.on_alive(&id, up),
                    (Msg::Observation(o), _) => r.on_observation(*o),
                    (Msg::Ticked(x), _) => r.on_ticked(Arc::unwrap_or_clone(x)),
                    (Msg::WorldAlive, _) => {
                        r.on_world_alive(true);
                        return Ok(());
                    }
                    _ => return Ok(()),
                };
                self.run.delivered += 1;
                self.publish(i, out);
            }
            (To::World, _) => {}
        }
        Ok(())
    }
}

/// Runs `scenario` with the tree of `forest` on every robot, the world's
/// timing `timing`, under `faults`, until the world ends the run or the
/// virtual clock passes `limit_ms`.
pub fn run(
    scenario: &Scenario,
    forest: &Forest,
    timing: Timing,
    faults: &Faults,
    limit_ms: u64,
) -> Result<TeamRun, SetupError> {
    run_observed(scenario, forest, &Extensions::default(), timing, faults, limit_ms, &mut Quiet)
}

/// Like [`run`], the robots built with the user's leaves, predicates and
/// task models (`ext`), telling `observer` what the world and the robots
/// publish as the run goes.
pub fn run_observed(
    scenario: &Scenario,
    forest: &Forest,
    ext: &Extensions,
    timing: Timing,
    faults: &Faults,
    limit_ms: u64,
    observer: &mut dyn Observer,
) -> Result<TeamRun, SetupError> {
    let template = match scenario.task {
        TaskKind::Navigation => Some(navigation_template(scenario)?),
        TaskKind::Manipulation { .. } => None,
    };
    let mut world = world::Driver::new(scenario.clone(), None).map_err(|e| SetupError::Scenario(e.to_string()))?;
    world.set_timing(timing);
    let ids: Vec<String> = scenario.robots.iter().map(|r| r.id.clone()).collect();
    let n = ids.len();
    let mut bus = Bus {
        scenario,
        forest,
        template,
        ext,
        faults,
        observer,
        ids,
        world,
        robots: (0..n).map(|_| None).collect(),
        decoded: Decoded::default(),
        deadlines: vec![None; n],
        queue: BinaryHeap::new(),
        seq: 0,
        rng: faults.seed,
        now: 0,
        run: TeamRun {
            finished: None,
            steps: 0,
            violations: 0,
            end_ms: 0,
            delivered: 0,
            lost: 0,
            timeouts: 0,
            trace: Vec::new(),
            events: Vec::new(),
        },
    };
    for i in 0..n {
        bus.start(i)?;
    }
    for k in &faults.kills {
        let Some(i) = bus.ids.iter().position(|r| *r == k.robot) else {
            return Err(SetupError::Scenario(format!("a kill of {:?}, who is not in the team", k.robot)));
        };
        bus.at(k.at_ms, To::Robot(i), Msg::Kill(i));
        if let Some(after) = k.restart_after_ms {
            bus.at(k.at_ms + after, To::Robot(i), Msg::Restart(i));
        }
    }
    // partitions: the tokens across vanish after the lease, come back after
    // the heal
    for p in &faults.partitions {
        for a in 0..n {
            for b in (0..n).filter(|&b| b != a) {
                let together = p.groups.iter().any(|g| g.contains(&bus.ids[a]) && g.contains(&bus.ids[b]));
                if !together {
                    bus.at(p.from_ms + faults.lease_ms, To::Robot(a), Msg::Lease(b));
                    bus.at(p.until_ms + faults.notice_ms, To::Robot(a), Msg::Alive(b, true));
                }
            }
        }
    }
    loop {
        let next_msg = bus.queue.peek().map(|Reverse(q)| q.at);
        let next_timer = bus.deadlines.iter().flatten().copied().chain(bus.world.poll_timeout()).min();
        let Some(next) = next_msg.into_iter().chain(next_timer).min() else { break };
        if next > limit_ms {
            break;
        }
        bus.now = bus.now.max(next);
        while let Some(Reverse(q)) = bus.queue.pop() {
            if q.at > bus.now {
                bus.queue.push(Reverse(q));
                break;
            }
            bus.deliver(q.to, q.msg)?;
        }
        for i in 0..n {
            if bus.deadlines[i].is_some_and(|d| d <= bus.now) {
                bus.observer.delivering();
                let now = bus.now;
                let out = bus.robots[i].as_mut().map(|r| r.handle_timeout(now)).unwrap_or_default();
                bus.publish(i, out);
            }
        }
        if bus.poll_world() {
            break;
        }
    }
    bus.run.end_ms = bus.now;
    bus.run.timeouts += bus.robots.iter().flatten().map(|r| r.timeouts).sum::<u64>();
    Ok(bus.run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_on_the_bus_is_small() {
        // a team of N queues N^2 reports a step: each is a tag and a handle
        assert!(std::mem::size_of::<Msg>() <= 16, "{} bytes", std::mem::size_of::<Msg>());
        assert!(std::mem::size_of::<Queued>() <= 48, "{} bytes", std::mem::size_of::<Queued>());
    }
}
