//! The navigation model of the paper's section 5.1, for a robot and the
//! peers it reasons about (pairwise in large teams, as the paper does).
//!
//! Factors: one position factor per robot (the map's places; actions the
//! map's moves: up, down, left, right, wait on a grid, a move to each
//! station and wait on a graph; B one-hot, a move into a wall, off the grid
//! or to a station that is not adjacent stays; and `any`, the spread over
//! what one move can reach, to predict a peer whose move is not known). Modalities: the robot's own position (accuracy `own`, the
//! paper's 0.9952), each peer's position (accuracy `peer`, 0.904), both with
//! the error mass on the free 4-neighbours as the world's sensors report
//! it; and for each peer a result over (own, peer), read by [`Arrival`]:
//! success when both stand on different goals, failure on the same goal,
//! and, arriving together (the paper's text), failure too when one stands
//! on a goal while the other does not; null otherwise.
//! C: goals 1 on every position modality, obstacles -1, the robot's own
//! waypoints 2; result success 1, failure [`Arrival::failure_preference`].

use std::sync::Arc;

use crate::infer::{Columns, Error, FactorSpec, ModalitySpec, Model, Normalize, Policy, Table};
use crate::plan::{Candidate, SharedDistances};
use crate::world::{Map, Sensors};

/// Outcomes of a result modality.
pub const RESULT_OUTCOMES: [&str; 3] = ["success", "failure", "null"];

/// When the result modality counts a success (section 5.1, `A_result`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Arrival {
    /// Success when the two stand on different goals, failure on the same
    /// goal, null otherwise: standing on a goal early costs nothing.
    Any,
    /// The paper's text: "success occurs when R1 and R2 achieve different
    /// goals simultaneously ... if the robots fail to achieve their goals
    /// simultaneously or select the same goal, it results in a task
    /// failure". One on a goal while the other is not is a failure too.
    /// `failure` is C of a failure: the paper prints only C(success) = 1,
    /// which leaves failure equal to null and so nothing to gain by
    /// arriving together ([`together_failure`] gives the default).
    Together {
        /// C of the failure outcome.
        failure: f64,
    },
}

/// C of a failure when a team of `team` arrives together, unless the
/// scenario says: -2 (team - 1). In a robot's model (its own position, each
/// peer's, and a result per pair with itself), m of the team arriving at
/// one step while the others do not gains m on the positions and m - 1
/// successes, and costs (team - m) failures; with m = team - 1 (the worst
/// case) that is a loss only below -(2 team - 3). For two robots it is -2:
/// one on its goal alone loses 2 and gains 1.
pub fn together_failure(team: usize) -> f64 {
    -2.0 * (team.max(2) - 1) as f64
}

impl Arrival {
    /// C of the result modality's failure outcome.
    pub fn failure_preference(self) -> f64 {
        match self {
            Arrival::Any => 0.0,
            Arrival::Together { failure } => failure,
        }
    }
}

/// What a navigation model is built from.
#[derive(Clone, Debug)]
pub struct Navigation<'a> {
    /// The map (with the obstacles known now blocked).
    pub map: &'a Map,
    /// Robot ids, the deciding robot first.
    pub robots: Vec<String>,
    /// Goal cells.
    pub goals: Vec<usize>,
    /// Cells to avoid (C -1 on positions).
    pub obstacles: Vec<usize>,
    /// The deciding robot's waypoints (C 2 on its own position).
    pub waypoints: Vec<usize>,
    /// Sensor accuracies.
    pub sensors: Sensors,
    /// What the result modality counts as success.
    pub arrival: Arrival,
}

