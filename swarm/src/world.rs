//! The world's side of the protocol without the network: `World::step`
//! and the scenario's timeline, stepped when every robot that is alive has
//! sent its action request for the step. `iibt sim` drives this machine in
//! process (`crate::sim`), the world daemon over Zenoh.
//!
//! A step `t` (the steps done so far): the timeline fires, each robot gets
//! its observation of `t`, the requests for `t` come in; once the alive
//! robots have all answered (a robot that is gone stays where it is), the
//! world steps, or the run ends when every tree is done or the scenario's
//! step limit is reached.

use std::collections::{BTreeMap, BTreeSet};

use iibt::scenario::Scenario;
use iibt::scenario::{refresh, verdict, Timeline, Verdict};
use iibt::world::{Action, Event, Observation, RestoreError, Snapshot, World, WorldEvent};
use iibt_proto::messages as wire;
use serde::{Deserialize, Serialize};

use crate::wire::{action_in, event_out, observation_out};

/// What the world daemon keeps on disk to carry on after a restart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Saved {
    /// The scenario's name and seed, checked on restore.
    pub scenario: String,
    /// Its seed.
    pub seed: u64,
    /// The world.
    pub world: Snapshot,
    /// What of the timeline fired.
    pub timeline: Timeline,
    /// The robots whose trees are done.
    pub done: Vec<String>,
    /// How the run ended, if it has.
    pub finished: Option<wire::Finished>,
    /// Steps taken while a robot of the team was gone (older states: 0).
    #[serde(default)]
    pub short: u64,
}

/// One world daemon's state.
pub struct Driver {
    scenario: Scenario,
    world: World,
    timeline: Timeline,
    ids: Vec<String>,
    observations: Vec<Observation>,
    /// The observations of the current step went out.
    published: bool,
    requests: BTreeMap<usize, Option<Action>>,
    alive: BTreeSet<String>,
    done: BTreeSet<String>,
    paused: bool,
    finished: Option<wire::Finished>,
    /// Steps taken while a robot of the team was gone: they do not count
    /// toward the scenario's step limit ([`OUTAGE_ALLOWANCE`]).
    short: u64,
    /// Every robot was alive once since the daemon started.
    started: bool,
    /// Requests dropped: late, for a robot it does not know, an unknown
    /// action.
    pub rejected_requests: u64,
    timing: Timing,
    /// When the current step's observations went out, and when they were
    /// last sent again (the caller's clock, milliseconds).
    began: u64,
    resent: u64,
    /// Paused at the last poll.
    was_paused: bool,
    /// Carried on from a saved state: when it stops waiting for every robot
    /// to be back (set at the first poll).
    rejoin_by: Option<u64>,
    resumed: bool,
}

/// The world's clock settings, milliseconds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timing {
    /// Shortest time between two steps (the scenario's `tick_ms`).
    pub period_ms: u64,
    /// How long to wait for an alive robot's action request before stepping
    /// without it.
    pub action_timeout_ms: u64,
    /// How often a step's observation is sent again to the robots that have
    /// not answered (a lost observation would cost the whole action
    /// timeout).
    pub resend_ms: u64,
    /// After carrying on from a saved state: how long to wait for every
    /// robot to be back before stepping without the missing ones.
    pub rejoin_timeout_ms: u64,
}

/// The scenario's step limit counts the steps the whole team could act: a
/// step taken while a robot is gone (its peers wait for it in place) does
/// not count, up to this many times the limit in all, so that a robot that
/// never comes back still ends the run.
pub const OUTAGE_ALLOWANCE: u64 = 4;

/// How long the world waits for an alive robot's request, unless told.
pub const DEFAULT_ACTION_TIMEOUT_MS: u64 = 3000;
/// How often it sends a step's observation again, unless told.
pub const DEFAULT_RESEND_MS: u64 = 1000;
/// How long a world carried on from its state waits for its robots, unless
/// told.
pub const DEFAULT_REJOIN_TIMEOUT_MS: u64 = 5000;

