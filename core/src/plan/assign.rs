//! The bottleneck assignment of robots to interchangeable goals: the
//! longest of the robots' shortest paths to their goals as short as it can
//! be, and among the assignments that reach it, the least total. The
//! makespan of any plan is at least that longest path, so this is the
//! assignment that leaves a makespan-optimal plan possible when the robots
//! do not get in each other's way; TSWAP (Okumura and Defago, "Solving
//! simultaneous target assignment and path planning efficiently with
//! time-independent execution", AIJ 2023) starts from it as well.

use pathfinding::prelude::{kuhn_munkres_min, Matrix};

/// The goal (column) of each robot (row): the largest `lengths[i][g]` of
/// the assignment least, then the sum least (Kuhn-Munkres among the pairs
/// within that bottleneck). `None` when a robot's lengths are all
/// `unreachable` or more, or there are fewer goals than robots.
pub fn assign_bottleneck(lengths: &[Vec<i64>], unreachable: i64) -> Option<Vec<usize>> {
    let rows = lengths.len();
    let columns = lengths.first().map_or(0, Vec::len);
    if rows == 0 || columns < rows || lengths.iter().any(|r| r.len() != columns) {
        return None;
    }
    let mut values: Vec<i64> = lengths.iter().flatten().copied().filter(|&x| x < unreachable).collect();
    values.sort_unstable();
    values.dedup();
    // the least threshold under which every robot still gets a goal
    let (mut lo, mut hi) = (0, values.len());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if perfect_within(lengths, values[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    let bottleneck = *values.get(lo)?;
    // pairs above the bottleneck cost more than any assignment within it
    let above = unreachable.max(1).saturating_mul(rows as i64 + 1);
    let weights: Vec<i64> = lengths.iter().flatten().map(|&x| if x <= bottleneck { x } else { above }).collect();
    let weights = Matrix::from_vec(rows, columns, weights).ok()?;
    let (_, assignment) = kuhn_munkres_min(&weights);
    assignment.iter().enumerate().all(|(i, &g)| lengths[i][g] <= bottleneck).then_some(assignment)
}

/// Whether every robot gets a goal of its own among the pairs of length
/// at most `t` (a maximum bipartite matching by augmenting paths).
fn perfect_within(lengths: &[Vec<i64>], t: i64) -> bool {
    let columns = lengths[0].len();
    let mut owner: Vec<Option<usize>> = vec![None; columns];
    (0..lengths.len()).all(|i| {
        let mut seen = vec![false; columns];
        augment(lengths, t, i, &mut seen, &mut owner)
    })
}

/// Kuhn's augmenting path from robot `i`.
fn augment(lengths: &[Vec<i64>], t: i64, i: usize, seen: &mut [bool], owner: &mut [Option<usize>]) -> bool {
    for g in 0..seen.len() {
        if lengths[i][g] > t || seen[g] {
            continue;
        }
        seen[g] = true;
        if owner[g].is_none_or(|j| augment(lengths, t, j, seen, owner)) {
            owner[g] = Some(i);
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::assign_min_sum;

    #[test]
    fn the_longest_path_is_least_then_the_sum() {
        // least total: r0 -> g0 (1), r1 -> g1 (10): 11, longest 10;
        // bottleneck: r0 -> g1 (6), r1 -> g0 (6): 12, longest 6
        let lengths = vec![vec![1, 6], vec![6, 10]];
        assert_eq!(assign_min_sum(&lengths, 100), Some(vec![0, 1]));
        assert_eq!(assign_bottleneck(&lengths, 100), Some(vec![1, 0]));
        // longest 3 either way (r0 -> g0 or g1): the least total, 3 + 1 + 1
        let lengths = vec![vec![3, 3, 9], vec![3, 9, 1], vec![9, 1, 3]];
        assert_eq!(assign_bottleneck(&lengths, 100), Some(vec![0, 2, 1]));
        // more goals than robots: the spare goal stays free
        assert_eq!(assign_bottleneck(&[vec![5, 2, 7]], 100), Some(vec![1]));
    }

    #[test]
    fn no_assignment_without_a_goal_for_everyone() {
        assert_eq!(assign_bottleneck(&[vec![100, 100], vec![1, 2]], 100), None);
        assert_eq!(assign_bottleneck(&[vec![1], vec![1]], 100), None);
        assert_eq!(assign_bottleneck(&[], 100), None);
        // two robots reach only the same goal
        assert_eq!(assign_bottleneck(&[vec![1, 100], vec![2, 100]], 100), None);
    }

    proptest::proptest! {
        #[test]
        fn never_longer_than_the_least_total_and_a_true_assignment(
            rows in proptest::collection::vec(proptest::collection::vec(0i64..20, 5), 1..5)
        ) {
            let a = assign_bottleneck(&rows, 1000).expect("every pair is reachable");
            let mut used = a.clone();
            used.sort_unstable();
            used.dedup();
            proptest::prop_assert_eq!(used.len(), a.len());
            let longest = |a: &[usize]| (0..a.len()).map(|i| rows[i][a[i]]).max().unwrap_or(0);
            let m = assign_min_sum(&rows, 1000).expect("every pair is reachable");
            proptest::prop_assert!(longest(&a) <= longest(&m));
        }
    }
}
