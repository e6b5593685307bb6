//! Task files (docs/TASK_FILE.md): a whole task model read from JSON, and
//! every refusal naming the file and the field.

use iibt::node::{Amount, Literal, Predicate, TaskFile};
use serde_json::{json, Value};

const DOCK: &str = include_str!("../../examples/docking/dock.task.json");

fn with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(DOCK).unwrap();
    edit(&mut v);
    v.to_string()
}

fn refused(text: &str) -> String {
    match TaskFile::parse(text, "t.json") {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_docking_task_file_reads_into_a_task_model() {
    let t = TaskFile::parse(DOCK, "dock.task.json").unwrap();
    assert_eq!(t.own_factor, 0);
    let names: Vec<&str> = t.policies.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["rest", "go", "go, rest"]);
    assert_eq!((t.stop, t.wait), (Some(0), 0));
    assert_eq!(t.c, vec![vec![0.0, 0.0, 2.0]]);
    assert_eq!(t.gamma, 4.0);
    let go = t.model.action_index(0, "go").unwrap();
    assert_eq!(t.prec[0][go], vec![Literal::parse("WayClear"), Literal::parse("!Docked")]);
    assert_eq!(t.predicates[0].1, Predicate::Belief { factor: 0, states: vec![2], threshold: 0.5 });
    assert_eq!(t.predicates[1], ("WayClear".to_string(), Predicate::External));
    let ruled = TaskFile::parse(
        &with(|v| v["rules"] = json!([{"when": "Docked", "modality": "o_self", "outcome": 2, "amount": "above_max"}])),
        "t.json",
    )
    .unwrap();
    assert_eq!(ruled.rules[0].amount, Amount::AboveMax);
}

#[test]
fn refusals_name_the_file_and_the_field() {
    let cases: Vec<(String, &str)> = vec![
        ("{".into(), "t.json: "),
        (with(|v| v["polices"] = json!([])), "unknown field `polices`"),
        (with(|v| v["model"]["factors"][0]["B"]["go"]["shape"] = json!([2, 3])), "t.json: model.factors[0].B"),
        (with(|v| v["own"] = json!("other")), "t.json: own: no factor \"other\" in the model"),
        (with(|v| v["prec"][0]["factor"] = json!("r9")), "t.json: prec[0].factor: no factor \"r9\""),
        (
            with(|v| v["prec"][0]["action"] = json!("fly")),
            "t.json: prec[0].action: no action \"fly\" of factor \"self\"",
        ),
        (
            with(|v| v["predicates"][0]["states"] = json!(["moon"])),
            "t.json: predicates[0].states[0]: no state \"moon\" of factor \"self\"",
        ),
        (with(|v| v["predicates"][0]["threshold"] = json!(1.5)), "t.json: predicates[0].threshold: is 1.5"),
        (
            with(|v| v["rules"] = json!([{"when": "Docked", "modality": "o_x", "outcome": 0, "amount": 1}])),
            "t.json: rules[0].modality: no modality \"o_x\"",
        ),
        (
            with(|v| v["rules"] = json!([{"when": "Docked", "modality": "o_self", "outcome": 3, "amount": 1}])),
            "t.json: rules[0].outcome: 3 is not an outcome of \"o_self\", which has 3",
        ),
        (
            with(|v| v["rules"] = json!([{"when": "Docked", "modality": "o_self", "outcome": 0, "amount": "lots"}])),
            "t.json: rules[0].amount: \"lots\", expected",
        ),
        (with(|v| v["stop"] = json!("sleep")), "t.json: stop: no policy \"sleep\" in model.policies"),
        (with(|v| v["stop_prec"] = json!(["go", "x"])), "t.json: stop_prec[1]: no policy \"x\""),
        (
            with(|v| {
                v.as_object_mut().unwrap().remove("wait");
            }),
            "missing field `wait`",
        ),
    ];
    for (text, want) in cases {
        let got = refused(&text);
        assert!(got.starts_with(want) || got.contains(want), "expected {want:?}, got {got:?}");
    }
}
