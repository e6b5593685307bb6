//! `iibt bench coord` end to end on small instances: every method reports
//! a row, the centralized controller and the IIBT trees solve them, and bad
//! flags exit 2.

use std::path::Path;
use std::process::{Command, Output};

/// One test at a time: the swarm benchmarks time real daemons, and the
/// coordination and fault sweeps beside them would take the two cores.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn iibt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iibt")).args(args).output().unwrap()
}

fn rows(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn generated_empty_map_three_robots() {
    let _one = one_at_a_time();
    let out =
        iibt(&["bench", "coord", "--generate", "--map", "empty-8-8", "--robots", "3", "--instances", "2", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let rows = rows(&out);
    let methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(methods, ["IIBT", "traditional", "PIBT", "centralized"]);
    for r in &rows {
        assert_eq!(r["runs"], 2);
        assert_eq!(r["violations"], 0, "{r}");
        assert_eq!(r["success_rate"], 1.0, "{r}");
        assert!(r["mean_makespan"].as_f64().unwrap() > 0.0);
        // the makespan is the last arrival; every tree is done at it or
        // after (once it estimates the team home)
        let (arrived, done) = (r["mean_makespan"].as_f64().unwrap(), r["mean_done"].as_f64().unwrap());
        assert!(done >= arrived, "{r}");
    }
    assert!(rows[0]["makespan_ratio"].as_f64().unwrap() >= 1.0, "no one beats the centralized controller here");
    assert!(rows.iter().all(|r| r["makespan_optimal_ratio"].is_null()), "with events the bound is not reported");
}

#[test]
fn without_events_no_method_beats_the_optimal_lower_bound() {
    let _one = one_at_a_time();
    let args = "bench coord --generate --map empty-8-8 --robots 4 --instances 3 --events none --json";
    let out = iibt(&args.split(' ').collect::<Vec<_>>());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    for r in rows(&out) {
        let ratio = r["makespan_optimal_ratio"].as_f64().unwrap_or_else(|| panic!("no bound: {r}"));
        assert!(ratio >= 1.0, "{} beat the lower bound: {r}", r["method"]);
    }
}

#[test]
fn the_movingai_maps_load_when_present() {
    let _one = one_at_a_time();
    let maps = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/maps");
    if !maps.join("empty-8-8.map").exists() {
        eprintln!("SKIPPED: {} is absent (the MovingAI maps are not part of the project)", maps.display());
        return;
    }
    let out = iibt(&[
        "bench",
        "coord",
        "--maps",
        maps.to_str().unwrap(),
        "--map",
        "empty-8-8",
        "--robots",
        "3",
        "--instances",
        "1",
        "--events",
        "none",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("MovingAI maps from") && text.contains("| empty-8-8 | 3 | centralized | 100% (1/1)"),
        "{text}"
    );
}

#[test]
fn bad_flags_exit_2() {
    let out = iibt(&["bench", "coord", "--map", "nowhere-1-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--map nowhere-1-1"));
    let out = iibt(&["bench", "coord", "--maps", "/nonexistent", "--map", "empty-8-8"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/empty-8-8.map"));
    // a map the generator has no style for comes from a folder only
    let out = iibt(&["bench", "coord", "--generate", "--map", "maze-32-32-2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--map maze-32-32-2: the generator makes no such map"));
}

#[test]
fn swarm_benchmarks_measure_what_they_say() {
    let _one = one_at_a_time();
    let out = iibt(&["bench", "latency", "--messages", "50", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v = &rows(&out)[0];
    let (raw, ours) = (v["raw"]["p50_us"].as_f64().unwrap(), v["intention"]["p50_us"].as_f64().unwrap());
    assert!(raw > 0.0 && ours > 0.0 && v["ratio_p50"].as_f64().unwrap() > 0.0, "{v}");
    assert!(v["bytes"].as_u64().unwrap() > 100);

    let two = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-robot-goals.toml");
    // a slow world: the kill lands while r2 still has steps to wait through
    let out = iibt(&["bench", "kill", two.to_str().unwrap(), "--runs", "1", "--period-ms", "300", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v = &rows(&out)[0];
    assert_eq!(v["runs"].as_array().unwrap().len(), 1, "r1's peer: {v}");
    for r in v["runs"].as_array().unwrap() {
        assert!(r["gone_ms"].as_f64().unwrap() <= r["wait_ms"].as_f64().unwrap(), "counted gone before waiting: {r}");
    }

    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/two-robot-goals.toml");
    let out = iibt(&["bench", "cpu", scenario.to_str().unwrap(), "--seconds", "1", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v = &rows(&out)[0];
    assert_eq!(v["robots"], 2);
    assert!(v["robot_cores"].as_f64().unwrap() >= 0.0 && v["steps"].as_u64().unwrap() >= 1, "{v}");
    // timed by the world's step messages: the steps fill the window, and
    // the world never steps faster than its period (100 ms) by much
    let (steps, wall) = (v["steps"].as_f64().unwrap(), v["wall_s"].as_f64().unwrap());
    assert!((v["steps_per_s"].as_f64().unwrap() * wall - steps).abs() < 1e-6, "{v}");
    let (p50, max) = (v["step_ms"]["p50"].as_f64().unwrap(), v["step_ms"]["max"].as_f64().unwrap());
    assert!(p50 > 50.0 && max >= p50, "{v}");
}

#[test]
fn faults_runs_the_protocol_under_seeded_faults_and_reports_per_scenario() {
    let _one = one_at_a_time();
    let s = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/conflict-obstacle.toml");
    let out = iibt(&["bench", "faults", s.to_str().unwrap(), "--seeds", "3", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let rows = rows(&out);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["scenario"], "conflict-obstacle");
    assert_eq!(rows[0]["runs"], 3);
    assert_eq!(rows[0]["failed_seeds"], serde_json::json!([]), "{}", rows[0]);
    assert!(rows[0]["mean_makespan"].as_f64().unwrap() >= 5.0);
    let text = iibt(&["bench", "faults", s.to_str().unwrap(), "--seeds", "1"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("| conflict-obstacle | 1 | 1 | - | - |"));
    assert_eq!(iibt(&["bench", "faults", "--seeds", "0"]).status.code(), Some(2));
}

#[test]
fn scale_times_the_robots_ticks_per_team_size() {
    let _one = one_at_a_time();
    let out = iibt(&["bench", "scale", "--robots", "2,3", "--steps", "2", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let teams = rows(&out);
    assert_eq!(teams.iter().map(|r| r["robots"].as_u64().unwrap()).collect::<Vec<_>>(), [2, 3]);
    for r in &teams {
        // every robot decides at each of the two steps, each tick timed
        // over the call in which it ticks
        assert_eq!(r["ticks"].as_u64().unwrap(), 2 * r["robots"].as_u64().unwrap(), "{r}");
        let (p50, p99) = (r["p50_ms"].as_f64().unwrap(), r["p99_ms"].as_f64().unwrap());
        assert!(p50 > 0.0 && p99 >= p50, "{r}");
        // the process's peak memory while the team ran (Linux)
        let peak = r["peak_mb"].as_f64().unwrap_or_else(|| panic!("no peak memory: {r}"));
        assert!(peak > 1.0 && peak < 4096.0, "{r}");
    }
    // a held-out instance (another seed) run to its end: solved, with no
    // rejected move, the team stopping when done
    let out = iibt(&["bench", "scale", "--robots", "4", "--steps", "300", "--seed", "11", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let r = &rows(&out)[0];
    assert_eq!((r["seed"].as_u64(), r["success"].as_bool(), r["violations"].as_u64()), (Some(11), Some(true), Some(0)));
    let makespan = r["makespan"].as_u64().unwrap();
    assert!(makespan > 0 && r["steps"].as_u64().unwrap() < 300, "{r}");
    let bad = iibt(&["bench", "scale", "--robots", "0"]);
    assert_eq!(bad.status.code(), Some(2));
    let bad = iibt(&["bench", "scale", "--maps", "/nonexistent", "--map", "warehouse-20-40-10-2-2"]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("--map warehouse-20-40-10-2-2: no /nonexistent/warehouse-20-40-10-2-2.map"), "{err}");
}
