//! `iibt bench scale`: how an IIBT robot's tick grows with the team, in
//! process. Teams of N robots on a MovingAI map (random-32-32-10 unless
//! told, from the MovingAI folder, else the generator's map of that style;
//! warehouse-20-40-10-2-2 from the folder), with the process's peak
//! resident memory while each team is built and runs,
//! goals at random (`coord::instance`, no events), run as `iibt sim` runs
//! them (the protocol's state machines, `iibt_swarm::team`) for a few
//! steps. A robot's tick is timed over the call in which it ticks (the
//! observation or the last report it waited for in, its summary out): its
//! decision (Algorithm 1 over its candidates) and the filters' update. The
//! robot ticks per second count every call of the run (the peers' reports
//! and intentions each robot hears), not the building of the team.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use anyhow::{anyhow, Result};
use iibt::bt::Forest;
use iibt::coord::{instance, Events};
use iibt::node::DecisionTrace;
use iibt::robot::Extensions;
use iibt::world::{generate, Map, MapStyle};
use iibt_proto::messages as wire;
use iibt_swarm::team::{self, Faults, Observer};
use iibt_swarm::world::Timing;
use serde_json::json;

use crate::error::{read_input, BadInput};

/// Times the robots' ticks: from the bus's call into a robot to the
/// summary that call published, when the summary reports a decision; and
/// the span of all the calls.
struct Clock {
    last: Instant,
    first: Option<Instant>,
    end: Option<Instant>,
    ticks: Vec<f64>,
}

impl Observer for Clock {
    fn delivering(&mut self) {
        self.last = Instant::now();
        self.first.get_or_insert(self.last);
    }
    fn summary(&mut self, s: &wire::Summary, _: Vec<DecisionTrace>) {
        let now = Instant::now();
        if !s.decisions.is_empty() {
            self.ticks.push((now - self.last).as_secs_f64());
        }
        self.end = Some(now);
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The map `name` when `dir` (default ../shared/data/maps) has it, else
/// the generator's map of that style for random-32-32-10; and its name.
fn map(dir: Option<&Path>, name: &str) -> Result<(Map, String)> {
    let default = Path::new("../shared/data/maps");
    let dir = dir.unwrap_or(default);
    let path = dir.join(format!("{name}.map"));
    if path.exists() {
        let text = read_input(&path)?;
        let g = Map::parse_movingai(&text).map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
        return Ok((g, name.into()));
    }
    if name == "random-32-32-10" {
        return Ok((generate(32, 32, MapStyle::Random(0.1), 1), "random-32-32-10 (generated)".into()));
    }
    Err(BadInput(format!(
        "--map {name}: no {} (give the folder of MovingAI maps with --maps; the generator makes only random-32-32-10)",
        path.display()
    ))
    .into())
}

/// The process's peak resident memory since the last [`reset_peak`], in
/// MB (`VmHWM` of /proc/self/status); `None` where there is no such file.
fn peak_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Starts the peak of [`peak_mb`] again from the memory held now (Linux:
/// 5 written to /proc/self/clear_refs).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Runs the scale benchmark and prints its table (or one JSON object per
/// team size).
pub fn print(
    forest: &Forest,
    robots: &[usize],
    (steps, seed): (u64, u64),
    maps: Option<&Path>,
    map_name: &str,
    json: bool,
) -> Result<()> {
    let (grid, name) = map(maps, map_name)?;
    let mut out = std::io::stdout().lock();
    if !json {
        writeln!(
            out,
            "IIBT robots on {name}, instance seed {seed}, {steps} steps at most, in process (iibt_swarm::team)"
        )?;
        writeln!(out)?;
        writeln!(
            out,
            "| robots | robot ticks | mean tick | p50 | p99 | robot ticks per second | peak memory | end | violations |"
        )?;
        writeln!(out, "|---:|---:|---:|---:|---:|---:|---:|---|---:|")?;
    }
    for &n in robots {
        reset_peak();
        let Some(mut s) = instance(&name, &grid, n, seed, Events::None) else {
            return Err(BadInput(format!("--robots {n}: {name} has too few free cells")).into());
        };
        s.max_steps = steps;
        let mut clock = Clock { last: Instant::now(), first: None, end: None, ticks: Vec::new() };
        let timing = Timing::with_period(s.tick_ms);
        let limit = (steps + 2) * 10_000;
        let run = team::run_observed(&s, forest, &Extensions::default(), timing, &Faults::default(), limit, &mut clock)
            .map_err(|e| anyhow!("{}: {e}", s.name))?;
        let end = match &run.finished {
            Some(f) if f.success => format!("solved at step {}", f.makespan),
            // (no events: a run fails by reaching the limit)
            Some(_) | None => format!("not solved in {} steps", run.steps),
        };
        let wall = match (clock.first, clock.end) {
            (Some(a), Some(b)) => (b - a).as_secs_f64(),
            _ => f64::NAN,
        };
        let mut t = clock.ticks;
        t.sort_by(f64::total_cmp);
        let mean = t.iter().sum::<f64>() / t.len().max(1) as f64;
        let (p50, p99) = (quantile(&t, 0.5), quantile(&t, 0.99));
        let rate = t.len() as f64 / wall;
        let peak = peak_mb();
        if json {
            let row = json!({"map": name, "robots": n, "seed": seed, "steps": run.steps, "ticks": t.len(),
                "mean_ms": mean * 1e3, "p50_ms": p50 * 1e3, "p99_ms": p99 * 1e3, "ticks_per_s": rate,
                "peak_mb": peak, "success": run.finished.as_ref().map(|f| f.success),
                "makespan": run.finished.as_ref().map(|f| f.makespan), "violations": run.violations});
            writeln!(out, "{row}")?;
        } else {
            let peak = peak.map_or("-".to_string(), |mb| format!("{mb:.0} MB"));
            writeln!(
                out,
                "| {n} | {} | {:.2} ms | {:.2} ms | {:.2} ms | {rate:.0} | {peak} | {end} | {} |",
                t.len(),
                mean * 1e3,
                p50 * 1e3,
                p99 * 1e3,
                run.violations
            )?;
        }
    }
    Ok(())
}
