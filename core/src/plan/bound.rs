//! The makespan-optimal lower bound of the unlabeled multi-robot path
//! problem (goals are interchangeable): the smallest T for which a flow
//! of one unit per robot exists in the time-expanded network of the map
//! (Yu and LaValle 2013, "Multi-agent path planning and network flow").
//! Each cell at each step holds one robot (a vertex split into in and out
//! with capacity 1); a robot waits or moves along an edge of the map; each
//! edge of the map carries one robot per step in either direction through
//! a gadget of capacity 1, which forbids two robots swapping cells. No plan
//! of any method can finish in fewer steps, so `makespan / bound` is how
//! far a method is from optimal (1 at best).

use std::collections::VecDeque;

use crate::world::Map;

/// A flow network with unit capacities, for Dinic's algorithm.
struct Net {
    /// Per edge: its head and its remaining capacity; edge `e ^ 1` is its
    /// reverse.
    head: Vec<u32>,
    cap: Vec<u8>,
    /// Per node: its first edge in `adj`.
    first: Vec<u32>,
    adj: Vec<u32>,
}

/// Edges before the adjacency is built.
struct Builder {
    nodes: usize,
    from: Vec<u32>,
    head: Vec<u32>,
    cap: Vec<u8>,
}

impl Builder {
    fn node(&mut self) -> u32 {
        self.nodes += 1;
        (self.nodes - 1) as u32
    }

    fn edge(&mut self, a: u32, b: u32) {
        self.from.extend([a, b]);
        self.head.extend([b, a]);
        self.cap.extend([1, 0]);
    }

    fn build(self) -> Net {
        let mut count = vec![0u32; self.nodes + 1];
        for &f in &self.from {
            count[f as usize + 1] += 1;
        }
        for i in 0..self.nodes {
            count[i + 1] += count[i];
        }
        let mut next = count.clone();
        let mut adj = vec![0u32; self.from.len()];
        for (e, &f) in self.from.iter().enumerate() {
            adj[next[f as usize] as usize] = e as u32;
            next[f as usize] += 1;
        }
        Net { head: self.head, cap: self.cap, first: count, adj }
    }
}

impl Net {
    /// The maximum flow from `s` to `t`, stopping at `want` units.
    fn max_flow(&mut self, s: u32, t: u32, want: usize) -> usize {
        let n = self.first.len() - 1;
        let mut flow = 0;
        let mut level = vec![u32::MAX; n];
        let mut it = vec![0u32; n];
        while flow < want {
            // BFS levels
            level.iter_mut().for_each(|l| *l = u32::MAX);
            level[s as usize] = 0;
            let mut queue = VecDeque::from([s]);
            while let Some(v) = queue.pop_front() {
                for k in self.first[v as usize]..self.first[v as usize + 1] {
                    let e = self.adj[k as usize] as usize;
                    let w = self.head[e] as usize;
                    if self.cap[e] > 0 && level[w] == u32::MAX {
                        level[w] = level[v as usize] + 1;
                        queue.push_back(w as u32);
                    }
                }
            }
            if level[t as usize] == u32::MAX {
                break;
            }
            it.copy_from_slice(&self.first[..n]);
            // unit paths by iterative DFS along the levels
            loop {
                if flow >= want {
                    break;
                }
                let mut path: Vec<usize> = Vec::new();
                let mut v = s as usize;
                let found = loop {
                    if v == t as usize {
                        break true;
                    }
                    let end = self.first[v + 1];
                    let mut advanced = false;
                    while it[v] < end {
                        let e = self.adj[it[v] as usize] as usize;
                        let w = self.head[e] as usize;
                        if self.cap[e] > 0 && level[w] == level[v] + 1 {
                            path.push(e);
                            v = w;
                            advanced = true;
                            break;
                        }
                        it[v] += 1;
                    }
                    if advanced {
                        continue;
                    }
                    // dead end: retreat
                    level[v] = u32::MAX;
                    match path.pop() {
                        Some(e) => {
                            v = self.head[e ^ 1] as usize;
                            it[v] += 1;
                        }
                        None => break false,
                    }
                };
                if !found {
                    break;
                }
                for &e in &path {
                    self.cap[e] -= 1;
                    self.cap[e ^ 1] += 1;
                }
                flow += 1;
            }
        }
        flow
    }
}