/// A built navigation model and its baseline preferences.
#[derive(Clone, Debug)]
pub struct NavigationModel {
    /// A, B, D.
    pub model: Model,
    /// Baseline C per modality, shared by every robot built from this
    /// model (a robot adds its pulls to a copy of its own each tick).
    pub c: Arc<Vec<Vec<f64>>>,
    /// The sensors' likelihoods of a robot's own cell and a peer's
    /// ([`position_likelihood`]), shared by every robot built from this
    /// model (their position filters read them).
    pub sensors: Arc<[Columns; 2]>,
    /// The goal each robot of the scenario (its index) is assigned from
    /// the starts, in a team that reasons locally (`robot::local`,
    /// `assignment`); empty where the whole team chooses its goals.
    pub assigned: Arc<[Option<usize>]>,
    /// The team's makespan-optimal plan from the starts (per robot of the
    /// scenario, its cell at every step; `plan::makespan_optimal_plan`), in
    /// a team that reasons locally; empty where there is none.
    pub plan: Arc<[Vec<usize>]>,
    /// The path lengths every robot built from this model shares (from
    /// the goals and from each other's cells).
    pub distances: Arc<SharedDistances>,
}

/// The position likelihood `A[o, s]`: `accuracy` on the diagonal, the rest
/// spread over the free neighbours (all of it on the diagonal where a cell
/// has none). Given by columns: a column is a cell and its neighbours.
pub fn position_likelihood(grid: &Map, accuracy: f64) -> Columns {
    let n = grid.cells();
    Columns::by_column(vec![n, n], |s| {
        let near: Vec<usize> = grid.neighbours(s).collect();
        if near.is_empty() || !grid.is_free(s) {
            return vec![(s, 1.0)];
        }
        let mut column: Vec<(usize, f64)> = near.iter().map(|&o| (o, (1.0 - accuracy) / near.len() as f64)).collect();
        column.push((s, accuracy));
        column
    })
}

/// Index of the action `any` (a move not known: the spread of
/// [`Map::reach`], the mean of the five moves on a grid), for predicting a
/// peer whose move is not known: after the map's moves.
pub fn any_move(map: &Map) -> usize {
    map.moves().len()
}

/// B of one robot's position factor: each of the map's moves (a move that
/// is not possible, or into a blocked place, stays) and `any`.
fn moves_b(grid: &Map) -> Vec<(String, Table)> {
    let n = grid.cells();
    let mut b: Vec<(String, Table)> = grid
        .moves()
        .into_iter()
        .map(|m| {
            let t = Columns::by_column(vec![n, n], |s| {
                vec![(grid.step(s, m).filter(|&q| grid.is_free(q)).unwrap_or(s), 1.0)]
            });
            (m.name().to_string(), t.into())
        })
        .collect();
    let any = Columns::by_column(vec![n, n], |s| {
        let reach = grid.reach(s);
        reach.iter().map(|&to| (to, 1.0 / reach.len() as f64)).collect()
    });
    b.push(("any".to_string(), any.into()));
    b
}

/// `A_result[o, (s_own, s_peer)]`, one-hot (section 5.1): "null" but where
/// one of the two stands on a goal, so given by those columns only.
fn result_likelihood(grid: &Map, goals: &[usize], arrival: Arrival) -> Columns {
    let n = grid.cells();
    let mut goals: Vec<usize> = goals.iter().copied().filter(|&g| g < n).collect();
    goals.sort_unstable();
    goals.dedup();
    let on_goal = |s: usize| goals.binary_search(&s).is_ok();
    let outcome = |s1: usize, s2: usize| match (on_goal(s1), on_goal(s2)) {
        (true, true) if s1 == s2 => 1,
        (true, true) => 0,
        (true, false) | (false, true) if arrival != Arrival::Any => 1,
        _ => 2,
    };
    // two patterns: success (0) and failure (1), each "null" no more
    let patterns = vec![vec![(0, 1.0), (2, 0.0)], vec![(1, 1.0), (2, 0.0)]];
    let mut listed = Vec::new();
    for s1 in 0..n {
        let mut exceptional = |s2: usize| {
            let o = outcome(s1, s2);
            if o != 2 {
                listed.push(((s1 * n + s2) as u64, o as u32));
            }
        };
        if on_goal(s1) && arrival != Arrival::Any {
            (0..n).for_each(&mut exceptional);
        } else {
            goals.iter().for_each(|&s2| exceptional(s2));
        }
    }
    Columns { shape: vec![3, n, n], base: vec![0.0, 0.0, 1.0], patterns, listed }
}