impl Timing {
    /// The daemon's defaults for a world stepping every `period_ms`.
    pub fn with_period(period_ms: u64) -> Timing {
        Timing {
            period_ms,
            action_timeout_ms: DEFAULT_ACTION_TIMEOUT_MS,
            resend_ms: DEFAULT_RESEND_MS,
            rejoin_timeout_ms: DEFAULT_REJOIN_TIMEOUT_MS,
        }
    }
}

/// One message to publish, in the order [`Driver::poll`] gives them.
#[derive(Clone, Debug, PartialEq)]
pub enum Transmit {
    /// On `world/obs/<id>`, for the robot of this index.
    Observation(usize, wire::Observation),
    /// On `world/event`.
    Event(wire::WorldEvent),
    /// On `world/step` (a step done, or the end of the run): the moment to
    /// save the state.
    Step(wire::Step),
}

/// What to publish as a step begins: each robot's observation (by id), and
/// what the timeline did.
pub type Begun = (Vec<(String, wire::Observation)>, Vec<wire::WorldEvent>);

/// What to publish after a step.
#[derive(Debug, Default)]
pub struct Stepped {
    /// On `world/event`.
    pub events: Vec<wire::WorldEvent>,
    /// On `world/step`.
    pub step: Option<wire::Step>,
}

/// Why a saved state cannot be carried on from.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SavedError {
    /// It is another scenario's or seed's.
    #[error("the saved state is of scenario {saved} seed {saved_seed}, not {scenario} seed {seed}")]
    OtherRun {
        /// The saved state's scenario.
        saved: String,
        /// Its seed.
        saved_seed: u64,
        /// This world's scenario.
        scenario: String,
        /// Its seed.
        seed: u64,
    },
    /// Its world does not fit this one.
    #[error(transparent)]
    World(#[from] RestoreError),
}

impl Driver {
    /// A world for `scenario`, from its start or from `saved`.
    pub fn new(scenario: Scenario, saved: Option<Saved>) -> Result<Driver, SavedError> {
        let mut world = scenario.world();
        let ids: Vec<String> = scenario.robots.iter().map(|r| r.id.clone()).collect();
        let mut timeline = Timeline::new(&scenario);
        let (mut done, mut finished, mut short) = (BTreeSet::new(), None, 0);
        let (resumed, tick_ms) = (saved.is_some(), scenario.tick_ms);
        if let Some(s) = saved {
            if s.scenario != scenario.name || s.seed != scenario.seed {
                return Err(SavedError::OtherRun {
                    saved: s.scenario,
                    saved_seed: s.seed,
                    scenario: scenario.name.clone(),
                    seed: scenario.seed,
                });
            }
            world.restore(s.world, scenario.seed)?;
            timeline = s.timeline;
            done = s.done.into_iter().filter(|d| ids.contains(d)).collect();
            finished = s.finished;
            short = s.short;
        }
        let observations = (0..ids.len()).map(|i| world.observe(i)).collect();
        Ok(Driver {
            scenario,
            world,
            timeline,
            ids,
            observations,
            published: false,
            requests: BTreeMap::new(),
            alive: BTreeSet::new(),
            done,
            paused: false,
            finished,
            short,
            started: false,
            rejected_requests: 0,
            timing: Timing::with_period(tick_ms),
            began: 0,
            resent: 0,
            was_paused: false,
            rejoin_by: None,
            resumed,
        })
    }

    /// Sets the clock settings (default: [`Timing::with_period`] of the
    /// scenario's `tick_ms`).
    pub fn set_timing(&mut self, timing: Timing) {
        self.timing = timing;
    }

