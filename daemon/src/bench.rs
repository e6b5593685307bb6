//! `iibt bench coord`: coordination quality of the IIBT trees against the
//! traditional trees and a centralized controller on random instances of
//! MovingAI maps (or the generator's maps of the same styles); the table
//! that docs/COORDINATION.md keeps. `latency`, `kill` and `cpu` measure
//! the daemons (swarmbench.rs).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use iibt::bt::Forest;
use iibt::coord::{instance, run_central, run_pibt, Events, Score};
use iibt::plan::makespan_lower_bound;
use iibt::robot::SetupError;
use iibt::scenario::Scenario;
use iibt::world::WorldEvent;
use iibt::world::{generate, Map, MapStyle};
use iibt_swarm::sim::SimResult;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::error::{read_input, BadInput};
use crate::load::TreeKind;

/// The IIBT tree of every robot: battery branch and one IIBT node.
const IIBT_TREE: &str = include_str!("../../scenarios/trees/factory-iibt.xml");
/// The traditional tree doing the same job.
const TRADITIONAL_TREE: &str = include_str!("../../scenarios/trees/navigation-traditional.xml");

/// Arguments of `iibt bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Success, makespan and violations of the IIBT trees, the traditional
    /// trees and a centralized controller on random instances: robots and
    /// goals at random, an obstacle injected on a robot's way, a battery drop.
    Coord {
        /// Folder of MovingAI maps with empty-8-8.map, random-32-32-10.map and
        /// room-32-32-4.map (default ../shared/data/maps when it exists, else
        /// the generator's maps of the same styles).
        #[arg(long, conflicts_with = "generate")]
        maps: Option<PathBuf>,
        /// Use the generator's maps even where the MovingAI files exist.
        #[arg(long)]
        generate: bool,
        /// Only these maps (empty-8-8, random-32-32-10, room-32-32-4; and,
        /// named here only, from the MovingAI folder: maze-32-32-2,
        /// random-32-32-20).
        #[arg(long = "map")]
        only: Vec<String>,
        /// Team sizes.
        #[arg(long, value_delimiter = ',', default_values_t = [3, 5, 8, 10])]
        robots: Vec<usize>,
        /// Instances per map and team size.
        #[arg(long, default_value_t = 10)]
        instances: u64,
        /// Seed of the first instance.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// What happens during a run: the obstacle and the battery drop,
        /// the obstacle only, or nothing (coordination alone).
        #[arg(long, value_enum, default_value_t = EventsArg::All)]
        events: EventsArg,
        /// Print one JSON object per row.
        #[arg(long)]
        json: bool,
    },
    /// One-way latency of an intention between two robot sessions over
    /// loopback against a raw Zenoh put to a subscriber.
    Latency {
        /// Round trips of each kind.
        #[arg(long, default_value_t = 2000)]
        messages: usize,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Time from SIGKILL of a robot daemon to its peers counting it gone and
    /// executing pi_wait.
    Kill {
        /// The scenario; its first robot is killed (default
        /// scenarios/two-robot-goals.toml: nobody leaves to charge there, so
        /// every pi_wait is the kill's).
        #[arg(default_value = "scenarios/two-robot-goals.toml")]
        scenario: PathBuf,
        /// Runs (a fresh swarm each).
        #[arg(long, default_value_t = 5)]
        runs: u32,
        /// The world's period, milliseconds.
        #[arg(long, default_value_t = 100)]
        period_ms: u64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// The protocol's state machines as a whole team in one process on a
    /// virtual clock, under seeded faults (drops, delays, a partition, a
    /// robot killed and restarted): runs that failed and rejected actions.
    Faults {
        /// The scenarios (default: the paper's four).
        #[arg(default_values = ["scenarios/two-robot-goals.toml", "scenarios/conflict-obstacle.toml", "scenarios/factory.toml", "scenarios/manipulation.toml"])]
        scenarios: Vec<PathBuf>,
        /// Seeds 1 to N per scenario.
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
        seeds: u64,
        /// Print one JSON object per scenario.
        #[arg(long)]
        json: bool,
    },
    /// How an IIBT robot's tick grows with the team, in process: per-robot
    /// tick (mean, p50, p99), robot ticks per second and peak memory for
    /// teams on a MovingAI map (random-32-32-10 unless told), and how the
    /// run ended (solved at a step, or still going at the step limit).
    Scale {
        /// Team sizes.
        #[arg(long, value_delimiter = ',', default_values_t = [10, 20, 50])]
        robots: Vec<usize>,
        /// Steps each team runs at most (a team that is done stops sooner).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        /// Seed of the instance (robots and goals at random, as `bench
        /// coord` makes them); another seed, another instance.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Folder of MovingAI maps (default ../shared/data/maps when it
        /// exists; without it, random-32-32-10 is the generator's map of
        /// that style).
        #[arg(long)]
        maps: Option<PathBuf>,
        /// The map, by its MovingAI name: random-32-32-10,
        /// warehouse-20-40-10-2-2, ...
        #[arg(long, default_value = "random-32-32-10")]
        map: String,
        /// Print one JSON object per team size.
        #[arg(long)]
        json: bool,
    },
    /// CPU of a scenario's robot daemons and world while they tick at its
    /// rate, and the world's steps per second and time between steps, from
    /// its step messages (from step 2 to the last step before the end).
    Cpu {
        /// The scenario (default scenarios/bench/swarm-20.toml).
        #[arg(default_value = "scenarios/bench/swarm-20.toml")]
        scenario: PathBuf,
        /// Which of its trees the robots run.
        #[arg(long, value_enum, default_value_t = TreeKind::Iibt)]
        tree: TreeKind,
        /// Longest measuring window, seconds.
        #[arg(long, default_value_t = 10)]
        seconds: u64,
        /// The robots as Zenoh clients of the world (it routes), not a
        /// full mesh of peers.
        #[arg(long)]
        via_world: bool,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum EventsArg {
    All,
    Obstacle,
    None,
}

/// The benchmark's maps: name and grid.
fn maps(dir: Option<&Path>, generate_only: bool, only: &[String]) -> Result<(Vec<(String, Map)>, String)> {
    let all = [
        ("empty-8-8", 8, MapStyle::Empty),
        ("random-32-32-10", 32, MapStyle::Random(0.10)),
        ("room-32-32-4", 32, MapStyle::Rooms(4)),
    ];
    // maps the generator has no style for: from the MovingAI folder, and
    // only when asked for by name
    let extra = ["maze-32-32-2", "random-32-32-20"];
    if let Some(bad) = only.iter().find(|m| !all.iter().any(|(n, _, _)| n == m) && !extra.contains(&m.as_str())) {
        return Err(BadInput(format!(
            "--map {bad}: expected empty-8-8, random-32-32-10, room-32-32-4, maze-32-32-2 or random-32-32-20"
        ))
        .into());
    }
    let styles: Vec<_> = all.into_iter().filter(|(n, _, _)| only.is_empty() || only.iter().any(|m| m == n)).collect();
    let asked: Vec<&str> = extra.into_iter().filter(|n| only.iter().any(|m| m == n)).collect();
    let default = Path::new("../shared/data/maps");
    let dir = dir.or_else(|| (!generate_only && default.join("empty-8-8.map").exists()).then_some(default));
    let mut out = Vec::new();
    let source = match dir {
        Some(d) => {
            let names = styles.iter().map(|(n, _, _)| *n).chain(asked);
            for name in names {
                let path = d.join(format!("{name}.map"));
                let text = read_input(&path)?;
                let g = Map::parse_movingai(&text).map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
                out.push((name.to_string(), g));
            }
            format!("MovingAI maps from {}", d.display())
        }
        None => {
            if let Some(name) = asked.first() {
                return Err(BadInput(format!(
                    "--map {name}: the generator makes no such map; give the MovingAI folder with --maps"
                ))
                .into());
            }
            for (name, side, style) in styles {
                out.push((format!("{name} (generated)"), generate(side, side, style, 1)));
            }
            "the generator's maps (no MovingAI folder found)".to_string()
        }
    };
    Ok((out, source))
}

fn forest(text: &str, name: &str) -> Result<Forest> {
    Forest::parse(text, name, &mut |p, _| Err(format!("{name} includes {p}, which the benchmark does not ship")))
        .map_err(|e| anyhow::anyhow!("{e}"))
}

/// Aggregates of one method on one row.
#[derive(Default)]
struct Tally {
    runs: u64,
    successes: u64,
    violations: u64,
    makespans: Vec<u64>,
    /// The steps until every robot's tree was done (the world's end), of
    /// the runs that succeeded.
    dones: Vec<u64>,
}

impl Tally {
    fn add(&mut self, o: Score, done: u64) {
        self.runs += 1;
        self.violations += o.violations;
        if o.success {
            self.successes += 1;
            self.dones.push(done);
        }
        self.makespans.push(o.makespan);
    }
}

/// Runs `iibt bench`.
pub fn run(args: &Args) -> Result<ExitCode> {
    let (dir, generate, only, robots, instances, seed, events, json) = match &args.command {
        Command::Coord { maps, generate, only, robots, instances, seed, events, json } => {
            (maps, generate, only, robots, instances, seed, events, json)
        }
        Command::Latency { messages, json } => {
            if *messages == 0 {
                return Err(BadInput("--messages must be at least 1".into()).into());
            }
            crate::swarmbench::print_latency(*messages, *json)?;
            return Ok(ExitCode::SUCCESS);
        }
        Command::Kill { scenario, runs, period_ms, json } => {
            crate::swarmbench::print_kill(scenario, (*runs).max(1), *period_ms, *json)?;
            return Ok(ExitCode::SUCCESS);
        }
        Command::Cpu { scenario, tree, seconds, via_world, json } => {
            crate::swarmbench::print_cpu(scenario, *tree, (*seconds).max(1), *via_world, *json)?;
            return Ok(ExitCode::SUCCESS);
        }
        Command::Faults { scenarios, seeds, json } => {
            crate::faultbench::print(scenarios, *seeds, *json)?;
            return Ok(ExitCode::SUCCESS);
        }
        Command::Scale { robots, steps, seed, maps, map, json } => {
            if robots.contains(&0) {
                return Err(BadInput("--robots must be at least 1".into()).into());
            }
            let iibt = forest(IIBT_TREE, "factory-iibt.xml")?;
            crate::scalebench::print(&iibt, robots, (*steps, *seed), maps.as_deref(), map, *json)?;
            return Ok(ExitCode::SUCCESS);
        }
    };
    let events = match events {
        EventsArg::All => Events::All,
        EventsArg::Obstacle => Events::Obstacle,
        EventsArg::None => Events::None,
    };
    if robots.contains(&0) || *instances == 0 {
        return Err(BadInput("--robots and --instances must be at least 1".into()).into());
    }
    let (maps, source) = maps(dir.as_deref(), *generate, only)?;
    let iibt = forest(IIBT_TREE, "factory-iibt.xml")?;
    let traditional = forest(TRADITIONAL_TREE, "navigation-traditional.xml")?;
    let total = maps.len() as u64 * robots.len() as u64 * instances;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} instances {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut out = std::io::stdout().lock();
    if !json {
        writeln!(out, "coordination on {source}; {instances} instances per row, seeds {seed}..")?;
        let what = match events {
            Events::All => format!(
                "an obstacle at step {} on a robot's way, a battery drop at step {}",
                iibt::coord::OBSTACLE_STEP,
                iibt::coord::BATTERY_STEP
            ),
            Events::Obstacle => format!("an obstacle at step {} on a robot's way", iibt::coord::OBSTACLE_STEP),
            Events::None => "none".to_string(),
        };
        writeln!(out, "events: {what}")?;
        // the generated instances' [task] arrive is "any" (docs/SCENARIO_FILE.md)
        writeln!(
            out,
            "arrival: the centralized controller plans all to arrive at one step; IIBT (arrive = \"any\"), \
             the traditional trees and PIBT may arrive one by one; each succeeds with every robot on a different goal"
        )?;
        writeln!(
            out,
            "makespan: the last robot's arrival on the cell it ends on (the limit for a failed run); \
             done: the mean step at which every tree had returned SUCCESS, over the solved runs (the trees stop \
             once they estimate the team home; PIBT and the controller stop at the arrival)"
        )?;
        writeln!(out)?;
        writeln!(
            out,
            "| map | robots | method | success | mean makespan | done | makespan / centralized | makespan / optimal | violations |\n|---|---:|---|---:|---:|---:|---:|---:|---:|"
        )?;
    }
    for (name, grid) in &maps {
        for &n in robots {
            bar.set_message(format!("{name}, {n} robots"));
            let (mut a, mut b, mut c, mut d) = (Tally::default(), Tally::default(), Tally::default(), Tally::default());
            // makespan ratios over the instances all three solved
            let (mut ra, mut rb, mut rd) = (Vec::new(), Vec::new(), Vec::new());
            // makespan over the optimal lower bound, per method, over the
            // instances it solved (without events only: the bound knows
            // nothing of obstacles and batteries to come)
            let mut opt: [Vec<f64>; 4] = Default::default();
            for k in 0..*instances {
                bar.inc(1);
                let Some(s) = instance(name, grid, n, seed + k, events) else { continue };
                let setup = |e: SetupError| anyhow::anyhow!("{}: {e}", s.name);
                let (oa, sa) = run_trees(&s, &iibt).map_err(setup)?;
                // the traditional trees without the team's plan: it is the
                // IIBT node's candidates, which they have none of, and its
                // order of ticks only changed whose claims they heard first
                // (empty-8-8, 16 robots: 16/20 solved with it, 19/20 without)
                let unplanned = Scenario { team_plan: false, ..s.clone() };
                let (ob, sb) = run_trees(&unplanned, &traditional).map_err(setup)?;

                for (method, o, r) in [("IIBT", oa, &sa), ("traditional", ob, &sb)] {
                    if !o.success {
                        let what: Vec<String> = r
                            .events
                            .iter()
                            .filter(|(_, e)| matches!(e, WorldEvent::Rejected(..)))
                            .map(|(t, e)| format!("step {t}: {}", e.describe(&r.robots, &s.map)))
                            .collect();
                        bar.suspend(|| {
                            eprintln!("{} with {method}: failed in {} steps; {}", s.name, o.makespan, what.join(", "))
                        });
                    }
                }
                let oc = run_central(&s);
                let od = run_pibt(&s);
                if events == Events::None {
                    let starts: Vec<usize> = s.robots.iter().map(|r| r.start).collect();
                    let bound = makespan_lower_bound(&s.map, &starts, &s.goals, s.max_steps as usize);
                    if let Some(b) = bound.filter(|&b| b > 0) {
                        for (k, o) in [oa, ob, oc, od].iter().enumerate() {
                            if o.success {
                                opt[k].push(o.makespan as f64 / b as f64);
                            }
                        }
                    }
                }
                if oa.success && ob.success && oc.success && oc.makespan > 0 {
                    ra.push(oa.makespan as f64 / oc.makespan as f64);
                    rb.push(ob.makespan as f64 / oc.makespan as f64);
                }
                if od.success && oc.success && oc.makespan > 0 {
                    rd.push(od.makespan as f64 / oc.makespan as f64);
                }
                a.add(oa, sa.makespan);
                b.add(ob, sb.makespan);
                c.add(oc, oc.makespan);
                d.add(od, od.makespan);
            }
            let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
            let mean_u = |v: &[u64]| mean(&v.iter().map(|&x| x as f64).collect::<Vec<_>>());
            let rows = [
                ("IIBT", &a, mean(&ra), &opt[0]),
                ("traditional", &b, mean(&rb), &opt[1]),
                ("PIBT", &d, mean(&rd), &opt[3]),
                ("centralized", &c, 1.0, &opt[2]),
            ];
            for (method, t, ratio, opt) in rows {
                let optimal = mean(opt);
                if t.runs == 0 {
                    continue;
                }
                let rate = 100.0 * t.successes as f64 / t.runs as f64;
                if *json {
                    let row = json!({
                        "map": name, "robots": n, "method": method, "runs": t.runs, "events": format!("{events:?}"),
                        "success_rate": rate / 100.0, "mean_makespan": mean_u(&t.makespans),
                        "mean_done": mean_u(&t.dones),
                        "makespan_ratio": ratio, "violations": t.violations, "compared": ra.len(),
                        "makespan_optimal_ratio": if optimal.is_nan() { None } else { Some(optimal) },
                    });
                    writeln!(out, "{row}")?;
                } else {
                    writeln!(
                        out,
                        "| {name} | {n} | {method} | {rate:.0}% ({}/{}) | {:.1} | {:.1} | {ratio:.3} | {} | {} |",
                        t.successes,
                        t.runs,
                        mean_u(&t.makespans),
                        mean_u(&t.dones),
                        if optimal.is_nan() { "-".to_string() } else { format!("{optimal:.3}") },
                        t.violations
                    )?;
                }
            }
        }
    }
    bar.finish_and_clear();
    Ok(ExitCode::SUCCESS)
}

/// Runs the instance with `forest` on every robot (the simulator); the
/// outcome and the run.
/// A run that succeeds counts its last arrival as makespan
/// (`SimResult::arrival`), as PIBT's and the centralized controller's
/// count; the step at which every tree was done is `SimResult::makespan`.
fn run_trees(s: &Scenario, forest: &Forest) -> Result<(Score, SimResult), SetupError> {
    let r = iibt_swarm::sim::run(s, forest)?;
    let makespan = if r.success { r.arrival() } else { r.makespan };
    Ok((Score { success: r.success, makespan, violations: r.violations }, r))
}