impl Navigation<'_> {
    /// Builds the model: factors in `robots` order, then the modalities
    /// own position, each peer's position, each (own, peer) result.
    pub fn build(&self) -> Result<NavigationModel, Error> {
        let (factors, modalities, c) = self.specs();
        let sensors = Arc::new([
            position_likelihood(self.map, self.sensors.own),
            position_likelihood(self.map, self.sensors.peer),
        ]);
        Ok(NavigationModel {
            model: Model::new(factors, modalities, Normalize::Reject)?,
            c: Arc::new(c),
            sensors,
            assigned: Arc::from(Vec::new()),
            plan: Arc::from(Vec::new()),
            distances: Arc::default(),
        })
    }

    /// The model's parts before compilation, and C (to write as a model
    /// file, say).
    pub fn specs(&self) -> (Vec<FactorSpec>, Vec<ModalitySpec>, Vec<Vec<f64>>) {
        let n = self.map.cells();
        let b = moves_b(self.map);
        let states: Vec<String> = (0..n).map(|p| self.map.name(p)).collect();
        let factors = self
            .robots
            .iter()
            .map(|r| FactorSpec { name: r.clone(), states: states.clone(), d: None, b: b.clone() })
            .collect();
        let mut modalities = Vec::new();
        let mut c = Vec::new();
        let position_c = |own: bool| -> Vec<f64> {
            (0..n)
                .map(|p| {
                    let mut v = 0.0;
                    if self.goals.contains(&p) {
                        v += 1.0;
                    }
                    if self.obstacles.contains(&p) {
                        v -= 1.0;
                    }
                    if own && self.waypoints.contains(&p) {
                        v += 2.0;
                    }
                    v
                })
                .collect()
        };
        // the peers' sensor is one table, compiled once (Model::new)
        let own: Table = position_likelihood(self.map, self.sensors.own).into();
        let peer: Table = position_likelihood(self.map, self.sensors.peer).into();
        for (k, r) in self.robots.iter().enumerate() {
            let a = if k == 0 { own.clone() } else { peer.clone() };
            modalities.push(ModalitySpec { name: format!("pos_{r}"), factors: vec![r.clone()], a });
            c.push(position_c(k == 0));
        }
        // one table for every peer, compiled once (Model::new)
        let result: Table = result_likelihood(self.map, &self.goals, self.arrival).into();
        for peer in self.robots.iter().skip(1) {
            modalities.push(ModalitySpec {
                name: format!("result_{}_{peer}", self.robots[0]),
                factors: vec![self.robots[0].clone(), peer.clone()],
                a: result.clone(),
            });
            c.push(vec![1.0, self.arrival.failure_preference(), 0.0]);
        }
        (factors, modalities, c)
    }
}

/// What joins the robots' parts in a joint policy's name.
pub const PART_SEPARATOR: &str = " | ";

/// A joint policy's name with each robot's part labelled by its robot
/// (`r1: goal p24 path 0 | r2: wait`), for people reading a robot's state;
/// a name without one part per robot stays as it is (the manipulation
/// task's pi1..pi16).
pub fn labelled(policy: &str, robots: &[String]) -> String {
    let parts: Vec<&str> = policy.split(PART_SEPARATOR).collect();
    if parts.len() != robots.len() || robots.len() < 2 {
        return policy.to_string();
    }
    robots.iter().zip(parts).map(|(r, p)| format!("{r}: {p}")).collect::<Vec<_>>().join(PART_SEPARATOR)
}

/// The joint policy of one candidate per robot (`idx[r]` of robot r) over
/// `horizon` steps, named by the candidates' names joined by
/// [`PART_SEPARATOR`].
fn joint(map: &Map, per_robot: &[Vec<Candidate>], idx: &[usize], horizon: usize) -> Policy {
    let steps = (0..horizon)
        .map(|t| idx.iter().enumerate().map(|(r, &k)| map.action_index(per_robot[r][k].moves[t])).collect())
        .collect();
    let name =
        idx.iter().enumerate().map(|(r, &k)| per_robot[r][k].name.as_str()).collect::<Vec<_>>().join(PART_SEPARATOR);
    let parts = idx.iter().enumerate().map(|(r, &k)| per_robot[r][k].meaning.clone()).collect();
    Policy { name, steps, parts }
}

