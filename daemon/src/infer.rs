//! `iibt infer --model FILE`: one active-inference decision from a model file
//! (see `iibt::infer::ModelFile` for the format), printed as a table or JSON.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use iibt::infer::{Inputs, Model, ModelFile, Normalize, PolicyPosterior, StatePosterior, Workspace};
use serde_json::{json, Map, Value};

use crate::error::{read_input, BadInput};

/// The model `iibt infer` decides on when no `--model` is given.
const EMBEDDED_MODEL: &str = include_str!("../../scenarios/models/manipulation-stage1.json");
const EMBEDDED_NAME: &str = "manipulation-stage1 (built in)";

/// Arguments of `iibt infer`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model file (JSON): factors, modalities, policies, E, gamma, efe.
    /// Default: the paper's first manipulation decision
    /// (scenarios/models/manipulation-stage1.json, built in).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Print one JSON object: G, F, posterior, map, map_name.
    #[arg(long)]
    json: bool,
    /// Renormalise columns of A and B (and D, belief) that do not sum to 1
    /// instead of rejecting them.
    #[arg(long)]
    normalize: bool,
    /// First infer the posterior over states from the modalities'
    /// observations (exact Bayes, or mean-field when a modality spans several
    /// factors), print it, and score policies from it.
    #[arg(long)]
    update_beliefs: bool,
    /// With --update-beliefs: the prior is B_a applied to each factor's
    /// belief, one action per factor, comma separated (default: the belief,
    /// which defaults to D).
    #[arg(long, value_name = "ACTIONS", requires = "update_beliefs", value_delimiter = ',')]
    after: Vec<String>,
    /// Evaluate the decision N times and report seconds per decision (mean,
    /// parsing excluded).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    repeat: Option<u64>,
}

