//! Path strategies on grids: the candidate policies of a navigation task.
//!
//! Per robot and goal: the k shortest paths (Yen's algorithm over A*, from
//! the `pathfinding` crate), variants with waits inserted at the start so
//! that team members can arrive at the same step, and the pure wait policy.
//! Paths that cross a known obstacle are dropped.

mod assign;
mod bound;
mod central;
mod lengths;
mod pibt;
mod shared;

use pathfinding::prelude::{astar, yen};

use crate::meaning::Meaning;
use crate::world::{Map, Move};

pub use assign::assign_bottleneck;
pub use bound::{makespan_lower_bound, makespan_optimal_plan};
pub use central::{assign_min_sum, centralized, centralized_with, CentralPlan, Detour};
pub use lengths::Lengths;
pub use pibt::Pibt;
pub use shared::{map_key, SharedDistances};

/// A shortest path (in moves) from `from` to `to` (both included), by A*.
/// `from` may be blocked (an obstacle appeared under the robot: it can
/// still leave).
pub fn shortest_path(grid: &Map, from: usize, to: usize) -> Option<Vec<usize>> {
    if from >= grid.cells() || !grid.is_free(to) {
        return None;
    }
    astar(
        &from,
        |&p| grid.neighbours(p).map(|q| (q, 1usize)).collect::<Vec<_>>(),
        |&p| grid.heuristic(p, to),
        |&p| p == to,
    )
    .map(|(path, _)| path)
}

/// Up to `k` shortest loopless paths from `from` to `to`, shortest first
/// (Yen's algorithm); ties in the crate's deterministic order.
pub fn k_shortest_paths(grid: &Map, from: usize, to: usize, k: usize) -> Vec<Vec<usize>> {
    if k == 0 || from >= grid.cells() || !grid.is_free(to) {
        return Vec::new();
    }
    yen(&from, |&p| grid.neighbours(p).map(|q| (q, 1usize)).collect::<Vec<_>>(), |&p| p == to, k)
        .into_iter()
        .map(|(path, _)| path)
        .collect()
}

/// The distance of every cell from the nearest of `from` by breadth-first
/// search over the free cells (`u32::MAX`: unreachable; cells of `from`
/// that are off the map or blocked are left out).
pub fn distances(grid: &Map, from: &[usize]) -> Vec<u32> {
    let cells = grid.cells();
    let mut d = vec![u32::MAX; cells];
    // the queue: every cell enters once, in order of distance
    let mut queue: Vec<usize> = Vec::with_capacity(cells);
    for &c in from {
        if c < cells && grid.is_free(c) && d[c] == u32::MAX {
            d[c] = 0;
            queue.push(c);
        }
    }
    let mut head = 0;
    if grid.is_grid() {
        // a grid's four neighbours by index, as `Map::neighbours` gives
        // them (the search the large teams make most, several a tick)
        let (w, h) = (grid.width(), grid.height());
        while let Some(&c) = queue.get(head) {
            head += 1;
            let next = d[c] + 1;
            let (x, y) = (c % w, c / w);
            for (ok, n) in
                [(y > 0, c.wrapping_sub(w)), (y + 1 < h, c + w), (x > 0, c.wrapping_sub(1)), (x + 1 < w, c + 1)]
            {
                if ok && d[n] == u32::MAX && grid.is_free(n) {
                    d[n] = next;
                    queue.push(n);
                }
            }
        }
        return d;
    }
    while let Some(&c) = queue.get(head) {
        head += 1;
        for n in grid.neighbours(c) {
            if d[n] == u32::MAX {
                d[n] = d[c] + 1;
                queue.push(n);
            }
        }
    }
    d
}

/// The breadth-first search of [`distances`], cell by cell in order of
/// distance, for as long as `visit(cell, distance)` asks (`true`): a search
/// bounded by what it looks for costs what it reaches, not the map (a
/// warehouse has 55,760 places).
pub fn breadth_first(grid: &Map, from: &[usize], mut visit: impl FnMut(usize, u32) -> bool) {
    let mut d: rustc_hash::FxHashMap<usize, u32> = rustc_hash::FxHashMap::default();
    let mut queue = std::collections::VecDeque::new();
    for &c in from {
        if c < grid.cells() && grid.is_free(c) && !d.contains_key(&c) {
            d.insert(c, 0);
            queue.push_back(c);
        }
    }
    while let Some(c) = queue.pop_front() {
        let here = d[&c];
        if !visit(c, here) {
            return;
        }
        for n in grid.neighbours(c).filter(|&n| grid.is_free(n)) {
            if let std::collections::hash_map::Entry::Vacant(e) = d.entry(n) {
                e.insert(here + 1);
                queue.push_back(n);
            }
        }
    }
}

