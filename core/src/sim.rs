//! The in-process simulator: the World and one Robot per robot of a
//! scenario, in lockstep over an in-memory bus, deterministic for the
//! scenario's seed. The same `Robot::tick` and `World::step` that the
//! daemons drive.
//!
//! Each step: every robot receives the world's observation; robots tick in
//! id order, and what one announces reaches the others at once (so a
//! follower sees its leader's intention of this step); the world applies
//! the actions; triggers of the timeline fire.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::bt::Forest;
use crate::node::Intention;
use crate::robot::{Robot, SetupError};
use crate::scenario::{Scenario, TaskKind, Trigger};
use crate::world::{Event, Observation, Place, World, WorldEvent};
use serde::{Deserialize, Serialize};

/// One decision of one robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// The robot.
    pub robot: String,
    /// The step.
    pub step: u64,
    /// The IIBT node's task.
    pub node: String,
    /// The chosen policy.
    pub policy: String,
    /// Its probability.
    pub p: f64,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// Every tree ended in SUCCESS, the task is done (navigation: the
    /// robots on different goals; manipulation: the first object on the
    /// second) and the world counted no violation.
    pub success: bool,
    /// Steps until the last tree finished (or the steps run).
    pub makespan: u64,
    /// Rejected actions.
    pub violations: u64,
    /// Robot ids, scenario order.
    pub robots: Vec<String>,
    /// Each robot's cell per step, start included.
    pub paths: Vec<Vec<usize>>,
    /// Each robot's battery level per step, start included.
    pub batteries: Vec<Vec<f64>>,
    /// The goal each robot ended on, if any.
    pub goals: Vec<Option<usize>>,
    /// Every decision.
    pub decisions: Vec<Decision>,
    /// The traces of every decision, with the robot and step.
    pub traces: Vec<(String, u64, crate::node::DecisionTrace)>,
    /// Intentions delivered.
    pub messages: u64,
    /// Robot ticks (one per robot per step until its tree is done).
    pub ticks: u64,
    /// What the world did, with the step (events applied, actions rejected,
    /// batteries low, waypoints reached).
    pub events: Vec<(u64, WorldEvent)>,
    /// Why nodes failed.
    pub log: Vec<String>,
}

/// The in-memory bus: intentions delayed by `delay_steps`, lost with
/// probability `drop` (seeded), and not delivered between groups of a
/// partition.
struct Bus {
    delay: u64,
    drop: f64,
    partitions: Vec<(u64, u64, Vec<Vec<usize>>)>,
    robots: usize,
    rng: ChaCha8Rng,
    queue: Vec<(u64, usize, Intention)>,
}

impl Bus {
    fn new(s: &Scenario) -> Bus {
        Bus {
            delay: s.bus.delay_steps,
            drop: s.bus.drop,
            partitions: s.bus.partitions.clone(),
            robots: s.robots.len(),
            rng: ChaCha8Rng::seed_from_u64(s.seed ^ 0x6275_735f_7365_6564),
            queue: Vec::new(),
        }
    }

    /// Whether robots `a` and `b` hear each other at `step`.
    fn linked(&self, step: u64, a: usize, b: usize) -> bool {
        self.partitions
            .iter()
            .filter(|(from, until, _)| (*from..*until).contains(&step))
            .all(|(_, _, groups)| groups.iter().any(|g| g.contains(&a) && g.contains(&b)))
    }

    /// The peers robot `i` hears at `step`.
    fn reachable(&self, step: u64, i: usize) -> Vec<usize> {
        (0..self.robots).filter(|&j| j != i && self.linked(step, i, j)).collect()
    }

    /// Sends an intention; false when the partition or the drop loses it.
    fn send(&mut self, step: u64, from: usize, to: usize, intention: Intention) -> bool {
        if !self.linked(step, from, to) || (self.drop > 0.0 && self.rng.random::<f64>() < self.drop) {
            return false;
        }
        // with no delay it arrives within the step, before later robots tick
        self.queue.push((step + self.delay, to, intention));
        true
    }

    /// The intentions due for robot `to` at `step`, oldest first.
    fn due(&mut self, step: u64, to: usize) -> Vec<Intention> {
        let (now, later): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.queue).into_iter().partition(|(at, t, _)| *t == to && *at <= step);
        self.queue = later;
        now.into_iter().map(|(_, _, i)| i).collect()
    }
}