    /// What to publish at `now` (the caller's clock, milliseconds), in
    /// order: the step it takes when every alive robot answered and the
    /// period is over, or when the action timeout leaves the silent ones
    /// standing; the next step's timeline events and observations; a
    /// step's observations again for the robots that have not answered.
    /// Call it after every input and at [`Driver::poll_timeout`].
    pub fn poll(&mut self, now: u64) -> Vec<Transmit> {
        let mut out = Vec::new();
        // a resumed step's timeouts count from the resume
        if self.was_paused && !self.paused {
            (self.began, self.resent) = (now, now);
        }
        self.was_paused = self.paused;
        if self.resumed && self.rejoin_by.is_none() {
            self.rejoin_by = Some(now.saturating_add(self.timing.rejoin_timeout_ms));
        }
        if self.is_starting() && self.rejoin_by.is_some_and(|at| now >= at) {
            tracing::warn!("world: {} did not come back; going on without them", self.missing().join(", "));
            self.start_anyway();
        }
        self.begin_at(now, &mut out);
        let stepped = if self.ready() && now >= self.began.saturating_add(self.timing.period_ms) {
            Some(self.advance())
        } else if self.awaiting() && now >= self.began.saturating_add(self.timing.action_timeout_ms) {
            tracing::warn!("world: no action from {} for step {}; they stay", self.missing().join(", "), self.tick());
            Some(self.advance())
        } else {
            if self.awaiting() && now >= self.resent.saturating_add(self.timing.resend_ms) {
                self.resent = now;
                for r in self.missing() {
                    if let Some(i) = self.ids.iter().position(|id| *id == r) {
                        out.extend(self.observation(i).map(|(_, o)| Transmit::Observation(i, o)));
                    }
                }
            }
            None
        };
        if let Some(s) = stepped {
            out.extend(s.events.into_iter().map(Transmit::Event));
            out.extend(s.step.map(Transmit::Step));
            self.begin_at(now, &mut out);
        }
        out
    }

    /// The step's timeline events and observations, if they are due.
    fn begin_at(&mut self, now: u64, out: &mut Vec<Transmit>) {
        if let Some((obs, events)) = self.begin() {
            (self.began, self.resent) = (now, now);
            out.extend(events.into_iter().map(Transmit::Event));
            out.extend(obs.into_iter().enumerate().map(|(i, (_, o))| Transmit::Observation(i, o)));
        }
    }

    /// When [`Driver::poll`] has something to do next without any input
    /// (the period, the action timeout, a resend, the rejoin timeout).
    pub fn poll_timeout(&self) -> Option<u64> {
        let t = &self.timing;
        let mut next: Vec<u64> = Vec::new();
        if self.ready() {
            next.push(self.began.saturating_add(t.period_ms));
        }
        if self.awaiting() {
            next.push(self.began.saturating_add(t.action_timeout_ms));
            next.push(self.resent.saturating_add(t.resend_ms));
        }
        if self.is_starting() {
            next.extend(self.rejoin_by);
        }
        next.into_iter().min()
    }

    /// The robots' ids, scenario order.
    pub fn ids(&self) -> &[String] {
        &self.ids
    }

    /// Steps done.
    pub fn tick(&self) -> u64 {
        self.world.steps()
    }

    /// What to keep on disk.
    pub fn saved(&self) -> Saved {
        Saved {
            scenario: self.scenario.name.clone(),
            seed: self.scenario.seed,
            world: self.world.snapshot(),
            timeline: self.timeline.clone(),
            done: self.done.iter().cloned().collect(),
            finished: self.finished.clone(),
            short: self.short,
        }
    }

    /// A robot's liveliness token appeared or vanished (ids outside the
    /// scenario are ignored). Returns the robot's index when it should be
    /// sent the current observation again (it joined mid-step).
    pub fn on_alive(&mut self, robot: &str, up: bool) -> Option<usize> {
        let i = self.ids.iter().position(|r| r == robot)?;
        if up {
            self.alive.insert(robot.to_string());
            if self.alive.len() == self.ids.len() {
                self.started = true;
            }
            (self.published && !self.requests.contains_key(&i)).then_some(i)
        } else {
            self.alive.remove(robot);
            None
        }
    }

    /// Lets the world go on without robots that never came back after a
    /// restart (the daemon's start timeout).
    pub fn start_anyway(&mut self) {
        self.started = true;
    }

    /// Whether it waits for robots to come up before the first step.
    pub fn is_starting(&self) -> bool {
        !self.started
    }

    /// The robots it waits for before stepping.
    pub fn missing(&self) -> Vec<String> {
        if !self.started {
            return self.ids.iter().filter(|r| !self.alive.contains(*r)).cloned().collect();
        }
        self.ids
            .iter()
            .enumerate()
            .filter(|(i, r)| self.alive.contains(*r) && !self.requests.contains_key(i))
            .map(|(_, r)| r.clone())
            .collect()
    }