/// The cells within `limit` moves of the nearest of `from`, with their
/// distance, as [`distances`] gives it.
pub fn within(grid: &Map, from: &[usize], limit: u32) -> rustc_hash::FxHashMap<usize, u32> {
    let mut out = rustc_hash::FxHashMap::default();
    breadth_first(grid, from, |c, d| {
        if d > limit {
            return false;
        }
        out.insert(c, d);
        true
    });
    out
}

/// The connected part of every free cell (cells of one part reach each
/// other; `u32::MAX` for blocked cells): one pass over the map, where a
/// search per pair would cost one [`distances`] each.
pub fn components(grid: &Map) -> Vec<u32> {
    let mut part = vec![u32::MAX; grid.cells()];
    let mut next = 0;
    let mut queue = std::collections::VecDeque::new();
    for start in 0..grid.cells() {
        if !grid.is_free(start) || part[start] != u32::MAX {
            continue;
        }
        part[start] = next;
        queue.push_back(start);
        while let Some(c) = queue.pop_front() {
            for n in grid.neighbours(c) {
                if part[n] == u32::MAX {
                    part[n] = next;
                    queue.push_back(n);
                }
            }
        }
        next += 1;
    }
    part
}

/// The moves along a path of adjacent cells.
pub fn moves_of(grid: &Map, path: &[usize]) -> Vec<Move> {
    path.windows(2).map(|w| grid.move_between(w[0], w[1]).unwrap_or(Move::Wait)).collect()
}

/// A candidate for one robot: its moves over the horizon, the cell it ends
/// in, and the cells it visits (start included, one per step).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Candidate {
    /// A name for people: `goal p26 path 0 wait 2`, `wait`.
    pub name: String,
    /// What it is for.
    pub meaning: Meaning,
    /// One move per step of the horizon.
    pub moves: Vec<Move>,
    /// The cell per step, start included (`moves.len() + 1` cells).
    pub cells: Vec<usize>,
}

/// `(goal, rank, path)` for the `k` shortest paths to each goal that avoid
/// every cell of `avoid`.
fn goal_paths(grid: &Map, at: usize, goals: &[usize], k: usize, avoid: &[usize]) -> Vec<(usize, usize, Vec<usize>)> {
    goals
        .iter()
        .flat_map(|&goal| k_shortest_paths(grid, at, goal, k).into_iter().enumerate().map(move |(n, p)| (goal, n, p)))
        .filter(|(_, _, p)| !p.iter().any(|c| avoid.contains(c)))
        .collect()
}

/// `path` after `delay` waits, cut or padded with waits to `horizon` steps.
fn delayed(grid: &Map, path: &[usize], delay: usize, horizon: usize, name: String, meaning: Meaning) -> Candidate {
    let at = path[0];
    let mut cells = vec![at; delay];
    cells.extend(path);
    cells.truncate(horizon + 1);
    let last = *cells.last().unwrap_or(&at);
    cells.resize(horizon + 1, last);
    Candidate { name, meaning, moves: moves_of(grid, &cells), cells }
}

/// The waits a candidate may hold before its path: up to `max`, and, when
/// the team is to arrive together, shifted so that a path does not reach
/// its goal long before `arrive_by` (the step the slowest robot of the team
/// can arrive at the earliest: the paper's "wait" inserted so that team
/// members arrive at the same step, section 5.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Delays {
    /// Waits at most, beyond the shift.
    pub max: usize,
    /// The team's earliest common arrival, when it arrives together.
    pub arrive_by: Option<usize>,
}

impl Delays {
    /// Up to `max` waits, not shifted.
    pub fn up_to(max: usize) -> Delays {
        Delays { max, arrive_by: None }
    }