/// The time-expanded network of `t` steps: its source, its sink, and per
/// (step, cell) the node where a robot on that cell at that step enters
/// (`u32::MAX` where none can be: not live). Only the cells a robot can be
/// on at a step and still reach a goal by `t` enter the network (`ds`,
/// `dg`: the distances from the nearest start and to the nearest goal).
struct Expanded {
    net: Net,
    source: u32,
    sink: u32,
    inn: Vec<u32>,
}

fn expanded(grid: &Map, starts: &[usize], goals: &[usize], t: usize, ds: &[u32], dg: &[u32]) -> Expanded {
    let cells = grid.cells();
    let live = |step: usize, c: usize| (ds[c] as usize) <= step && (dg[c] as usize).saturating_add(step) <= t;
    let mut b = Builder { nodes: 0, from: Vec::new(), head: Vec::new(), cap: Vec::new() };
    let (s, sink) = (b.node(), b.node());
    // in(c, step), out = in + 1, for the live ones
    let mut inn = vec![u32::MAX; cells * (t + 1)];
    for step in 0..=t {
        for c in 0..cells {
            if grid.is_free(c) && live(step, c) {
                let i = b.node();
                b.node();
                inn[step * cells + c] = i;
                b.edge(i, i + 1);
            }
        }
    }
    let at = |step: usize, c: usize| inn[step * cells + c];
    for step in 0..t {
        for u in 0..cells {
            let from = at(step, u);
            if from == u32::MAX {
                continue;
            }
            if at(step + 1, u) != u32::MAX {
                b.edge(from + 1, at(step + 1, u));
            }
            for v in grid.neighbours(u).filter(|&v| u < v) {
                let (uv, vu, vv) = (at(step + 1, v), at(step, v), at(step + 1, u));
                // the gadget: one robot along {u, v} per step, either way
                let (g1, g2) = (b.node(), b.node());
                b.edge(from + 1, g1);
                if vu != u32::MAX {
                    b.edge(vu + 1, g1);
                }
                b.edge(g1, g2);
                if uv != u32::MAX {
                    b.edge(g2, uv);
                }
                if vv != u32::MAX {
                    b.edge(g2, vv);
                }
            }
        }
        // the edges whose lower end is not live but whose upper end is
        for v in 0..cells {
            let from = at(step, v);
            if from == u32::MAX {
                continue;
            }
            for u in grid.neighbours(v).filter(|&u| u < v && at(step, u) == u32::MAX) {
                let to = at(step + 1, u);
                if to != u32::MAX {
                    b.edge(from + 1, to);
                }
            }
        }
    }
    for &c in starts {
        b.edge(s, at(0, c));
    }
    for &g in goals {
        if at(t, g) != u32::MAX {
            b.edge(at(t, g) + 1, sink);
        }
    }
    Expanded { net: b.build(), source: s, sink, inn }
}

/// Whether every robot can reach a distinct goal in `t` steps without two
/// robots on one cell or swapping cells.
fn feasible(grid: &Map, starts: &[usize], goals: &[usize], t: usize, ds: &[u32], dg: &[u32]) -> bool {
    let mut x = expanded(grid, starts, goals, t, ds, dg);
    x.net.max_flow(x.source, x.sink, starts.len()) == starts.len()
}