    /// The observations of the current step, once per step, after the
    /// timeline's events that are due (`None` until the robots are up,
    /// while paused, after the end, or when they went out already).
    pub fn begin(&mut self) -> Option<Begun> {
        if self.published || !self.started || self.paused || self.finished.is_some() {
            return None;
        }
        let t = self.world.steps();
        let mut log = Vec::new();
        let fired = self.timeline.fire(&self.scenario, &mut self.world, t, &mut log);
        if !fired.is_empty() {
            refresh(&self.world, &mut self.observations);
        }
        self.published = true;
        let events = fired.iter().map(|e| self.event(t, e)).collect();
        Some((self.observations_out(), events))
    }

    /// Robot `i`'s current observation, for the wire.
    pub fn observation(&self, i: usize) -> Option<(String, wire::Observation)> {
        Some((self.ids.get(i)?.clone(), observation_out(self.observations.get(i)?, &self.ids)))
    }

    fn observations_out(&self) -> Vec<(String, wire::Observation)> {
        (0..self.ids.len()).filter_map(|i| self.observation(i)).collect()
    }

    fn event(&self, tick: u64, e: &WorldEvent) -> wire::WorldEvent {
        event_out(e, tick, &self.ids, self.world.map())
    }

    /// A robot's request; a late one, or one that does not fit, is
    /// dropped (counted).
    pub fn on_request(&mut self, r: wire::ActionRequest) {
        let Some(i) = self.ids.iter().position(|id| *id == r.robot) else {
            self.rejected_requests += 1;
            return;
        };
        if r.tick != self.world.steps() || !self.published {
            // a late answer to a step already done, or the resend of a
            // robot whose world restarted: the current step is asked again
            if r.tick > self.world.steps() {
                self.rejected_requests += 1;
            }
            return;
        }
        let action = match r.action.map(action_in).transpose() {
            Ok(a) => a,
            Err(e) => {
                tracing::warn!("world: {}'s request dropped: {e}", r.robot);
                self.rejected_requests += 1;
                return;
            }
        };
        if r.done {
            self.done.insert(r.robot.clone());
        } else {
            self.done.remove(&r.robot);
        }
        self.requests.insert(i, action);
    }

    /// Whether a command paused the steps.
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// Whether every robot that is alive has answered the current step.
    pub fn ready(&self) -> bool {
        self.stepping() && self.missing().is_empty()
    }

    /// Whether the step's observations went out and some alive robot has
    /// not answered yet.
    pub fn awaiting(&self) -> bool {
        self.stepping() && !self.missing().is_empty()
    }

    fn stepping(&self) -> bool {
        self.published && self.started && !self.paused && self.finished.is_none()
    }

    /// Steps (call when [`Driver::ready`], or when the robots that did not
    /// answer are to be left standing), or ends the run.
    pub fn advance(&mut self) -> Stepped {
        if !self.stepping() {
            return Stepped::default();
        }
        let t = self.world.steps();
        let n = self.ids.len();
        if self.done.len() == n {
            return self.finish(t, true);
        }
        let actions: Vec<Option<Action>> = (0..n).map(|i| self.requests.get(&i).cloned().flatten()).collect();
        if self.ids.iter().any(|id| !self.alive.contains(id)) {
            self.short += 1;
        }
        let (obs, evs) = self.world.step(&actions);
        self.observations = obs;
        self.requests.clear();
        self.published = false;
        // a refused request is of the step it asked for; a waypoint reached
        // or a battery run low by the move is of the step it ends in, where
        // the robot's path puts it on that cell
        let after = self.world.steps();
        let mut events: Vec<wire::WorldEvent> = evs
            .iter()
            .map(|e| match e {
                WorldEvent::Waypoint(..) | WorldEvent::BatteryLow(_) => self.event(after, e),
                _ => self.event(t, e),
            })
            .collect();
        let steps = self.world.steps();
        let limit = self.scenario.max_steps;
        if steps - self.short.min(steps) >= limit || steps >= limit.saturating_mul(OUTAGE_ALLOWANCE) {
            if self.short > 0 {
                tracing::warn!(
                    "world: the step limit ({limit}) is reached after {steps} steps, {} of them with a robot gone",
                    self.short
                );
            }
            let end = self.finish(self.world.steps(), false);
            events.extend(end.events);
            return Stepped { events, step: end.step };
        }
        Stepped { events, step: Some(self.step_message()) }
    }

