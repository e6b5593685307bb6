//! PIBT, Priority Inheritance with Backtracking (Okumura et al., "Priority
//! inheritance with backtracking for iterative multi-agent path finding",
//! AIJ 2022): a centralized planner of one step at a time, the field's
//! reference for large teams, as a baseline of `iibt bench coord`. Each
//! step the robots choose their next cells in order of priority, each its
//! free neighbour nearest its target; a robot that wants a cell another
//! stands on makes that one move first (the priority is inherited), and if
//! it cannot, the first tries its next best cell (backtracking). A robot's
//! priority rises every step it is away from its target and drops to its
//! small initial tie-breaker once there, so that nobody waits forever. Two
//! robots never share a cell or swap.

use super::distances;
use crate::world::Map;

/// A team's PIBT state: its targets, their distance tables and the
/// robots' priorities.
pub struct Pibt {
    targets: Vec<usize>,
    dist: Vec<Vec<u32>>,
    priority: Vec<f64>,
    /// Each robot's initial tie-breaker, in (0, 1).
    epsilon: Vec<f64>,
}

impl Pibt {
    /// A planner for robots heading for `targets` (one per robot) on
    /// `grid`.
    pub fn new(grid: &Map, targets: Vec<usize>) -> Pibt {
        let n = targets.len();
        let epsilon: Vec<f64> = (0..n).map(|i| (i as f64 + 1.0) / (n as f64 + 1.0)).collect();
        let dist = targets.iter().map(|&t| distances(grid, &[t])).collect();
        Pibt { targets, dist, priority: epsilon.clone(), epsilon }
    }

    /// The robots' targets.
    pub fn targets(&self) -> &[usize] {
        &self.targets
    }

    /// Points robot `i` at `target` (a charger, then its goal again), on
    /// the map as it is now.
    pub fn retarget(&mut self, grid: &Map, i: usize, target: usize) {
        if self.targets[i] != target {
            self.targets[i] = target;
            self.dist[i] = distances(grid, &[target]);
        }
    }

    /// The map changed (an obstacle): the distances are computed again.
    pub fn remap(&mut self, grid: &Map) {
        self.dist = self.targets.iter().map(|&t| distances(grid, &[t])).collect();
    }

    /// Every robot's next cell from `at` (one step; a robot may stay).
    pub fn step(&mut self, grid: &Map, at: &[usize]) -> Vec<usize> {
        let n = at.len();
        for (i, &a) in at.iter().enumerate() {
            self.priority[i] = if a == self.targets[i] { self.epsilon[i] } else { self.priority[i] + 1.0 };
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.priority[b].total_cmp(&self.priority[a]));
        // who stands where now
        let mut standing = vec![usize::MAX; grid.cells()];
        for (i, &c) in at.iter().enumerate() {
            standing[c] = i;
        }
        let mut next = vec![usize::MAX; n];
        let mut taken = vec![usize::MAX; grid.cells()];
        for &i in &order {
            if next[i] == usize::MAX {
                self.choose(grid, at, &standing, &mut next, &mut taken, i, None);
            }
        }
        next
    }

    /// PIBT(i, parent): robot `i` takes its best cell not taken for the
    /// next step and not its parent's cell; a robot standing there is asked
    /// to move first. False when `i` has to stay.
    #[allow(clippy::too_many_arguments)]
    fn choose(
        &self,
        grid: &Map,
        at: &[usize],
        standing: &[usize],
        next: &mut [usize],
        taken: &mut [usize],
        i: usize,
        parent: Option<usize>,
    ) -> bool {
        let here = at[i];
        let mut options: Vec<usize> = grid.neighbours(here).chain(std::iter::once(here)).collect();
        let d = &self.dist[i];
        // nearest the target first; staying last among equals; then by cell
        // (deterministic)
        options.sort_by_key(|&c| (d[c], c == here, c));
        for c in options {
            if taken[c] != usize::MAX {
                continue;
            }
            if parent.is_some_and(|p| at[p] == c) {
                continue;
            }
            next[i] = c;
            taken[c] = i;
            let k = standing[c];
            if k != usize::MAX
                && k != i
                && next[k] == usize::MAX
                && !self.choose(grid, at, standing, next, taken, k, Some(i))
            {
                // k stays on c: i cannot have it
                taken[c] = k;
                continue;
            }
            return true;
        }
        next[i] = here;
        taken[here] = i;
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs PIBT until every robot is on its target or `limit` steps,
    /// checking the rules at every step; the steps taken.
    fn run(grid: &Map, starts: &[usize], targets: &[usize], limit: usize) -> Option<usize> {
        let mut p = Pibt::new(grid, targets.to_vec());
        let mut at = starts.to_vec();
        for t in 0..limit {
            if at.iter().zip(targets).all(|(a, b)| a == b) {
                return Some(t);
            }
            let next = p.step(grid, &at);
            for i in 0..at.len() {
                assert!(next[i] == at[i] || grid.neighbours(at[i]).any(|c| c == next[i]), "a jump");
                for j in 0..i {
                    assert_ne!(next[i], next[j], "two robots on one cell");
                    assert!(!(next[i] == at[j] && next[j] == at[i]), "a swap");
                }
            }
            at = next;
        }
        None
    }

    #[test]
    fn robots_trade_places_around_a_ring() {
        // a ring of eight cells around a wall: four robots each head for
        // the cell opposite; they go round without a swap
        let mut g = Map::empty(3, 3);
        g.set_blocked(4, true);
        let steps = run(&g, &[0, 2, 8, 6], &[8, 6, 0, 2], 40).expect("all arrive");
        assert!(steps >= 4, "{steps}");
    }

    #[test]
    fn in_a_dead_end_corridor_pibt_may_not_arrive_but_breaks_no_rule() {
        // PIBT reaches every target on graphs where adjacent cells lie on a
        // cycle; in a corridor with one side pocket two robots trading ends
        // can go back and forth (LaCAM's search on top of PIBT is the
        // field's answer): this is the limit of the baseline, bounded
        let mut g = Map::empty(5, 2);
        for c in [5, 6, 8, 9] {
            g.set_blocked(c, true);
        }
        let _ = run(&g, &[0, 4], &[4, 0], 40);
    }

    #[test]
    fn a_crowd_on_an_open_map_arrives_without_conflicts() {
        let g = Map::empty(8, 8);
        let starts: Vec<usize> = (0..16).collect();
        let targets: Vec<usize> = (48..64).collect();
        assert!(run(&g, &starts, &targets, 100).is_some());
    }
}
