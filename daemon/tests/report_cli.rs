//! `iibt sim SCENARIO --report DIR` as a user runs it: the folder's pictures,
//! trace and page agree with the run's JSON.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{SystemTime, UNIX_EPOCH};

use serde_json::Value;

fn scenario(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name).display().to_string()
}

fn iibt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iibt")).args(args).output().expect("the iibt binary runs")
}

/// A folder of its own under the temporary directory (not created).
fn fresh_dir(tag: &str) -> PathBuf {
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    std::env::temp_dir().join(format!("iibt-report-{tag}-{}-{nanos}", std::process::id()))
}

/// Runs the scenario with `--json --report DIR`; the JSON and the folder.
fn report(name: &str) -> (Value, PathBuf) {
    let dir = fresh_dir(name.trim_end_matches(".toml"));
    let out = iibt(&["sim", &scenario(name), "--json", "--report", dir.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains(&format!("report: {}", dir.join("index.html").display())), "{stderr}");
    (serde_json::from_slice(&out.stdout).unwrap(), dir)
}

/// The SVG files of the report, relative to it ("q/r1-000-0.svg").
fn svgs(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for sub in ["", "q"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            if name.ends_with(".svg") {
                out.insert(if sub.is_empty() { name } else { format!("{sub}/{name}") });
            }
        }
    }
    out
}

fn num(n: roxmltree::Node, attr: &str) -> f64 {
    n.attribute(attr).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

/// The fill of the (last drawn) filled rectangle that holds the point.
fn fill_at(doc: &roxmltree::Document, x: f64, y: f64) -> Option<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("rect") && n.attribute("fill").is_some_and(|f| f != "none"))
        .rfind(|n| {
            let (rx, ry) = (num(*n, "x"), num(*n, "y"));
            (rx..rx + num(*n, "width")).contains(&x) && (ry..ry + num(*n, "height")).contains(&y)
        })
        .and_then(|n| n.attribute("fill").map(str::to_string))
}

/// Where the label `text` is drawn.
fn text_at<'a>(doc: &'a roxmltree::Document, text: &str) -> Vec<roxmltree::Node<'a, 'a>> {
    doc.descendants().filter(|n| n.has_tag_name("text") && n.text().map(str::trim) == Some(text)).collect()
}

/// Everything `--report` promises, checked against the run's JSON.
fn check(name: &str) -> (Value, PathBuf) {
    let (v, dir) = report(name);
    let decisions = v["decisions"].as_array().unwrap();
    let robots = v["robots"].as_object().unwrap();
    let files = svgs(&dir);
    for f in &files {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{f} is not XML: {e}"));
    }
    assert!(files.contains("trajectory.svg") && files.contains("battery.svg"), "{files:?}");
    assert_eq!(files.iter().filter(|f| f.starts_with("q/")).count(), decisions.len());
    let first = &decisions[0];
    assert!(files.contains(&format!(
        "q/{}-{:03}-0.svg",
        first["robot"].as_str().unwrap(),
        first["step"].as_u64().unwrap()
    )));

    // one path per robot: a colour each, as many points as the path has moves
    let text = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let mut points: HashMap<&str, Vec<usize>> = HashMap::new();
    for p in doc.descendants().filter(|n| n.has_tag_name("polyline")) {
        let n = p.attribute("points").unwrap_or("").split_whitespace().count();
        points.entry(p.attribute("stroke").unwrap()).or_default().push(n);
    }
    assert_eq!(points.len(), robots.len(), "{points:?}");
    for (id, r) in robots {
        let mut path: Vec<u64> = r["path"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).collect();
        path.dedup();
        assert!(points.values().any(|ns| ns.contains(&path.len())), "{id}: {} cells, {points:?}", path.len());
    }

    // the trace, in the order of the decisions
    let trace = std::fs::read_to_string(dir.join("trace.jsonl")).unwrap();
    let lines: Vec<Value> = trace.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), decisions.len());
    for (t, d) in lines.iter().zip(decisions) {
        assert_eq!((&t["chosen"], &t["robot"], &t["step"]), (&d["policy"], &d["robot"], &d["step"]));
        assert_eq!(t["candidates"].as_array().unwrap().len(), t["q"].as_array().unwrap().len());
        assert!(t["outcome"].is_string() && t["rounds"].is_u64() && t["c"].is_array() && t["holds"].is_array());
    }

    // the page shows every picture
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains(v["scenario"].as_str().unwrap()));
    for f in &files {
        assert!(html.contains(&format!("src=\"{f}\"")), "index.html lacks {f}");
    }
    assert_eq!(html.matches("<img ").count(), files.len());
    (v, dir)
}

#[test]
fn two_robot_goals_report() {
    let (_, dir) = check("two-robot-goals.toml");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn factory_and_manipulation_reports() {
    // the "done when": iibt sim scenarios/factory.toml --report out/
    let (v, dir) = check("factory.toml");
    let battery = std::fs::read_to_string(dir.join("battery.svg")).unwrap();
    for id in ["r1", "r2", "r3"] {
        assert!(battery.contains(id), "battery.svg names {id}");
    }
    assert_eq!(v["success"], true);
    std::fs::remove_dir_all(&dir).ok();
    let (v, dir) = check("manipulation.toml");
    assert_eq!(v["success"], true);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn conflict_obstacle_report_shows_the_obstacle() {
    let (_, dir) = check("conflict-obstacle.toml");
    let text = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    // p30 is coloured unlike the free p31 beside it, with the step it came
    let at = |label: &str| {
        let t = text_at(&doc, label);
        assert_eq!(t.len(), 1, "label {label}");
        (num(t[0], "x"), num(t[0], "y"))
    };
    let (x30, y30) = at("p30");
    let (x31, y31) = at("p31");
    let obstacle = fill_at(&doc, x30, y30).unwrap();
    assert_ne!(Some(&obstacle), fill_at(&doc, x31, y31).as_ref());
    let step = doc
        .descendants()
        .filter(|n| n.has_tag_name("text") && n.text().is_some_and(|t| t.trim().starts_with('+')))
        .find(|n| fill_at(&doc, num(*n, "x"), num(*n, "y")).as_ref() == Some(&obstacle));
    assert!(step.is_some(), "no step written in p30's cell");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_report_folder_that_cannot_be_made_is_an_error_naming_it() {
    let out = iibt(&["sim", &scenario("two-robot-goals.toml"), "--report", "/proc/forbidden"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot create the report folder /proc/forbidden"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");

    let file = fresh_dir("file");
    std::fs::write(&file, "not a folder").unwrap();
    let under = file.join("report");
    let out = iibt(&["sim", &scenario("two-robot-goals.toml"), "--report", under.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&under.display().to_string()), "{stderr}");
    std::fs::remove_file(&file).ok();
}
