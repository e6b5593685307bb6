//! Golden runs of the paper's four scenarios with their IIBT trees: the
//! decision sequence (robot, step, node, policy, P) and the outcome are
//! compared with `swarm/tests/golden/<scenario>.txt`, and the story each
//! scenario tells is asserted on its own (goals, detours, charging,
//! placement). After an intended change, `IIBT_BLESS=1 cargo test --test
//! golden` rewrites the files; review their diff like code.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use iibt::bt::Forest;
use iibt::scenario::Scenario;
use iibt_swarm::sim::{run, SimResult};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn load(name: &str) -> (Scenario, Forest) {
    let path = repo(&format!("scenarios/{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let s = Scenario::parse(&text, &path.display().to_string(), &mut |p| Err(format!("no map {p}"))).unwrap();
    let tree = repo(&format!("scenarios/{}", s.trees.iibt.as_deref().unwrap()));
    let xml = std::fs::read_to_string(&tree).unwrap();
    let f = Forest::parse(&xml, &tree.display().to_string(), &mut |p, _| Err(format!("no {p}"))).unwrap();
    (s, f)
}

/// The run as text: outcome, paths, then one line per decision.
fn render(s: &Scenario, r: &SimResult) -> String {
    let mut out = format!(
        "# {} seed {} (IIBT tree)\nsuccess {} makespan {} violations {}\n",
        s.name, s.seed, r.success, r.makespan, r.violations
    );
    for (i, id) in r.robots.iter().enumerate() {
        let path: Vec<String> = r.paths[i].iter().map(|c| format!("p{c}")).collect();
        let goal = r.goals[i].map_or("-".into(), |g| format!("p{g}"));
        writeln!(out, "{id} goal {goal} path {}", path.join(" ")).unwrap();
    }
    for d in &r.decisions {
        writeln!(out, "step {:>3} {} {} P={:.3} {}", d.step, d.robot, d.node, d.p, d.policy).unwrap();
    }
    out
}

fn golden(name: &str) -> SimResult {
    let (s, f) = load(name);
    let r = run(&s, &f).unwrap();
    let text = render(&s, &r);
    let file = repo(&format!("swarm/tests/golden/{name}.txt"));
    if std::env::var_os("IIBT_BLESS").is_some() {
        std::fs::write(&file, &text).unwrap();
    }
    let want = std::fs::read_to_string(&file).unwrap_or_default();
    if want != text {
        let first = want.lines().zip(text.lines()).position(|(a, b)| a != b).unwrap_or(0);
        panic!(
            "{name}: the run differs from {} from line {} on:\n  golden: {:?}\n  now:    {:?}\n(IIBT_BLESS=1 rewrites it)",
            file.display(),
            first + 1,
            want.lines().nth(first),
            text.lines().nth(first)
        );
    }
    r
}

/// The step from which each robot stands on its last cell to the end.
fn arrivals(r: &SimResult) -> Vec<usize> {
    r.paths
        .iter()
        .map(|p| {
            let last = p.last().copied();
            (0..p.len()).rev().take_while(|&t| Some(p[t]) == last).last().unwrap_or(0)
        })
        .collect()
}

/// The robot's own action per decision, consecutive repeats merged.
fn own_actions(r: &SimResult, robot: &str, own: usize) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for d in r.decisions.iter().filter(|d| d.robot == robot) {
        // "pi3 (moveTo,idle)": the own action is the own-th of the pair
        let pair = d.policy.split(['(', ')']).nth(1).unwrap_or("");
        let a = pair.split(',').nth(own).unwrap_or("").to_string();
        if out.last() != Some(&a) {
            out.push(a);
        }
    }
    out
}

#[test]
fn two_robot_goals() {
    let r = golden("two-robot-goals");
    assert!(r.success);
    assert_eq!(r.makespan, 6, "both arrive at step 6 (the paper's paths are 6 moves long)");
    assert_eq!(arrivals(&r), [6, 6], "together, as the paper's A_result asks: {:?}", r.paths);
    assert_eq!(r.goals, [Some(26), Some(24)], "the paper's pair: R1 to p26, R2 to p24");
}

#[test]
fn conflict_obstacle() {
    let r = golden("conflict-obstacle");
    assert!(r.success);
    assert!(r.paths.iter().all(|p| !p.contains(&30)), "nobody steps on p30");
    assert!(r.paths[0].contains(&29), "r1 reached p29, where the obstacle appears");
    let a = arrivals(&r);
    assert_eq!(a[0], a[1], "after the detour both arrive at one step: {:?}", r.paths);
}

#[test]
fn factory() {
    let r = golden("factory");
    assert!(r.success);
    let r1 = &r.paths[0];
    let at = |p: &[usize], c: usize| p.iter().position(|&x| x == c);
    let (w, charger) = (at(r1, 4).unwrap(), at(r1, 13).unwrap());
    assert!(w < charger, "r1 visits its waypoint p4, then its charger p13");
    assert!(at(&r.paths[2], 35).is_some(), "r3 visits its waypoint p35");
    // a waypoint is reported at the step the path puts its robot on it
    let reached: Vec<(u64, usize, usize)> = r
        .events
        .iter()
        .filter_map(|(t, e)| match e {
            iibt::world::WorldEvent::Waypoint(i, c) => Some((*t, *i, *c)),
            _ => None,
        })
        .collect();
    assert_eq!(reached.len(), 2, "{:?}", r.events);
    for (t, i, c) in reached {
        assert_eq!(r.paths[i][t as usize], c, "robot {i} reported on p{c} at step {t}: {:?}", r.paths[i]);
        assert_ne!(r.paths[i][t as usize - 1], c, "robot {i} was on p{c} a step before it was reported");
    }
    assert!(at(&r.paths[2], 41).is_some(), "r3 goes to its charger p41");
    // while r1 charges (on p13, its battery rising), r2 and r3 do not move
    let level = &r.batteries[0];
    let charging: Vec<usize> =
        (1..r1.len()).filter(|&t| r1[t] == 13 && r1[t - 1] == 13 && level[t] > level[t - 1]).collect();
    assert!(!charging.is_empty());
    for t in charging {
        assert_eq!(r.paths[1][t], r.paths[1][t - 1], "r2 waits at step {t}");
        assert_eq!(r.paths[2][t], r.paths[2][t - 1], "r3 waits at step {t}");
    }
    let mut goals: Vec<usize> = r.goals.iter().map(|g| g.unwrap()).collect();
    goals.sort_unstable();
    assert_eq!(goals, [24, 26, 32]);
    let a = arrivals(&r);
    assert!(a.iter().all(|&t| t == a[0]), "after the last charging all three arrive together: {a:?}");
}

#[test]
fn manipulation() {
    let r = golden("manipulation");
    assert!(r.success, "the bottle ends on the plate");
    let first = |robot: &str| r.decisions.iter().find(|d| d.robot == robot).unwrap();
    assert_eq!(first("r1").policy, "pi3 (moveTo,idle)");
    assert!((first("r1").p - 0.255).abs() < 0.005, "P = {} (paper: 0.255)", first("r1").p);
    assert_eq!(first("r2").policy, "pi12 (idle,moveTo)");
    assert_eq!(own_actions(&r, "r1", 0)[..3], ["moveTo", "pick", "idle"], "pi3, then pi7's pick, then stop");
    assert_eq!(own_actions(&r, "r2", 1)[..2], ["moveTo", "pick"], "pi12, then pi13");
    let placed = r.decisions.iter().any(|d| d.robot == "r1" && d.node == "place" && d.policy.contains("(place,"));
    assert!(placed, "r1 places the bottle");
}
