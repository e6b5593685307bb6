//! `iibt sim` as a user runs it.

use std::path::PathBuf;
use std::process::{Command, Output};

fn scenario(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name).display().to_string()
}

fn iibt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iibt")).args(args).output().expect("the iibt binary runs")
}

#[test]
fn json_has_the_documented_keys() {
    let out = iibt(&["sim", &scenario("two-robot-goals.toml"), "--json", "--seed", "5"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["success"], true);
    assert_eq!(v["violations"], 0);
    assert!(v["makespan"].as_u64().unwrap() >= 6);
    let goals: Vec<u64> = ["r1", "r2"].iter().map(|r| v["robots"][r]["goal"].as_u64().unwrap()).collect();
    assert!(goals.contains(&24) && goals.contains(&26));
    assert_eq!(v["robots"]["r1"]["path"][0], 28);
    let d = &v["decisions"][0];
    assert!(d["robot"].is_string() && d["step"] == 0 && d["node"] == "navigate" && d["policy"].is_string());
    assert!(d["p"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let a = iibt(&["sim", &scenario("conflict-obstacle.toml"), "--json", "--seed", "9"]);
    let b = iibt(&["sim", &scenario("conflict-obstacle.toml"), "--json", "--seed", "9"]);
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn the_summary_names_goals_and_paths() {
    let out = iibt(&["sim", &scenario("two-robot-goals.toml")]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("two-robot-goals (seed 1): success"), "{text}");
    assert!(text.contains("0 violations") && text.contains("  r1: goal p2"), "{text}");
}

#[test]
fn bad_scenarios_and_missing_trees_exit_2() {
    let dir = std::env::temp_dir().join(format!("iibt-sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\ngoals = [99]\n[map]\nrows = [\"..\"]\n[[robots]]\nid = \"a\"\nstart = 0\n[task]\nkind = \"navigation\"\n").unwrap();
    let out = iibt(&["sim", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml:2:"), "{}", String::from_utf8_lossy(&out.stderr));
    let plain = dir.join("plain.toml");
    std::fs::write(&plain, "name = \"x\"\ngoals = [1]\n[map]\nrows = [\"..\"]\n[[robots]]\nid = \"a\"\nstart = 0\n[task]\nkind = \"navigation\"\n").unwrap();
    let out = iibt(&["sim", plain.to_str().unwrap(), "--tree", "traditional"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("names no traditional tree"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = iibt(&["sim", plain.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "one robot, one goal, the built-in tree");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn both_trees_of_every_scenario_reach_the_same_outcome() {
    for name in ["two-robot-goals", "conflict-obstacle", "factory", "manipulation"] {
        let mut outcomes = Vec::new();
        for tree in ["iibt", "traditional"] {
            let out = iibt(&["sim", &scenario(&format!("{name}.toml")), "--tree", tree, "--json"]);
            assert_eq!(out.status.code(), Some(0), "{name} --tree {tree}: {}", String::from_utf8_lossy(&out.stdout));
            let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(v["success"], true);
            assert_eq!(v["violations"], 0);
            outcomes.push(v);
        }
        // the same job done: every goal taken (navigation), the same
        // object on the same other (manipulation)
        let goals = |v: &serde_json::Value| {
            let mut g: Vec<u64> =
                v["robots"].as_object().unwrap().values().filter_map(|r| r["goal"].as_u64()).collect();
            g.sort_unstable();
            g
        };
        if name != "manipulation" {
            assert_eq!(goals(&outcomes[0]).len(), outcomes[0]["robots"].as_object().unwrap().len(), "{name}");
            assert_eq!(goals(&outcomes[1]).len(), goals(&outcomes[0]).len(), "{name}");
        }
        assert!(outcomes[1]["decisions"].as_array().unwrap().is_empty(), "the traditional tree infers nothing");
        assert!(!outcomes[0]["decisions"].as_array().unwrap().is_empty());
    }
}

#[test]
fn without_a_scenario_the_built_in_factory_runs() {
    let built_in = iibt(&["sim", "--json"]);
    assert_eq!(built_in.status.code(), Some(0), "{}", String::from_utf8_lossy(&built_in.stderr));
    let file = iibt(&["sim", &scenario("factory.toml"), "--json"]);
    assert_eq!(built_in.stdout, file.stdout, "the built-in scenario is scenarios/factory.toml");
    let traditional = iibt(&["sim", "--tree", "traditional"]);
    assert_eq!(traditional.status.code(), Some(0));
}

#[test]
fn the_bus_can_lose_and_delay_from_the_command_line() {
    let lossy = iibt(&["sim", &scenario("two-robot-goals.toml"), "--drop", "0.3", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&lossy.stdout).unwrap();
    let clean = iibt(&["sim", &scenario("two-robot-goals.toml"), "--json"]);
    let w: serde_json::Value = serde_json::from_slice(&clean.stdout).unwrap();
    assert!(
        v["messages"].as_u64() < w["messages"].as_u64(),
        "fewer intentions delivered: {} vs {}",
        v["messages"],
        w["messages"]
    );
    assert_eq!(v["violations"], 0);
    let late = iibt(&["sim", &scenario("two-robot-goals.toml"), "--delay", "1"]);
    assert!(late.status.code().is_some());
    let bad = iibt(&["sim", &scenario("two-robot-goals.toml"), "--drop", "2"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--drop is 2"));
}
