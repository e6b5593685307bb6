//! `iibt infer` as a user runs it: output, exit codes, error messages.

use std::path::PathBuf;
use std::process::{Command, Output};

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn iibt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iibt")).args(args).output().expect("the iibt binary runs")
}

fn stage(n: u8) -> String {
    repo(&format!("scenarios/models/manipulation-stage{n}.json")).display().to_string()
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

#[test]
fn json_has_the_documented_keys() {
    let v = json_of(&iibt(&["infer", "--model", &stage(1), "--json"]));
    assert_eq!(v["G"].as_array().map(Vec::len), Some(16));
    assert_eq!(v["posterior"].as_array().map(Vec::len), Some(16));
    assert!(v["F"].is_f64());
    assert_eq!(v["map"], 3);
    assert_eq!(v["map_name"], "pi3");
    let p = v["posterior"][3].as_f64().unwrap();
    assert!((p - 0.255).abs() < 0.005, "{p}");
    assert!(v.get("seconds_per_decision").is_none());
}

#[test]
fn without_a_model_it_decides_the_built_in_one() {
    let out = iibt(&["infer"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("manipulation-stage1 (built in): 2 factors"), "{text}");
    assert!(text.contains("MAP: pi3 (moveTo,idle) with Q = 0.255"), "{text}");
}

#[test]
fn table_marks_the_map_policy() {
    let out = iibt(&["infer", "--model", &stage(2)]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let map_line = text.lines().find(|l| l.contains("<- MAP")).expect("a MAP row");
    assert!(map_line.starts_with("pi7 ") && map_line.contains("(pick,idle)"), "{map_line}");
    assert!(text.contains("MAP: pi7 (pick,idle) with Q = 0.204"), "{text}");
}

#[test]
fn repeat_reports_seconds_per_decision() {
    let v = json_of(&iibt(&["infer", "--model", &stage(1), "--json", "--repeat", "50"]));
    let s = v["seconds_per_decision"].as_f64().expect("seconds_per_decision");
    assert!(s > 0.0 && s.is_finite());
    let bad = iibt(&["infer", "--model", &stage(1), "--repeat", "0"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn update_beliefs_prints_the_state_posterior() {
    // Stage 2 observes R1 at loc: from the uniform prior D would say free,
    // but the file's belief already says loc; after one pick (B_pick), the
    // observation "loc" pulls the belief back towards loc.
    let v = json_of(&iibt(&["infer", "--model", &stage(2), "--json", "--update-beliefs", "--after", "pick,idle"]));
    let r1: Vec<f64> = serde_json::from_value(v["beliefs"]["r1"].clone()).unwrap();
    assert_eq!(r1.len(), 4);
    assert!((r1.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    // prior after pick: hold 0.97, loc 0.03; likelihood of "loc": 0.923 vs 0.0256
    let expect_loc = 0.03 * (0.9 / 0.975) / (0.03 * (0.9 / 0.975) + 0.97 * (0.025 / 0.975));
    assert!((r1[0] - expect_loc).abs() < 1e-9, "{r1:?}");
    assert_eq!(v["state_iterations"], 1);
    let bad = iibt(&["infer", "--model", &stage(2), "--update-beliefs", "--after", "pick,fly"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown action \"fly\""));
}

#[test]
fn bad_input_names_file_and_path_and_exits_2() {
    let dir = std::env::temp_dir().join(format!("iibt-infer-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(stage(1)).unwrap();
    let bad = text.replacen("0.9230769230769231", "0.9", 1);
    assert_ne!(bad, text, "fixture text changed: update the test");
    let path = dir.join("bad.json");
    std::fs::write(&path, bad).unwrap();
    let out = iibt(&["infer", "--model", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.json: modalities[0].A: column 0 sums to 0.97"), "{err}");
    // --normalize accepts the same file
    assert!(iibt(&["infer", "--model", path.to_str().unwrap(), "--normalize"]).status.success());

    let missing = iibt(&["infer", "--model", "/nonexistent/model.json"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/model.json: cannot read"));

    std::fs::write(&path, "{ \"factors\": [ }").unwrap();
    let syntax = iibt(&["infer", "--model", path.to_str().unwrap()]);
    assert_eq!(syntax.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&syntax.stderr).contains("line 1 column"));
    std::fs::remove_dir_all(&dir).ok();
}
