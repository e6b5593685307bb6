//! The world's side of a scenario's run: its timeline of events as they
//! fire, and the verdict on how the run ended. The world's state machine
//! (`iibt_swarm::world::Driver`) runs both, in `iibt sim` and in the world
//! daemon alike.

use serde::{Deserialize, Serialize};

use super::{Scenario, TaskKind, Trigger};
use crate::world::{Event, Observation, Place, World, WorldEvent};

/// The scenario's timeline (`[[events]]`) as it fires: an event "at step
/// s" happens once s world steps are done, before the robots decide at
/// step s (step 0 is the start), and is reported as step s; a "when" fires
/// once every robot it names stands on its cell. An obstacle whose cell a
/// robot stands on when it is due waits until the cell is free (a robot
/// that stays where it is never breaks a rule), and is reported at the
/// step it lands. The world's state machine (`iibt_swarm::world`) and the centralized
/// baseline (`coord::run_central`) run it.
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

/// How a run ended, as the world judges it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Verdict {
    /// Every tree done, the task done and no violation.
    pub success: bool,
    /// The goal each robot stands on, if any.
    pub goals: Vec<Option<usize>>,
}

/// Whether the scenario's task is done in `world` (navigation: every robot
/// on a different goal; manipulation: the first object on the second),
/// with `all_done` telling whether every robot's tree has finished.
pub fn verdict(scenario: &Scenario, world: &World, all_done: bool) -> Verdict {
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
    Verdict { success: all_done && reached && world.violations() == 0, goals }
}
