//! The paper's section 6.2 decisions, reproduced from the shipped model files.

use iibt::infer::{ModelFile, Normalize};

fn decide(text: &str) -> (usize, f64, String) {
    let file = ModelFile::parse(text, Normalize::Reject).expect("shipped model file is valid");
    let r = file.model.infer_policies(&file.inputs).expect("decision is consistent");
    let sum: f64 = r.q.iter().sum();
    assert!((sum - 1.0).abs() < 1e-12, "posterior sums to {sum}");
    (r.map, r.q[r.map], file.inputs.policies[r.map].name.clone())
}

#[test]
fn stage1_moves_r1_while_r2_idles() {
    let (map, p, name) = decide(include_str!("../../scenarios/models/manipulation-stage1.json"));
    assert_eq!((map, name.as_str()), (3, "pi3"), "paper: pi3 = (moveTo, idle)");
    assert!((p - 0.255).abs() < 0.005, "paper: P(pi3) = 0.255, got {p}");
}

#[test]
fn stage2_picks_once_at_the_goal() {
    let (map, p, name) = decide(include_str!("../../scenarios/models/manipulation-stage2.json"));
    assert_eq!((map, name.as_str()), (7, "pi7"), "paper: pi7 = (pick, idle)");
    assert!((p - 0.205).abs() < 0.005, "paper: P(pi7) = 0.205, got {p}");
}

#[test]
fn paper_raw_a_needs_normalize() {
    // The paper's A has columns summing to 0.975: rejected as is, accepted
    // with --normalize, and then the same decision.
    let text = include_str!("../../scenarios/models/manipulation-stage1.json");
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    let raw: Vec<f64> = (0..16).map(|k| if k % 5 == 0 { 0.9 } else { 0.025 }).collect();
    for m in v["modalities"].as_array_mut().unwrap() {
        m["A"]["data"] = serde_json::json!(raw);
    }
    let raw_text = v.to_string();
    let err = ModelFile::parse(&raw_text, Normalize::Reject).unwrap_err();
    assert_eq!(err.path(), "modalities[0].A");
    assert!(err.message().contains("column 0 sums to 0.975"), "{err}");
    let file = ModelFile::parse(&raw_text, Normalize::Columns).unwrap();
    let r = file.model.infer_policies(&file.inputs).unwrap();
    assert_eq!(r.map, 3);
    assert!((r.q[3] - 0.2552).abs() < 1e-3);
}
