//! The coordination benchmark behind `iibt bench coord`: random instances
//! on a map (robots, goals, an obstacle injected mid-run on a robot's way,
//! a battery drop), run by the IIBT trees, the traditional trees (both in
//! the simulator, `iibt_swarm::sim`) and a
//! centralized controller that sees the true state: Kuhn-Munkres goal
//! assignment plus prioritized space-time A* with waits so that all arrive
//! together, replanned whenever the world changes (an obstacle, a robot
//! that must charge first). Deterministic for a seed.

use std::collections::VecDeque;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::infer::Efe;
use crate::plan::{centralized_with, shortest_path, Detour};
use crate::scenario::{Bus, RobotSpec, Scenario, TaskKind, Trees, Trigger};
use crate::world::{Action, Battery, Event, Map, Move, Sensors, World, WorldEvent};

/// The step at which the obstacle appears (after two moves, before the
/// robots decide at step 2).
pub const OBSTACLE_STEP: u64 = 2;
/// The step at which one robot's battery drops below its threshold.
pub const BATTERY_STEP: u64 = 5;

/// How one run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Score {
    /// Every robot on a different goal, every tree done (or the plan
    /// complete), no violation, within the step limit.
    pub success: bool,
    /// Steps until done (or the limit).
    pub makespan: u64,
    /// Rejected actions.
    pub violations: u64,
}

/// The free cells connected to the most others.
fn largest_component(grid: &Map) -> Vec<usize> {
    let mut seen = vec![false; grid.cells()];
    let mut best = Vec::new();
    for s in 0..grid.cells() {
        if seen[s] || !grid.is_free(s) {
            continue;
        }
        let mut part = vec![s];
        let mut queue = VecDeque::from([s]);
        seen[s] = true;
        while let Some(p) = queue.pop_front() {
            for q in grid.neighbours(p) {
                if !seen[q] {
                    seen[q] = true;
                    part.push(q);
                    queue.push_back(q);
                }
            }
        }
        if part.len() > best.len() {
            best = part;
        }
    }
    best
}

/// Whether every cell of `cells` reaches every other on `grid` (one
/// search from the first: the map's moves go both ways).
fn connected(grid: &Map, cells: &[usize]) -> bool {
    let Some(&first) = cells.first() else { return true };
    let d = crate::plan::distances(grid, &[first]);
    cells.iter().all(|&c| c == first || d.get(c).is_some_and(|&x| x != u32::MAX))
}

/// The most places on a shortest way from a start to a goal (both ends
/// counted, as `shortest_path` gives them), 1 where none: one search from
/// each goal, not one per start and goal (a million searches of a
/// warehouse for 1000 robots).
fn longest_way(grid: &Map, starts: &[usize], goals: &[usize]) -> u64 {
    goals
        .iter()
        .flat_map(|&g| {
            let d = crate::plan::distances(grid, &[g]);
            starts.iter().filter_map(move |&s| d.get(s).copied().filter(|&x| x != u32::MAX)).collect::<Vec<_>>()
        })
        .map(|x| u64::from(x) + 1)
        .max()
        .unwrap_or(1)
}

/// What happens during an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Events {
    /// The obstacle and the battery drop.
    All,
    /// The obstacle only.
    Obstacle,
    /// Nothing: coordination alone.
    None,
}

