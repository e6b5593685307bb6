//! The model file (JSON): the contract of `iibt infer`.
//!
//! ```json
//! {
//!   "factors": [{"name": "r1", "states": ["loc", "hold"], "D": [1, 0],
//!                "belief": [1, 0], "B": {"move": T, "idle": T}}],
//!   "modalities": [{"name": "o_r1", "factors": ["r1"], "A": T,
//!                   "C": [0, 1], "observation": 0}],
//!   "policies": [{"name": "pi0", "steps": [["move"], ["idle"]]}],
//!   "E": [1], "gamma": 1.0, "efe": "standard"
//! }
//! ```
//! with `T = {"shape": [d0, d1, ...], "data": [row-major numbers]}`. Every
//! object may carry a `"comment"` (any JSON value), which is ignored: JSON has
//! no comments, and parameters deserve an explanation beside them.

use indexmap::IndexMap;
use serde::Deserialize;

use super::error::{Error, ErrorKind};
use super::model::{check_distribution, Efe, FactorSpec, Inputs, ModalitySpec, Model, Normalize, Policy};
use super::tensor::Tensor;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileModel {
    factors: Vec<FileFactor>,
    modalities: Vec<FileModality>,
    policies: Vec<FilePolicy>,
    #[serde(rename = "E")]
    e: Option<Vec<f64>>,
    gamma: Option<f64>,
    efe: Option<FileEfe>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileFactor {
    name: String,
    states: Vec<String>,
    #[serde(rename = "D")]
    d: Option<Vec<f64>>,
    belief: Option<Vec<f64>>,
    #[serde(rename = "B")]
    b: IndexMap<String, Tensor>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileModality {
    name: String,
    factors: Vec<String>,
    #[serde(rename = "A")]
    a: Tensor,
    #[serde(rename = "C")]
    c: Option<Vec<f64>>,
    observation: Option<usize>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePolicy {
    name: Option<String>,
    steps: Vec<Vec<String>>,
    #[serde(rename = "comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum FileEfe {
    Standard,
    Risk,
}

/// A model file read into a compiled [`Model`] and the [`Inputs`] it
/// describes (beliefs, C, observations, policies, E, gamma, efe).
#[derive(Clone, Debug)]
pub struct ModelFile {
    /// A, B and D.
    pub model: Model,
    /// The decision inputs.
    pub inputs: Inputs,
}

/// What each part of a model file is, for errors (docs/MODEL_FILE.md).
const FORMS: &[(&str, &str)] = &[
    ("FileModel", "a model: a JSON object with \"factors\", \"modalities\" and \"policies\" (docs/MODEL_FILE.md)"),
    ("FileFactor", "a factor: an object with \"name\", \"states\" and \"B\""),
    ("FileModality", "a modality: an object with \"name\", \"factors\" and \"A\""),
    ("FilePolicy", "a policy: an object with \"steps\""),
    ("Tensor", "a tensor: an object with \"shape\" and \"data\""),
];

/// The first place where a model file has something else than an object
/// where an object belongs, as an error naming its path and form.
fn not_an_object(v: &serde_json::Value) -> Option<Error> {
    let form = |name: &str| FORMS.iter().find(|(n, _)| *n == name).map_or("an object", |(_, w)| w);
    let bad = |path: String, name: &str| Some(Error::new(ErrorKind::Schema, path, format!("expected {}", form(name))));
    let list = |key: &str, name: &str| -> Option<Error> {
        let items = v.get(key)?.as_array()?;
        let (i, _) = items.iter().enumerate().find(|(_, x)| !x.is_object())?;
        bad(format!("{key}[{i}]"), name)
    };
    if !v.is_object() {
        return bad(String::new(), "FileModel");
    }
    list("factors", "FileFactor")
        .or_else(|| list("modalities", "FileModality"))
        .or_else(|| list("policies", "FilePolicy"))
}

fn json_error(e: serde_path_to_error::Error<serde_json::Error>) -> Error {
    let path = e.path().to_string();
    let inner = e.into_inner();
    let kind = match inner.classify() {
        serde_json::error::Category::Data => ErrorKind::Schema,
        _ => ErrorKind::Syntax,
    };
    // serde_json appends " at line L column C"; keep it, it locates the value.
    let path = if path == "." { String::new() } else { path };
    Error::new(kind, path, crate::serde_text::plain(&inner.to_string(), FORMS))
}

impl ModelFile {
    /// Parses and validates a model file's text.
    pub fn parse(text: &str, normalize: Normalize) -> Result<ModelFile, Error> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: FileModel = serde_path_to_error::deserialize(de).map_err(|e| {
            let e = json_error(e);
            // serde reads an array where an object belongs as the fields in
            // order and complains about the first: name the object instead
            match serde_json::from_str::<serde_json::Value>(text) {
                Ok(v) if e.kind() == ErrorKind::Schema => not_an_object(&v).unwrap_or(e),
                _ => e,
            }
        })?;
        let factors = file
            .factors
            .iter()
            .map(|f| FactorSpec {
                name: f.name.clone(),
                states: f.states.clone(),
                d: f.d.clone(),
                b: f.b.iter().map(|(a, t)| (a.clone(), t.clone().into())).collect(),
            })
            .collect();
        let modalities = file
            .modalities
            .iter()
            .map(|m| ModalitySpec { name: m.name.clone(), factors: m.factors.clone(), a: m.a.clone().into() })
            .collect();
        let model = Model::new(factors, modalities, normalize)?;

        let mut beliefs = Vec::with_capacity(file.factors.len());
        for (i, f) in file.factors.iter().enumerate() {
            let b = match &f.belief {
                Some(b) => {
                    let mut b = b.clone();
                    let path = format!("factors[{i}].belief");
                    if b.len() != f.states.len() {
                        return Err(Error::invalid(
                            path,
                            format!("has {} entries, expected {} (one per state)", b.len(), f.states.len()),
                        ));
                    }
                    check_distribution(&mut b, &path, normalize)?;
                    b
                }
                None => model.prior(i).to_vec(),
            };
            beliefs.push(b);
        }
        let c = file
            .modalities
            .iter()
            .enumerate()
            .map(|(m, fm)| fm.c.clone().unwrap_or_else(|| vec![0.0; model.outcomes(m)]))
            .collect();
        let observations = file.modalities.iter().map(|m| m.observation).collect();

        if file.policies.is_empty() {
            return Err(Error::invalid("policies", "is empty, expected at least one policy"));
        }
        let mut policies = Vec::with_capacity(file.policies.len());
        for (p, fp) in file.policies.iter().enumerate() {
            if fp.steps.is_empty() {
                return Err(Error::invalid(format!("policies[{p}].steps"), "is empty, expected one or more steps"));
            }
            let mut steps = Vec::with_capacity(fp.steps.len());
            for (t, step) in fp.steps.iter().enumerate() {
                if step.len() != model.factor_count() {
                    return Err(Error::invalid(
                        format!("policies[{p}].steps[{t}]"),
                        format!("has {} actions, expected one per factor ({})", step.len(), model.factor_count()),
                    ));
                }
                let mut actions = Vec::with_capacity(step.len());
                for (f, name) in step.iter().enumerate() {
                    let Some(a) = model.action_index(f, name) else {
                        return Err(Error::invalid(
                            format!("policies[{p}].steps[{t}][{f}]"),
                            format!(
                                "unknown action {name:?} of factor {:?}, expected one of {:?}",
                                model.factor_name(f),
                                model.actions(f)
                            ),
                        ));
                    };
                    actions.push(a);
                }
                steps.push(actions);
            }
            policies.push(Policy {
                name: fp.name.clone().unwrap_or_else(|| format!("pi{p}")),
                steps,
                parts: Vec::new(),
            });
        }

        let e = match file.e {
            None => Vec::new(),
            Some(mut e) => {
                if e.len() != policies.len() {
                    return Err(Error::invalid(
                        "E",
                        format!("has {} entries, expected {} (one per policy)", e.len(), policies.len()),
                    ));
                }
                if let Some(i) = e.iter().position(|x| !x.is_finite() || *x < 0.0) {
                    return Err(Error::invalid(
                        format!("E[{i}]"),
                        format!("{} is not a probability, expected a finite number >= 0", e[i]),
                    ));
                }
                let sum: f64 = e.iter().sum();
                if sum <= 0.0 {
                    return Err(Error::invalid("E", "sums to 0, expected a positive total (it is normalised)"));
                }
                e.iter_mut().for_each(|x| *x /= sum);
                e
            }
        };
        let gamma = file.gamma.unwrap_or(1.0);
        if !gamma.is_finite() || gamma < 0.0 {
            return Err(Error::invalid("gamma", format!("is {gamma}, expected a finite number >= 0")));
        }
        let efe = match file.efe {
            None | Some(FileEfe::Standard) => Efe::Standard,
            Some(FileEfe::Risk) => Efe::Risk,
        };
        let inputs = Inputs { beliefs, c, observations, policies, e, gamma, efe };
        model.check_inputs(&inputs)?;
        Ok(ModelFile { model, inputs })
    }
}
