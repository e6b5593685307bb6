//! A whole team of the daemons' state machines in one process on a virtual
//! clock: it ends as `iibt sim` does when nothing goes wrong, and completes
//! without a conflict when the bus loses and delays messages, a partition
//! cuts the robots apart and a robot is killed and restarted.

use std::path::{Path, PathBuf};

use iibt::bt::Forest;
use iibt::scenario::Scenario;
use iibt_proto::messages::EventKind;
use iibt_swarm::team::{run, Faults, Kill, Partition, TeamRun};
use iibt_swarm::world::Timing;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

fn read(p: &Path) -> Result<(String, String), String> {
    std::fs::read_to_string(p).map(|t| (p.display().to_string(), t)).map_err(|e| format!("{}: {e}", p.display()))
}

fn load(name: &str) -> (Scenario, Forest) {
    let (file, text) = read(&dir().join(name)).unwrap();
    let s = Scenario::parse(&text, &file, &mut |m| read(&dir().join(m)).map(|(_, t)| t)).unwrap();
    let (file, text) = read(&dir().join(s.trees.iibt.as_deref().unwrap())).unwrap();
    let forest = Forest::parse(&text, &file, &mut |p, from| read(&Path::new(from).parent().unwrap().join(p))).unwrap();
    (s, forest)
}

/// The world of the daemons at the scenario's pace.
fn timing(s: &Scenario) -> Timing {
    Timing::with_period(s.tick_ms)
}

fn finished_ok(r: &TeamRun) {
    let f = r.finished.as_ref().unwrap_or_else(|| panic!("the run did not end by {} ms: {r:?}", r.end_ms));
    assert!(f.success, "{r:?}");
    assert_eq!(r.violations, 0, "{r:?}");
}

#[test]
fn without_faults_nobody_waits_out_a_timeout() {
    // `iibt sim` is this team with the scenario's bus (swarm/src/sim.rs);
    // its goldens (tests/golden.rs) pin the decisions step by step
    for name in ["two-robot-goals.toml", "conflict-obstacle.toml", "factory.toml", "manipulation.toml"] {
        let (s, forest) = load(name);
        let sim = iibt_swarm::sim::run(&s, &forest).unwrap();
        let r = run(&s, &forest, timing(&s), &Faults::default(), 600_000).unwrap();
        finished_ok(&r);
        assert_eq!(r.finished.as_ref().unwrap().makespan, sim.makespan, "{name}");
        for (tick, cells) in &r.trace {
            for (id, cell) in cells {
                let i = sim.robots.iter().position(|x| x == id).unwrap();
                let want = sim.paths[i].get(*tick as usize).or(sim.paths[i].last()).copied();
                assert_eq!(Some(*cell as usize), want, "{name}: {id} at step {tick}");
            }
        }
        assert_eq!(r.timeouts, 0, "{name}: nobody had to give up on a peer");
        assert_eq!(r.lost, 0, "{name}");
    }
}

fn broken() -> Faults {
    Faults {
        seed: 7,
        drop: 0.05,
        delay_ms: (0, 40),
        partitions: vec![Partition {
            from_ms: 3_000,
            until_ms: 5_000,
            groups: vec![vec!["r1".into()], vec!["r2".into(), "r3".into()]],
        }],
        kills: vec![Kill { robot: "r2".into(), at_ms: 1_500, restart_after_ms: Some(1_200) }],
        ..Faults::default()
    }
}

#[test]
fn lost_and_late_messages_a_partition_and_a_killed_robot_do_not_break_the_factory() {
    let (s, forest) = load("factory.toml");
    let r = run(&s, &forest, timing(&s), &broken(), 600_000).unwrap();
    finished_ok(&r);
    assert!(r.lost > 0, "the bus lost nothing: {r:?}");
    eprintln!(
        "factory under faults: makespan {}, {} steps in {} virtual ms, {} copies delivered, {} lost, {} timeouts",
        r.finished.as_ref().unwrap().makespan,
        r.steps,
        r.end_ms,
        r.delivered,
        r.lost,
        r.timeouts
    );
}

#[test]
fn a_seed_gives_the_same_run_and_robots_killed_for_good_leave_the_others_waiting() {
    let (s, forest) = load("factory.toml");
    let a = run(&s, &forest, timing(&s), &broken(), 600_000).unwrap();
    let b = run(&s, &forest, timing(&s), &broken(), 600_000).unwrap();
    assert_eq!(a, b, "the same seed, the same run");
    // r3 killed for good: the others wait for it (pi_wait), nobody breaks a
    // rule, and the run does not succeed within the step limit
    let gone =
        Faults { kills: vec![Kill { robot: "r3".into(), at_ms: 800, restart_after_ms: None }], ..Faults::default() };
    let r = run(&s, &forest, timing(&s), &gone, 30_000).unwrap();
    assert_eq!(r.violations, 0, "{r:?}");
    assert!(r.finished.as_ref().is_none_or(|f| !f.success), "{r:?}");
    let last = &r.trace.last().unwrap().1;
    let early = &r.trace[20.min(r.trace.len() - 1)].1;
    assert_eq!(last, early, "the others do not move while r3 is missing");
}

#[test]
fn seeded_faults_never_break_a_rule_and_the_task_completes() {
    for name in ["two-robot-goals.toml", "conflict-obstacle.toml", "manipulation.toml"] {
        let (s, forest) = load(name);
        let ids: Vec<String> = s.robots.iter().map(|r| r.id.clone()).collect();
        for seed in 1..=10 {
            let faults = Faults::drawn(seed, &ids);
            let r = run(&s, &forest, timing(&s), &faults, 600_000).unwrap();
            let f = r.finished.as_ref().unwrap_or_else(|| panic!("{name} seed {seed}: no end by {} ms", r.end_ms));
            let rejected: Vec<_> =
                r.events.iter().filter(|e| matches!(e.kind, EventKind::Rejected { .. })).map(|e| &e.text).collect();
            assert!(f.success && r.violations == 0, "{name} seed {seed}: {faults:?}\n{f:?}, rejected: {rejected:?}");
        }
    }
}

#[test]
fn the_step_limit_counts_the_steps_the_whole_team_could_act() {
    // the factory ends in 22 steps; r3 away for 2.5 s (25 steps of 100 ms)
    // would make 47 under a limit of 35: the steps without it do not count
    let (mut s, forest) = load("factory.toml");
    s.max_steps = 35;
    let away = Faults {
        kills: vec![Kill { robot: "r3".into(), at_ms: 800, restart_after_ms: Some(2500) }],
        ..Faults::default()
    };
    let r = run(&s, &forest, timing(&s), &away, 600_000).unwrap();
    let f = r.finished.as_ref().unwrap_or_else(|| panic!("no end: {r:?}"));
    assert!(f.success && r.violations == 0, "{f:?}");
    assert!(f.makespan > s.max_steps, "the run took {} steps, the limit is {}", f.makespan, s.max_steps);
    // a robot that never comes back still ends the run, at 4 times the limit
    let gone =
        Faults { kills: vec![Kill { robot: "r3".into(), at_ms: 800, restart_after_ms: None }], ..Faults::default() };
    let r = run(&s, &forest, timing(&s), &gone, 600_000).unwrap();
    let f = r.finished.as_ref().unwrap_or_else(|| panic!("no end: {r:?}"));
    assert!(!f.success);
    assert_eq!(f.makespan, 4 * s.max_steps);
}
