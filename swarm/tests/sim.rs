//! The in-process simulator on the paper's navigation scenarios, through
//! Robot::tick and World::step, over many world seeds: every run ends with
//! the robots on different goals, their trees in pi_stop and no violation.
//! (What each ingredient of the Robot's navigation task fixed is in
//! core/src/robot.rs.)

use std::path::Path;

use iibt::bt::Forest;
use iibt::robot::DEFAULT_TREE;
use iibt::scenario::Scenario;
use iibt::world::{Event, WorldEvent};
use iibt_swarm::sim::run;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    Scenario::parse(&text, &path.display().to_string(), &mut |p| Err(format!("no map {p}"))).unwrap()
}

/// The step from which a robot stands on its last cell.
fn arrival(p: &[usize]) -> usize {
    p.iter().rposition(|&c| c != p[p.len() - 1]).map_or(0, |t| t + 1)
}

fn forest() -> Forest {
    Forest::parse(DEFAULT_TREE, "default.xml", &mut |p, _| Err(format!("no {p}"))).unwrap()
}

#[test]
fn two_robot_goals_succeeds_for_every_seed() {
    let mut s = scenario("two-robot-goals");
    let mut makespans = Vec::new();
    let mut together = 0;
    for seed in 0..100 {
        s.seed = seed;
        let r = run(&s, &forest()).unwrap();
        assert!(r.success, "seed {seed}: {:?} violations {} log {:?}", r.paths, r.violations, r.log);
        assert_ne!(r.goals[0], r.goals[1]);
        makespans.push(r.makespan);
        // the step from which each stands on its goal
        together += usize::from(arrival(&r.paths[0]) == arrival(&r.paths[1]));
    }
    println!("makespans {makespans:?}, {together} of 100 arrive together");
    // the shortest pair of paths is 6 moves; a wrong reading can cost a few
    assert!(makespans.iter().all(|&m| m <= 9), "{makespans:?}");
    // arrive = "together" (the paper's A_result): nearly every seed
    assert!(together >= 90, "{together} of 100 seeds arrive at one step");
}

#[test]
fn a_roadmap_of_stations_is_navigated_as_the_grid_is() {
    let mut s = scenario("stations");
    assert!(!s.map.is_grid());
    let aisle = s.map.named("aisle_2").unwrap();
    for seed in 0..30 {
        s.seed = seed;
        let r = run(&s, &forest()).unwrap();
        assert!(r.success, "seed {seed}: {:?} violations {} log {:?}", r.paths, r.violations, r.log);
        let mut goals: Vec<_> = r.goals.iter().map(|g| g.unwrap()).collect();
        goals.sort_unstable();
        assert_eq!(goals, s.goals, "seed {seed}: every shelf taken");
        // along the edges only, and never onto the closed aisle once closed
        let closed =
            r.events.iter().find(|(_, e)| *e == WorldEvent::Applied(Event::AddObstacle(aisle))).map(|(t, _)| *t);
        for p in &r.paths {
            assert!(p.windows(2).all(|w| w[0] == w[1] || s.map.neighbours(w[0]).any(|q| q == w[1]) || w[1] == aisle));
            if let Some(t) = closed {
                assert!(p[t as usize + 1..].iter().all(|&c| c != aisle), "seed {seed}: {p:?}");
            }
        }
    }
}

#[test]
fn conflict_obstacle_detours_and_still_succeeds() {
    let mut s = scenario("conflict-obstacle");
    let mut fired = 0;
    for seed in 0..30 {
        s.seed = seed;
        let r = run(&s, &forest()).unwrap();
        assert!(r.success, "seed {seed}: {:?} violations {} events {:?}", r.paths, r.violations, r.events);
        // once the obstacle is there, nobody stands on it
        let appeared =
            r.events.iter().find(|(_, e)| *e == WorldEvent::Applied(Event::AddObstacle(30))).map(|(s, _)| *s);
        if let Some(at) = appeared {
            fired += 1;
            for p in &r.paths {
                assert!(p[at as usize + 1..].iter().all(|&c| c != 30), "seed {seed}: {p:?}");
            }
        }
    }
    println!("the obstacle appeared in {fired} of 30 runs");
    assert!(fired >= 25, "the obstacle appeared in {fired} of 30 runs");
}

