//! The paper's section 5.1 decision: R1 at p28 and R2 at p2 on the 7x7 grid
//! choose between the goals p24 and p26 and arrive at the same step.

use iibt::infer::{Efe, Inputs};
use iibt::plan::synchronized;
use iibt::scenario::navigation::{at, joint_policies, Arrival, Navigation};
use iibt::world::{Map, Sensors};

/// Section 5.1's model: r1 and r2 on `grid`, goals p24 and p26, the
/// paper's sensors.
fn section_5_1(grid: &Map, arrival: Arrival) -> Navigation<'_> {
    Navigation {
        map: grid,
        robots: vec!["r1".into(), "r2".into()],
        goals: vec![24, 26],
        obstacles: vec![],
        waypoints: vec![],
        sensors: Sensors { own: 0.9952, peer: 0.904 },
        arrival,
    }
}

#[test]
fn two_robots_take_different_goals_and_arrive_together() {
    let grid = Map::empty(7, 7);
    let goals = vec![24, 26];
    let built = section_5_1(&grid, Arrival::Any).build().unwrap();
    let horizon = 6;
    let per_robot =
        vec![synchronized(&grid, 28, &goals, 2, horizon, &[]), synchronized(&grid, 2, &goals, 2, horizon, &[])];
    let policies = joint_policies(&grid, &per_robot);
    assert_eq!(policies.len(), 25, "(2 goals x 2 paths + wait) per robot");
    let d = Inputs {
        beliefs: vec![at(&grid, 28), at(&grid, 2)],
        c: built.c.to_vec(),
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

/// Section 5.1's first decision over the paper's own candidate set: the
/// four paths it prints for each robot (two to each goal), every pair of
/// them (16 joint policies, `P_{g_i-g_j}` four at a time), padded with
/// waits to the longest (10 moves), scored by our model with the paper's
/// result semantics (arriving together). The paper gives P = 0.847 to R1
/// on {p28 .. p32, p33, p26} with R2 on {p2, p1, p8, p15, p22, p23, p24}.
#[test]
fn the_papers_own_candidates_for_the_first_decision() {
    let grid = Map::empty(7, 7);
    let r1: [&[usize]; 4] = [
        &[28, 29, 30, 31, 24],
        &[28, 35, 36, 37, 38, 31, 24],
        &[28, 29, 30, 31, 32, 33, 26],
        &[28, 35, 36, 37, 38, 39, 40, 41, 34, 27, 26],
    ];
    let r2: [&[usize]; 4] =
        [&[2, 1, 8, 15, 22, 23, 24], &[2, 3, 10, 17, 24], &[2, 3, 4, 11, 18, 25, 26], &[2, 3, 4, 5, 12, 19, 26]];
    let horizon = 10;
    let actions = |path: &[usize]| -> Vec<usize> {
        (0..horizon)
            .map(|t| match (path.get(t), path.get(t + 1)) {
                (Some(&a), Some(&b)) => grid.action_index(grid.move_between(a, b).unwrap()),
                _ => grid.wait_action(),
            })
            .collect()
    };
    let mut policies = Vec::new();
    for (i, a) in r1.iter().enumerate() {
        for (j, b) in r2.iter().enumerate() {
            let (x, y) = (actions(a), actions(b));
            let steps = (0..horizon).map(|t| vec![x[t], y[t]]).collect();
            policies.push((i, j, iibt::infer::Policy { name: format!("r1 {i} / r2 {j}"), steps, parts: vec![] }));
        }
    }
    let score = |arrival: Arrival| {
        let built = section_5_1(&grid, arrival).build().unwrap();
        let d = Inputs {
            beliefs: vec![at(&grid, 28), at(&grid, 2)],
            c: built.c.to_vec(),
            observations: vec![None; built.model.modality_count()],
            policies: policies.iter().map(|p| p.2.clone()).collect(),
            e: vec![],
            gamma: 1.0,
            efe: Efe::Standard,
        };
        built.model.infer_policies(&d).unwrap()
    };
    let together = score(Arrival::Together { failure: -2.0 });
    let any = score(Arrival::Any);
    let paper = policies.iter().position(|p| p.0 == 2 && p.1 == 0).unwrap();
    for (k, (i, j, _)) in policies.iter().enumerate() {
        println!("r1 path {i} / r2 path {j}: P together {:.3}, P any {:.3}", together.q[k], any.q[k]);
    }
    println!(
        "the paper's pair: P = {:.3} arriving together, {:.3} any way (paper: 0.847)",
        together.q[paper], any.q[paper]
    );
    // arriving together: the pairs that reach different goals at one step
    // (both 6 moves: the paper's pair, and r1 6 moves to p24 with either of
    // r2's 6-move paths to p26) share nearly all of Q, about equally; the
    // same goal is near 0, and so is arriving at different steps
    let moves = |p: &[usize]| p.len() - 1;
    let simultaneous: Vec<usize> = (0..policies.len())
        .filter(|&k| {
            let (i, j) = (policies[k].0, policies[k].1);
            i / 2 != j / 2 && moves(r1[i]) == moves(r2[j])
        })
        .collect();
    assert_eq!(simultaneous.len(), 3);
    assert!(simultaneous.contains(&paper));
    assert!(simultaneous.contains(&together.map), "the MAP arrives together");
    assert!(simultaneous.iter().all(|&k| together.q[k] > 0.25), "{:?}", together.q);
    assert!(simultaneous.iter().map(|&k| together.q[k]).sum::<f64>() > 0.85);
    for (k, (i, j, _)) in policies.iter().enumerate() {
        if i / 2 == j / 2 {
            assert!(together.q[k] < 1e-3, "the same goal: {}", together.q[k]);
        }
    }
    // any way: r1's 4 moves to p24 with r2's 6 to p26 (on p24 two steps
    // early costs nothing) take that mass, and the paper's pair has little
    let early: f64 = (0..policies.len()).filter(|&k| policies[k].0 == 0 && policies[k].1 >= 2).map(|k| any.q[k]).sum();
    assert!(early > 0.5, "{:?}", any.q);
    assert!(any.q[paper] < 0.1);
}
