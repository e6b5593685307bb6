//! `World::step`: applies one action per robot, rejects (and counts) moves
//! into obstacles, off the grid, into a cell another robot ends in (vertex
//! conflict) or through each other (edge conflict), drains batteries, runs
//! the timeline, and observes each robot through noisy sensors drawn from a
//! seeded RNG. Deterministic for a seed; nothing teleports.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::map::{Map, Move};

/// A robot's battery.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Battery {
    /// Full charge.
    pub capacity: f64,
    /// Current charge.
    pub level: f64,
    /// Used per move (waiting uses nothing).
    pub drain_per_move: f64,
    /// At or below this the robot is low.
    pub low: f64,
    /// Gained per `Charge` step at the charger.
    pub charge_per_step: f64,
}

impl Battery {
    /// Whether the level is at or below the low threshold.
    pub fn is_low(&self) -> bool {
        self.level <= self.low
    }
}

/// Why a snapshot cannot be restored: it does not fit the world (another
/// map or team).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RestoreError(pub String);

/// A robot's body as the world sees it: its cell, battery, charger and what
/// it holds (the robot that decides is `robot::Robot`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Its id.
    pub id: String,
    /// Its cell.
    pub at: usize,
    /// Its battery.
    pub battery: Battery,
    /// Its charger's cell.
    pub charger: Option<usize>,
    /// The object it holds.
    pub holding: Option<String>,
    /// Waypoints still to visit.
    pub waypoints: Vec<usize>,
}

/// Where an object is.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Place {
    /// On a cell.
    Cell(usize),
    /// Held by robot i.
    Held(usize),
    /// Put onto the named object (the bottle on the plate).
    On(String),
}

/// An object that can be picked and placed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Object {
    /// Its name.
    pub name: String,
    /// Where it is.
    pub at: Place,
}

/// What a robot does in one step.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Action {
    /// Move (or wait).
    Move(Move),
    /// Pick up the named object on its cell.
    Pick(String),
    /// Put down the object it holds.
    Place,
    /// Put the object it holds onto the named object, which must be on its
    /// cell or a neighbouring one (lying there or held by a robot there).
    PlaceOn(String),
    /// Charge, at its charger.
    Charge,
}

/// A change to the world, on the timeline or on command.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// Block a cell.
    AddObstacle(usize),
    /// Free a cell.
    RemoveObstacle(usize),
    /// Set robot i's battery level.
    SetBattery(usize, f64),
    /// Add a waypoint for robot i.
    AddWaypoint(usize, usize),
    /// Move the named object to a cell.
    MoveObject(String, usize),
}

/// Why an action was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Violation {
    /// Off the grid.
    OffGrid,
    /// Into a blocked cell.
    Obstacle,
    /// Into a cell another robot ends the step in.
    Vertex,
    /// Through another robot (a swap).
    Edge,
    /// Pick, place or charge where it is not possible.
    Invalid,
}

/// What happened in a step.
#[derive(Clone, Debug, PartialEq)]
pub enum WorldEvent {
    /// An event was applied.
    Applied(Event),
    /// Robot i's action was rejected.
    Rejected(usize, Violation),
    /// Robot i's battery went low.
    BatteryLow(usize),
    /// Robot i reached a waypoint.
    Waypoint(usize, usize),
}

impl WorldEvent {
    /// The event in words, robots named by `robots` (their ids by index),
    /// places as `map` names them.
    pub fn describe(&self, robots: &[String], map: &Map) -> String {
        let id = |i: &usize| robots.get(*i).cloned().unwrap_or_else(|| format!("robot {i}"));
        let at = |p: &usize| map.name(*p);
        match self {
            WorldEvent::Applied(Event::AddObstacle(p)) => format!("obstacle added at {}", at(p)),
            WorldEvent::Applied(Event::RemoveObstacle(p)) => format!("obstacle removed from {}", at(p)),
            WorldEvent::Applied(Event::SetBattery(i, level)) => format!("{}'s battery set to {level}", id(i)),
            WorldEvent::Applied(Event::AddWaypoint(i, p)) => format!("waypoint {} added for {}", at(p), id(i)),
            WorldEvent::Applied(Event::MoveObject(name, p)) => format!("object {name} moved to {}", at(p)),
            WorldEvent::Rejected(i, v) => format!("{}'s action rejected: {v:?}", id(i)),
            WorldEvent::BatteryLow(i) => format!("{}'s battery is low", id(i)),
            WorldEvent::Waypoint(i, p) => format!("{} reached its waypoint {}", id(i), at(p)),
        }
    }
}

