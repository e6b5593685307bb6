//! Loading a scenario and its tree for `iibt sim`, `iibt run` and the
//! daemons: from a file (what it names is relative to its folder) or, with
//! no file, the paper's factory scenario built into the binary.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};
use iibt::bt::Forest;
use iibt::robot::{SetupError, DEFAULT_TREE};
use iibt::scenario::Scenario;

use crate::error::{read_input, BadInput};

/// The scenario's two trees (`[trees]`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TreeKind {
    /// The IIBT tree.
    Iibt,
    /// The traditional tree doing the same job.
    Traditional,
}

impl TreeKind {
    /// Its name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            TreeKind::Iibt => "iibt",
            TreeKind::Traditional => "traditional",
        }
    }
}

/// A scenario and the tree its robots run.
pub struct Loaded {
    /// The scenario.
    pub scenario: Scenario,
    /// The tree (a robot runs the tree whose ID is its id, else the main one).
    pub forest: Forest,
    /// The scenario's display name (its path, or "factory (built in)").
    pub name: String,
}

/// The built-in scenario and the files it names.
const BUILT_IN: &[(&str, &str)] = &[
    ("factory.toml", include_str!("../../scenarios/factory.toml")),
    ("trees/factory-iibt.xml", include_str!("../../scenarios/trees/factory-iibt.xml")),
    ("trees/navigation-traditional.xml", include_str!("../../scenarios/trees/navigation-traditional.xml")),
];

/// Where the scenario and the files it names come from.
enum Source<'a> {
    /// A file; what it names is relative to its folder.
    File(&'a Path),
    /// [`BUILT_IN`].
    BuiltIn,
}

impl Source<'_> {
    /// The scenario's own text and name.
    fn scenario(&self) -> Result<(String, String)> {
        match self {
            Source::File(p) => Ok((p.display().to_string(), read_input(p)?)),
            Source::BuiltIn => Ok(("factory (built in)".to_string(), BUILT_IN[0].1.to_string())),
        }
    }

    /// A file the scenario names (a map, a tree): its display name and text.
    fn named(&self, name: &str) -> Result<(String, String), String> {
        match self {
            Source::File(p) => {
                let full = beside(p, name);
                std::fs::read_to_string(&full)
                    .map(|t| (full.display().to_string(), t))
                    .map_err(|e| format!("cannot read {}: {e}", full.display()))
            }
            Source::BuiltIn => BUILT_IN
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(n, t)| (format!("{n} (built in)"), t.to_string()))
                .ok_or_else(|| format!("the built-in scenario has no file {name}")),
        }
    }
}

/// Where `key` of table `[table]` is written in a TOML `text`: line and
/// column, 1-based.
fn key_line(text: &str, table: &str, key: &str) -> Option<(usize, usize)> {
    let mut inside = false;
    for (n, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with('[') {
            inside = t.trim_end().trim_end_matches(|c: char| c != ']') == format!("[{table}]");
            continue;
        }
        if inside && t.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('=')) {
            return Some((n + 1, line.len() - t.len() + 1));
        }
    }
    None
}

/// Reads a file named relative to the scenario's folder.
fn beside(scenario: &Path, name: &str) -> PathBuf {
    scenario.parent().unwrap_or(Path::new(".")).join(name)
}

/// Loads the scenario at `path` (none: the built-in factory) and its
/// `tree`; what is wrong in either is [`BadInput`].
pub fn load(path: Option<&Path>, tree: TreeKind) -> Result<Loaded> {
    let source = match path {
        Some(p) => Source::File(p),
        None => Source::BuiltIn,
    };
    let (name, text) = source.scenario()?;
    let mut read_map = |m: &str| source.named(m).map(|(_, t)| t);
    let scenario = Scenario::parse(&text, &name, &mut read_map).map_err(|e| BadInput(e.to_string()))?;
    let chosen = match tree {
        TreeKind::Iibt => &scenario.trees.iibt,
        TreeKind::Traditional => &scenario.trees.traditional,
    };
    let (tree_name, tree_text) = match (chosen, tree) {
        (Some(t), _) => source.named(t).map_err(|e| {
            let at = key_line(&text, "trees", tree.as_str()).map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default();
            BadInput(format!("{name}{at}: trees.{}: {e}", tree.as_str()))
        })?,
        (None, TreeKind::Iibt) => ("the built-in navigation tree".to_string(), DEFAULT_TREE.to_string()),
        (None, TreeKind::Traditional) => {
            let hint = match scenario.task {
                iibt::scenario::TaskKind::Navigation => {
                    "; for a navigation task the shipped one serves: traditional = \"trees/navigation-traditional.xml\" \
                     under [trees] (scenarios/trees/navigation-traditional.xml, beside your scenario)"
                }
                _ => "",
            };
            return Err(
                BadInput(format!("{name}: [trees] names no traditional tree for --tree traditional{hint}")).into()
            );
        }
    };
    let mut include = |path: &str, from: &str| -> Result<(String, String), String> {
        match &source {
            Source::File(_) => {
                let full = Path::new(from).parent().unwrap_or(Path::new(".")).join(path);
                std::fs::read_to_string(&full)
                    .map(|t| (full.display().to_string(), t))
                    .map_err(|e| format!("cannot read {}: {e}", full.display()))
            }
            Source::BuiltIn => source.named(path),
        }
    };
    let forest = Forest::parse(&tree_text, &tree_name, &mut include).map_err(|e| BadInput(e.to_string()))?;
    Ok(Loaded { scenario, forest, name })
}

/// Why a robot of the scenario `name` could not be set up, as the command
/// says it: a tree that does not load, or a scenario that asks of a tree
/// what it cannot do, is bad input (exit 2); a model that cannot be built
/// is a failure (exit 1).
pub fn setup_error(name: &str, e: SetupError) -> anyhow::Error {
    match e {
        SetupError::Tree(e) => BadInput(e.to_string()).into(),
        SetupError::Scenario(e) => BadInput(format!("{name}: {e}")).into(),
        SetupError::Model(e) => anyhow!("{name}: {e}"),
    }
}