    /// The delays for a path of `moves` moves: `0..=max`, shifted by as
    /// many waits as the path would otherwise arrive more than `max` steps
    /// before `arrive_by`. The window keeps its width, so a team whose
    /// members lie within `max` steps of each other gets what it had.
    pub fn for_path(&self, moves: usize) -> std::ops::RangeInclusive<usize> {
        let shift = self.arrive_by.map_or(0, |t| t.saturating_sub(moves + self.max));
        shift..=shift + self.max
    }
}

/// The candidates of one robot at `at`: for each goal, the `k` shortest
/// paths, each also delayed by 1..=`max_delay` waits at the start, padded
/// with waits to `horizon` steps (paths longer than the horizon are cut);
/// then the pure wait. Candidates crossing a cell of `avoid` are dropped.
pub fn candidates(
    grid: &Map,
    at: usize,
    goals: &[usize],
    k: usize,
    max_delay: usize,
    horizon: usize,
    avoid: &[usize],
) -> Vec<Candidate> {
    timed_candidates(grid, at, goals, k, Delays::up_to(max_delay), horizon, avoid)
}

/// [`candidates`] with the waits of `delays` before each path.
pub fn timed_candidates(
    grid: &Map,
    at: usize,
    goals: &[usize],
    k: usize,
    delays: Delays,
    horizon: usize,
    avoid: &[usize],
) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (goal, n, path) in goal_paths(grid, at, goals, k, avoid) {
        for delay in delays.for_path(path.len().saturating_sub(1)) {
            let name = if delay == 0 {
                format!("goal {} path {n}", grid.name(goal))
            } else {
                format!("goal {} path {n} wait {delay}", grid.name(goal))
            };
            let meaning = Meaning::Goal { goal, rank: n, waits: delay, via: None };
            let c = delayed(grid, &path, delay, horizon, name, meaning);
            if !out.iter().any(|o: &Candidate| o.moves == c.moves) {
                out.push(c);
            }
        }
    }
    out.push(wait(at, horizon));
    out
}

/// Staying at `at` for `horizon` steps.
pub fn wait(at: usize, horizon: usize) -> Candidate {
    Candidate {
        name: "wait".into(),
        meaning: Meaning::Wait,
        moves: vec![Move::Wait; horizon],
        cells: vec![at; horizon + 1],
    }
}