/// Sensor accuracies: the probability that a position is observed as it
/// is (else a random free neighbour is reported).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors {
    /// Own position (the paper: 0.9952).
    pub own: f64,
    /// Peers' positions (the paper: 0.904).
    pub peer: f64,
}

/// What one robot observes after a step.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The step.
    pub step: u64,
    /// Its own cell, through the own-position sensor.
    pub own: usize,
    /// Each other robot's cell (robot index order, itself left out),
    /// through the peer sensor.
    pub peers: Vec<(usize, usize)>,
    /// Cells blocked by events (the map's own walls are known).
    pub obstacles: Vec<usize>,
    /// Battery level.
    pub battery: f64,
    /// The object it holds.
    pub holding: Option<String>,
    /// Its remaining waypoints.
    pub waypoints: Vec<usize>,
    /// Where every object is (cameras: exact).
    pub objects: Vec<Object>,
    /// Each other robot's remaining waypoints (robot index order): tasks
    /// the world hands out are known to the whole team, which plans the
    /// detours together (the paper's l^1_r3(p35) in R1's C).
    pub peer_waypoints: Vec<(usize, Vec<usize>)>,
}

/// The state of a world between steps (see [`World::snapshot`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// The robots.
    pub robots: Vec<Body>,
    /// The objects.
    pub objects: Vec<Object>,
    /// Cells blocked by events.
    pub obstacles: Vec<usize>,
    /// Steps done.
    pub step: u64,
    /// Rejected actions so far.
    pub violations: u64,
}

/// The world.
#[derive(Clone, Debug)]
pub struct World {
    map: Map,
    robots: Vec<Body>,
    objects: Vec<Object>,
    obstacles: Vec<usize>,
    timeline: Vec<(u64, Event)>,
    sensors: Sensors,
    rng: ChaCha8Rng,
    step: u64,
    violations: u64,
}

impl World {
    /// A world with robots and objects on a grid; `timeline` events apply
    /// before the step with that number (step 1 is the first `step` call).
    pub fn new(
        map: Map,
        robots: Vec<Body>,
        objects: Vec<Object>,
        timeline: Vec<(u64, Event)>,
        sensors: Sensors,
        seed: u64,
    ) -> World {
        World {
            map,
            robots,
            objects,
            obstacles: Vec::new(),
            timeline,
            sensors,
            rng: ChaCha8Rng::seed_from_u64(seed),
            step: 0,
            violations: 0,
        }
    }

    /// The grid, with the obstacles events added.
    pub fn map(&self) -> &Map {
        &self.map
    }

    /// The robots.
    pub fn robots(&self) -> &[Body] {
        &self.robots
    }

    /// The objects.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    /// Cells blocked by events, in the order they appeared.
    pub fn obstacles(&self) -> &[usize] {
        &self.obstacles
    }

    /// Steps done.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Rejected actions so far.
    pub fn violations(&self) -> u64 {
        self.violations
    }

