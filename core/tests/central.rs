//! The centralized baseline: Hungarian assignment and prioritized
//! space-time A*, run through World::step: every robot reaches a distinct
//! goal, arrivals are no earlier than the makespan bound, and the world
//! counts no violation.

use iibt::plan::{centralized, CentralPlan};
use iibt::world::{generate, Action, Battery, Body, Map, MapStyle, Sensors, World};

fn robot(i: usize, at: usize) -> Body {
    Body {
        id: format!("r{i}"),
        at,
        battery: Battery { capacity: 1e9, level: 1e9, drain_per_move: 0.0, low: 0.0, charge_per_step: 0.0 },
        charger: None,
        holding: None,
        waypoints: vec![],
    }
}

/// Runs the plan in the world; returns (violations, final cells).
fn run(grid: &Map, starts: &[usize], plan: &CentralPlan) -> (u64, Vec<usize>) {
    let robots = starts.iter().enumerate().map(|(i, &s)| robot(i, s)).collect();
    let mut w = World::new(grid.clone(), robots, vec![], vec![], Sensors { own: 1.0, peer: 1.0 }, 1);
    for t in 0..plan.makespan {
        let actions: Vec<Option<Action>> =
            plan.paths.iter().map(|p| grid.move_between(p[t], p[t + 1]).map(Action::Move)).collect();
        w.step(&actions);
    }
    (w.violations(), w.robots().iter().map(|r| r.at).collect())
}

#[test]
fn the_papers_two_robots() {
    let grid = Map::empty(7, 7);
    let (starts, goals) = ([28, 2], [24, 26]);
    let plan = centralized(&grid, &starts, &goals, 50).unwrap();
    assert_eq!(plan.makespan, 6);
    let (violations, ends) = run(&grid, &starts, &plan);
    assert_eq!(violations, 0);
    let mut sorted = ends.clone();
    sorted.sort();
    assert_eq!(sorted, [24, 26]);
    for p in &plan.paths {
        let first = p.iter().position(|&c| c == *p.last().unwrap()).unwrap();
        assert_eq!(first, 6, "both arrive at step 6: {p:?}");
    }
}

#[test]
fn random_instances_are_conflict_free() {
    let mut solved = 0;
    for seed in 0..20u64 {
        let grid = generate(16, 16, MapStyle::Random(0.1), seed);
        let free: Vec<usize> = (0..grid.cells()).filter(|&p| grid.is_free(p)).collect();
        let n = 3 + (seed as usize % 6);
        let pick = |k: usize| free[(k * 7919 + seed as usize * 104729) % free.len()];
        let mut cells: Vec<usize> = Vec::new();
        let mut k = 0;
        while cells.len() < 2 * n {
            let c = pick(k);
            if !cells.contains(&c) {
                cells.push(c);
            }
            k += 1;
        }
        let (starts, goals) = cells.split_at(n);
        let Some(plan) = centralized(&grid, starts, goals, 200) else { continue };
        solved += 1;
        let (violations, ends) = run(&grid, starts, &plan);
        assert_eq!(violations, 0, "seed {seed}");
        for (i, &g) in plan.assignment.iter().enumerate() {
            assert_eq!(ends[i], goals[g], "seed {seed}: robot {i}");
        }
        let mut distinct = plan.assignment.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), n);
    }
    println!("solved {solved} of 20");
    assert!(solved >= 18, "solved {solved} of 20");
}

#[test]
fn impossible_instances_are_none() {
    let walled = Map::from_rows(&["..@..", "..@..", "..@.."]).unwrap();
    assert!(centralized(&walled, &[0], &[4], 50).is_none());
    assert!(centralized(&walled, &[0, 1], &[5], 50).is_none(), "fewer goals than robots");
}
