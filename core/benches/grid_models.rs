//! Navigation-sized benchmark models on an open grid, shared by the criterion
//! bench and `examples/bench_models.rs` (which writes them as model files for
//! the pymdp comparison).
//!
//! One position factor per robot (actions up, down, left, right, wait; a move
//! off the grid stays), the first robot's own-position modality (accuracy
//! `own`), one peer-position modality per other robot (accuracy `peer`), the
//! rest of each column spread over the 4-neighbours (near-diagonal A), and a
//! result modality over the first robot and each peer: success when both
//! stand on different goals, failure on the same goal, null otherwise.
//! Policies: per robot, paths to each goal (x first or y first) with waits,
//! padded with waits to `steps`; the joint set is their product.

#![allow(dead_code)]

use iibt::infer::{Decision, Efe, FactorSpec, ModalitySpec, Policy, Tensor};

/// Grid and team of a benchmark model.
pub struct Grid {
    pub width: usize,
    pub height: usize,
    pub starts: Vec<usize>,
    pub goals: Vec<usize>,
    pub own: f64,
    pub peer: f64,
    pub paths_per_robot: usize,
    pub steps: usize,
}

/// (b): two robots on the paper's 7x7 grid, R1 at p28, R2 at p2, goals p24
/// and p26, 4 x 4 joint policies of 9 steps.
pub fn navigation_7x7() -> Grid {
    Grid {
        width: 7,
        height: 7,
        starts: vec![28, 2],
        goals: vec![24, 26],
        own: 0.9952,
        peer: 0.904,
        paths_per_robot: 4,
        steps: 9,
    }
}

/// (c): three robots on a 32x32 grid, 4 x 4 x 4 joint policies of 40 steps.
pub fn grid_32x32() -> Grid {
    Grid {
        width: 32,
        height: 32,
        starts: vec![32 + 1, 32 * 30 + 2, 32 * 2 + 29],
        goals: vec![32 * 16 + 16, 32 * 20 + 8, 32 * 9 + 22],
        own: 0.9952,
        peer: 0.904,
        paths_per_robot: 4,
        steps: 40,
    }
}

const ACTIONS: [&str; 5] = ["up", "down", "left", "right", "wait"];

impl Grid {
    fn cells(&self) -> usize {
        self.width * self.height
    }

    fn step(&self, cell: usize, action: usize) -> usize {
        let (x, y) = (cell % self.width, cell / self.width);
        match action {
            0 if y > 0 => cell - self.width,
            1 if y + 1 < self.height => cell + self.width,
            2 if x > 0 => cell - 1,
            3 if x + 1 < self.width => cell + 1,
            _ => cell,
        }
    }

    fn neighbours(&self, cell: usize) -> Vec<usize> {
        (0..4).map(|a| self.step(cell, a)).filter(|&c| c != cell).collect()
    }

    fn position_a(&self, accuracy: f64) -> Tensor {
        let n = self.cells();
        let mut a = Tensor::filled(vec![n, n], 0.0);
        for s in 0..n {
            let nb = self.neighbours(s);
            a.set(s, s, accuracy);
            for &o in &nb {
                a.set(o, s, (1.0 - accuracy) / nb.len() as f64);
            }
        }
        a
    }

    fn result_a(&self) -> Tensor {
        let n = self.cells();
        let mut a = Tensor::filled(vec![3, n, n], 0.0);
        for s1 in 0..n {
            for s2 in 0..n {
                let o = match (self.goals.contains(&s1), self.goals.contains(&s2)) {
                    (true, true) if s1 == s2 => 1,
                    (true, true) => 0,
                    _ => 2,
                };
                a.set(o, s1 * n + s2, 1.0);
            }
        }
        a
    }

    /// Actions from `from` to `to`, x first or y first.
    fn path(&self, from: usize, to: usize, x_first: bool) -> Vec<usize> {
        let (fx, fy, tx, ty) = (from % self.width, from / self.width, to % self.width, to / self.width);
        let xs = if tx >= fx { vec![3; tx - fx] } else { vec![2; fx - tx] };
        let ys = if ty >= fy { vec![1; ty - fy] } else { vec![0; fy - ty] };
        if x_first {
            [xs, ys].concat()
        } else {
            [ys, xs].concat()
        }
    }

