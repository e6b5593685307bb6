//! The centralized baseline of `iibt bench coord`: goals assigned by
//! Kuhn-Munkres on shortest-path lengths (least total), then robots planned
//! one after another on a space-time grid that reserves the cells and edges
//! of the robots planned before (prioritized planning), each entering its
//! goal no earlier than the team's makespan bound so that all arrive at the
//! same step, and staying there.

use std::collections::HashSet;

use pathfinding::prelude::{astar, kuhn_munkres_min, Matrix};

use super::shortest_path;
use crate::world::Map;

/// A plan for the whole team.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CentralPlan {
    /// The goal index of each robot.
    pub assignment: Vec<usize>,
    /// Each robot's cell per step, start included; all the same length.
    pub paths: Vec<Vec<usize>>,
    /// Steps until the last robot is at its goal.
    pub makespan: usize,
}

struct Reservations {
    cells: HashSet<(usize, usize)>,
    edges: HashSet<(usize, usize, usize)>,
    /// Cells occupied for good from a step on (robots parked at goals).
    parked: Vec<(usize, usize)>,
}

impl Reservations {
    fn blocked(&self, from: usize, to: usize, t: usize) -> bool {
        self.cells.contains(&(to, t + 1))
            || self.edges.contains(&(to, from, t))
            || self.parked.iter().any(|&(c, since)| c == to && t + 1 >= since)
    }

    fn add(&mut self, path: &[usize]) {
        for (t, &c) in path.iter().enumerate() {
            self.cells.insert((c, t));
            if t + 1 < path.len() {
                self.edges.insert((c, path[t + 1], t));
            }
        }
        if let Some(&last) = path.last() {
            self.parked.push((last, path.len() - 1));
        }
    }
}

/// Plans every robot from `starts` to a distinct goal of `goals` (at least
/// as many goals as robots), or `None` when a robot cannot reach any goal
/// or no conflict-free schedule is found within `max_steps`.
pub fn centralized(grid: &Map, starts: &[usize], goals: &[usize], max_steps: usize) -> Option<CentralPlan> {
    centralized_with(grid, starts, goals, &vec![None; starts.len()], max_steps)
}

/// A stop on the way to the goal: the cell, and how many steps to stay
/// there (a robot that must charge first).
pub type Detour = Option<(usize, usize)>;

/// The goal (column) of each robot (row) that makes the sum of
/// `lengths[i][g]` least (Kuhn-Munkres); `None` when a robot's is
/// `unreachable` or more, or there are fewer goals than robots.
pub fn assign_min_sum(lengths: &[Vec<i64>], unreachable: i64) -> Option<Vec<usize>> {
    let weights = Matrix::from_rows(lengths.to_vec()).ok()?;
    if weights.rows > weights.columns {
        return None;
    }
    let (_, assignment) = kuhn_munkres_min(&weights);
    assignment.iter().enumerate().all(|(i, &g)| lengths[i][g] < unreachable).then_some(assignment)
}

/// Like [`centralized`], robot i first going to `detours[i]` and staying
/// there for its steps when it has one; those robots are planned first
/// (the others move around them).
pub fn centralized_with(
    grid: &Map,
    starts: &[usize],
    goals: &[usize],
    detours: &[Detour],
    max_steps: usize,
) -> Option<CentralPlan> {
    let n = starts.len();
    if n == 0 || goals.len() < n || detours.len() != n {
        return None;
    }
    let unreachable = (grid.cells() * 4) as i64;
    let dist = |a: usize, b: usize| shortest_path(grid, a, b).map_or(unreachable, |p| p.len() as i64 - 1);
    let lengths: Vec<Vec<i64>> = (0..n)
        .map(|i| {
            goals
                .iter()
                .map(|&g| match detours[i] {
                    Some((d, hold)) => dist(starts[i], d).saturating_add(hold as i64).saturating_add(dist(d, g)),
                    None => dist(starts[i], g),
                })
                .collect()
        })
        .collect();
    let assignment = assign_min_sum(&lengths, unreachable)?;
    let bound = (0..n).map(|i| lengths[i][assignment[i]] as usize).max().unwrap_or(0);
    // detours first, then the longest first: they have the least slack
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| (detours[i].is_none(), std::cmp::Reverse(lengths[i][assignment[i]])));
    let mut res = Reservations { cells: HashSet::new(), edges: HashSet::new(), parked: Vec::new() };
    // no robot may enter another's start before that robot has left: the
    // start is reserved at step 0 by the robot standing there
    for &s in starts {
        res.cells.insert((s, 0));
    }
    let mut paths = vec![Vec::new(); n];
    for &i in &order {
        let goal = goals[assignment[i]];
        let mut path = vec![starts[i]];
        if let Some((d, hold)) = detours[i] {
            let leg = leg(grid, &res, (starts[i], 0), d, 0, max_steps, false)?;
            path.extend_from_slice(&leg[1..]);
            for _ in 0..hold {
                let t = path.len() - 1;
                if res.blocked(d, d, t) {
                    return None;
                }
                path.push(d);
            }
        }
        let t0 = path.len() - 1;
        let leg = leg(grid, &res, (*path.last()?, t0), goal, bound, max_steps, true)?;
        path.extend_from_slice(&leg[1..]);
        res.add(&path);
        paths[i] = path;
    }
    let makespan = paths.iter().map(|p| p.len() - 1).max().unwrap_or(0);
    for p in &mut paths {
        let last = *p.last().unwrap_or(&0);
        p.resize(makespan + 1, last);
    }
    Some(CentralPlan { assignment, paths, makespan })
}

/// A space-time A* leg from `start` (cell, step) to `to`, around the
/// reservations; at the goal (`park`) not before step `bound` and free to
/// stay there.
fn leg(
    grid: &Map,
    res: &Reservations,
    start: (usize, usize),
    to: usize,
    bound: usize,
    max_steps: usize,
    park: bool,
) -> Option<Vec<usize>> {
    let successors = |&(c, t): &(usize, usize)| -> Vec<((usize, usize), usize)> {
        if t >= max_steps {
            return Vec::new();
        }
        std::iter::once(c)
            .chain(grid.neighbours(c))
            .filter(|&q| !res.blocked(c, q, t))
            .filter(|&q| !park || q != to || t + 1 >= bound || c == to)
            .map(|q| ((q, t + 1), 1))
            .collect()
    };
    let heuristic = |&(c, t): &(usize, usize)| grid.heuristic(c, to).max(bound.saturating_sub(t));
    let done = |&(c, t): &(usize, usize)| {
        c == to && t >= bound && (!park || !res.cells.iter().any(|&(rc, rt)| rc == to && rt > t))
    };
    let (states, _) = astar(&start, successors, heuristic, done)?;
    Some(states.into_iter().map(|(c, _)| c).collect())
}
