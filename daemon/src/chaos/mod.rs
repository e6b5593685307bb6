//! `iibt chaos`: the seeded fault suite over real daemons. Each run starts
//! the scenario's world and robots (hosts of their own in network
//! namespaces, or processes on loopback), kills a robot and restarts it,
//! and adds a second fault that takes turns by run: a partition, a
//! SIGSTOP longer than the lease, the world killed and restarted on its
//! state file, a partial mesh (two robots cut from each other, both still
//! linked to the world's router), random packet loss, netem delay. Every
//! run is then checked from what an observer saw (`record`): the task
//! done within a bound after the last heal, no two robots on one cell or
//! swapping, no robot moving in a step its tree said it waits, no action
//! rejected, no daemon panicked, every alive set whole again. The table
//! at the end is docs/RELIABILITY.md's.

mod lab;
mod plan;
mod record;
mod runner;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::{anyhow, Context, Result};

use crate::error::BadInput;
use crate::load::{load, TreeKind};
use lab::Lab;
use plan::Kind;
use runner::{Outcome, Setup};

/// Arguments of `iibt chaos`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML); default: the built-in factory scenario.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// How many runs (every run kills a robot; the second faults take
    /// turns, so 7n runs have n of each kind).
    #[arg(long, default_value_t = 140, value_parser = clap::value_parser!(u64).range(1..))]
    runs: u64,
    /// The suite's seed: the same seed gives the same faults.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run only run K of the suite (to look at one that failed).
    #[arg(long, value_name = "K")]
    only: Option<u64>,
    /// Runs at a time, each on hosts of its own.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=16))]
    parallel: u64,
    /// The world's step period, milliseconds.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    period_ms: u64,
    /// How long a run may go on after its last fault healed, seconds.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(1..))]
    bound_s: u64,
    /// Fail when network namespaces cannot be made (else the network
    /// faults are skipped, each with the reason, on loopback).
    #[arg(long)]
    require_netns: bool,
    /// Where the runs' folders go (logs, the world's state); a run that
    /// broke an invariant keeps its folder. Default: a temporary folder.
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
}

/// Runs `iibt chaos`.
pub fn run(args: &Args) -> Result<ExitCode> {
    crate::net::init_tracing("warn");
    let loaded = load(args.scenario.as_deref(), TreeKind::Iibt)?;
    let ids: Vec<String> = loaded.scenario.robots.iter().map(|r| r.id.clone()).collect();
    if ids.len() < 2 {
        return Err(BadInput(format!("{}: the chaos suite needs at least 2 robots", loaded.name)).into());
    }
    if let Some(k) = args.only.filter(|k| *k >= args.runs) {
        return Err(BadInput(format!("--only {k}: the suite has runs 0 to {}", args.runs - 1)).into());
    }
    let dir =
        args.dir.clone().unwrap_or_else(|| std::env::temp_dir().join(format!("iibt-chaos-{}", std::process::id())));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let setup = Setup {
        exe: std::env::current_exe().context("cannot find the iibt binary")?,
        scenario: args.scenario.clone(),
        ids: ids.clone(),
        period_ms: args.period_ms,
        bound_ms: args.bound_s * 1000,
        dir: dir.clone(),
    };
    let runs: Vec<u64> = match args.only {
        Some(k) => vec![k],
        None => (0..args.runs).collect(),
    };
    let slots = (args.parallel as usize).min(runs.len());
    let mut labs = Vec::new();
    for slot in 0..slots {
        match Lab::namespaces(slot, ids.len() + 1) {
            Ok(l) => labs.push(l),
            Err(e) if args.require_netns => return Err(anyhow!("network namespaces are required: {e:#}")),
            Err(e) => {
                eprintln!("chaos: no network namespaces ({e:#}): processes on loopback, network faults skipped");
                drop(labs);
                labs = (0..slots).map(|_| Lab::loopback(ids.len() + 1)).collect::<Result<_>>()?;
                break;
            }
        }
    }
    if let Err(e) = &labs[0].netem {
        eprintln!("chaos: netem faults skipped: {e}");
    }
    eprintln!(
        "chaos: {} runs of {} ({} robots, {} ms steps), seed {}, {slots} at a time, on {}",
        runs.len(),
        loaded.name,
        ids.len(),
        args.period_ms,
        args.seed,
        if labs[0].is_networked() { "network namespaces" } else { "loopback" }
    );
    let next = AtomicUsize::new(0);
    let outcomes = Mutex::new(Vec::new());
    let started = std::time::Instant::now();
    std::thread::scope(|s| {
        for lab in &labs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&k) = runs.get(i) else { break };
                let faults = plan::draw(args.seed, k, ids.len());
                let o = runner::run(&setup, lab, k, &faults);
                eprintln!("{}", line(&o, &ids));
                if o.held() {
                    let _ = std::fs::remove_dir_all(&o.dir);
                }
                if let Ok(mut v) = outcomes.lock() {
                    v.push(o);
                }
            });
        }
    });
    let mut outcomes = outcomes.into_inner().map_err(|_| anyhow!("a run's thread panicked"))?;
    outcomes.sort_by_key(|o| o.run);
    print!("{}", table(&outcomes, started.elapsed().as_secs()));
    let failed: Vec<&Outcome> = outcomes.iter().filter(|o| !o.held()).collect();
    if failed.is_empty() {
        let _ = std::fs::remove_dir(&dir);
        return Ok(ExitCode::SUCCESS);
    }
    for o in &failed {
        eprintln!("chaos: run {} broke an invariant; its logs: {}", o.run, o.dir.display());
        eprintln!("       again alone: iibt chaos --seed {} --runs {} --only {}", args.seed, args.runs, o.run);
    }
    Ok(ExitCode::from(1))
}