/// The scenario's timeline (`[[events]]`) as it fires: an event "at step
/// s" happens once s world steps are done, before the robots decide at
/// step s (step 0 is the start), and is reported as step s; a "when" fires
/// once every robot it names stands on its cell. An obstacle whose cell a
/// robot stands on when it is due waits until the cell is free (a robot
/// that stays where it is never breaks a rule), and is reported at the
/// step it lands. The simulator and the world daemon run it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Timeline {
    fired: Vec<bool>,
}

impl Timeline {
    /// Nothing fired yet.
    pub fn new(scenario: &Scenario) -> Timeline {
        Timeline { fired: vec![false; scenario.events.len()] }
    }

    /// Applies what is due at step `done` (the steps done so far, before
    /// the robots decide), appending what it did to `events` with `done`;
    /// returns what it did.
    pub fn fire(
        &mut self,
        scenario: &Scenario,
        world: &mut World,
        done: u64,
        events: &mut Vec<(u64, WorldEvent)>,
    ) -> Vec<WorldEvent> {
        self.fired.resize(scenario.events.len(), false);
        let mut out = Vec::new();
        for (k, (t, e)) in scenario.events.iter().enumerate() {
            let due = !self.fired[k]
                && match t {
                    Trigger::AtStep(s) => done >= *s,
                    Trigger::When(conds) => conds.iter().all(|&(r, c)| world.robots()[r].at == c),
                };
            let occupied = matches!(e, Event::AddObstacle(p) if world.robots().iter().any(|r| r.at == *p));
            let due = due && !occupied;
            if due {
                self.fired[k] = true;
                out.extend(world.apply(e.clone()));
            }
        }
        events.extend(out.iter().map(|ev| (done, ev.clone())));
        out
    }
}