#[test]
fn a_partition_makes_the_team_wait_then_finish() {
    // 30 steps of 100 ms: longer than the 1 s lease, so each robot's token
    // vanishes for the other, countConnectedRobot drops and the IIBT nodes
    // execute pi_wait until the partition heals (Algorithm 1 lines 31-36)
    let mut s = scenario("two-robot-goals");
    s.bus.partitions = vec![(0, 30, vec![vec![0], vec![1]])];
    for seed in 0..10 {
        s.seed = seed;
        let r = run(&s, &forest()).unwrap();
        assert!(r.success, "seed {seed}: {:?}", r.paths);
        assert_eq!(r.violations, 0, "seed {seed}: {:?}", r.paths);
        println!("seed {seed}: {:?}", r.paths);
        let still = (1..r.makespan as usize)
            .filter(|&t| {
                r.paths.iter().all(|p| p.get(t) == p.get(t - 1)) && r.paths.iter().any(|p| p.get(t) != p.last())
            })
            .count();
        assert!(still >= 5, "seed {seed}: they waited for each other {still} steps: {:?}", r.paths);
    }
    // a cut shorter than the lease goes unnoticed: a follower gives up on
    // its silent leader after its timeout and keeps clear of it
    s.bus.partitions = vec![(0, 3, vec![vec![0], vec![1]])];
    for seed in 0..10 {
        s.seed = seed;
        let r = run(&s, &forest()).unwrap();
        assert!(r.success && r.violations == 0, "seed {seed}: {:?}", r.paths);
    }
}

#[test]
fn lost_and_late_intentions_cost_time_not_safety() {
    // a lost or late plan is aged, not trusted as the plan for now: a
    // follower that lacks its leader's plan keeps clear of every cell the
    // leader could enter
    let mut s = scenario("two-robot-goals");
    s.bus.drop = 0.3;
    for seed in 0..20 {
        s.seed = seed;
        let r = run(&s, &forest()).unwrap();
        assert_eq!(r.violations, 0, "drop 0.3, seed {seed}: {:?}", r.paths);
        assert!(r.success, "drop 0.3, seed {seed}: {:?}", r.paths);
    }
    s.bus.drop = 0.0;
    s.bus.delay_steps = 1;
    let ok = (0..20)
        .filter(|&seed| {
            s.seed = seed;
            run(&s, &forest()).unwrap().success
        })
        .count();
    assert!(ok >= 18, "delay 1: {ok} of 20");
}

