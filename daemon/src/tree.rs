//! `iibt tree run|stats|show|model`: BehaviorTree.CPP v4 XML files, ticked
//! with the built-in nodes, counted as in the paper's complexity tables,
//! drawn, and the TreeNodesModel palette for Groot2.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use iibt::bt::{nodes_model_xml, render, Blackboards, Forest, Registry, Tree, TreeStats};
use serde_json::{json, Map};

use crate::error::{read_input, BadInput};

/// Arguments of `iibt tree`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Tick the main tree exactly N times with the built-in nodes and print
    /// the root status after each tick.
    Run {
        /// The XML file.
        file: PathBuf,
        /// The tree to run (default: main_tree_to_execute, or the only tree).
        #[arg(long)]
        id: Option<String>,
        /// How many ticks.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        ticks: u64,
        /// Virtual milliseconds between ticks (Sleep, Timeout and Delay use
        /// this clock).
        #[arg(long, default_value_t = 100)]
        tick_ms: u64,
        /// Print {"statuses": [...], "blackboard": {...}}.
        #[arg(long)]
        json: bool,
    },
    /// The node counts of the paper's complexity tables and the depth; with
    /// two files, the paper's comparison table (the first is the baseline:
    /// absolute and relative reduction of the second).
    Stats {
        /// The XML file.
        file: PathBuf,
        /// A second tree to compare with the first (same `--id` rules).
        other: Option<PathBuf>,
        /// The tree (default: the main tree).
        #[arg(long)]
        id: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Draw the tree.
    Show {
        /// The XML file.
        file: PathBuf,
        /// The tree (default: the main tree).
        #[arg(long)]
        id: Option<String>,
    },
    /// A <TreeNodesModel> of the registered nodes (IIBT included) for
    /// Groot2's palette.
    Model {
        /// Include BT.CPP's built-in nodes too (Groot2 knows them already).
        #[arg(long)]
        builtin: bool,
    },
}

/// Reads `file` and what it includes, relative to the including file.
fn load_forest(file: &Path) -> Result<Forest> {
    let text = read_input(file)?;
    let mut include = |path: &str, from: &str| -> Result<(String, String), String> {
        let base = Path::new(from).parent().unwrap_or(Path::new("."));
        let full = base.join(path);
        std::fs::read_to_string(&full)
            .map(|t| (full.display().to_string(), t))
            .map_err(|e| format!("cannot read {}: {e}", full.display()))
    };
    Forest::parse(&text, &file.display().to_string(), &mut include).map_err(|e| BadInput(e.to_string()).into())
}

/// The built-in nodes, the IIBT node, whatever the file's TreeNodesModel
/// declares and the robot's leaves (BatteryEnough, MoveTo, ...), known by
/// name and ports.
fn palette(forest: Option<&Forest>) -> Registry<()> {
    let mut r = Registry::with_builtins();
    iibt::node::declare(&mut r);
    if let Some(f) = forest {
        for (id, category, ports) in f.declared() {
            r.declare(id, *category, ports.clone(), "declared in the file's TreeNodesModel");
        }
    }
    // the robot's leaves, unless the file declares its own under that name
    iibt::robot::declare_leaves(&mut r);
    r
}

fn instantiate(forest: &Forest, registry: &Registry<()>, id: Option<&str>) -> Result<Tree<()>> {
    forest.instantiate(registry, id).map_err(|e| BadInput(e.to_string()).into())
}

/// Runs `iibt tree`.
pub fn run(args: &Args) -> Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    match &args.command {
        Command::Run { file, id, ticks, tick_ms, json } => {
            let forest = load_forest(file)?;
            let mut tree = instantiate(&forest, &palette(Some(&forest)), id.as_deref())?;
            let mut statuses = Vec::new();
            for k in 0..*ticks {
                let s = tree.tick_exactly_once(k * tick_ms, &mut ());
                for line in tree.take_log() {
                    eprintln!("tick {}: {} ({})", k + 1, line.message, tree.node(line.node).path);
                }
                if !json {
                    writeln!(out, "tick {}: {s}", k + 1)?;
                }
                statuses.push(s.as_str());
            }
            if *json {
                let bb: Map<String, serde_json::Value> = tree
                    .blackboards()
                    .entries(Blackboards::ROOT)
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v.to_json()))
                    .collect();
                writeln!(out, "{}", json!({"statuses": statuses, "blackboard": bb}))?;
            }
        }
        Command::Stats { file, other, id, json } => {
            let stats = |f: &Path| -> Result<TreeStats> {
                let forest = load_forest(f)?;
                Ok(TreeStats::of(&instantiate(&forest, &palette(Some(&forest)), id.as_deref())?))
            };
            let s = stats(file)?;
            let o = other.as_deref().map(stats).transpose()?;
            let rows = |s: &TreeStats| {
                [
                    ("sequence", s.sequence),
                    ("fallback", s.fallback),
                    ("condition", s.condition),
                    ("action", s.action),
                    ("decorator", s.decorator),
                    ("other", s.other),
                    ("total", s.total),
                    ("depth", s.depth),
                ]
            };
            match (&o, *json) {
                (None, true) => writeln!(out, "{}", serde_json::to_string(&s)?)?,
                (Some(o), true) => writeln!(out, "{}", json!({"baseline": s, "other": o}))?,
                (None, false) => {
                    writeln!(out, "{:<10} {:>5}", "component", "nodes")?;
                    for (name, n) in rows(&s) {
                        writeln!(out, "{name:<10} {n:>5}")?;
                    }
                }
                (Some(o), false) => {
                    let stem = |p: &Path| p.file_stem().map_or("?".into(), |x| x.to_string_lossy().into_owned());
                    let (a, b) = (stem(file), stem(other.as_deref().unwrap_or(file)));
                    writeln!(out, "{:<10} {a:>26} {b:>26} {:>9} {:>9}", "component", "absolute", "relative")?;
                    for ((name, x), (_, y)) in rows(&s).into_iter().zip(rows(o)) {
                        let rel = if x == 0 {
                            "-".to_string()
                        } else {
                            format!("{:.1}%", 100.0 * (x as f64 - y as f64) / x as f64)
                        };
                        writeln!(out, "{name:<10} {x:>26} {y:>26} {:>9} {rel:>9}", x as i64 - y as i64)?;
                    }
                }
            }
        }
        Command::Show { file, id } => {
            let forest = load_forest(file)?;
            let tree = instantiate(&forest, &palette(Some(&forest)), id.as_deref())?;
            write!(out, "{}", render(&tree))?;
        }
        Command::Model { builtin } => {
            write!(out, "{}", nodes_model_xml(&palette(None), *builtin))?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
