//! Bad model files: every one is an error naming the JSON path and what was
//! expected, never a panic.

use iibt::infer::{ErrorKind, ModelFile, Normalize};
use serde_json::{json, Value};

fn good() -> Value {
    json!({
        "factors": [
            {"name": "a", "states": ["x", "y"], "D": [0.5, 0.5],
             "B": {"stay": {"shape": [2, 2], "data": [1, 0, 0, 1]},
                   "flip": {"shape": [2, 2], "data": [0, 1, 1, 0]}}},
            {"name": "b", "states": ["u", "v", "w"],
             "B": {"stay": {"shape": [3, 3], "data": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}}
        ],
        "modalities": [
            {"name": "oa", "factors": ["a"], "A": {"shape": [2, 2], "data": [0.9, 0.2, 0.1, 0.8]},
             "C": [1, 0], "observation": 1},
            {"name": "ab", "factors": ["a", "b"], "A": {"shape": [2, 2, 3], "data": [1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 1, 1]}}
        ],
        "policies": [
            {"name": "p0", "steps": [["stay", "stay"], ["flip", "stay"]]},
            {"steps": [["flip", "stay"]]}
        ],
        "E": [1, 3],
        "gamma": 2.0
    })
}

fn err_of(v: &Value) -> iibt::infer::Error {
    ModelFile::parse(&v.to_string(), Normalize::Reject).expect_err("bad model must be rejected")
}

fn expect(mutate: impl FnOnce(&mut Value), path: &str, message_part: &str) {
    let mut v = good();
    mutate(&mut v);
    let e = err_of(&v);
    assert_eq!(e.path(), path, "error was: {e}");
    assert!(e.message().contains(message_part), "message {:?} lacks {message_part:?}", e.message());
}

#[test]
fn the_good_model_loads_with_defaults() {
    let f = ModelFile::parse(&good().to_string(), Normalize::Reject).unwrap();
    assert_eq!(f.inputs.policies[1].name, "pi1");
    assert_eq!(f.inputs.e, vec![0.25, 0.75]);
    assert_eq!(f.inputs.beliefs[1], vec![1.0 / 3.0; 3]);
    assert_eq!(f.inputs.c[1], vec![0.0, 0.0]);
    let r = f.model.infer_policies(&f.inputs).unwrap();
    assert_eq!(r.q.len(), 2);
}

#[test]
fn a_file_that_is_not_an_object_says_what_a_model_is() {
    for text in ["[1, 2]", "\"model\"", "3", "[]"] {
        let e = ModelFile::parse(text, Normalize::Reject).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Schema);
        assert!(e.message().contains("expected a model: a JSON object with \"factors\""), "{text}: {e}");
    }
    // a part that is not an object names its form, not a type of ours
    let mut v = good();
    v["factors"][0] = json!([1, 2]);
    let e = err_of(&v);
    assert_eq!(e.path(), "factors[0]");
    assert!(!e.message().contains("FileFactor"), "{e}");
    let mut v = good();
    v["policies"][0] = json!("pi0");
    let e = err_of(&v);
    assert!(e.message().contains("a policy: an object with \"steps\""), "{e}");
}

#[test]
fn malformed_json_names_line_and_column() {
    let e = ModelFile::parse("{\n  \"factors\": [\n", Normalize::Reject).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Syntax);
    assert!(e.to_string().contains("line 3"), "{e}");
}

#[test]
fn wrong_types_and_unknown_fields_name_the_path() {
    let mut v = good();
    v["modalities"][0]["A"]["data"][1] = json!("high");
    let e = err_of(&v);
    assert_eq!(e.kind(), ErrorKind::Schema);
    assert_eq!(e.path(), "modalities[0].A.data[1]");
    let mut v = good();
    v["factors"][0]["Bee"] = json!(1);
    let e = err_of(&v);
    assert_eq!(e.path(), "factors[0].Bee");
    assert!(e.message().contains("unknown field `Bee`"), "{e}");
    let mut v = good();
    v["efe"] = json!("curious");
    assert_eq!(err_of(&v).path(), "efe");
}

