//! `iibt sim SCENARIO --report DIR`: a folder one can open in a browser after
//! a run. `index.html` (self-contained, relative links) shows the summary,
//! each robot's path, `trajectory.svg` (the map with every path),
//! `battery.svg` (levels per step) and one bar chart of Q(pi) per decision
//! (`q/<robot>-<step>-<k>.svg`, like the paper's figures of policy
//! posteriors); `trace.jsonl` holds every decision trace, one JSON object a
//! line. The pictures are SVG drawn with plotters (its own text, no fonts).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{anyhow, Context, Result};
use iibt::node::{DecisionTrace, Outcome, Sparse};
use iibt::scenario::Scenario;
use iibt_swarm::sim::SimResult;
use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use serde_json::json;

mod battery;
mod html;
mod q;
mod trajectory;

/// Writes the report of run `r` of `scenario` into `dir` (created if need
/// be): `index.html`, `trajectory.svg`, `battery.svg`, `trace.jsonl` and
/// `q/*.svg`. Fails, naming the path, when a file cannot be written.
pub fn write(dir: &Path, scenario: &Scenario, r: &SimResult) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create the report folder {}", dir.display()))?;
    let qdir = dir.join("q");
    std::fs::create_dir_all(&qdir).with_context(|| format!("cannot create the report folder {}", qdir.display()))?;
    let names = q_names(&r.traces);
    for ((robot, step, t), name) in r.traces.iter().zip(&names) {
        save(dir, name, &q::chart(robot, *step, t)?)?;
    }
    save(dir, "trajectory.svg", &trajectory::chart(scenario, r)?)?;
    save(dir, "battery.svg", &battery::chart(scenario, r)?)?;
    save(dir, "trace.jsonl", &trace_jsonl(&r.traces))?;
    save(dir, "index.html", &html::page(scenario, r, &names))?;
    Ok(())
}

/// The relative file name of each trace's chart: `q/<robot>-<step>-<k>.svg`,
/// k counting that robot's traces at that step.
fn q_names(traces: &[(String, u64, DecisionTrace)]) -> Vec<String> {
    let mut seen: HashMap<(&str, u64), usize> = HashMap::new();
    traces
        .iter()
        .map(|(robot, step, _)| {
            let k = seen.entry((robot.as_str(), *step)).or_default();
            let name = format!("q/{}-{step:03}-{k}.svg", file_safe(robot));
            *k += 1;
            name
        })
        .collect()
}

/// A robot id as a file name: letters, digits, `-`, `_` and `.` kept, the
/// rest `_`.
fn file_safe(id: &str) -> String {
    let s: String = id.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    if s.is_empty() || s.starts_with('.') {
        format!("_{s}")
    } else {
        s
    }
}

fn save(dir: &Path, name: &str, text: &str) -> Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// The lower-case name of an outcome, as in trace.jsonl.
fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Execute => "execute",
        Outcome::Wait => "wait",
        Outcome::Stop => "stop",
        Outcome::Timeout => "timeout",
        Outcome::Hold => "hold",
    }
}

fn trace_jsonl(traces: &[(String, u64, DecisionTrace)]) -> String {
    let mut out = String::new();
    for (robot, step, t) in traces {
        let v = json!({
            "robot": robot,
            "step": step,
            "task": t.task,
            "at_ms": t.at_ms,
            "candidates": t.candidates,
            "q": t.q,
            "chosen": t.chosen,
            "rounds": t.rounds,
            "f": t.f,
            "outcome": outcome_name(t.outcome),
            "holds": t.holds,
            "c": t.c.iter().map(Sparse::to_dense).collect::<Vec<_>>(),
            "l": t.l.iter().map(Sparse::to_dense).collect::<Vec<_>>(),
        });
        let _ = writeln!(out, "{v}");
    }
    out
}

/// Robot i's colour: a qualitative palette (no amber, which marks
/// obstacles), then hues a golden angle apart.
fn robot_colour(i: usize) -> RGBColor {
    const PALETTE: [RGBColor; 8] = [
        RGBColor(0x1f, 0x77, 0xb4),
        RGBColor(0xd6, 0x27, 0x28),
        RGBColor(0x2c, 0xa0, 0x2c),
        RGBColor(0x94, 0x67, 0xbd),
        RGBColor(0x17, 0xbe, 0xcf),
        RGBColor(0xe3, 0x77, 0xc2),
        RGBColor(0x8c, 0x56, 0x4b),
        RGBColor(0x39, 0x3b, 0x79),
    ];
    if let Some(c) = PALETTE.get(i) {
        return *c;
    }
    let h = ((i - PALETTE.len()) as f64 * 137.508 + 15.0) % 360.0;
    let l = [0.35, 0.5, 0.42][i % 3];
    let c = (1.0 - (2.0 * l - 1.0_f64).abs()) * 0.7;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let byte = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    RGBColor(byte(r), byte(g), byte(b))
}

/// What drawing on an SVG area can fail with.
type DrawError = DrawingAreaErrorKind<std::io::Error>;

/// Draws a `w` x `h` SVG picture into a string.
fn svg(
    what: &str,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), DrawError>,
) -> Result<String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        root.fill(&WHITE).and_then(|_| draw(&root)).and_then(|_| root.present()).map_err(|e| anyhow!("{what}: {e}"))?;
    }
    Ok(out)
}

/// `text` cut to `n` characters, an ellipsis marking the cut.
fn truncate(text: &str, n: usize) -> String {
    if text.chars().count() <= n {
        text.to_string()
    } else {
        let mut s: String = text.chars().take(n.saturating_sub(1)).collect();
        s.push('…');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_names_count_traces_per_robot_and_step() {
        let t = |r: &str, s: u64| (r.to_string(), s, dummy());
        let names = q_names(&[t("r1", 0), t("r2", 0), t("r1", 0), t("r1", 12), t("a/b", 3)]);
        assert_eq!(names, ["q/r1-000-0.svg", "q/r2-000-0.svg", "q/r1-000-1.svg", "q/r1-012-0.svg", "q/a_b-003-0.svg"]);
    }

    #[test]
    fn colours_are_distinct() {
        let c: std::collections::HashSet<(u8, u8, u8)> =
            (0..40).map(robot_colour).map(|RGBColor(r, g, b)| (r, g, b)).collect();
        assert_eq!(c.len(), 40);
    }

    #[test]
    fn truncate_keeps_short_text() {
        assert_eq!(truncate("pi3", 5), "pi3");
        assert_eq!(truncate("abcdefgh", 5), "abcd…");
    }

    pub(super) fn dummy() -> DecisionTrace {
        DecisionTrace {
            task: "navigate".into(),
            at_ms: 0,
            c: vec![],
            l: vec![],
            holds: vec![],
            candidates: vec!["pi0".into(), "pi1".into()],
            q: vec![0.25, 0.75],
            chosen: "pi1".into(),
            own: iibt::node::Meaning::Unknown,
            rounds: 1,
            f: 0.5,
            outcome: Outcome::Execute,
        }
    }
}