    fn finish(&mut self, makespan: u64, all_done: bool) -> Stepped {
        let Verdict { success, .. } = verdict(&self.scenario, &self.world, all_done);
        let f = wire::Finished { success, makespan };
        self.finished = Some(f);
        Stepped { events: Vec::new(), step: Some(self.step_message()) }
    }

    fn step_message(&self) -> wire::Step {
        wire::Step {
            tick: self.world.steps(),
            robots: self.world.robots().iter().map(|r| (r.id.clone(), r.at as u32, r.battery.level)).collect(),
            violations: self.world.violations(),
            finished: self.finished.clone(),
        }
    }

    /// A command from `world/cmd`; what it did (the command's own event
    /// first), or why not.
    pub fn on_command(&mut self, c: wire::Command) -> Result<Vec<wire::WorldEvent>, String> {
        let t = self.world.steps();
        let cells = self.scenario.map.cells();
        let cell = |p: u32| -> Result<usize, String> {
            let p = p as usize;
            if p < cells {
                Ok(p)
            } else {
                Err(format!("cell p{p} is not on the map of {cells} cells"))
            }
        };
        let robot = |id: &str| -> Result<usize, String> {
            self.ids.iter().position(|r| r == id).ok_or_else(|| format!("no robot {id:?} in this swarm"))
        };
        let event = match &c {
            wire::Command::Pause | wire::Command::Resume => {
                self.paused = matches!(c, wire::Command::Pause);
                let (text, kind) = if self.paused {
                    ("paused", wire::EventKind::Paused)
                } else {
                    ("resumed", wire::EventKind::Resumed)
                };
                return Ok(vec![wire::WorldEvent { tick: t, text: text.into(), kind }]);
            }
            wire::Command::AddObstacle(p) => {
                let p = cell(*p)?;
                if self.world.robots().iter().any(|r| r.at == p) {
                    return Err(format!("a robot stands on p{p}"));
                }
                if !self.scenario.map.is_free(p) {
                    return Err(format!("p{p} is a wall of the map"));
                }
                Event::AddObstacle(p)
            }
            wire::Command::RemoveObstacle(p) => {
                let p = cell(*p)?;
                if !self.world.obstacles().contains(&p) {
                    return Err(format!("no obstacle was added at p{p}"));
                }
                Event::RemoveObstacle(p)
            }
            wire::Command::SetBattery { robot: id, level } => {
                let i = robot(id)?;
                let capacity = self.world.robots()[i].battery.capacity;
                if !level.is_finite() || *level < 0.0 || *level > capacity {
                    return Err(format!("battery level {level}: expected 0 to {capacity} ({id}'s capacity)"));
                }
                Event::SetBattery(i, *level)
            }
            wire::Command::AddWaypoint { robot: id, cell: p } => {
                let p = cell(*p)?;
                if !self.world.map().is_free(p) {
                    return Err(format!("p{p} is not free"));
                }
                Event::AddWaypoint(robot(id)?, p)
            }
        };
        let happened = self.world.apply(event);
        refresh(&self.world, &mut self.observations);
        Ok(happened.iter().map(|e| self.event(t, e)).collect())
    }