    /// What a restarted world needs to carry on where this one stands:
    /// robots, objects, obstacles, steps and violations.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            robots: self.robots.clone(),
            objects: self.objects.clone(),
            obstacles: self.obstacles.clone(),
            step: self.step,
            violations: self.violations,
        }
    }

    /// Carries on from `snapshot` (taken of a world built from the same
    /// grid): the sensor noise is reseeded from `seed` and the step, so a
    /// restarted world does not replay the draws of the one it replaces.
    pub fn restore(&mut self, snapshot: Snapshot, seed: u64) -> Result<(), RestoreError> {
        if snapshot.robots.len() != self.robots.len() {
            return Err(RestoreError(format!(
                "the snapshot has {} robots, the world {}",
                snapshot.robots.len(),
                self.robots.len()
            )));
        }
        let cells = self.map.cells();
        let n = snapshot.robots.len();
        let robot_cells = snapshot.robots.iter().flat_map(|r| std::iter::once(r.at).chain(r.waypoints.iter().copied()));
        let object_cells = snapshot.objects.iter().filter_map(|o| match o.at {
            Place::Cell(c) => Some(c),
            _ => None,
        });
        if let Some(c) = robot_cells.chain(object_cells).chain(snapshot.obstacles.iter().copied()).find(|&c| c >= cells)
        {
            return Err(RestoreError(format!("the snapshot names cell {c}, the map has {cells}")));
        }
        for o in &snapshot.objects {
            match &o.at {
                Place::Held(i) if *i >= n || snapshot.robots[*i].holding.as_deref() != Some(o.name.as_str()) => {
                    return Err(RestoreError(format!(
                        "the snapshot has {} held by robot {i}, which does not hold it",
                        o.name
                    )));
                }
                Place::On(t) if !snapshot.objects.iter().any(|x| x.name == *t) => {
                    return Err(RestoreError(format!("the snapshot has {} on {t}, which is not an object", o.name)));
                }
                _ => {}
            }
        }
        let holds_nothing_real =
            |r: &Body| r.holding.as_ref().is_some_and(|h| !snapshot.objects.iter().any(|o| o.name == *h));
        if let Some(r) = snapshot.robots.iter().find(|r| holds_nothing_real(r)) {
            return Err(RestoreError(format!("the snapshot has {} holding an object that does not exist", r.id)));
        }
        for &p in &self.obstacles {
            self.map.set_blocked(p, false);
        }
        for &p in &snapshot.obstacles {
            self.map.set_blocked(p, true);
        }
        self.robots = snapshot.robots;
        self.objects = snapshot.objects;
        self.obstacles = snapshot.obstacles;
        self.step = snapshot.step;
        self.violations = snapshot.violations;
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ snapshot.step.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        Ok(())
    }

    /// Applies an event now (a command), returning what it did.
    pub fn apply(&mut self, e: Event) -> Vec<WorldEvent> {
        let mut out = Vec::new();
        match &e {
            Event::AddObstacle(p) => {
                self.map.set_blocked(*p, true);
                if !self.obstacles.contains(p) {
                    self.obstacles.push(*p);
                }
            }
            Event::RemoveObstacle(p) => {
                self.map.set_blocked(*p, false);
                self.obstacles.retain(|q| q != p);
            }
            Event::SetBattery(i, level) => {
                if let Some(r) = self.robots.get_mut(*i) {
                    let was_low = r.battery.is_low();
                    r.battery.level = level.clamp(0.0, r.battery.capacity);
                    if r.battery.is_low() && !was_low {
                        out.push(WorldEvent::BatteryLow(*i));
                    }
                }
            }
            Event::AddWaypoint(i, p) => {
                if let Some(r) = self.robots.get_mut(*i) {
                    r.waypoints.push(*p);
                }
            }
            Event::MoveObject(name, p) => {
                if let Some(o) = self.objects.iter_mut().find(|o| &o.name == name) {
                    if let Place::Held(i) = o.at {
                        self.robots[i].holding = None;
                    }
                    o.at = Place::Cell(*p);
                }
            }
        }
        out.insert(0, WorldEvent::Applied(e));
        out
    }

    /// One step: the timeline's events for this step, then one action per
    /// robot (`None`: wait), then the observations.
    pub fn step(&mut self, actions: &[Option<Action>]) -> (Vec<Observation>, Vec<WorldEvent>) {
        self.step += 1;
        let mut events = Vec::new();
        let due: Vec<Event> = self.timeline.iter().filter(|(s, _)| *s == self.step).map(|(_, e)| e.clone()).collect();
        for e in due {
            events.extend(self.apply(e));
        }
        let n = self.robots.len();
        let from: Vec<usize> = self.robots.iter().map(|r| r.at).collect();
        let mut to = from.clone();
        let mut rejected: Vec<Option<Violation>> = vec![None; n];
        for i in 0..n {
            match actions.get(i).cloned().flatten() {
                Some(Action::Move(m)) => match self.map.step(from[i], m) {
                    None => rejected[i] = Some(Violation::OffGrid),
                    Some(q) if !self.map.is_free(q) => rejected[i] = Some(Violation::Obstacle),
                    Some(q) => to[i] = q,
                },
                Some(Action::Pick(name)) => {
                    let here = self.objects.iter().position(|o| o.name == name && o.at == Place::Cell(from[i]));
                    match (here, &self.robots[i].holding) {
                        (Some(k), None) => {
                            self.objects[k].at = Place::Held(i);
                            self.robots[i].holding = Some(name);
                        }
                        _ => rejected[i] = Some(Violation::Invalid),
                    }
                }
                Some(Action::Place) => match self.robots[i].holding.take() {
                    Some(name) => {
                        if let Some(o) = self.objects.iter_mut().find(|o| o.name == name) {
                            o.at = Place::Cell(from[i]);
                        }
                    }
                    None => rejected[i] = Some(Violation::Invalid),
                },
                Some(Action::PlaceOn(target)) => {
                    let reach = |c: usize| c == from[i] || self.map.neighbours(from[i]).any(|q| q == c);
                    let there = self.objects.iter().find(|o| o.name == target).and_then(|o| match &o.at {
                        Place::Cell(c) => Some(*c),
                        Place::Held(j) => Some(from[*j]),
                        Place::On(_) => None,
                    });
                    match (&self.robots[i].holding, there) {
                        (Some(name), Some(c)) if reach(c) && *name != target => {
                            let name = name.clone();
                            if let Some(o) = self.objects.iter_mut().find(|o| o.name == name) {
                                o.at = Place::On(target);
                            }
                            self.robots[i].holding = None;
                        }
                        _ => rejected[i] = Some(Violation::Invalid),
                    }
                }
                Some(Action::Charge) => {
                    let r = &mut self.robots[i];
                    if r.charger == Some(from[i]) {
                        r.battery.level = (r.battery.level + r.battery.charge_per_step).min(r.battery.capacity);
                    } else {
                        rejected[i] = Some(Violation::Invalid);
                    }
                }
                None => {}
            }
        }
        // Conflicts: revert movers until no two robots share a cell and no
        // two swap; a reverted robot can cause the next conflict.
        // Each round finds every mover in conflict given the current targets
        // and reverts them together.
        loop {
            let conflicts: Vec<(usize, Violation)> = (0..n)
                .filter(|&i| to[i] != from[i])
                .filter_map(|i| {
                    if (0..n).any(|j| j != i && to[j] == from[i] && from[j] == to[i]) {
                        Some((i, Violation::Edge))
                    } else if (0..n).any(|j| j != i && to[j] == to[i]) {
                        Some((i, Violation::Vertex))
                    } else {
                        None
                    }
                })
                .collect();
            if conflicts.is_empty() {
                break;
            }
            for (i, v) in conflicts {
                to[i] = from[i];
                rejected[i] = Some(v);
            }
        }
        for i in 0..n {
            if let Some(v) = rejected[i] {
                self.violations += 1;
                events.push(WorldEvent::Rejected(i, v));
            }
            let r = &mut self.robots[i];
            if to[i] != from[i] {
                let was_low = r.battery.is_low();
                r.battery.level = (r.battery.level - r.battery.drain_per_move).max(0.0);
                if r.battery.is_low() && !was_low {
                    events.push(WorldEvent::BatteryLow(i));
                }
                r.at = to[i];
                if let Some(name) = &r.holding {
                    if let Some(o) = self.objects.iter_mut().find(|o| &o.name == name) {
                        o.at = Place::Held(i);
                    }
                }
            }
            if let Some(k) = r.waypoints.iter().position(|&w| w == r.at) {
                r.waypoints.remove(k);
                events.push(WorldEvent::Waypoint(i, r.at));
            }
        }
        let observations = (0..n).map(|i| self.observe(i)).collect();
        (observations, events)
    }

    fn sense(&mut self, p: usize, accuracy: f64) -> usize {
        if self.rng.random::<f64>() < accuracy {
            return p;
        }
        let near: Vec<usize> = self.map.neighbours(p).collect();
        if near.is_empty() {
            p
        } else {
            near[self.rng.random_range(0..near.len())]
        }
    }

    /// What robot i observes now (draws from the sensor noise).
    pub fn observe(&mut self, i: usize) -> Observation {
        let own = self.sense(self.robots[i].at, self.sensors.own);
        let peers = (0..self.robots.len())
            .filter(|&j| j != i)
            .map(|j| {
                let at = self.robots[j].at;
                (j, self.sense(at, self.sensors.peer))
            })
            .collect();
        Observation { own, peers, ..self.observe_state(i) }
    }

    /// Robot i's observation without the position sensors (no draw): the
    /// cells are the true ones.
    pub fn observe_state(&self, i: usize) -> Observation {
        let r = &self.robots[i];
        Observation {
            step: self.step,
            own: r.at,
            peers: (0..self.robots.len()).filter(|&j| j != i).map(|j| (j, self.robots[j].at)).collect(),
            obstacles: self.obstacles.clone(),
            battery: r.battery.level,
            holding: r.holding.clone(),
            waypoints: r.waypoints.clone(),
            objects: self.objects.clone(),
            peer_waypoints: (0..self.robots.len())
                .filter(|&j| j != i)
                .map(|j| (j, self.robots[j].waypoints.clone()))
                .collect(),
        }
    }
}