/// Candidates that all arrive exactly at the last step of the horizon: for
/// each goal the `k` shortest paths, each holding `horizon - length` waits
/// on the cell before the goal (the paper's waits inserted so team members
/// arrive at the same step; held at the end, not the start, so that a
/// robot replanning every tick keeps moving), paths longer than the horizon
/// left out; then the pure wait.
pub fn synchronized(
    grid: &Map,
    at: usize,
    goals: &[usize],
    k: usize,
    horizon: usize,
    avoid: &[usize],
) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (goal, n, path) in goal_paths(grid, at, goals, k, avoid) {
        if path.len() <= horizon + 1 {
            let delay = horizon + 1 - path.len();
            let mut cells = path.clone();
            if cells.len() >= 2 {
                let before = cells[cells.len() - 2];
                cells.splice(cells.len() - 1..cells.len() - 1, std::iter::repeat_n(before, delay));
            } else {
                cells.resize(horizon + 1, at);
            }
            out.push(Candidate {
                name: format!("goal {} path {n} hold {delay}", grid.name(goal)),
                meaning: Meaning::Goal { goal, rank: n, waits: delay, via: None },
                moves: moves_of(grid, &cells),
                cells,
            });
        }
    }
    out.push(wait(at, horizon));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_search_finds_the_distances_of_the_moves_the_map_has() {
        // against a search over Map::neighbours, on seeded maps of every
        // style, from one cell and from several (blocked ones are left out)
        use crate::world::{generate, MapStyle};
        for (k, style) in
            [MapStyle::Empty, MapStyle::Random(0.2), MapStyle::Random(0.35), MapStyle::Rooms(3)].into_iter().enumerate()
        {
            let g = generate(13, 9, style, k as u64);
            for from in [vec![0], vec![5, 40, 116], (0..g.cells()).step_by(17).collect()] {
                let mut want = vec![u32::MAX; g.cells()];
                let mut queue: std::collections::VecDeque<usize> =
                    from.iter().copied().filter(|&c| g.is_free(c)).collect();
                queue.iter().for_each(|&c| want[c] = 0);
                while let Some(c) = queue.pop_front() {
                    for n in g.neighbours(c) {
                        if want[n] == u32::MAX {
                            want[n] = want[c] + 1;
                            queue.push_back(n);
                        }
                    }
                }
                assert_eq!(distances(&g, &from), want, "{style:?} from {from:?}");
            }
        }
    }

    #[test]
    fn delays_shift_towards_the_teams_arrival_and_keep_their_width() {
        let d = Delays { max: 2, arrive_by: Some(11) };
        // 3 moves: arriving at 3..=5 would stand on a goal 6 steps early
        assert_eq!(d.for_path(3), 6..=8);
        // within max of the arrival: as without a team
        assert_eq!(d.for_path(9), 0..=2);
        assert_eq!(d.for_path(11), 0..=2);
        assert_eq!(Delays::up_to(2).for_path(3), 0..=2);
        let g = Map::empty(7, 7);
        let timed = timed_candidates(&g, 0, &[3], 1, d, 11, &[]);
        let arrivals: Vec<usize> = timed.iter().filter_map(|c| c.cells.iter().position(|&p| p == 3)).collect();
        assert_eq!(arrivals, vec![9, 10, 11]);
    }

    #[test]
    fn the_parts_of_a_map_are_the_cells_that_reach_each_other() {
        let g = Map::from_rows(&["..@..", "..@..", "@@@.."]).unwrap();
        let part = components(&g);
        assert_eq!(part[0], part[6], "p0 and p6 on the left");
        assert_eq!(part[3], part[14], "p3 and p14 on the right");
        assert_ne!(part[0], part[3], "the wall between them");
        assert_eq!(part[2], u32::MAX, "a wall is in no part");
    }

    #[test]
    fn paths_on_the_papers_grid() {
        let g = Map::empty(7, 7);
        let p = shortest_path(&g, 28, 26).unwrap();
        assert_eq!(p.len(), 7, "p28 to p26: 6 moves");
        assert_eq!((p[0], p[6]), (28, 26));
        let ks = k_shortest_paths(&g, 2, 24, 3);
        assert_eq!(ks.len(), 3);
        assert!(ks.iter().all(|p| p.len() == 5 && p[0] == 2 && p[4] == 24), "p2 (2,0) to p24 (3,3): 4 moves");
        assert_ne!(ks[0], ks[1]);
    }

    #[test]
    fn obstacles_are_avoided_and_unreachable_goals_give_nothing() {
        let mut g = Map::empty(7, 7);
        g.set_blocked(30, true);
        let p = shortest_path(&g, 29, 31).unwrap();
        assert!(!p.contains(&30));
        assert_eq!(p.len(), 5, "a detour of two extra moves");
        let walled = Map::from_rows(&["..@..", "..@..", "..@.."]).unwrap();
        assert!(shortest_path(&walled, 0, 4).is_none());
        assert!(k_shortest_paths(&walled, 0, 4, 3).is_empty());
    }

    #[test]
    fn candidates_with_waits_and_the_wait_policy() {
        let g = Map::empty(7, 7);
        let c = candidates(&g, 28, &[26], 2, 1, 8, &[]);
        assert_eq!(c.len(), 5, "2 paths x (no delay, 1 wait) + wait");
        assert!(c.iter().all(|x| x.moves.len() == 8 && x.cells.len() == 9));
        assert_eq!(c[0].cells[6], 26);
        assert_eq!(c[1].moves[0], Move::Wait);
        assert_eq!(c[1].cells[7], 26, "delayed by one step");
        assert_eq!(c.last().unwrap().name, "wait");
        let s = synchronized(&g, 2, &[24, 26], 1, 6, &[]);
        assert_eq!(s.len(), 3);
        assert!(s[..2].iter().all(|x| x.cells[5] != x.cells[6] && [24, 26].contains(&x.cells[6])), "arrive at step 6");
        let avoiding = candidates(&g, 28, &[26], 5, 0, 8, &[29]);
        assert!(avoiding.iter().all(|x| !x.cells.contains(&29)));
    }
}
