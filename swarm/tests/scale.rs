//! Large teams (issue: swarm scale): each robot reasons over itself and
//! its nearest peers (`iibt::robot::local`), and the team finishes on the
//! benchmark maps with no rejected move.

use std::path::Path;

use iibt::bt::Forest;
use iibt::coord::{instance, Events};
use iibt::plan::makespan_lower_bound;
use iibt::world::{generate, Map, MapStyle};
use iibt_swarm::sim::run;

/// The MovingAI map of ../shared/data/maps, if the folder is there.
fn movingai(name: &str) -> Option<Map> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../shared/data/maps/{name}.map"));
    let text = std::fs::read_to_string(&path).ok()?;
    Some(Map::parse_movingai(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

/// A MovingAI map of ../shared/data/maps, or the generator's map of the
/// same style where the folder is not there.
fn map(name: &str, style: MapStyle, side: usize) -> Map {
    movingai(name).unwrap_or_else(|| generate(side, side, style, 1))
}

/// room-32-32-4 from ../shared/data/maps, for the instances that are that
/// map's (the generator's room map makes other ones); `None`, said on
/// stderr, where the folder is not there.
fn movingai_room() -> Option<Map> {
    let grid = movingai("room-32-32-4");
    if grid.is_none() {
        eprintln!("SKIPPED: ../shared/data/maps/room-32-32-4.map is not here (the instance is that map's)");
    }
    grid
}

/// The tree `iibt bench coord` runs: section 6.1's battery branch, then
/// the IIBT node.
fn forest() -> Forest {
    let text = include_str!("../../scenarios/trees/factory-iibt.xml");
    Forest::parse(text, "factory-iibt.xml", &mut |_, _| Err("no includes".into())).unwrap()
}

/// Runs `bench coord`'s instance and says how it ended.
fn ends(name: &str, grid: &Map, robots: usize, seed: u64, events: Events) -> (bool, u64, u64) {
    let s = instance(name, grid, robots, seed, events).expect("the map holds the team");
    let r = run(&s, &forest()).unwrap();
    (r.success, r.makespan, r.violations)
}

/// [`ends`] without the team's plan (`[planner] team_plan = false`), as a
/// team too large for one goes (`PLAN_CELL_STEPS`): the instances of the
/// tests below were found before the plan, with which the team may never
/// meet the situation they are for (robots off the plan still do).
fn ends_unplanned(name: &str, grid: &Map, robots: usize, seed: u64, events: Events) -> (bool, u64, u64) {
    let mut s = instance(name, grid, robots, seed, events).expect("the map holds the team");
    s.team_plan = false;
    let r = run(&s, &forest()).unwrap();
    (r.success, r.makespan, r.violations)
}

#[test]
fn sixteen_robots_on_empty_8_8_finish_with_no_rejected_move() {
    let grid = map("empty-8-8", MapStyle::Empty, 8);
    for seed in 0..5 {
        let (success, makespan, violations) = ends("empty-8-8", &grid, 16, seed, Events::None);
        assert!(success && violations == 0, "seed {seed}: {makespan} steps, {violations} violations");
    }
    // with the obstacle and a robot that leaves to charge (the team waits;
    // seed 5: the robot back from charging stops one cell from its goal
    // when its IIBT node resumes the belief it had before)
    for seed in [0, 5] {
        let (success, makespan, violations) = ends("empty-8-8", &grid, 16, seed, Events::All);
        assert!(success && violations == 0, "events, seed {seed}: {makespan} steps, {violations} violations");
    }
}

#[test]
fn sixteen_robots_on_empty_8_8_keep_the_teams_plan_and_arrive_at_the_bound() {
    // every robot computes the same makespan-optimal plan from the starts
    // and ticks after the robot whose cell its path enters (team_plan.rs):
    // the team arrives at the optimal lower bound, robots entering cells
    // that others leave in the same step (1.65 times the bound on average
    // over seeds 0-19 before, each robot waiting for a free cell)
    let grid = map("empty-8-8", MapStyle::Empty, 8);
    let mut followed = 0;
    for seed in 0..5 {
        let s = instance("empty-8-8", &grid, 16, seed, Events::None).expect("the map holds the team");
        let r = run(&s, &forest()).unwrap();
        let starts: Vec<usize> = s.robots.iter().map(|r| r.start).collect();
        let bound = makespan_lower_bound(&s.map, &starts, &s.goals, s.max_steps as usize).unwrap();
        assert!(r.success && r.violations == 0, "seed {seed}: {} steps, {} violations", r.makespan, r.violations);
        assert_eq!(r.arrival(), bound as u64, "seed {seed}: the last arrival");
        let steps = r.paths[0].len();
        for t in 0..steps - 1 {
            for a in &r.paths {
                followed += r.paths.iter().filter(|b| a[t + 1] != a[t] && a[t + 1] == b[t] && b[t + 1] != b[t]).count();
            }
        }
    }
    assert!(followed > 0, "no robot entered a cell being left");
}

#[test]
fn sixteen_robots_pass_the_one_cell_doors_of_room_32_32_4() {
    // seeds 3 and 4: robots parked on goals in and next to the doors (one
    // cell wide) must step out of the way, two cells, and carry on with it
    let grid = map("room-32-32-4", MapStyle::Rooms(4), 32);
    for seed in [3, 4] {
        let (success, makespan, violations) = ends_unplanned("room-32-32-4", &grid, 16, seed, Events::None);
        assert!(success && violations == 0, "seed {seed}: {makespan} steps, {violations} violations");
    }
}

#[test]
fn robots_in_each_others_way_swap_goals() {
    // room-32-32-4: with 32 robots, seed 18, the last free goal lies
    // behind a door on which a robot sits on its own goal (it takes the
    // free goal, the robot behind takes its); with 50, seed 9, two robots
    // wait each in the other's way, and seed 13 one stands on the goal of
    // the robot that blocks its way out (both swap, swap.rs). All three
    // waited until the step limit before.
    let grid = map("room-32-32-4", MapStyle::Rooms(4), 32);
    for (robots, seed) in [(32, 18), (50, 9), (50, 13)] {
        let (success, makespan, violations) = ends_unplanned("room-32-32-4", &grid, robots, seed, Events::None);
        assert!(success && violations == 0, "{robots} robots, seed {seed}: {makespan} steps, {violations} violations");
    }
}

#[test]
fn fifty_robots_on_random_32_32_10_finish_with_no_rejected_move() {
    let grid = map("random-32-32-10", MapStyle::Random(0.1), 32);
    let (success, makespan, violations) = ends("random-32-32-10", &grid, 50, 1, Events::None);
    assert!(success && violations == 0, "{makespan} steps, {violations} violations");
}

#[test]
fn a_robot_waiting_on_the_charger_of_a_peer_away_charging_makes_way() {
    // empty-8-8, 16 robots, seed 19 with events: r16's battery drops at
    // step 5 while r01 stands on r16's charger (its start) waiting for the
    // team, r16 waiting next to it for the charger: both held for good
    // until r01 stepped off (RobotEnv::make_way); its node's belief then
    // follows the step it took, not the wait it chose
    // (IibtEnv::replaced_action), else it believed itself a cell further
    // on, at its goal, and waited for good beside it. Without the team's
    // plan (`[planner] team_plan = false`): with it the team is home at
    // step 4, before the battery drops.
    let grid = map("empty-8-8", MapStyle::Empty, 8);
    let mut s = instance("empty-8-8", &grid, 16, 19, Events::All).expect("the map holds the team");
    s.team_plan = false;
    let r = run(&s, &forest()).unwrap();
    let last = s.robots.len() - 1;
    let full = s.robots[last].battery.capacity;
    assert!(r.batteries[last].iter().skip(6).any(|&b| b >= full), "r16 never charged: {:?}", r.paths[last]);
    assert!(r.goals[last].is_some(), "r16 charged and went on to a goal");
    assert!(r.success, "the team finished ({} steps)", r.makespan);
    assert_eq!(r.violations, 0);
}

#[test]
fn a_robot_waiting_in_the_way_of_a_peer_going_to_charge_makes_way() {
    // room-32-32-4, 8 robots, seed 18 with events: r08 goes to charge at
    // step 5, r06 waits for it in the one cell of its way through a door,
    // and r08 waits for r06 (228 steps, failed, until RobotEnv::make_way
    // cleared the way as well as the charger). The instance is the
    // MovingAI map's; the generator's room map makes another one.
    let Some(grid) = movingai_room() else { return };
    let (success, makespan, violations) = ends_unplanned("room-32-32-4", &grid, 8, 18, Events::All);
    assert!(success, "failed in {makespan} steps");
    assert_eq!(violations, 0);
}

#[test]
fn a_robot_in_a_door_goes_on_ahead_of_a_peer_going_to_charge() {
    // room-32-32-4, 32 robots, seed 3 with events: r32's battery drops at
    // step 5 above a one-cell door; r30 waits in the door, on r32's way
    // down to its charger, with no neighbour off that way (walls left and
    // right, r32 above, the way below). Both waited until the step limit
    // (249 steps) until RobotEnv::make_way sent r30 on ahead, along the
    // way, to where it can step off it.
    let Some(grid) = movingai_room() else { return };
    let (success, makespan, violations) = ends_unplanned("room-32-32-4", &grid, 32, 3, Events::All);
    assert!(success, "failed in {makespan} steps");
    assert_eq!(violations, 0);
}

#[test]
fn the_makespan_of_bench_coord_is_the_last_arrival() {
    // empty-8-8, 16 robots, seed 2: the last robot arrives after 3 moves
    // (the bound); a robot that estimates a peer a cell off stops later,
    // and the world ends when every tree is done (step 5)
    let grid = map("empty-8-8", MapStyle::Empty, 8);
    let s = instance("empty-8-8", &grid, 16, 2, Events::None).expect("the map holds the team");
    let r = run(&s, &forest()).unwrap();
    assert!(r.success && r.violations == 0);
    let t = r.arrival() as usize;
    // the world's end comes after the arrival here, which is the point
    assert!(t > 0 && t < r.makespan as usize, "arrival {t}, makespan {}", r.makespan);
    for p in &r.paths {
        assert!(p[t..].iter().all(|&c| c == p[p.len() - 1]), "a robot moves after the arrival: {p:?}");
    }
    assert!(r.paths.iter().any(|p| p[t - 1] != p[t]), "some robot arrives at step {t}");
}

#[test]
fn a_leader_waiting_on_a_goal_in_a_door_is_a_sitter_to_pass_not_a_wall() {
    // room-32-32-4, 50 robots, seed 17: r49, after a swap, holds a goal 6
    // moves away through a door where a leader waits on its goal; with
    // that cell blocked as a wall it went 40 moves round the rooms and
    // arrived at step 48 (the bound: 15). Planned as a sitter (round, or
    // through when the way round is longer than an aside), it arrives
    // within 1.5 times the bound.
    let Some(grid) = movingai_room() else { return };
    let mut s = instance("room-32-32-4", &grid, 50, 17, Events::None).expect("the map holds the team");
    s.team_plan = false;
    let starts: Vec<usize> = s.robots.iter().map(|r| r.start).collect();
    let bound = makespan_lower_bound(&s.map, &starts, &s.goals, s.max_steps as usize).expect("a bound");
    let r = run(&s, &forest()).unwrap();
    assert!(r.success && r.violations == 0, "{} steps, {} violations", r.makespan, r.violations);
    assert!(2 * r.arrival() <= 3 * bound as u64, "arrived at {}, the bound {bound}", r.arrival());
}