/// A random instance: `robots` robots and as many goals on distinct free
/// cells of the largest connected part of `grid`; every robot's charger
/// is its start; at step [`OBSTACLE_STEP`] an obstacle appears on the
/// middle of robot 0's shortest path to its nearest goal (when that keeps
/// the cells connected); at step [`BATTERY_STEP`] the last robot's
/// battery drops below its threshold. `None` when the map is too small.
/// The same seed gives the same robots and goals whatever `events` is.
pub fn instance(name: &str, grid: &Map, robots: usize, seed: u64, events_kind: Events) -> Option<Scenario> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut free = largest_component(grid);
    if free.len() < 2 * robots + 1 || robots == 0 {
        return None;
    }
    // a partial Fisher-Yates shuffle: the first 2 * robots cells
    for i in 0..2 * robots {
        let j = rng.random_range(i..free.len());
        free.swap(i, j);
    }
    let starts = free[..robots].to_vec();
    let goals = free[robots..2 * robots].to_vec();
    let mut events = Vec::new();
    let nearest = goals
        .iter()
        .filter_map(|&g| shortest_path(grid, starts[0], g))
        .min_by_key(Vec::len)
        .filter(|_| events_kind != Events::None);
    if let Some(path) = nearest.filter(|p| p.len() > 4) {
        let cell = path[path.len() / 2];
        let mut blocked = grid.clone();
        blocked.set_blocked(cell, true);
        let ends: Vec<usize> = starts.iter().chain(&goals).copied().collect();
        if !ends.contains(&cell) && connected(&blocked, &ends) {
            events.push((Trigger::AtStep(OBSTACLE_STEP), Event::AddObstacle(cell)));
        }
    }
    if events_kind == Events::All {
        events.push((Trigger::AtStep(BATTERY_STEP), Event::SetBattery(robots - 1, 15.0)));
    }
    let longest = longest_way(grid, &starts, &goals);
    let battery = fitted_battery(longest);
    Some(Scenario {
        name: format!("{name} {robots} robots seed {seed}"),
        description: String::new(),
        seed,
        max_steps: 3 * longest + 60,
        tick_ms: 100,
        map: grid.clone(),
        sensors: Sensors { own: 0.9952, peer: 0.904 },
        goals,
        robots: (0..robots)
            .map(|i| RobotSpec {
                id: format!("r{:02}", i + 1),
                start: starts[i],
                charger: Some(starts[i]),
                battery: battery.clone(),
                waypoints: Vec::new(),
            })
            .collect(),
        objects: Vec::new(),
        events,
        k: 1,
        max_delay: 0,
        horizon: None,
        interact: crate::scenario::DEFAULT_INTERACT,
        team_plan: true,
        gamma: 1.0,
        efe: Efe::Standard,
        task: TaskKind::Navigation,
        arrival: crate::scenario::navigation::Arrival::Any,
        trees: Trees::default(),
        bus: Bus { delay_steps: 0, drop: 0.0, partitions: Vec::new() },
    })
}

/// The robots' battery on a map whose longest way between a start and a
/// goal is `longest` cells: capacity 100, low at 20, 25 a step at the
/// charger (section 6.1's numbers), and one unit a move unless the longest
/// way is more than 40 moves, then less, so that a full battery goes the
/// longest way twice before it is low. A benchmark of coordination
/// otherwise measures round trips to the charger on long-way maps (a
/// maze's ways run to 90 moves and more), which every method then makes.
fn fitted_battery(longest: u64) -> Battery {
    let (capacity, low) = (100.0, 20.0);
    let moves = longest.saturating_sub(1).max(1) as f64;
    let drain_per_move = ((capacity - low) / (2.0 * moves)).min(1.0);
    Battery { capacity, level: capacity, drain_per_move, low, charge_per_step: 25.0 }
}

/// Runs the instance with the centralized controller: a robot whose
/// battery drops (the scenario's event, or low on the way) goes to its
/// charger first, as the trees' battery branch sends it.
pub fn run_central(s: &Scenario) -> Score {
    let n = s.robots.len();
    let mut world = s.world();
    let mut charging = vec![false; n];
    let horizon = s.max_steps as usize;
    let plan = |world: &World, charging: &[bool]| {
        let starts: Vec<usize> = world.robots().iter().map(|r| r.at).collect();
        let detours: Vec<Detour> = world
            .robots()
            .iter()
            .zip(charging)
            .map(|(r, &c)| {
                let charger = r.charger.filter(|_| c)?;
                let way = shortest_path(world.map(), r.at, charger)?.len() - 1;
                let b = &r.battery;
                let arriving = (b.level - b.drain_per_move * way as f64).max(0.0);
                let hold = ((b.capacity - arriving) / b.charge_per_step).ceil().max(0.0) as usize;
                Some((charger, hold))
            })
            .collect();
        centralized_with(world.map(), &starts, &s.goals, &detours, horizon)
    };
    let mut current = plan(&world, &charging);
    let mut t = 0;
    // the timeline the trees' runs see (an obstacle on a robot waits)
    let mut timeline = crate::scenario::Timeline::new(s);
    let mut record = Vec::new();
    let mut low_on_the_way = false;
    for step in 0..s.max_steps {
        let fired = timeline.fire(s, &mut world, step, &mut record);
        for ev in &fired {
            if let WorldEvent::BatteryLow(i) = ev {
                charging[*i] = true;
            }
        }
        if !fired.is_empty() || low_on_the_way {
            current = plan(&world, &charging);
            t = 0;
        }
        let Some(p) = &current else { break };
        if t >= p.makespan {
            let violations = world.violations();
            return Score { success: violations == 0, makespan: step, violations };
        }
        let actions: Vec<Option<Action>> = (0..n)
            .map(|i| {
                let (from, to) = (p.paths[i][t], p.paths[i][t + 1]);
                let r = &world.robots()[i];
                if from == to && charging[i] && r.charger == Some(from) {
                    Some(Action::Charge)
                } else {
                    Some(Action::Move(world.map().move_between(from, to).unwrap_or(Move::Wait)))
                }
            })
            .collect();
        let (_, happened) = world.step(&actions);
        low_on_the_way = false;
        for ev in &happened {
            if let WorldEvent::BatteryLow(i) = ev {
                charging[*i] = true;
                low_on_the_way = true;
            }
        }
        for (i, r) in world.robots().iter().enumerate() {
            if charging[i] && r.battery.level >= r.battery.capacity {
                charging[i] = false;
            }
        }
        t += 1;
    }
    Score { success: false, makespan: s.max_steps, violations: world.violations() }
}