    fn robot_paths(&self, start: usize) -> Vec<Vec<usize>> {
        let mut out = Vec::new();
        'outer: for waits in 0.. {
            for &goal in &self.goals {
                for x_first in [true, false] {
                    let mut p = vec![4; waits];
                    p.extend(self.path(start, goal, x_first));
                    p.resize(self.steps, 4);
                    if !out.contains(&p) {
                        out.push(p);
                    }
                    if out.len() == self.paths_per_robot {
                        break 'outer;
                    }
                }
            }
        }
        out
    }

    /// Belief after observing the true cell from a flat prior: the cell and
    /// its neighbours, by Bayes with the own-position A.
    fn belief(&self, cell: usize, accuracy: f64) -> Vec<f64> {
        let a = self.position_a(accuracy);
        let n = self.cells();
        let mut b: Vec<f64> = (0..n).map(|s| a.at(cell, s)).collect();
        let sum: f64 = b.iter().sum();
        b.iter_mut().for_each(|x| *x /= sum);
        b
    }

    /// The model and the decision.
    pub fn build(&self) -> (Vec<FactorSpec>, Vec<ModalitySpec>, Decision) {
        let n = self.cells();
        let names: Vec<String> = (0..self.starts.len()).map(|r| format!("r{}", r + 1)).collect();
        let b: Vec<(String, Tensor)> = ACTIONS
            .iter()
            .enumerate()
            .map(|(a, name)| {
                let mut t = Tensor::filled(vec![n, n], 0.0);
                for s in 0..n {
                    t.set(self.step(s, a), s, 1.0);
                }
                (name.to_string(), t)
            })
            .collect();
        let factors: Vec<FactorSpec> = names
            .iter()
            .map(|r| FactorSpec {
                name: r.clone(),
                states: (0..n).map(|p| format!("p{p}")).collect(),
                d: None,
                b: b.clone(),
            })
            .collect();
        let mut modalities = Vec::new();
        let mut c = Vec::new();
        let mut beliefs = Vec::new();
        let own_c: Vec<f64> = (0..n).map(|p| if self.goals.contains(&p) { 1.0 } else { 0.0 }).collect();
        for (r, name) in names.iter().enumerate() {
            let acc = if r == 0 { self.own } else { self.peer };
            modalities.push(ModalitySpec {
                name: format!("pos_{name}"),
                factors: vec![name.clone()],
                a: self.position_a(acc),
            });
            c.push(own_c.clone());
            beliefs.push(self.belief(self.starts[r], acc));
        }
        for peer in names.iter().skip(1) {
            modalities.push(ModalitySpec {
                name: format!("result_{}_{peer}", names[0]),
                factors: vec![names[0].clone(), peer.clone()],
                a: self.result_a(),
            });
            c.push(vec![1.0, -1.0, 0.0]);
        }
        let per_robot: Vec<Vec<Vec<usize>>> = self.starts.iter().map(|&s| self.robot_paths(s)).collect();
        let mut policies = Vec::new();
        let mut index = vec![0usize; names.len()];
        loop {
            let steps =
                (0..self.steps).map(|t| (0..names.len()).map(|r| per_robot[r][index[r]][t]).collect()).collect();
            policies.push(Policy { name: format!("pi{}", policies.len()), steps });
            let mut r = names.len();
            loop {
                if r == 0 {
                    let observations = vec![None; modalities.len()];
                    let decision =
                        Decision { beliefs, c, observations, policies, e: Vec::new(), gamma: 1.0, efe: Efe::Standard };
                    return (factors, modalities, decision);
                }
                r -= 1;
                index[r] += 1;
                if index[r] < per_robot[r].len() {
                    break;
                }
                index[r] = 0;
            }
        }
    }

    /// The model as a model file (JSON value).
    pub fn to_json(&self) -> serde_json::Value {
        let (factors, modalities, d) = self.build();
        let factors: Vec<_> = factors
            .iter()
            .zip(&d.beliefs)
            .map(|(f, b)| {
                let bs: serde_json::Map<String, serde_json::Value> =
                    f.b.iter().map(|(a, t)| (a.clone(), serde_json::to_value(t).unwrap())).collect();
                serde_json::json!({"name": f.name, "states": f.states, "belief": b, "B": bs})
            })
            .collect();
        let modalities: Vec<_> = modalities
            .iter()
            .zip(&d.c)
            .map(|(m, c)| serde_json::json!({"name": m.name, "factors": m.factors, "A": m.a, "C": c}))
            .collect();
        let policies: Vec<_> = d
            .policies
            .iter()
            .map(|p| {
                let steps: Vec<Vec<&str>> = p.steps.iter().map(|s| s.iter().map(|&a| ACTIONS[a]).collect()).collect();
                serde_json::json!({"name": p.name, "steps": steps})
            })
            .collect();
        serde_json::json!({"factors": factors, "modalities": modalities, "policies": policies, "gamma": d.gamma})
    }
}