#[test]
fn a_team_further_apart_than_max_delay_still_arrives_together() {
    // chaos runs 46 and 90 (seed 1): after a restart and a low battery the
    // factory team stood at p13, p30 and p41, R3's waypoint p35 still ahead
    // of it, 11 moves from a goal while the others were 3 and 4 away (run
    // 46); or at p3, p28 and p41 with R1's waypoint p4 ahead too (run 90).
    // With up to 2 waits every joint policy that moved made some robot
    // stand on a goal while another did not (a failure), so all three
    // waited until the step limit. The waits are now shifted towards the
    // slowest robot's arrival (plan::Delays), held on the waypoint for a
    // path through one.
    for (chaos_run, r1, r2) in [
        (46, "start = 13", "start = 30"),
        (90, "start = 3\nwaypoints = [{ cell = 4, preference = 2.0 }]", "start = 28"),
    ] {
        let text = APART.replace("start = 13", r1).replace("start = 30", r2);
        let mut s = Scenario::parse(&text, "apart.toml", &mut |p| Err(format!("no map {p}"))).unwrap();
        let mut together = 0;
        for seed in 0..10 {
            s.seed = seed;
            let r = run(&s, &forest()).unwrap();
            assert!(
                r.success,
                "run {chaos_run} seed {seed}: {:?} violations {} log {:?}",
                r.paths, r.violations, r.log
            );
            assert_eq!(r.violations, 0, "run {chaos_run} seed {seed}: {:?}", r.paths);
            for (k, w) in s.robots.iter().enumerate().flat_map(|(k, x)| x.waypoints.iter().map(move |w| (k, w.0))) {
                assert!(
                    r.paths[k].contains(&w),
                    "run {chaos_run} seed {seed}: r{} skipped p{w}: {:?}",
                    k + 1,
                    r.paths[k]
                );
            }
            let at: Vec<usize> = r.paths.iter().map(|p| arrival(p)).collect();
            println!("run {chaos_run} seed {seed}: makespan {} arrivals {at:?}", r.makespan);
            together += usize::from(at.iter().all(|&t| t == at[0]));
        }
        assert!(together >= 8, "run {chaos_run}: {together} of 10 seeds arrive at one step");
    }
}

#[test]
fn arriving_together_from_any_state_never_waits_for_good() {
    // 40 seeded states of the factory's map after both obstacles: three
    // robots anywhere but on a goal, each with a waypoint left or not.
    // With the waits shifted alone, 15 of 60 such states (another seed)
    // waited until the step limit; with arrive = "any" none did. Now a team
    // that stands still gives up arriving together (navigate::Stillness).
    // Every state must end with the team home and no violation, and most
    // still at one step.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = |n: u64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % n) as usize
    };
    let free: Vec<usize> = (0..49).filter(|c| ![23, 31, 24, 26, 32].contains(c)).collect();
    let mut together = 0;
    for state in 0..40 {
        let mut starts: Vec<usize> = Vec::new();
        while starts.len() < 3 {
            let c = free[next(free.len() as u64)];
            if !starts.contains(&c) {
                starts.push(c);
            }
        }
        let mut text = APART.split("[[robots]]").next().unwrap_or_default().to_string();
        for (k, &at) in starts.iter().enumerate() {
            text += &format!("[[robots]]\nid = \"r{}\"\nstart = {at}\n", k + 1);
            let w = free[next(free.len() as u64)];
            if next(2) == 0 && w != at {
                text += &format!("waypoints = [{{ cell = {w}, preference = 2.0 }}]\n");
            }
        }
        text += "[planner]\nk = 1\nmax_delay = 2\n\n[task]\nkind = \"navigation\"\narrive = \"together\"\n";
        let s = Scenario::parse(&text, "state.toml", &mut |p| Err(format!("no map {p}"))).unwrap();
        let r = run(&s, &forest()).unwrap();
        assert!(r.success && r.violations == 0, "state {state} {starts:?}: {:?} violations {}", r.paths, r.violations);
        let at: Vec<usize> = r.paths.iter().map(|p| arrival(p)).collect();
        together += usize::from(at.iter().all(|&t| t == at[0]));
        println!("state {state} {starts:?}: makespan {} arrivals {at:?}", r.makespan);
    }
    println!("{together} of 40 arrive at one step");
    assert!(together >= 27, "{together} of 40 states arrive at one step");
}

/// The factory's map after both obstacles, its goals, no events; R3 with
/// its waypoint p35 still to visit.
const APART: &str = r#"
name = "apart"
seed = 1
max_steps = 60
goals = [24, 26, 32]

[map]
rows = [".......", ".......", ".......", "..@....", "...@...", ".......", "......."]

[[robots]]
id = "r1"
start = 13

[[robots]]
id = "r2"
start = 30

[[robots]]
id = "r3"
start = 41
waypoints = [{ cell = 35, preference = 2.0 }]

[planner]
k = 1
max_delay = 2

[task]
kind = "navigation"
arrive = "together"
"#;