/// Runs the instance with PIBT (`plan::Pibt`), centralized and seeing the
/// true state, as the centralized controller does: goals assigned once by
/// Kuhn-Munkres on the distances, one step planned at a time; an obstacle
/// makes it measure the map again, a robot whose battery drops (the
/// scenario's event, or low on the way) heads for its charger, charges to
/// full and heads back for its goal.
pub fn run_pibt(s: &Scenario) -> Score {
    let n = s.robots.len();
    let mut world = s.world();
    let starts: Vec<usize> = s.robots.iter().map(|r| r.start).collect();
    let Some(goals) = assign(world.map(), &starts, &s.goals) else {
        return Score { success: false, makespan: s.max_steps, violations: 0 };
    };
    let mut pibt = crate::plan::Pibt::new(world.map(), goals.clone());
    let mut charging = vec![false; n];
    let mut timeline = crate::scenario::Timeline::new(s);
    let mut record = Vec::new();
    let mut low_on_the_way = Vec::new();
    for step in 0..s.max_steps {
        let fired = timeline.fire(s, &mut world, step, &mut record);
        if fired.iter().any(|e| matches!(e, WorldEvent::Applied(Event::AddObstacle(_) | Event::RemoveObstacle(_)))) {
            pibt.remap(world.map());
        }
        for ev in fired.iter().chain(&low_on_the_way) {
            if let WorldEvent::BatteryLow(i) = ev {
                if let Some(c) = world.robots()[*i].charger {
                    charging[*i] = true;
                    pibt.retarget(world.map(), *i, c);
                }
            }
        }
        let at: Vec<usize> = world.robots().iter().map(|r| r.at).collect();
        if (0..n).all(|i| !charging[i] && at[i] == goals[i]) {
            let violations = world.violations();
            return Score { success: violations == 0, makespan: step, violations };
        }
        let next = pibt.step(world.map(), &at);
        let actions: Vec<Option<Action>> = (0..n)
            .map(|i| {
                let r = &world.robots()[i];
                if charging[i] && r.charger == Some(at[i]) && next[i] == at[i] {
                    Some(Action::Charge)
                } else {
                    Some(Action::Move(world.map().move_between(at[i], next[i]).unwrap_or(Move::Wait)))
                }
            })
            .collect();
        low_on_the_way = world.step(&actions).1;
        for i in 0..n {
            let b = &world.robots()[i].battery;
            if charging[i] && b.level >= b.capacity {
                charging[i] = false;
                pibt.retarget(world.map(), i, goals[i]);
            }
        }
    }
    Score { success: false, makespan: s.max_steps, violations: world.violations() }
}