/// A run's line in the log.
fn line(o: &Outcome, ids: &[String]) -> String {
    let faults: Vec<String> = o
        .faults
        .iter()
        .map(|(f, why)| match why {
            None => f.describe(ids),
            Some(_) => format!("{} (skipped)", f.describe(ids)),
        })
        .collect();
    let verdict = if o.held() { "ok".to_string() } else { format!("BROKEN: {}", o.broken().join("; ")) };
    let end = match o.finished {
        Some((s, m)) => format!("{} at step {m}", if s { "success" } else { "failure" }),
        None => "not finished".into(),
    };
    let relinks = if o.relinks > 0 { format!(" ({} sessions opened again)", o.relinks) } else { String::new() };
    format!("run {:>3}: {}; {end}{relinks}: {verdict}", o.run, faults.join(", "))
}

/// The suite's table (Markdown).
fn table(outcomes: &[Outcome], seconds: u64) -> String {
    let mut s = String::new();
    s += &format!("\n{} runs in {seconds} s\n\n", outcomes.len());
    s += "| fault | tried | skipped | overlapping another | recovered | worst heal to progress (ms) |\n";
    s += "|---|---:|---:|---:|---:|---:|\n";
    let mut reasons = std::collections::BTreeMap::new();
    for kind in Kind::ALL {
        let mut tried = 0;
        let mut skipped = 0;
        let mut overlapping = 0;
        let mut recovered = 0;
        let mut worst: Option<u64> = None;
        for o in outcomes {
            let mut progress = o.progress_ms.iter();
            for (f, why) in &o.faults {
                if let Some(w) = why {
                    if f.kind == kind {
                        skipped += 1;
                        reasons.insert(kind.name(), w.clone());
                    }
                    continue;
                }
                let p = progress.next().copied().flatten();
                if f.kind != kind {
                    continue;
                }
                tried += 1;
                if o.faults.iter().any(|(g, w)| w.is_none() && g != f && g.overlaps(f)) {
                    overlapping += 1;
                }
                if p.is_some() || o.finished.is_some_and(|(s, _)| s) {
                    recovered += 1;
                }
                if let Some(p) = p {
                    worst = Some(worst.map_or(p, |w| w.max(p)));
                }
            }
        }
        if tried + skipped == 0 {
            continue;
        }
        let worst = worst.map_or("-".to_string(), |w| w.to_string());
        s += &format!("| {} | {tried} | {skipped} | {overlapping} | {recovered} | {worst} |\n", kind.name());
    }
    for (kind, why) in reasons {
        s += &format!("\n{kind} skipped: {why}\n");
    }
    let count = |f: &dyn Fn(&Outcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let n = outcomes.len();
    let rows: [(&str, usize); 8] = [
        ("the task done, within the bound after the last heal", count(&|o| o.finished.is_some_and(|(s, _)| s))),
        ("no action rejected by the world", count(&|o| o.rejected == Some(0))),
        ("0 vertex conflicts", count(&|o| o.breaches.vertex.is_empty())),
        ("0 edge (swap) conflicts", count(&|o| o.breaches.edge.is_empty())),
        ("no robot moved while its tree waited", count(&|o| o.breaches.moved_while_waiting.is_empty())),
        ("no daemon panicked", count(&|o| o.panics.is_empty())),
        ("alive sets whole again", count(&|o| o.alive_gap.is_none())),
        ("steps went on through a partial mesh", count(&|o| o.steps_while_cut.is_none_or(|x| x > 0))),
    ];
    s += "\n| invariant | held in | broken in |\n|---|---:|---:|\n";
    for (name, held) in rows {
        s += &format!("| {name} | {held} | {} |\n", n - held);
    }
    let worst_end = outcomes.iter().filter_map(|o| o.heal_to_end_ms).max();
    let errors = count(&|o| o.error.is_some());
    let steps: usize = outcomes.iter().map(|o| o.checked.0).sum();
    let waits: usize = outcomes.iter().map(|o| o.checked.1).sum();
    s += &format!("\nchecked on {steps} steps seen with the next, {waits} of a robot's with its tree waiting\n");
    let relinks: usize = outcomes.iter().map(|o| o.relinks).sum();
    let relinked = count(&|o| o.relinks > 0);
    s += &format!(
        "sessions opened again by a robot whose link to a peer was broken on one side: {relinks}, in {relinked} runs\n"
    );
    s += &format!(
        "\nruns that held every invariant: {} of {n}; worst time from the last heal to the end: {}; runs the driver could not carry out: {errors}\n",
        count(&|o| o.held()),
        worst_end.map_or("-".to_string(), |w| format!("{w} ms")),
    );
    s
}
