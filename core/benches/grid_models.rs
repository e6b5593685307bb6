//! Navigation-sized benchmark models, built with the library's own
//! navigation model builder (`iibt::scenario::navigation`) and planner
//! (`iibt::plan`), shared by the criterion bench and
//! `examples/bench_models.rs` (which writes them as model files for the
//! pymdp comparison).
//!
//! Per robot: the two shortest paths to each of the first two goals
//! (4 candidates), padded with waits to the horizon; the joint set is their
//! product. Beliefs are the Bayes posterior of one observation of the true
//! cell (the cell and its neighbours).

#![allow(dead_code)]

use iibt::infer::{Efe, FactorSpec, Inputs, ModalitySpec, Policy};
use iibt::plan::candidates;
use iibt::scenario::navigation::{joint_policies, position_likelihood, Navigation};
use iibt::world::{Map, Move, Sensors};

/// Map and team of a benchmark model.
pub struct Bench {
    pub grid: Map,
    pub starts: Vec<usize>,
    pub goals: Vec<usize>,
    pub steps: usize,
}

/// (b): two robots on the paper's 7x7 grid, R1 at p28, R2 at p2, goals p24
/// and p26, 4 x 4 joint policies of 9 steps.
pub fn navigation_7x7() -> Bench {
    Bench { grid: Map::empty(7, 7), starts: vec![28, 2], goals: vec![24, 26], steps: 9 }
}

/// (c): three robots on a 32x32 grid, 4 x 4 x 4 joint policies of 40 steps.
pub fn grid_32x32() -> Bench {
    Bench {
        grid: Map::empty(32, 32),
        starts: vec![32 + 1, 32 * 30 + 2, 32 * 2 + 29],
        goals: vec![32 * 16 + 16, 32 * 20 + 8, 32 * 9 + 22],
        steps: 40,
    }
}

const SENSORS: Sensors = Sensors { own: 0.9952, peer: 0.904 };

impl Bench {
    fn navigation(&self) -> Navigation<'_> {
        Navigation {
            map: &self.grid,
            robots: (1..=self.starts.len()).map(|r| format!("r{r}")).collect(),
            goals: self.goals.clone(),
            obstacles: vec![],
            waypoints: vec![],
            sensors: SENSORS,
            arrival: iibt::scenario::navigation::Arrival::Any,
        }
    }

    fn policies(&self) -> Vec<Policy> {
        let per_robot: Vec<_> = self
            .starts
            .iter()
            .map(|&s| candidates(&self.grid, s, &self.goals[..2], 2, 0, self.steps, &[]).into_iter().take(4).collect())
            .collect();
        joint_policies(&self.grid, &per_robot)
    }

    fn beliefs(&self) -> Vec<Vec<f64>> {
        self.starts
            .iter()
            .enumerate()
            .map(|(r, &s)| {
                let a = position_likelihood(&self.grid, if r == 0 { SENSORS.own } else { SENSORS.peer });
                let row: Vec<f64> = (0..self.grid.cells()).map(|p| a.at(s, p)).collect();
                let sum: f64 = row.iter().sum();
                row.iter().map(|x| x / sum).collect()
            })
            .collect()
    }

    /// The model's parts and the decision.
    pub fn build(&self) -> (Vec<FactorSpec>, Vec<ModalitySpec>, Inputs) {
        let (factors, modalities, c) = self.navigation().specs();
        let observations = vec![None; modalities.len()];
        let d = Inputs {
            beliefs: self.beliefs(),
            c,
            observations,
            policies: self.policies(),
            e: vec![],
            gamma: 1.0,
            efe: Efe::Standard,
        };
        (factors, modalities, d)
    }

    /// The model as a model file (JSON value).
    pub fn to_json(&self) -> serde_json::Value {
        let (factors, modalities, d) = self.build();
        let factors: Vec<_> = factors
            .iter()
            .zip(&d.beliefs)
            .map(|(f, b)| {
                let bs: serde_json::Map<String, serde_json::Value> =
                    f.b.iter().map(|(a, t)| (a.clone(), serde_json::to_value(t.to_tensor()).unwrap())).collect();
                serde_json::json!({"name": f.name, "states": f.states, "belief": b, "B": bs})
            })
            .collect();
        let modalities: Vec<_> = modalities
            .iter()
            .zip(&d.c)
            .map(|(m, c)| serde_json::json!({"name": m.name, "factors": m.factors, "A": m.a.to_tensor(), "C": c}))
            .collect();
        let policies: Vec<_> = d
            .policies
            .iter()
            .map(|p| {
                let steps: Vec<Vec<String>> =
                    p.steps.iter().map(|s| s.iter().map(|&a| Move::ALL[a].name().into_owned()).collect()).collect();
                serde_json::json!({"name": p.name, "steps": steps})
            })
            .collect();
        serde_json::json!({"factors": factors, "modalities": modalities, "policies": policies, "gamma": d.gamma})
    }
}
