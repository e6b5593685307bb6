//! The paper's section 5.1 decision: R1 at p28 and R2 at p2 on the 7x7 grid
//! choose between the goals p24 and p26 and arrive at the same step.

use iibt::infer::{Efe, Inputs};
use iibt::plan::synchronized;
use iibt::scenario::navigation::{at, joint_policies, Navigation};
use iibt::world::{Map, Sensors};

#[test]
fn two_robots_take_different_goals_and_arrive_together() {
    let grid = Map::empty(7, 7);
    let goals = vec![24, 26];
    let nav = Navigation {
        map: &grid,
        robots: vec!["r1".into(), "r2".into()],
        goals: goals.clone(),
        obstacles: vec![],
        waypoints: vec![],
        sensors: Sensors { own: 0.9952, peer: 0.904 },
    };
    let built = nav.build().unwrap();
    let horizon = 6;
    let per_robot =
        vec![synchronized(&grid, 28, &goals, 2, horizon, &[]), synchronized(&grid, 2, &goals, 2, horizon, &[])];
    let policies = joint_policies(&grid, &per_robot);
    assert_eq!(policies.len(), 25, "(2 goals x 2 paths + wait) per robot");
    let d = Inputs {
        beliefs: vec![at(&grid, 28), at(&grid, 2)],
        c: built.c.clone(),
        observations: vec![None; built.model.modality_count()],
        policies: policies.clone(),
        e: vec![],
        gamma: 1.0,
        efe: Efe::Standard,
    };
    let r = built.model.infer_policies(&d).unwrap();
    let (i, j) = (r.map / per_robot[1].len(), r.map % per_robot[1].len());
    let (c1, c2) = (&per_robot[0][i], &per_robot[1][j]);
    println!("MAP: r1 {} {:?}, r2 {} {:?}, P = {:.3} (paper: 0.847)", c1.name, c1.cells, c2.name, c2.cells, r.q[r.map]);
    let mut ranked: Vec<(f64, String)> = (0..policies.len())
        .map(|k| (r.q[k], format!("r1 {} / r2 {}", per_robot[0][k / 5].name, per_robot[1][k % 5].name)))
        .collect();
    ranked.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for (q, name) in ranked.iter().take(6) {
        println!("  {q:.4} {name}");
    }
    assert_ne!(c1.cells[horizon], c2.cells[horizon], "different goals");
    assert!(goals.contains(&c1.cells[horizon]) && goals.contains(&c2.cells[horizon]));
    assert!(
        c1.cells[horizon - 1] != c1.cells[horizon] && c2.cells[horizon - 1] != c2.cells[horizon],
        "both arrive at step 6"
    );
}

#[test]
fn clashing_joint_candidates_are_left_out() {
    use iibt::plan::candidates;
    use iibt::scenario::navigation::{clash, clash_free_joint_policies};
    assert!(clash(&[1, 2, 3], &[3, 2, 1]), "the same cell at step 1");
    assert!(clash(&[1, 2], &[2, 1]), "a swap");
    assert!(!clash(&[1, 2, 3], &[2, 3, 4]), "following is fine");
    // head-on in a corridor: any move runs into the other; both waiting is
    // the only clash-free joint candidate
    let grid = Map::from_rows(&["....."]).unwrap();
    let per_robot = vec![candidates(&grid, 0, &[4], 1, 0, 4, &[]), candidates(&grid, 4, &[0], 1, 0, 4, &[])];
    assert_eq!(joint_policies(&grid, &per_robot).len(), 4);
    let free = clash_free_joint_policies(&grid, &per_robot);
    assert_eq!(free.len(), 1);
    assert!(free[0].steps.iter().all(|s| s == &vec![4, 4]), "wait, wait");
    let open = Map::empty(3, 3);
    let per_robot = vec![candidates(&open, 0, &[2], 2, 0, 2, &[]), candidates(&open, 2, &[0], 2, 0, 2, &[])];
    let free = clash_free_joint_policies(&grid, &per_robot);
    assert!(!free.is_empty() && free.len() < joint_policies(&grid, &per_robot).len());
}
