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
    // a lossy run may take more steps: fewer intentions heard a step
    let per_step = |x: &serde_json::Value| x["messages"].as_f64().unwrap() / x["makespan"].as_f64().unwrap();
    assert!(
        per_step(&v) < per_step(&w),
        "fewer intentions delivered a step: {} in {} steps vs {} in {}",
        v["messages"],
        v["makespan"],
        w["messages"],
        w["makespan"]
    );
    assert_eq!(v["violations"], 0);
    let late = iibt(&["sim", &scenario("two-robot-goals.toml"), "--delay", "1"]);
    assert!(late.status.code().is_some());
    let bad = iibt(&["sim", &scenario("two-robot-goals.toml"), "--drop", "2"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--drop is 2"));
}

/// A scenario file in a folder of its own, with `trees/` beside it holding
/// copies of the shipped trees: for runs that must fail at load.
fn write_scenario(dir: &std::path::Path, name: &str, text: &str) -> String {
    std::fs::create_dir_all(dir.join("trees")).unwrap();
    for tree in ["navigation-iibt.xml", "factory-iibt.xml"] {
        let from = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/trees").join(tree);
        std::fs::copy(from, dir.join("trees").join(tree)).unwrap();
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

const TWO: &str = r#"name = "two"
goals = [24, 26]
[map]
generate = { style = "empty", width = 7, height = 7 }
[[robots]]
id = "r1"
start = 28
charger = 27
battery = { capacity = 100.0, drain = 1.0, low = 20.0, charge = 40.0 }
[[robots]]
id = "r2"
start = 2
[[events]]
at_step = 2
set_battery = { robot = "r1", level = 10.0 }
[task]
kind = "navigation"
[trees]
iibt = "trees/factory-iibt.xml"
"#;

#[test]
fn what_the_trees_cannot_do_is_refused_before_the_run() {
    let dir = std::env::temp_dir().join(format!("iibt-sim-load-{}", std::process::id()));
    // the good one runs
    let good = write_scenario(&dir, "good.toml", TWO);
    assert_eq!(iibt(&["sim", &good]).status.code(), Some(0), "{}", stderr(&iibt(&["sim", &good])));
    // a battery event for a tree without a battery branch
    let no_branch = write_scenario(&dir, "nobranch.toml", &TWO.replace("factory-iibt.xml", "navigation-iibt.xml"));
    let out = iibt(&["sim", &no_branch]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("nobranch.toml: events[0].set_battery: r1's tree"), "{err}");
    assert!(err.contains("no battery branch"), "{err}");
    // an IIBT node naming a task the scenario does not have
    let typo = dir.join("trees/typo.xml");
    std::fs::write(
        &typo,
        "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"M\">\n  <IIBT task=\"navigat\"/>\n</BehaviorTree>\n</root>\n",
    )
    .unwrap();
    let typo_s = write_scenario(
        &dir,
        "typo.toml",
        &TWO.replace("factory-iibt.xml", "typo.xml")
            .replace("[[events]]\nat_step = 2\nset_battery = { robot = \"r1\", level = 10.0 }\n", ""),
    );
    let out = iibt(&["sim", &typo_s]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("typo.xml:3:1: <IIBT task=\"navigat\">"), "{err}");
    assert!(err.contains("its tasks are \"navigate\""), "{err}");
    assert_eq!(err.lines().count(), 1, "one line, not one per tick: {err}");
    // a tree file that is not there names the scenario, its line and its key
    let missing = write_scenario(&dir, "missing.toml", &TWO.replace("factory-iibt.xml", "nope.xml"));
    let out = iibt(&["sim", &missing]);
    assert_eq!(out.status.code(), Some(2));
    let line = TWO.lines().position(|l| l.starts_with("iibt = ")).unwrap() + 1;
    let want = format!("missing.toml:{line}:1: trees.iibt: cannot read");
    assert!(stderr(&out).contains(&want), "{}", stderr(&out));
    // the scenario's own checks, through the command
    let few = write_scenario(&dir, "few.toml", &TWO.replace("goals = [24, 26]", "goals = [24]"));
    let out = iibt(&["sim", &few]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("few.toml:2:9: goals: has 1 cells for 2 robots"), "{}", stderr(&out));
    for (bad, part) in [
        ("goals = [24, \"p24\"]", "goals[1]: cell 24 is goals[0] already"),
        ("goals = [-1, 26]", "goals[0]: -1 is negative"),
        ("name = \"two\"\nmax_steps = 0", "max_steps: is 0"),
    ] {
        let what = if bad.starts_with("name") { "name = \"two\"" } else { "goals = [24, 26]" };
        let f = write_scenario(&dir, "bad.toml", &TWO.replace(what, bad));
        let out = iibt(&["run", &f, "--port", "0"]);
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains(part), "{bad}: {}", stderr(&out));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn events_are_reported_at_the_step_the_file_names() {
    let out = iibt(&["sim", &scenario("factory.toml"), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let at = |text: &str| {
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["event"].as_str().unwrap().contains(text))
            .map(|e| e["step"].clone())
    };
    // scenarios/factory.toml: at_step = 1 (p23), 11 (p31), 12 (r3's battery)
    assert_eq!(at("obstacle added at p23"), Some(1.into()), "{}", v["events"]);
    assert_eq!(at("obstacle added at p31"), Some(11.into()), "{}", v["events"]);
    assert_eq!(at("r3's battery set to 15"), Some(12.into()), "{}", v["events"]);
}

#[test]
fn negative_and_zero_values_get_our_message_not_a_flag_tip() {
    for (args, part) in [
        (vec!["sim", "--drop", "-0.1"], "--drop is -0.1, expected a probability in [0, 1]"),
        (vec!["sim", "--gamma", "-1"], "--gamma is -1"),
        (vec!["ctl", "battery", "r1", "-5", "--port", "1"], "battery level -5: expected a number >= 0"),
        (vec!["run", "--period-ms", "0"], "--period-ms"),
        (vec!["run", "--stall-timeout", "0"], "--stall-timeout"),
        (vec!["robot", "--id", "r1", "--peer-timeout-ms", "0"], "--peer-timeout-ms"),
    ] {
        let out = iibt(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains(part), "{args:?}: {err}");
        assert!(!err.contains("to pass '-"), "{args:?}: {err}");
    }
}

#[test]
fn robot_leaves_in_tree_run_say_they_need_a_robot() {
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/trees/factory-iibt.xml");
    let out = iibt(&["tree", "run", f.to_str().unwrap(), "--ticks", "1"]);
    let err = stderr(&out);
    assert!(
        err.contains("BatteryEnough needs a robot and its world (run the tree with iibt sim or iibt run)"),
        "{err}"
    );
}

/// A new folder of this test's, and the text of two-robot-goals.toml with
/// its trees named where they are, to be changed and written there.
fn two_robot_goals_elsewhere(name: &str) -> (PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("iibt-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scenario("two-robot-goals.toml")).unwrap();
    let trees = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/trees");
    (dir, text.replace("\"trees/", &format!("\"{}/", trees.display())))
}

#[test]
fn a_failed_run_says_a_goal_walled_off_and_since_when() {
    // two-robot-goals with p26 walled in at step 1: nobody can reach it
    let (dir, text) = two_robot_goals_elsewhere("walled");
    let walls: String =
        [19, 25, 27, 33].iter().map(|c| format!("\n[[events]]\nat_step = 1\nadd_obstacle = {c}\n")).collect();
    let file = dir.join("walled.toml");
    std::fs::write(&file, format!("{text}{walls}")).unwrap();
    let out = iibt(&["sim", file.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let why: Vec<&str> = v["why"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    assert!(why.iter().any(|w| w.contains("cannot reach a goal left (p26) since step 1")), "{why:?}");
    assert!(why.iter().any(|w| w.contains("step limit (30 steps")), "{why:?}");
    let text = String::from_utf8_lossy(&iibt(&["sim", file.to_str().unwrap()]).stdout).to_string();
    assert!(text.contains("  why: ") && text.contains("cannot reach a goal left (p26)"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_run_says_who_waits_for_whom_since_when() {
    // the traditional tree on the stations: r3 stops behind r2
    let out = iibt(&["sim", &scenario("stations.toml"), "--tree", "traditional", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let why = v["why"].to_string();
    assert!(
        why.contains("r3 stood still at aisle_3 from step 3 to the end") && why.contains("waiting for r2"),
        "{why}"
    );
    // a run that succeeds says no why
    let ok = iibt(&["sim", &scenario("stations.toml"), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(v["why"], serde_json::json!([]));
}

#[test]
fn mistakes_point_at_where_to_look() {
    let (dir, base) = two_robot_goals_elsewhere("mistakes");
    let battery = "start = 2\nbattery = { capacity = 100.0, drain = 2.0, low = 20.0, charge = 40.0, level = -5.0 }";
    let cases = [
        ("dup", base.replace("id = \"r2\"", "id = \"r1\""), "robot \"r1\" is defined twice (first at line "),
        ("battery", base.replace("start = 2\n", &format!("{battery}\n")), "robots[1].battery.level: is -5, expected"),
        ("tree", base.replace("navigation-iibt.xml", "nothere.xml"), ".toml:"),
        ("key", base.replace("max_steps = 30", "max_step = 30"), "; did you mean `max_steps`?"),
    ];
    for (name, text, said) in cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = iibt(&["sim", file.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(said), "{name}: {err}");
    }
    // the missing tree's line in the scenario
    let line = base.lines().position(|l| l.starts_with("iibt = ")).unwrap() + 1;
    let err = String::from_utf8_lossy(&iibt(&["sim", dir.join("tree.toml").to_str().unwrap()]).stderr).to_string();
    assert!(err.contains(&format!("tree.toml:{line}:1: trees.iibt: cannot read")), "{err}");
    let out = iibt(&["sim", &scenario("crowd-16.toml"), "--tree", "traditional"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("trees/navigation-traditional.xml"));
    let _ = std::fs::remove_dir_all(&dir);
}