    /// The reply of `world/state`; `dropped` what the loop dropped (the
    /// driver adds the requests it refused as not fitting).
    pub fn state(&self, dropped: &wire::Dropped) -> wire::WorldState {
        let g = self.world.map();
        let rows = g.to_rows();
        wire::WorldState {
            scenario: self.scenario.name.clone(),
            tick: self.world.steps(),
            width: g.width() as u32,
            height: g.height() as u32,
            rows,
            robots: self.world.robots().iter().map(|r| (r.id.clone(), r.at as u32, r.battery.level)).collect(),
            goals: self.scenario.goals.iter().map(|&g| g as u32).collect(),
            violations: self.world.violations(),
            paused: self.paused,
            alive: self.alive.iter().cloned().collect(),
            done: self.done.iter().cloned().collect(),
            finished: self.finished.clone(),
            dropped: wire::Dropped { mismatched: dropped.mismatched + self.rejected_requests, ..dropped.clone() },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn factory() -> Scenario {
        crate::scenarios::load("factory.toml").0
    }

    fn request(robot: &str, tick: u64, action: Option<wire::Action>) -> wire::ActionRequest {
        wire::ActionRequest { robot: robot.into(), tick, action, done: false }
    }

    #[test]
    fn it_steps_once_every_alive_robot_answered_and_leaves_the_dead_standing() {
        let mut w = Driver::new(factory(), None).unwrap();
        assert!(w.begin().is_none(), "nobody is up yet");
        for r in ["r1", "r2", "r3"] {
            assert_eq!(w.on_alive(r, true), None);
        }
        let (obs, _) = w.begin().unwrap();
        assert_eq!(obs.len(), 3);
        w.on_request(request("r1", 0, Some(wire::Action::Move("right".into()))));
        assert!(!w.ready());
        assert_eq!(w.missing(), vec!["r2".to_string(), "r3".to_string()]);
        w.on_request(request("r2", 0, None));
        // r3 is gone: the world does not wait for it
        w.on_alive("r3", false);
        assert!(w.ready());
        let step = w.advance().step.unwrap();
        assert_eq!(step.tick, 1);
        assert_eq!(step.robots[0].1, 3, "r1 moved right");
        assert_eq!(step.robots[2].1, 45, "r3 stayed");
        // a late request for step 0 is dropped; r3 back mid-step gets its observation again
        w.on_request(request("r1", 0, None));
        assert!(w.begin().is_some());
        assert_eq!(w.on_alive("r3", true), Some(2));
    }

    #[test]
    fn poll_steps_on_the_callers_clock_after_the_period_or_the_action_timeout() {
        let mut w = Driver::new(factory(), None).unwrap();
        w.set_timing(Timing { period_ms: 100, action_timeout_ms: 1000, resend_ms: 300, rejoin_timeout_ms: 5000 });
        assert!(w.poll(0).is_empty(), "nobody is up yet");
        assert_eq!(w.poll_timeout(), None);
        for r in ["r1", "r2", "r3"] {
            w.on_alive(r, true);
        }
        let begun = w.poll(10);
        let observed: Vec<usize> =
            begun.iter().filter_map(|t| if let Transmit::Observation(i, _) = t { Some(*i) } else { None }).collect();
        assert_eq!(observed, [0, 1, 2]);
        // waiting for answers: the resend comes before the action timeout
        assert_eq!(w.poll_timeout(), Some(310));
        let again = w.poll(310);
        assert_eq!(again.len(), 3, "every robot's observation again: {again:?}");
        assert_eq!(w.poll_timeout(), Some(610));
        for r in ["r1", "r2", "r3"] {
            w.on_request(request(r, 0, None));
        }
        // everyone answered: the step waits for the period, from the
        // observations' time
        assert_eq!(w.poll_timeout(), Some(110));
        assert!(w.poll(50).is_empty(), "the period is not over");
        let stepped = w.poll(110);
        assert!(matches!(stepped.first(), Some(Transmit::Step(s)) if s.tick == 1), "{stepped:?}");
        assert!(
            stepped.iter().any(|t| matches!(t, Transmit::Observation(0, o) if o.tick == 1)),
            "the next step begins"
        );
        // r3 does not answer: the action timeout leaves it standing
        w.on_request(request("r1", 1, None));
        w.on_request(request("r2", 1, None));
        assert_eq!(w.poll_timeout(), Some(410), "a resend first");
        w.poll(410);
        w.poll(710);
        assert_eq!(w.poll_timeout(), Some(1010));
        let late = w.poll(1110);
        assert!(matches!(late.first(), Some(Transmit::Step(s)) if s.tick == 2), "{late:?}");
    }

    #[test]
    fn a_world_carried_on_waits_for_its_robots_until_the_rejoin_timeout() {
        let mut w = Driver::new(factory(), None).unwrap();
        let saved = w.saved();
        w = Driver::new(factory(), Some(saved)).unwrap();
        w.set_timing(Timing { period_ms: 100, action_timeout_ms: 1000, resend_ms: 300, rejoin_timeout_ms: 500 });
        w.on_alive("r1", true);
        assert!(w.poll(1000).is_empty(), "r2 and r3 are not back");
        assert_eq!(w.poll_timeout(), Some(1500));
        let begun = w.poll(1500);
        assert_eq!(begun.iter().filter(|t| matches!(t, Transmit::Observation(..))).count(), 3, "going on without them");
    }

    #[test]
    fn commands_are_checked_and_pause_stops_the_steps() {
        let mut w = Driver::new(factory(), None).unwrap();
        assert!(w.on_command(wire::Command::AddObstacle(2)).unwrap_err().contains("a robot stands on p2"));
        assert!(w.on_command(wire::Command::AddObstacle(49)).unwrap_err().contains("not on the map"));
        assert!(w.on_command(wire::Command::RemoveObstacle(5)).unwrap_err().contains("no obstacle"));
        let e = w.on_command(wire::Command::SetBattery { robot: "r9".into(), level: 1.0 });
        assert!(e.unwrap_err().contains("no robot \"r9\""));
        let e = w.on_command(wire::Command::SetBattery { robot: "r2".into(), level: 1000.0 });
        assert_eq!(e.unwrap_err(), "battery level 1000: expected 0 to 100 (r2's capacity)");
        let ok = w.on_command(wire::Command::AddObstacle(48)).unwrap();
        assert_eq!(ok[0].text, "obstacle added at p48");
        let low = w.on_command(wire::Command::SetBattery { robot: "r2".into(), level: 5.0 }).unwrap();
        assert_eq!(
            low.iter().map(|e| e.text.as_str()).collect::<Vec<_>>(),
            ["r2's battery set to 5", "r2's battery is low"]
        );
        assert!(w.state(&wire::Dropped::default()).rows[6].ends_with('@'));
        w.on_command(wire::Command::Pause).unwrap();
        for r in ["r1", "r2", "r3"] {
            w.on_alive(r, true);
        }
        assert!(w.begin().is_none(), "paused");
        assert!(!w.awaiting() && !w.ready(), "a paused world waits for nobody");
        assert!(w.advance().step.is_none());
        w.on_command(wire::Command::Resume).unwrap();
        assert!(w.begin().is_some());
        assert!(w.awaiting());
        // paused mid-step: it neither waits for the missing nor steps
        w.on_command(wire::Command::Pause).unwrap();
        assert!(!w.awaiting() && w.advance().step.is_none());
    }

    #[test]
    fn a_restarted_world_carries_on_from_what_it_saved() {
        let mut w = Driver::new(factory(), None).unwrap();
        for r in ["r1", "r2", "r3"] {
            w.on_alive(r, true);
        }
        w.begin();
        for r in ["r1", "r2", "r3"] {
            w.on_request(request(r, 0, Some(wire::Action::Move("up".into()))));
        }
        w.advance();
        let saved: Saved = serde_json::from_str(&serde_json::to_string(&w.saved()).unwrap()).unwrap();
        let again = Driver::new(factory(), Some(saved.clone())).unwrap();
        assert_eq!(again.tick(), 1);
        assert_eq!(again.state(&wire::Dropped::default()).robots, w.state(&wire::Dropped::default()).robots);
        let mut off = saved.clone();
        off.world.robots[0].at = 4900;
        let Err(e) = Driver::new(factory(), Some(off)) else { panic!("a cell off the map was taken") };
        assert!(matches!(e, SavedError::World(_)) && e.to_string().contains("cell 4900"), "{e}");
        let mut other = factory();
        other.seed = 9;
        let Err(e) = Driver::new(other, Some(saved)) else { panic!("another seed's state was taken") };
        assert!(matches!(e, SavedError::OtherRun { saved_seed: 1, .. }), "{e}");
    }
}
