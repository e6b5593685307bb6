//! `iibt sim SCENARIO`: the scenario's World and Robots in one process, in
//! lockstep, deterministic for the seed; a summary or JSON at the end.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, Result};
use iibt::bt::Forest;
use iibt::robot::{SetupError, DEFAULT_TREE};
use iibt::scenario::Scenario;
use serde_json::{json, Map, Value};

use crate::error::{read_input, BadInput};

/// Arguments of `iibt sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Seed of the world's sensor noise (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Precision gamma of the robots' decisions (default: the scenario's
    /// `[inference] gamma`).
    #[arg(long)]
    gamma: Option<f64>,
    /// Print one JSON object: success, makespan, violations, robots, decisions.
    #[arg(long)]
    json: bool,
    /// Also write a report into this folder: index.html, trajectory.svg,
    /// battery.svg, one Q(pi) chart per decision and trace.jsonl.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// Reads a file named relative to the scenario's folder.
fn beside(scenario: &Path, name: &str) -> PathBuf {
    scenario.parent().unwrap_or(Path::new(".")).join(name)
}

/// Runs `iibt sim`.
pub fn run(args: &Args) -> Result<ExitCode> {
    let text = read_input(&args.scenario)?;
    let name = args.scenario.display().to_string();
    let mut read_map = |m: &str| {
        let p = beside(&args.scenario, m);
        std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    };
    let mut scenario = Scenario::parse(&text, &name, &mut read_map).map_err(|e| BadInput(e.to_string()))?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(g) = args.gamma {
        if !g.is_finite() || g < 0.0 {
            return Err(BadInput(format!("--gamma is {g}, expected a finite number >= 0")).into());
        }
        scenario.gamma = g;
    }
    let (tree_name, tree_text) = match &scenario.trees.iibt {
        Some(t) => {
            let p = beside(&args.scenario, t);
            (p.display().to_string(), read_input(&p)?)
        }
        None => ("the built-in navigation tree".to_string(), DEFAULT_TREE.to_string()),
    };
    let mut include = |path: &str, from: &str| -> Result<(String, String), String> {
        let full = Path::new(from).parent().unwrap_or(Path::new(".")).join(path);
        std::fs::read_to_string(&full)
            .map(|t| (full.display().to_string(), t))
            .map_err(|e| format!("cannot read {}: {e}", full.display()))
    };
    let forest = Forest::parse(&tree_text, &tree_name, &mut include).map_err(|e| BadInput(e.to_string()))?;
    let r = match iibt::sim::run(&scenario, &forest) {
        Ok(r) => r,
        Err(SetupError::Tree(e)) => return Err(BadInput(e.to_string()).into()),
        Err(SetupError::Model(e)) => return Err(anyhow!("{name}: {e}")),
    };
    if let Some(dir) = &args.report {
        crate::report::write(dir, &scenario, &r)?;
        eprintln!("report: {}", dir.join("index.html").display());
    }
    let mut out = std::io::stdout().lock();
    if args.json {
        let robots: Map<String, Value> = r
            .robots
            .iter()
            .enumerate()
            .map(|(i, id)| (id.clone(), json!({"goal": r.goals[i], "path": r.paths[i]})))
            .collect();
        let decisions: Vec<Value> = r
            .decisions
            .iter()
            .map(|d| json!({"robot": d.robot, "step": d.step, "node": d.node, "policy": d.policy, "p": d.p}))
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
        });
        writeln!(out, "{v}")?;
    } else {
        writeln!(out, "{} (seed {}): {}", scenario.name, scenario.seed, if r.success { "success" } else { "FAILED" })?;
        writeln!(
            out,
            "makespan {} steps, {} violations, {} decisions, {} messages",
            r.makespan,
            r.violations,
            r.decisions.len(),
            r.messages
        )?;
        for (i, id) in r.robots.iter().enumerate() {
            let goal = r.goals[i].map_or("none".to_string(), |g| format!("p{g}"));
            let path: Vec<String> = r.paths[i].iter().map(|c| format!("p{c}")).collect();
            writeln!(out, "  {id}: goal {goal}, path {}", path.join(" "))?;
        }
        for line in &r.log {
            writeln!(out, "  log: {line}")?;
        }
    }
    Ok(if r.success { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
