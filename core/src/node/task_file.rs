//! The task file (JSON, docs/TASK_FILE.md): a whole task model of an IIBT
//! node — the model file of docs/MODEL_FILE.md (A, B, D, C, the candidate
//! policies, E, gamma) plus the logical variables, the preconditions of
//! each action, f_L's rows, pi_stop and pi_wait — read into a
//! [`TaskModel`], every error naming the file and the field.

use std::sync::Arc;

use serde::Deserialize;

use super::task::{Amount, Literal, Predicate, Rule, TaskModel};
use crate::infer::{ModelFile, Normalize};

/// Why a task file was refused: the file, the path of the field in it
/// (`rules[1].outcome`, `model.factors[0].B`), and what was expected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {path}{}{message}", if path.is_empty() { "" } else { ": " })]
pub struct TaskFileError {
    /// The file, as the caller named it.
    pub file: String,
    /// The field (empty: the whole file).
    pub path: String,
    /// What is wrong and what was expected.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    model: serde_json::Value,
    own: Option<String>,
    #[serde(default)]
    predicates: Vec<FilePredicate>,
    #[serde(default)]
    prec: Vec<FilePrec>,
    #[serde(default)]
    rules: Vec<FileRule>,
    stop: Option<String>,
    #[serde(default)]
    stop_prec: Vec<String>,
    wait: String,
    #[serde(default)]
    follow_leader: bool,
    #[serde(default)]
    prune: bool,
    intention_prior: Option<f64>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePredicate {
    name: String,
    factor: Option<String>,
    #[serde(default)]
    states: Vec<String>,
    threshold: Option<f64>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePrec {
    factor: String,
    action: String,
    requires: Vec<String>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRule {
    when: String,
    modality: String,
    outcome: usize,
    amount: FileAmount,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum FileAmount {
    Named(String),
    Fixed(f64),
}

/// A task model read from a task file.
pub struct TaskFile;

impl TaskFile {
    /// Parses the task file `text` (named `file` in errors).
    pub fn parse(text: &str, file: &str) -> Result<TaskModel, TaskFileError> {
        let err = |path: String, message: String| TaskFileError { file: file.to_string(), path, message };
        let de = &mut serde_json::Deserializer::from_str(text);
        let f: File = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            err(if path == "." { String::new() } else { path }, e.into_inner().to_string())
        })?;
        let model = ModelFile::parse(&f.model.to_string(), Normalize::Reject).map_err(|e| {
            let path = if e.path().is_empty() { "model".to_string() } else { format!("model.{}", e.path()) };
            err(path, e.message().to_string())
        })?;
        let (m, d) = (&model.model, &model.inputs);
        let factor = |path: String, name: &str| {
            (0..m.factor_count()).find(|&k| m.factor_name(k) == name).ok_or_else(|| {
                let names: Vec<&str> = (0..m.factor_count()).map(|k| m.factor_name(k)).collect();
                err(path, format!("no factor {name:?} in the model, expected one of {names:?}"))
            })
        };
        let policy = |path: String, name: &str| {
            d.policies.iter().position(|p| p.name == name).ok_or_else(|| {
                let names: Vec<&str> = d.policies.iter().map(|p| p.name.as_str()).collect();
                err(path, format!("no policy {name:?} in model.policies, expected one of {names:?}"))
            })
        };
        let own_factor = match &f.own {
            Some(o) => factor("own".into(), o)?,
            None => 0,
        };
        let mut predicates = Vec::new();
        for (i, p) in f.predicates.iter().enumerate() {
            let pred = match &p.factor {
                None => Predicate::External,
                Some(name) => {
                    let k = factor(format!("predicates[{i}].factor"), name)?;
                    let states = p
                        .states
                        .iter()
                        .enumerate()
                        .map(|(j, s)| {
                            m.states(k).iter().position(|x| x == s).ok_or_else(|| {
                                err(
                                    format!("predicates[{i}].states[{j}]"),
                                    format!("no state {s:?} of factor {name:?}, expected one of {:?}", m.states(k)),
                                )
                            })
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                    if states.is_empty() {
                        return Err(err(format!("predicates[{i}].states"), "is empty, expected a state".into()));
                    }
                    let threshold = p.threshold.unwrap_or(0.5);
                    if !(0.0..1.0).contains(&threshold) {
                        return Err(err(
                            format!("predicates[{i}].threshold"),
                            format!("is {threshold}, expected a probability in [0, 1)"),
                        ));
                    }
                    Predicate::Belief { factor: k, states, threshold }
                }
            };
            predicates.push((p.name.clone(), pred));
        }
        let mut prec: Vec<Vec<Vec<Literal>>> =
            (0..m.factor_count()).map(|k| vec![Vec::new(); m.actions(k).len()]).collect();
        for (i, p) in f.prec.iter().enumerate() {
            let k = factor(format!("prec[{i}].factor"), &p.factor)?;
            let a = m.action_index(k, &p.action).ok_or_else(|| {
                err(
                    format!("prec[{i}].action"),
                    format!("no action {:?} of factor {:?}, expected one of {:?}", p.action, p.factor, m.actions(k)),
                )
            })?;
            prec[k][a].extend(p.requires.iter().map(|r| Literal::parse(r)));
        }
        let mut rules = Vec::new();
        for (i, r) in f.rules.iter().enumerate() {
            let modality = (0..m.modality_count()).find(|&x| m.modality_name(x) == r.modality).ok_or_else(|| {
                let names: Vec<&str> = (0..m.modality_count()).map(|x| m.modality_name(x)).collect();
                err(format!("rules[{i}].modality"), format!("no modality {:?}, expected one of {names:?}", r.modality))
            })?;
            if r.outcome >= m.outcomes(modality) {
                return Err(err(
                    format!("rules[{i}].outcome"),
                    format!("{} is not an outcome of {:?}, which has {}", r.outcome, r.modality, m.outcomes(modality)),
                ));
            }
            let amount = match &r.amount {
                FileAmount::Named(n) if n == "above_max" => Amount::AboveMax,
                FileAmount::Named(n) if n == "below_max" => Amount::BelowMax,
                FileAmount::Fixed(v) if v.is_finite() => Amount::Fixed(*v),
                FileAmount::Named(n) => {
                    return Err(err(
                        format!("rules[{i}].amount"),
                        format!("{n:?}, expected \"above_max\", \"below_max\" or a number"),
                    ))
                }
                FileAmount::Fixed(v) => {
                    return Err(err(format!("rules[{i}].amount"), format!("{v}, expected a finite number")))
                }
            };
            rules.push(Rule { literal: Literal::parse(&r.when), modality, outcome: r.outcome, amount });
        }
        let stop = f.stop.as_deref().map(|s| policy("stop".into(), s)).transpose()?;
        let stop_prec = f
            .stop_prec
            .iter()
            .enumerate()
            .map(|(i, s)| policy(format!("stop_prec[{i}]"), s))
            .collect::<Result<Vec<_>, _>>()?;
        let wait = policy("wait".into(), &f.wait)?;
        let task = TaskModel {
            own_factor,
            c: d.c.clone(),
            policies: d.policies.clone(),
            prec,
            predicates,
            rules,
            stop,
            stop_prec,
            wait,
            unknown_action: Vec::new(),
            e: d.e.clone(),
            intention_prior: f.intention_prior.unwrap_or(1.0),
            follow_leader: f.follow_leader,
            prune: f.prune,
            underway: None,
            fresh_after_halt: false,
            gamma: d.gamma,
            efe: d.efe,
            model: Arc::new(model.model),
        };
        task.check().map_err(|e| err(String::new(), e.to_string()))?;
        Ok(task)
    }
}
