//! `iibt sim [SCENARIO]`: the scenario's world and robots in one process
//! (`iibt_swarm::sim`: the daemons' state machines on a virtual clock),
//! deterministic for the seed; a progress bar, then a summary or JSON, and
//! a report on request. Without a scenario: the paper's factory scenario,
//! built in.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use iibt::robot::Extensions;
use iibt::scenario::Scenario;
use iibt_swarm::sim::SimResult;
use serde_json::{json, Map, Value};

use crate::error::BadInput;
use crate::load::{load, setup_error, Loaded, TreeKind};
use crate::progress::Progress;

/// Arguments of `iibt sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML); default: the paper's factory scenario
    /// (scenarios/factory.toml), built in.
    scenario: Option<PathBuf>,
    /// Seed of the world's sensor noise (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Precision gamma of the robots' decisions (default: the scenario's
    /// `[inference] gamma`).
    #[arg(long, allow_negative_numbers = true)]
    gamma: Option<f64>,
    /// Probability that the bus loses a message between robots (an
    /// intention or a summary; default: the scenario's `[bus] drop`).
    #[arg(long, allow_negative_numbers = true)]
    drop: Option<f64>,
    /// Steps (of the scenario's `tick_ms`) a message between robots takes
    /// on the bus (default: the scenario's `[bus] delay_steps`).
    #[arg(long)]
    delay: Option<u64>,
    /// Which of the scenario's trees every robot runs.
    #[arg(long, value_enum, default_value_t = TreeKind::Iibt)]
    tree: TreeKind,
    /// Print one JSON object: scenario, seed, success, makespan, violations,
    /// robots (goal and path of each), decisions, messages, replans, events
    /// (step and text) and log.
    #[arg(long)]
    json: bool,
    /// Also write a report into this folder: index.html, trajectory.svg,
    /// battery.svg, one Q(pi) chart per decision and trace.jsonl.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// Runs `iibt sim`.
pub fn run(args: &Args, ext: &Extensions) -> Result<ExitCode> {
    let Loaded { mut scenario, forest, name } = load(args.scenario.as_deref(), args.tree)?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(g) = args.gamma {
        if !g.is_finite() || g < 0.0 {
            return Err(BadInput(format!("--gamma is {g}, expected a finite number >= 0")).into());
        }
        scenario.gamma = g;
    }
    if let Some(d) = args.drop {
        if !(0.0..=1.0).contains(&d) {
            return Err(BadInput(format!("--drop is {d}, expected a probability in [0, 1]")).into());
        }
        scenario.bus.drop = d;
    }
    if let Some(d) = args.delay {
        scenario.bus.delay_steps = d;
    }
    // on stderr, drawn only when it is a terminal
    let mut progress = Progress::new(&scenario, scenario.name.clone());
    let r = iibt_swarm::sim::run_with(&scenario, &forest, ext, &mut |s| {
        progress.step(s.tick, s.robots.iter().map(|(_, c, _)| *c as usize))
    });
    progress.finish();
    let r = r.map_err(|e| setup_error(&name, e))?;
    print(&scenario, &r, args.json)?;
    // after the summary, so that a report that cannot be written loses nothing
    if let Some(dir) = &args.report {
        crate::report::write(dir, &scenario, &r)?;
        eprintln!("report: {}", dir.join("index.html").display());
    }
    Ok(if r.success { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Prints a run's summary (or with `json` one JSON object) on stdout: what
/// `iibt sim` and `iibt run` end with.
pub fn print(scenario: &Scenario, r: &SimResult, json: bool) -> Result<()> {
    let events = &r.event_texts;
    let why = iibt_swarm::why::failed(scenario, r);
    let args_json = json;
    let replans = r.replans();
    let mut out = std::io::stdout().lock();
    if args_json {
        let robots: Map<String, Value> = r
            .robots
            .iter()
            .enumerate()
            .map(|(i, id)| (id.clone(), json!({"goal": r.goals[i], "path": r.paths[i]})))
            .collect();
        let decisions: Vec<Value> = r
            .decisions
            .iter()
            .map(|d| json!({"robot": d.robot, "step": d.step, "node": d.node, "policy": d.policy, "p": d.p, "own": d.own}))
            .collect();
        let v = json!({
            "scenario": scenario.name,
            "seed": scenario.seed,
            "success": r.success,
            "makespan": r.makespan,
            "violations": r.violations,
            "robots": robots,
            "decisions": decisions,
            "messages": r.messages,
            "replans": replans,
            "events": events.iter().map(|(step, e)| json!({"step": step, "event": e})).collect::<Vec<_>>(),
            "log": r.log,
            "why": why,
        });
        writeln!(out, "{v}")?;
    } else {
        writeln!(out, "{} (seed {}): {}", scenario.name, scenario.seed, if r.success { "success" } else { "FAILED" })?;
        writeln!(
            out,
            "makespan {} steps, {} violations, {} decisions, {} replans, {} messages",
            r.makespan,
            r.violations,
            r.decisions.len(),
            replans,
            r.messages
        )?;
        for (i, id) in r.robots.iter().enumerate() {
            let goal = r.goals[i].map_or("none".to_string(), |g| match scenario.map.is_grid() {
                true => {
                    let (x, y) = scenario.map.coords(g);
                    format!("{} [{x}, {y}]", scenario.map.name(g))
                }
                false => scenario.map.name(g),
            });
            let path: Vec<String> = r.paths[i].iter().map(|&c| scenario.map.name(c)).collect();
            writeln!(out, "  {id}: goal {goal}, path {}", path.join(" "))?;
        }
        for line in &r.log {
            writeln!(out, "  log: {line}")?;
        }
        for line in &why {
            writeln!(out, "  why: {line}")?;
        }
    }
    Ok(())
}
