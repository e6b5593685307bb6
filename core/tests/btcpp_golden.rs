//! Differential tests against BehaviorTree.CPP: every fixture in
//! tests/bt/fixtures is ticked here as BT.CPP's tickExactlyOnce, and the root
//! statuses and the root blackboard must equal what BT.CPP 4.8.2 produced
//! (tests/bt/golden, written by tools/btcpp_golden.py from the behaviortreepy
//! wheel: golden values from an independent source).

use std::path::Path;

use iibt::bt::{Blackboards, Forest, Registry, Value};

fn no_include(path: &str, _: &str) -> Result<(String, String), String> {
    Err(format!("fixtures include nothing, asked for {path}"))
}

/// BT.CPP prints doubles as "3.500000": compare numbers as numbers.
fn same_value(ours: &Value, theirs: &str) -> bool {
    match (ours.as_f64(), theirs.parse::<f64>()) {
        (Some(a), Ok(b)) if ours.is_number() || matches!(ours, Value::Str(_)) => (a - b).abs() < 1e-9,
        _ => ours.to_string() == theirs,
    }
}

#[test]
fn fixtures_tick_as_btcpp() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bt");
    let mut checked = 0;
    let mut entries: Vec<_> = std::fs::read_dir(dir.join("fixtures")).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for path in entries {
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let golden: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("golden").join(format!("{name}.json"))).unwrap())
                .unwrap();
        let want: Vec<&str> = golden["statuses"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
        let forest = Forest::parse(&text, &format!("{name}.xml"), &mut no_include).unwrap_or_else(|e| panic!("{e}"));
        let mut tree = forest.instantiate(&Registry::<()>::with_builtins(), None).unwrap_or_else(|e| panic!("{e}"));
        let got: Vec<String> =
            (0..want.len()).map(|k| tree.tick_exactly_once(k as u64 * 10, &mut ()).as_str().to_string()).collect();
        assert_eq!(got, want, "{name}: statuses (log: {:?})", tree.take_log());
        for (key, value) in golden["blackboard"].as_object().unwrap() {
            let ours = tree.blackboards().get(Blackboards::ROOT, key);
            match value.as_str() {
                None => assert!(ours.is_none(), "{name}: [{key}] was never written in BT.CPP, ours holds {ours:?}"),
                Some(theirs) => {
                    let ours = ours.unwrap_or_else(|| panic!("{name}: [{key}] missing, BT.CPP has {theirs:?}"));
                    assert!(same_value(ours, theirs), "{name}: [{key}] is {ours:?}, BT.CPP has {theirs:?}");
                }
            }
        }
        for (key, _) in tree.blackboards().entries(Blackboards::ROOT) {
            assert!(golden["blackboard"].get(key).is_some(), "{name}: [{key}] is ours only");
        }
        checked += 1;
    }
    assert!(checked >= 15, "only {checked} fixtures");
}
