//! The example's own leaves, predicate and task model run in one process
//! (`docking sim`) and as daemons over Zenoh on loopback (`docking run`):
//! both robots dock, their Beacon leaves say so, and both drivers end the
//! same way.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn docking(args: &[&str]) -> Output {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("docking.toml");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_docking"));
    cmd.args(args).arg(scenario).arg("--json");
    cmd.output().expect("docking runs")
}

fn json(out: &Output) -> Value {
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn docked(v: &Value) {
    assert_eq!(v["success"], true, "{v}");
    assert_eq!(v["violations"], 0, "{v}");
    assert_eq!(v["robots"]["r1"]["goal"], 24, "r1 ends on its dock");
    assert_eq!(v["robots"]["r2"]["goal"], 20, "r2 ends on its dock");
    let log: Vec<&str> = v["log"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    for want in ["r1 step", "Beacon: docked at p24", "r2 step", "Beacon: docked at p20"] {
        assert!(log.iter().any(|l| l.contains(want)), "the Beacon leaf logged {want:?}: {log:?}");
    }
    // every decision was the task file's
    let policies: Vec<&str> = v["decisions"].as_array().unwrap().iter().filter_map(|d| d["policy"].as_str()).collect();
    assert!(!policies.is_empty());
    assert!(policies.iter().all(|p| ["rest", "go", "go, rest"].contains(p)), "{policies:?}");
}

#[test]
fn the_examples_team_docks_in_sim_and_as_daemons_and_both_end_the_same_way() {
    let sim = json(&docking(&["sim"]));
    docked(&sim);
    let daemons = json(&docking(&["run", "--port", "0"]));
    docked(&daemons);
    for key in ["robots", "makespan", "decisions", "log"] {
        assert_eq!(sim[key], daemons[key], "{key}: in one process and as daemons");
    }
}
