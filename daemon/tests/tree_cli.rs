//! `iibt tree` as a user runs it.

use std::path::PathBuf;
use std::process::{Command, Output};

fn repo(path: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(path).display().to_string()
}

fn iibt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iibt")).args(args).output().expect("the iibt binary runs")
}

fn stdout(out: &Output) -> String {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn run_prints_statuses_and_blackboard() {
    let f = repo("core/tests/bt/fixtures/sequence.xml");
    let text = stdout(&iibt(&["tree", "run", &f, "--ticks", "3"]));
    assert_eq!(text, "tick 1: SUCCESS\ntick 2: SUCCESS\ntick 3: FAILURE\n");
    let v: serde_json::Value =
        serde_json::from_str(&stdout(&iibt(&["tree", "run", &f, "--ticks", "3", "--json"]))).unwrap();
    assert_eq!(v["statuses"], serde_json::json!(["SUCCESS", "SUCCESS", "FAILURE"]));
    assert_eq!(v["blackboard"]["c"], 3);
    assert_eq!(v["blackboard"]["done"], 2);
}

#[test]
fn run_uses_the_virtual_clock() {
    let dir = std::env::temp_dir().join(format!("iibt-tree-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("sleep.xml");
    std::fs::write(&f, r#"<root BTCPP_format="4"><BehaviorTree ID="M"><Sleep msec="250"/></BehaviorTree></root>"#)
        .unwrap();
    let text = stdout(&iibt(&["tree", "run", f.to_str().unwrap(), "--ticks", "4", "--tick-ms", "100"]));
    assert_eq!(text, "tick 1: RUNNING\ntick 2: RUNNING\ntick 3: RUNNING\ntick 4: SUCCESS\n");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stats_counts_like_the_paper() {
    let f = repo("daemon/tests/trees/paper_r1.xml");
    let v: serde_json::Value = serde_json::from_str(&stdout(&iibt(&["tree", "stats", &f, "--json"]))).unwrap();
    assert_eq!(
        v,
        serde_json::json!({"sequence": 1, "fallback": 1, "condition": 1, "action": 3, "decorator": 0, "other": 0, "total": 6, "depth": 3})
    );
    let table = stdout(&iibt(&["tree", "stats", &f]));
    assert!(table.contains("total          6") && table.contains("depth          3"), "{table}");
}

#[test]
fn show_draws_the_tree() {
    let f = repo("daemon/tests/trees/paper_r1.xml");
    let text = stdout(&iibt(&["tree", "show", &f]));
    assert_eq!(
        text,
        "Sequence\n├── Fallback\n│   ├── IsReached\n│   └── IsHolding(Bottle) (IIBT)\n├── IsPlaced(Bottle,Plate) (IIBT)\n└── MoveTo\n"
    );
}

#[test]
fn model_lists_the_iibt_node_for_groot2() {
    let text = stdout(&iibt(&["tree", "model"]));
    assert!(text.contains("<Action ID=\"IIBT\">"), "{text}");
    assert!(text.contains("<input_port name=\"timeout_ms\" type=\"int\" default=\"1000\">"), "{text}");
    assert!(!text.contains("ID=\"Sequence\""));
    assert!(stdout(&iibt(&["tree", "model", "--builtin"])).contains("<Control ID=\"Sequence\">"));
}

#[test]
fn declared_but_unimplemented_leaves_fail_with_a_reason() {
    let f = repo("daemon/tests/trees/paper_r1.xml");
    let out = iibt(&["tree", "run", &f, "--ticks", "1"]);
    assert_eq!(stdout(&out), "tick 1: FAILURE\n");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("IsReached is declared but not implemented"), "{err}");
}

#[test]
fn load_errors_exit_2_with_file_line_column() {
    let dir = std::env::temp_dir().join(format!("iibt-tree-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.xml");
    std::fs::write(&f, "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"M\">\n    <Sequence><Retry/></Sequence>\n  </BehaviorTree>\n</root>\n").unwrap();
    let out = iibt(&["tree", "run", f.to_str().unwrap(), "--ticks", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.xml:3:15: unknown node type \"Retry\""), "{err}");
    let missing = iibt(&["tree", "stats", "/nonexistent.xml"]);
    assert_eq!(missing.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