/// Brings observations up to date with what events changed (obstacles,
/// batteries, holdings, waypoints, objects); the position readings stay.
pub fn refresh(world: &World, observations: &mut [Observation]) {
    for (i, o) in observations.iter_mut().enumerate() {
        let fresh = world.observe_state(i);
        o.obstacles = fresh.obstacles;
        o.battery = fresh.battery;
        o.holding = fresh.holding;
        o.waypoints = fresh.waypoints;
        o.objects = fresh.objects;
        o.peer_waypoints = fresh.peer_waypoints;
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outcome {
    /// Every tree done, the task done and no violation.
    pub success: bool,
    /// The goal each robot stands on, if any.
    pub goals: Vec<Option<usize>>,
}

/// Whether the scenario's task is done in `world` (navigation: every robot
/// on a different goal; manipulation: the first object on the second),
/// with `all_done` telling whether every robot's tree has finished.
pub fn outcome(scenario: &Scenario, world: &World, all_done: bool) -> Outcome {
    let ends: Vec<usize> = world.robots().iter().map(|r| r.at).collect();
    let goals: Vec<Option<usize>> = ends.iter().map(|c| scenario.goals.contains(c).then_some(*c)).collect();
    let mut distinct = ends.clone();
    distinct.sort_unstable();
    distinct.dedup();
    let reached = match scenario.task {
        TaskKind::Navigation => goals.iter().all(Option::is_some) && distinct.len() == ends.len(),
        TaskKind::Manipulation { .. } => match (world.objects().first(), world.objects().get(1)) {
            (Some(a), Some(b)) => a.at == Place::On(b.name.clone()),
            _ => false,
        },
    };
    Outcome { success: all_done && reached && world.violations() == 0, goals }
}

/// Runs a navigation scenario with the tree of `forest` on every robot
/// (gamma and the planner's settings are the scenario's).
pub fn run(scenario: &Scenario, forest: &Forest) -> Result<SimResult, SetupError> {
    Ok(Sim::new(scenario, forest)?.run())
}

/// A prepared run: the world and the robots built (their models compiled),
/// nothing stepped yet.
pub struct Sim<'a> {
    scenario: &'a Scenario,
    world: World,
    robots: Vec<Robot>,
}

impl<'a> Sim<'a> {
    /// Builds the world and a Robot per robot of the scenario.
    pub fn new(scenario: &'a Scenario, forest: &Forest) -> Result<Sim<'a>, SetupError> {
        let world = scenario.world();
        // the team's navigation model, compiled once for every robot
        let template = match scenario.task {
            TaskKind::Navigation => Some(crate::robot::navigation_template(scenario)?),
            TaskKind::Manipulation { .. } => None,
        };
        let robots: Vec<Robot> = (0..scenario.robots.len())
            .map(|i| Robot::with_template(scenario, i, forest, template.as_ref()))
            .collect::<Result<_, _>>()?;
        Ok(Sim { scenario, world, robots })
    }

    /// Runs until every tree is done or the scenario's step limit.
    pub fn run(self) -> SimResult {
        self.run_observed(&mut |_, _| {})
    }

    /// Like [`Sim::run`], calling `on_step(steps_done, world)` after each
    /// world step (for a progress line).
    pub fn run_observed(self, on_step: &mut dyn FnMut(u64, &World)) -> SimResult {
        let Sim { scenario, mut world, mut robots } = self;
        let mut order: Vec<usize> = (0..robots.len()).collect();
        order.sort_by(|&a, &b| robots[a].id().cmp(robots[b].id()));
        let mut timeline = Timeline::new(scenario);
        let mut paths: Vec<Vec<usize>> = scenario.robots.iter().map(|r| vec![r.start]).collect();
        let mut batteries: Vec<Vec<f64>> = world.robots().iter().map(|r| vec![r.battery.level]).collect();
        let mut observations: Vec<_> = (0..robots.len()).map(|i| world.observe(i)).collect();
        let (mut decisions, mut traces, mut log) = (Vec::new(), Vec::new(), Vec::new());
        let mut messages = 0;
        let mut ticks = 0;
        let mut events = Vec::new();
        let mut makespan = 0;
        let mut bus = Bus::new(scenario);
        for step in 0..scenario.max_steps {
            // the timeline: an event "at step s" happens once s steps are
            // done (this loop's step s), a "when" once every named robot
            // is there; both before anyone decides, and the robots
            // see what they changed in this step's observation
            if !timeline.fire(scenario, &mut world, step, &mut events).is_empty() {
                refresh(&world, &mut observations);
            }
            // what peers announced last step (the moves they made) before
            // the observation that those moves explain
            for (i, r) in robots.iter_mut().enumerate() {
                for int in bus.due(step, i) {
                    r.handle_intention(int);
                }
                r.handle_observation(observations[i].clone());
            }
            let ids: Vec<String> = robots.iter().map(|r| r.id().to_string()).collect();
            let mut actions = vec![None; robots.len()];
            for &i in &order {
                if robots[i].is_done() {
                    continue;
                }
                for int in bus.due(step, i) {
                    robots[i].handle_intention(int);
                }
                // countConnectedRobot: the peers it hears that are in the
                // team now (one that left to charge this step is not)
                let alive: Vec<String> = bus
                    .reachable(step, i)
                    .into_iter()
                    .filter(|&j| robots[j].is_engaged())
                    .map(|j| ids[j].clone())
                    .collect();
                robots[i].handle_alive(&alive);
                robots[i].tick(step * scenario.tick_ms);
                ticks += 1;
                actions[i] = robots[i].poll_action();
                while let Some(t) = robots[i].poll_trace() {
                    let p = t
                        .candidates
                        .iter()
                        .position(|c| *c == t.chosen)
                        .map_or(0.0, |k| t.q.get(k).copied().unwrap_or(0.0));
                    decisions.push(Decision {
                        robot: robots[i].id().to_string(),
                        step,
                        node: t.task.clone(),
                        policy: t.chosen.clone(),
                        p,
                    });
                    traces.push((robots[i].id().to_string(), step, t));
                }
                log.extend(robots[i].take_log().into_iter().map(|m| format!("{} step {step}: {m}", robots[i].id())));
                let done = robots[i].is_done();
                let intention = robots[i].poll_intention();
                let id = robots[i].id().to_string();
                for j in (0..robots.len()).filter(|&j| j != i) {
                    if done {
                        robots[j].handle_peer_stopped(&id);
                    } else if let Some(int) = &intention {
                        if bus.send(step, i, j, int.clone()) {
                            messages += 1;
                        }
                    }
                }
            }
            if robots.iter().all(Robot::is_done) {
                makespan = step;
                break;
            }
            let (obs, evs) = world.step(&actions);
            events.extend(evs.into_iter().map(|ev| (step, ev)));
            observations = obs;
            for (i, r) in world.robots().iter().enumerate() {
                paths[i].push(r.at);
                batteries[i].push(r.battery.level);
            }
            makespan = step + 1;
            on_step(step + 1, &world);
        }
        let Outcome { success, goals } = outcome(scenario, &world, robots.iter().all(Robot::is_done));
        SimResult {
            success,
            makespan,
            violations: world.violations(),
            robots: scenario.robots.iter().map(|r| r.id.clone()).collect(),
            paths,
            batteries,
            goals,
            decisions,
            traces,
            messages,
            ticks,
            events,
            log,
        }
    }
}