/// Each robot's goal: Kuhn-Munkres on the path lengths (the sum of
/// distances, least; one breadth-first search per goal); `None` when some
/// robot reaches no goal.
fn assign(grid: &Map, starts: &[usize], goals: &[usize]) -> Option<Vec<usize>> {
    let big = 1_000_000i64;
    let from_goal: Vec<Vec<u32>> = goals.iter().map(|&g| crate::plan::distances(grid, &[g])).collect();
    let rows: Vec<Vec<i64>> = starts
        .iter()
        .map(|&s| from_goal.iter().map(|d| if d[s] == u32::MAX { big } else { i64::from(d[s]) }).collect())
        .collect();
    let a = crate::plan::assign_min_sum(&rows, big)?;
    Some(a.iter().map(|&g| goals[g]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{generate, MapStyle};

    #[test]
    fn the_longest_way_is_the_longest_shortest_path() {
        let g = generate(16, 16, MapStyle::Random(0.2), 5);
        let free: Vec<usize> = largest_component(&g);
        let (starts, goals) = (&free[..6], &free[free.len() - 5..]);
        let grid = &g;
        let by_paths = starts
            .iter()
            .flat_map(|&s| goals.iter().filter_map(move |&t| shortest_path(grid, s, t)))
            .map(|p| p.len() as u64)
            .max()
            .unwrap();
        assert_eq!(longest_way(&g, starts, goals), by_paths);
        assert!(connected(&g, &free[..10]));
    }

    #[test]
    fn instances_are_seeded_and_the_centralized_controller_solves_them() {
        let g = generate(16, 16, MapStyle::Random(0.1), 3);
        let a = instance("random-16-16", &g, 4, 7, Events::All).unwrap();
        let b = instance("random-16-16", &g, 4, 7, Events::All).unwrap();
        assert_eq!(a.goals, b.goals);
        assert_eq!(a.robots, b.robots);
        assert!(a.events.iter().any(|(_, e)| matches!(e, Event::SetBattery(3, _))));
        let o = run_central(&a);
        assert!(o.success, "{o:?}");
        let p = run_pibt(&a);
        assert!(p.success && p.violations == 0, "PIBT: {p:?}");
        assert_eq!(o.violations, 0);
        // the robot that charges goes home first: longer than the plain plan
        let starts: Vec<usize> = a.robots.iter().map(|r| r.start).collect();
        let plain = crate::plan::centralized(&g, &starts, &a.goals, 200).unwrap();
        assert!(o.makespan as usize >= plain.makespan, "{} vs {}", o.makespan, plain.makespan);
        assert!(instance("tiny", &Map::empty(2, 2), 3, 0, Events::All).is_none());
        let quiet = instance("random-16-16", &g, 4, 7, Events::None).unwrap();
        assert!(quiet.events.is_empty());
        assert_eq!(quiet.goals, a.goals, "the same robots and goals");
    }

    #[test]
    fn a_battery_low_on_the_way_sends_every_method_to_the_charger() {
        let g = generate(16, 16, MapStyle::Random(0.1), 3);
        let mut a = instance("random-16-16", &g, 4, 7, Events::None).unwrap();
        let starts: Vec<usize> = a.robots.iter().map(|r| r.start).collect();
        let goals = assign(&g, &starts, &a.goals).unwrap();
        let way = |i: usize| shortest_path(&g, starts[i], goals[i]).unwrap().len() - 1;
        // the robot with the longest way is low after its first move: one
        // move back, 4 steps of charging (19.5 + 4 x 25 fills 100), off again
        let far = (0..starts.len()).max_by_key(|&i| way(i)).unwrap();
        a.robots[far].battery.level = 20.5;
        let least = (6 + way(far)) as u64;
        let plain = instance("random-16-16", &g, 4, 7, Events::None).unwrap();
        let quiet = (run_central(&plain), run_pibt(&plain));
        assert!(quiet.0.makespan.max(quiet.1.makespan) < least, "the test needs a charge to show: {quiet:?}");
        let o = run_central(&a);
        assert!(o.success && o.makespan >= least, "{o:?}, at least {least}");
        let p = run_pibt(&a);
        assert!(p.success && p.violations == 0 && p.makespan >= least, "PIBT: {p:?}, at least {least}");
    }

    #[test]
    fn the_battery_lasts_the_longest_way_twice() {
        // up to 40 moves: section 6.1's one unit a move
        assert_eq!(fitted_battery(41).drain_per_move, 1.0);
        assert_eq!(fitted_battery(2).drain_per_move, 1.0);
        // a 90-move way: 180 moves from full to low
        let b = fitted_battery(91);
        assert!(((b.capacity - b.low) / b.drain_per_move - 180.0).abs() < 1e-9);
        assert_eq!((b.capacity, b.low, b.charge_per_step), (100.0, 20.0, 25.0));
    }
}