/// Runs `iibt infer`.
pub fn run(args: &Args) -> Result<ExitCode> {
    let (name, text) = match &args.model {
        Some(path) => (path.display().to_string(), read_input(path)?),
        None => (EMBEDDED_NAME.to_string(), EMBEDDED_MODEL.to_string()),
    };
    let normalize = if args.normalize { Normalize::Columns } else { Normalize::Reject };
    let ModelFile { model, inputs: mut decision } =
        ModelFile::parse(&text, normalize).map_err(|e| BadInput(format!("{name}: {e}")))?;

    let states = if args.update_beliefs {
        let prior = if args.after.is_empty() {
            decision.beliefs.clone()
        } else {
            let actions = action_indices(&model, &args.after).map_err(|e| BadInput(format!("--after: {e}")))?;
            model.predict_states(&decision.beliefs, &actions).map_err(|e| BadInput(format!("{name}: {e}")))?
        };
        let posterior =
            model.infer_states(&prior, &decision.observations).map_err(|e| BadInput(format!("{name}: {e}")))?;
        decision.beliefs = posterior.beliefs.clone();
        Some(posterior)
    } else {
        None
    };

    let mut ws = Workspace::default();
    let result = model.infer_policies_with(&decision, &mut ws).map_err(|e| BadInput(format!("{name}: {e}")))?;
    let seconds = args.repeat.map(|n| {
        let start = Instant::now();
        for _ in 0..n {
            std::hint::black_box(model.infer_policies_with(std::hint::black_box(&decision), &mut ws).ok());
        }
        start.elapsed().as_secs_f64() / n as f64
    });

    let mut out = std::io::stdout().lock();
    if args.json {
        let v = to_json(&model, &decision, &result, states.as_ref(), seconds);
        writeln!(out, "{v}")?;
    } else {
        print_table(&mut out, &name, &model, &decision, &result, states.as_ref(), seconds)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn action_indices(model: &Model, names: &[String]) -> Result<Vec<usize>, String> {
    if names.len() != model.factor_count() {
        return Err(format!("{} actions given, expected one per factor ({})", names.len(), model.factor_count()));
    }
    names
        .iter()
        .enumerate()
        .map(|(f, a)| {
            model.action_index(f, a).ok_or_else(|| {
                format!(
                    "unknown action {a:?} of factor {:?}, expected one of {:?}",
                    model.factor_name(f),
                    model.actions(f)
                )
            })
        })
        .collect()
}

fn to_json(
    model: &Model,
    d: &Inputs,
    r: &PolicyPosterior,
    states: Option<&StatePosterior>,
    seconds: Option<f64>,
) -> Value {
    let mut v = json!({
        "G": r.g,
        "F": r.f,
        "posterior": r.q,
        "map": r.map,
        "map_name": d.policies[r.map].name,
    });
    let obj = v.as_object_mut().expect("json! of an object literal is an object");
    if let Some(s) = states {
        let beliefs: Map<String, Value> =
            (0..model.factor_count()).map(|f| (model.factor_name(f).to_string(), json!(s.beliefs[f]))).collect();
        obj.insert("beliefs".into(), Value::Object(beliefs));
        obj.insert("state_iterations".into(), json!(s.iterations));
    }
    if let Some(s) = seconds {
        obj.insert("seconds_per_decision".into(), json!(s));
    }
    v
}

fn describe_steps(model: &Model, steps: &[Vec<usize>]) -> String {
    let step =
        |s: &Vec<usize>| s.iter().enumerate().map(|(f, &a)| model.actions(f)[a].as_str()).collect::<Vec<_>>().join(",");
    let first = step(&steps[0]);
    if steps.len() == 1 {
        format!("({first})")
    } else {
        format!("({first}) +{} steps", steps.len() - 1)
    }
}

fn print_table(
    out: &mut impl Write,
    name: &str,
    model: &Model,
    d: &Inputs,
    r: &PolicyPosterior,
    states: Option<&StatePosterior>,
    seconds: Option<f64>,
) -> Result<()> {
    writeln!(
        out,
        "{name}: {} factors, {} modalities, {} policies, gamma {}",
        model.factor_count(),
        model.modality_count(),
        d.policies.len(),
        d.gamma
    )?;
    if let Some(s) = states {
        writeln!(
            out,
            "posterior over states ({} iteration{}):",
            s.iterations,
            if s.iterations == 1 { "" } else { "s" }
        )?;
        for f in 0..model.factor_count() {
            let cells: Vec<String> =
                model.states(f).iter().zip(&s.beliefs[f]).map(|(n, p)| format!("{n}={p:.4}")).collect();
            writeln!(out, "  {}: {}", model.factor_name(f), cells.join(" "))?;
        }
    }
    writeln!(out, "F = {:.6}", r.f)?;
    let name_w = d.policies.iter().map(|p| p.name.len()).max().unwrap_or(6).max(6);
    let descs: Vec<String> = d.policies.iter().map(|p| describe_steps(model, &p.steps)).collect();
    let desc_w = descs.iter().map(|s| s.chars().count()).max().unwrap_or(5).min(48);
    let q_max = r.q.iter().copied().fold(0.0, f64::max);
    writeln!(out, "{:<name_w$}  {:<desc_w$}  {:>12}  {:>8}", "policy", "steps", "G", "Q(pi)")?;
    for (p, policy) in d.policies.iter().enumerate() {
        let bar = if q_max > 0.0 { (r.q[p] / q_max * 30.0).round() as usize } else { 0 };
        let mark = if p == r.map { " <- MAP" } else { "" };
        let desc: String = descs[p].chars().take(desc_w).collect();
        writeln!(
            out,
            "{:<name_w$}  {desc:<desc_w$}  {:>12.6}  {:>8.4}  {}{mark}",
            policy.name,
            r.g[p],
            r.q[p],
            "#".repeat(bar)
        )?;
    }
    writeln!(out, "MAP: {} {} with Q = {:.4}", d.policies[r.map].name, descs[r.map], r.q[r.map])?;
    if let Some(s) = seconds {
        writeln!(out, "seconds per decision: {s:.3e}")?;
    }
    Ok(())
}