#[test]
fn shapes_and_lengths() {
    expect(|v| v["modalities"][0]["A"]["shape"] = json!([2, 3]), "modalities[0].A.shape", "expected [2, 2]");
    expect(
        |v| v["modalities"][0]["A"]["data"] = json!([0.9, 0.2, 0.1]),
        "modalities[0].A.data",
        "has 3 entries, expected 4",
    );
    expect(|v| v["factors"][1]["B"]["stay"]["shape"] = json!([3, 2]), "factors[1].B.stay.shape", "expected [3, 3]");
    expect(|v| v["factors"][0]["D"] = json!([1]), "factors[0].D", "expected 2");
    expect(|v| v["factors"][0]["belief"] = json!([0.2, 0.3, 0.5]), "factors[0].belief", "expected 2");
    expect(|v| v["modalities"][0]["C"] = json!([1, 0, 0]), "modalities[0].C", "expected 2");
    expect(|v| v["E"] = json!([1]), "E", "expected 2");
    expect(|v| v["modalities"][0]["observation"] = json!(2), "modalities[0].observation", "below 2");
}

#[test]
fn probabilities() {
    expect(
        |v| v["modalities"][0]["A"]["data"] = json!([0.9, 0.2, 0.075, 0.8]),
        "modalities[0].A",
        "column 0 sums to 0.975",
    );
    expect(
        |v| v["modalities"][1]["A"]["data"] = json!([1, 1, 1, 0, 0.5, 0, 0, 0, 0, 1, 1, 1]),
        "modalities[1].A",
        "column [1, 1] sums to 1.5",
    );
    expect(
        |v| v["factors"][0]["B"]["flip"]["data"] = json!([0, 1, -1, 0]),
        "factors[0].B.flip.data[2]",
        "expected a finite number >= 0",
    );
    expect(|v| v["factors"][0]["D"] = json!([0.5, 0.6]), "factors[0].D", "sums to 1.1");
    expect(|v| v["E"] = json!([0, 0]), "E", "sums to 0");
    expect(|v| v["E"] = json!([1, -1]), "E[1]", ">= 0");
    expect(|v| v["gamma"] = json!(-1), "gamma", ">= 0");
}

#[test]
fn names() {
    expect(|v| v["modalities"][1]["factors"] = json!(["a", "zz"]), "modalities[1].factors[1]", "unknown factor \"zz\"");
    expect(|v| v["modalities"][1]["factors"] = json!([]), "modalities[1].factors", "is empty");
    expect(|v| v["policies"][0]["steps"][1][0] = json!("jump"), "policies[0].steps[1][0]", "unknown action \"jump\"");
    expect(|v| v["factors"][1]["name"] = json!("a"), "factors[1].name", "already used");
    expect(|v| v["factors"][0]["states"] = json!([]), "factors[0].states", "is empty");
    expect(|v| v["factors"][0]["B"] = json!({}), "factors[0].B", "is empty");
}

#[test]
fn policies() {
    expect(|v| v["policies"] = json!([]), "policies", "is empty");
    expect(|v| v["policies"][1]["steps"] = json!([]), "policies[1].steps", "is empty");
    expect(
        |v| v["policies"][1]["steps"] = json!([["flip"]]),
        "policies[1].steps[0]",
        "has 1 actions, expected one per factor (2)",
    );
}

#[test]
fn normalize_renormalises_but_rejects_zero_columns() {
    let mut v = good();
    v["modalities"][0]["A"]["data"] = json!([0.9, 0.2, 0.075, 0.8]);
    let f = ModelFile::parse(&v.to_string(), Normalize::Columns).unwrap();
    assert!(f.model.infer_policies(&f.inputs).is_ok());
    v["modalities"][0]["A"]["data"] = json!([0, 0.2, 0, 0.8]);
    let e = ModelFile::parse(&v.to_string(), Normalize::Columns).unwrap_err();
    assert!(e.message().contains("column 0 sums to 0"), "{e}");
}

#[test]
fn garbage_never_panics() {
    for text in [
        "",
        "null",
        "[]",
        "{}",
        "{\"factors\": 3}",
        "{\"factors\": [], \"modalities\": [], \"policies\": []}",
        "\u{0}\u{1}",
    ] {
        assert!(ModelFile::parse(text, Normalize::Reject).is_err(), "{text:?}");
    }
    let mut v = good();
    v["modalities"][0]["A"]["shape"] = json!([]);
    assert!(ModelFile::parse(&v.to_string(), Normalize::Reject).is_err());
    v["modalities"][0]["A"]["shape"] = json!([0, 2]);
    assert!(ModelFile::parse(&v.to_string(), Normalize::Reject).is_err());
}