/// The smallest makespan any plan can have for robots at `starts` to end
/// on distinct cells of `goals` (which robot on which goal is free), at
/// most `limit`; `None` when there is none within it (a robot walled in,
/// fewer goals than robots, a start or goal off the free cells).
pub fn makespan_lower_bound(grid: &Map, starts: &[usize], goals: &[usize], limit: usize) -> Option<usize> {
    let ok = |c: &usize| *c < grid.cells() && grid.is_free(*c);
    if goals.len() < starts.len() || !starts.iter().all(ok) || !goals.iter().all(ok) {
        return None;
    }
    // each robot needs at least its distance to the nearest goal
    let (ds, dg) = (super::distances(grid, starts), super::distances(grid, goals));
    let mut t = 0;
    for &s in starts {
        if dg[s] == u32::MAX {
            return None;
        }
        t = t.max(dg[s] as usize);
    }
    if t > limit {
        return None;
    }
    let feasible = |t: usize| feasible(grid, starts, goals, t, &ds, &dg);
    // feasibility only grows with T (a robot on its goal may wait there):
    // gallop up from the distance bound, then halve the gap
    if feasible(t) {
        return Some(t);
    }
    let (mut bad, mut step) = (t, 1);
    let good = loop {
        let next = bad.saturating_add(step).min(limit);
        if next <= bad {
            return None;
        }
        if feasible(next) {
            break next;
        }
        bad = next;
        step *= 2;
    };
    let mut good = good;
    while good - bad > 1 {
        let mid = bad + (good - bad) / 2;
        if feasible(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Some(good)
}

/// A plan of the bound's makespan: per robot (in the order of `starts`),
/// its cell at every step from 0 to T, no two robots on one cell at a step
/// and none swapping cells; a robot may enter a cell another leaves in the
/// same step (the world allows it), but no robots move round a cycle of
/// cells together (the robots of such a cycle wait instead and each takes
/// over the rest of the path of the one that would have come to its cell:
/// the cells held at every step stay the same, so the plan stays valid).
/// The flow of the bound's network at T, decomposed into paths (Yu and
/// LaValle 2013, section IV). `None` where the bound is.
pub fn makespan_optimal_plan(grid: &Map, starts: &[usize], goals: &[usize], limit: usize) -> Option<Vec<Vec<usize>>> {
    let t = makespan_lower_bound(grid, starts, goals, limit)?;
    let (ds, dg) = (super::distances(grid, starts), super::distances(grid, goals));
    let mut x = expanded(grid, starts, goals, t, &ds, &dg);
    if x.net.max_flow(x.source, x.sink, starts.len()) != starts.len() {
        return None;
    }
    let cells = grid.cells();
    let mut cell_of = vec![u32::MAX; x.net.first.len() - 1];
    for (k, &i) in x.inn.iter().enumerate() {
        if i != u32::MAX {
            cell_of[i as usize] = (k % cells) as u32;
        }
    }
    let net = &x.net;
    // the edge out of `v` that carries a unit (a forward edge, even, spent)
    let carried = |v: u32| {
        (net.first[v as usize]..net.first[v as usize + 1])
            .map(|k| net.adj[k as usize] as usize)
            .find(|&e| e % 2 == 0 && net.cap[e] == 0)
            .map(|e| net.head[e])
    };
    let mut paths = Vec::with_capacity(starts.len());
    for &start in starts {
        let mut path = vec![start];
        let mut v = x.inn[start];
        for _ in 0..t {
            // in -> out, then a wait, a move or a gadget, to the next in
            let mut w = carried(v + 1)?;
            while cell_of[w as usize] == u32::MAX {
                w = carried(w)?;
            }
            path.push(cell_of[w as usize] as usize);
            v = w;
        }
        paths.push(path);
    }
    without_rotations(&mut paths);
    Some(paths)
}

/// Replaces every cycle of robots moving round cells together by waits,
/// each robot of a cycle taking over the rest of the path of the robot
/// that would have entered its cell (see [`makespan_optimal_plan`]).
fn without_rotations(paths: &mut [Vec<usize>]) {
    let steps = paths.first().map_or(0, Vec::len);
    for t in 0..steps.saturating_sub(1) {
        // who stands on each cell at t
        let on = |paths: &[Vec<usize>], c: usize| paths.iter().position(|p| p[t] == c);
        for r in 0..paths.len() {
            // follow the chain of robots whose cells r's move enters
            let mut cycle = vec![r];
            let mut k = r;
            let closed = loop {
                let next = paths[k][t + 1];
                if next == paths[k][t] {
                    break false;
                }
                match on(paths, next) {
                    Some(j) if j == r => break true,
                    Some(j) if !cycle.contains(&j) => {
                        cycle.push(j);
                        k = j;
                    }
                    _ => break false,
                }
            };
            if !closed {
                continue;
            }
            // robot cycle[i] moves onto cycle[i + 1]'s cell: cycle[i + 1]
            // stays and goes on as cycle[i] would have
            let tails: Vec<Vec<usize>> = cycle.iter().map(|&j| paths[j][t + 1..].to_vec()).collect();
            for (i, &j) in cycle.iter().enumerate() {
                let from = (i + cycle.len() - 1) % cycle.len();
                paths[j].truncate(t + 1);
                paths[j].extend_from_slice(&tails[from]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_counts_waits_and_forbids_swaps() {
        // a corridor of three cells: robots at both ends want each other's
        // cell; they cannot swap, and no cell lets one step aside: none
        let g = Map::empty(3, 1);
        assert_eq!(makespan_lower_bound(&g, &[0, 2], &[2, 0], 20), Some(0), "unlabeled: they are on goals");
        assert_eq!(makespan_lower_bound(&g, &[0], &[2], 20), Some(2));
        // two robots in a row, two goals ahead: the one behind follows
        assert_eq!(makespan_lower_bound(&g, &[0, 1], &[1, 2], 20), Some(1), "a robot may enter a cell being left");
        // a 2x2 block: all four rotate one cell
        let g = Map::empty(2, 2);
        assert_eq!(makespan_lower_bound(&g, &[0, 1], &[3, 2], 20), Some(1));
        // the paper's 7x7 two-robot scenario: p28 and p2 to p24 and p26
        let g = Map::empty(7, 7);
        assert_eq!(makespan_lower_bound(&g, &[28, 2], &[24, 26], 40), Some(6), "the paper: both paths take 6 moves");
        assert_eq!(makespan_lower_bound(&g, &[28, 2], &[24], 40), None, "fewer goals than robots");
    }

    #[test]
    fn a_row_shifts_in_one_step_and_a_robot_on_a_goal_stays() {
        // three robots in a row of four shift right by one: each enters the
        // cell the next one leaves, one step
        let g = Map::empty(4, 1);
        assert_eq!(makespan_lower_bound(&g, &[0, 1, 2], &[1, 2, 3], 10), Some(1));
        // one robot, one goal behind another robot that must reach the
        // first cell: 0 -> 3 and 1 -> 0 in a row of 4: they cannot pass
        assert_eq!(
            makespan_lower_bound(&g, &[0, 1], &[3, 0], 10),
            Some(2),
            "the robot on 0 stays, the other walks to 3"
        );
    }

    /// The exact unlabeled optimum by breadth-first search over the joint
    /// states, with the world's rules: no two robots on a cell, no swap,
    /// following into a cell being left allowed.
    fn brute_force(g: &Map, starts: &[usize], goals: &[usize], limit: usize) -> Option<usize> {
        use std::collections::{HashSet, VecDeque};
        let done = |s: &[usize]| {
            let mut left: Vec<usize> = goals.to_vec();
            s.iter().all(|c| left.iter().position(|g| g == c).map(|k| left.remove(k)).is_some())
        };
        let mut seen = HashSet::from([starts.to_vec()]);
        let mut queue = VecDeque::from([(starts.to_vec(), 0)]);
        while let Some((s, t)) = queue.pop_front() {
            if done(&s) {
                return Some(t);
            }
            if t == limit {
                continue;
            }
            // every joint move
            let options: Vec<Vec<usize>> =
                s.iter().map(|&c| std::iter::once(c).chain(g.neighbours(c)).collect()).collect();
            let mut idx = vec![0; s.len()];
            loop {
                let next: Vec<usize> = idx.iter().enumerate().map(|(r, &k)| options[r][k]).collect();
                let distinct = (0..next.len()).all(|a| (a + 1..next.len()).all(|b| next[a] != next[b]));
                let swap = (0..next.len())
                    .any(|a| (0..next.len()).any(|b| a != b && next[a] == s[b] && next[b] == s[a] && s[a] != s[b]));
                if distinct && !swap && seen.insert(next.clone()) {
                    queue.push_back((next, t + 1));
                }
                let mut r = 0;
                loop {
                    if r == idx.len() {
                        break;
                    }
                    idx[r] += 1;
                    if idx[r] < options[r].len() {
                        break;
                    }
                    idx[r] = 0;
                    r += 1;
                }
                if r == idx.len() {
                    break;
                }
            }
        }
        None
    }

    /// A seeded xorshift: each call a number below `m`.
    fn xorshift(mut x: u64) -> impl FnMut(u64) -> usize {
        move |m: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % m) as usize
        }
    }

    #[test]
    fn the_bound_is_the_exact_optimum_on_small_maps() {
        // seeded maps of 4x3 with walls, 2 or 3 robots: the flow's T equals
        // the optimum found by searching every joint move
        let mut next = xorshift(0x2545_F491_4F6C_DD1D);
        let mut checked = 0;
        for _ in 0..60 {
            let mut g = Map::empty(4, 3);
            for _ in 0..next(3) {
                g.set_blocked(next(12), true);
            }
            let free: Vec<usize> = (0..12).filter(|&c| g.is_free(c)).collect();
            let n = 2 + next(2);
            if free.len() < 2 * n {
                continue;
            }
            let mut pick = free.clone();
            let mut take = |k: usize| -> Vec<usize> { (0..k).map(|_| pick.remove(next(pick.len() as u64))).collect() };
            let starts = take(n);
            let goals = take(n);
            let want = brute_force(&g, &starts, &goals, 12);
            assert_eq!(makespan_lower_bound(&g, &starts, &goals, 12), want, "starts {starts:?} goals {goals:?}");
            checked += 1;
        }
        assert!(checked >= 30, "{checked} instances");
    }

    #[test]
    fn the_optimal_plan_keeps_the_rules_and_ends_at_the_bound() {
        // seeded instances of 8x8 with walls, 16 robots: every plan moves
        // a robot to a neighbour or keeps it, holds one robot per cell,
        // swaps none, moves no cycle round, and ends on distinct goals at T
        let mut next = xorshift(0x9E37_79B9_7F4A_7C15);
        let mut followed = 0;
        for _ in 0..20 {
            let mut g = Map::empty(8, 8);
            for _ in 0..next(8) {
                g.set_blocked(next(64), true);
            }
            let mut free: Vec<usize> = crate::plan::distances(&g, &[(0..64).find(|&c| g.is_free(c)).unwrap()])
                .iter()
                .enumerate()
                .filter(|(_, d)| **d != u32::MAX)
                .map(|(c, _)| c)
                .collect();
            let mut take = |k: usize| -> Vec<usize> { (0..k).map(|_| free.remove(next(free.len() as u64))).collect() };
            let (starts, goals) = (take(16), take(16));
            let t = makespan_lower_bound(&g, &starts, &goals, 60).unwrap();
            let plan = makespan_optimal_plan(&g, &starts, &goals, 60).unwrap();
            assert_eq!(plan.len(), 16);
            for (r, p) in plan.iter().enumerate() {
                assert_eq!(p.len(), t + 1);
                assert_eq!(p[0], starts[r]);
                assert!(p.windows(2).all(|w| w[0] == w[1] || g.neighbours(w[0]).any(|n| n == w[1])), "{p:?}");
            }
            let mut ends: Vec<usize> = plan.iter().map(|p| p[t]).collect();
            ends.sort_unstable();
            ends.dedup();
            assert!(ends.len() == 16 && ends.iter().all(|c| goals.contains(c)));
            for s in 0..t {
                for a in 0..16 {
                    for b in 0..16 {
                        if a == b {
                            continue;
                        }
                        assert_ne!(plan[a][s + 1], plan[b][s + 1], "two on a cell");
                        assert!(!(plan[a][s + 1] == plan[b][s] && plan[b][s + 1] == plan[a][s]), "a swap");
                        followed += usize::from(plan[a][s + 1] == plan[b][s] && plan[b][s + 1] != plan[b][s]);
                    }
                }
                // no cycle: from any mover, the chain of cells it enters
                // ends at a cell nobody stands on
                for a in 0..16 {
                    let mut k = a;
                    for _ in 0..=16 {
                        match (0..16).find(|&b| plan[b][s] == plan[k][s + 1] && b != k) {
                            Some(b) if plan[k][s + 1] != plan[k][s] => k = b,
                            _ => break,
                        }
                        assert_ne!(k, a, "a cycle at step {s}");
                    }
                }
            }
        }
        assert!(followed > 0, "the plans enter cells being left");
    }
}