/// Every combination of one candidate per robot, in mixed-radix order (the
/// last robot's index turning fastest), those `keep` accepts.
fn combinations(map: &Map, per_robot: &[Vec<Candidate>], mut keep: impl FnMut(&[usize]) -> bool) -> Vec<Policy> {
    let horizon = per_robot.iter().flatten().map(|c| c.moves.len()).min().unwrap_or(0);
    let mut out = Vec::new();
    if per_robot.is_empty() || per_robot.iter().any(Vec::is_empty) {
        return out;
    }
    let mut idx = vec![0usize; per_robot.len()];
    loop {
        if keep(&idx) {
            out.push(joint(map, per_robot, &idx, horizon));
        }
        let mut r = per_robot.len();
        loop {
            if r == 0 {
                return out;
            }
            r -= 1;
            idx[r] += 1;
            if idx[r] < per_robot[r].len() {
                break;
            }
            idx[r] = 0;
        }
    }
}

/// The joint policies of a team: every combination of one candidate per
/// robot (robot order as the model's factors), over the shortest horizon
/// among them; named by their candidates' names joined by " | ".
pub fn joint_policies(map: &Map, per_robot: &[Vec<Candidate>]) -> Vec<Policy> {
    combinations(map, per_robot, |_| true)
}

/// Whether two robots' cell sequences meet: the same cell at a step
/// (vertex) or a swap between two steps (edge).
pub fn clash(a: &[usize], b: &[usize]) -> bool {
    let n = a.len().min(b.len());
    (0..n).any(|t| a[t] == b[t]) || (0..n.saturating_sub(1)).any(|t| a[t] == b[t + 1] && a[t + 1] == b[t])
}

/// Like [`joint_policies`], leaving out every combination in which two
/// robots clash (over the shortest horizon). Empty when every one does.
/// The clashes of each pair of candidates are found once.
pub fn clash_free_joint_policies(map: &Map, per_robot: &[Vec<Candidate>]) -> Vec<Policy> {
    clash_free_within(map, per_robot, usize::MAX)
}

/// Like [`clash_free_joint_policies`], the clashes looked for over the
/// first `steps` steps only (a team that plans again at every step).
pub fn clash_free_within(map: &Map, per_robot: &[Vec<Candidate>], steps: usize) -> Vec<Policy> {
    let horizon = per_robot.iter().flatten().map(|c| c.moves.len()).min().unwrap_or(0).min(steps);
    let n = per_robot.len();
    // table[a][b][i][j] for robots a < b: candidate i of a clashes with j of b
    let table: Vec<Vec<Vec<Vec<bool>>>> = (0..n)
        .map(|a| {
            (0..n)
                .map(|b| {
                    if b <= a {
                        return Vec::new();
                    }
                    per_robot[a]
                        .iter()
                        .map(|x| {
                            per_robot[b].iter().map(|y| clash(&x.cells[..=horizon], &y.cells[..=horizon])).collect()
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    combinations(map, per_robot, |idx| !(0..n).any(|a| (a + 1..n).any(|b| table[a][b][idx[a]][idx[b]])))
}

/// A belief that is certain of one cell.
pub fn at(grid: &Map, cell: usize) -> Vec<f64> {
    let mut b = vec![0.0; grid.cells()];
    b[cell] = 1.0;
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_policys_parts_are_labelled_with_their_robots() {
        let robots: Vec<String> = vec!["r1".into(), "r2".into()];
        assert_eq!(labelled("goal p24 path 0 | wait", &robots), "r1: goal p24 path 0 | r2: wait");
        assert_eq!(labelled("pi3 (moveTo,idle)", &robots), "pi3 (moveTo,idle)", "not one part a robot");
        assert_eq!(labelled("wait", &robots[..1]), "wait", "a robot alone needs no label");
    }
}
