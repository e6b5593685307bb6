//! Local interaction in a large team: which peers enter a robot's joint
//! policy space, and which leaders it waits for before it ticks.
//!
//! The paper's robots reason over the whole team (section 5.1, pairwise
//! above three robots). A robot of a team larger than `[planner] interact`
//! (K) reasons over itself and its K - 1 nearest peers (by path length on
//! the map, ties to the lower id): the factors of its model are theirs,
//! renamed from one compiled template of K factors, so that a decision
//! costs what K costs, not what the team costs. Every other peer counts
//! by what it announced: its plan is a reservation, its goal a claim
//! (`navigate`).

use crate::plan::distances;
use crate::world::Map;

/// Moves within which two robots are near enough that the one whose id
/// sorts after waits for the other's plan of a step before it moves: a
/// vertex conflict needs two robots 2 moves apart, a swap 1; one more
/// leaves room for a place its filter has wrong.
pub const MEET: u32 = 3;

/// The team indexes (factor order, this robot 0) of the robots in this
/// robot's joint policy space: all of them in a team of at most `k`, else
/// itself and its `k - 1` nearest peers from `at` (estimated cells), by
/// path length on `map` (a peer it cannot reach last), ties to the lower
/// index; the peers in team order.
pub fn nearest(map: &Map, at: &[usize], k: usize) -> Vec<usize> {
    let k = k.max(1);
    if at.len() <= k {
        return (0..at.len()).collect();
    }
    let d = distances(map, &at[..1]);
    let mut peers: Vec<usize> = (1..at.len()).collect();
    peers.sort_by_key(|&j| (d.get(at[j]).copied().unwrap_or(u32::MAX), j));
    peers.truncate(k - 1);
    peers.sort_unstable();
    std::iter::once(0).chain(peers).collect()
}

/// Whether a peer that may be on any of `theirs` is within [`MEET`] moves
/// of a robot whose distances from its places are `near` (from
/// `plan::distances`): a peer with no place it may be on counts as near.
pub fn within_meet(near: &[u32], theirs: &[usize]) -> bool {
    theirs.is_empty() || theirs.iter().any(|&p| near.get(p).is_some_and(|&x| x <= MEET))
}

/// A goal a peer holds or heads for: the goal its announced plan is for
/// (or the one it stopped on), how far it is from it, its id.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim<'a> {
    /// The goal cell.
    pub goal: usize,
    /// The claimant's path length to it (0 once it stopped there).
    pub moves: u32,
    /// Its id.
    pub robot: &'a str,
}

/// The goals robot `id` may choose, `moves[i]` being its path length to
/// `goals[i]` (`u32::MAX` if none): those no other robot's claim holds
/// better, the claimant nearer (ties to the lower id), nearest first, at
/// most `count`; all goals nearest first when every one is held better.
/// The claims settle goals as a greedy matching settles a bid: the nearer
/// robot keeps the goal, the other one turns to its next nearest free one
/// (a robot whose nearest goals are all held finds the one left, however
/// far). Between robots of one joint policy space that want the same free
/// goal, their result modalities decide (section 5.1).
pub fn options(goals: &[usize], moves: &[u32], id: &str, claims: &[Claim<'_>], count: usize) -> Vec<usize> {
    let mut by_distance: Vec<(u32, usize)> = moves.iter().copied().zip(goals.iter().copied()).collect();
    by_distance.sort_unstable();
    let held = |d: u32, g: usize| claims.iter().any(|c| c.goal == g && c.robot != id && (c.moves, c.robot) < (d, id));
    let mut free: Vec<usize> = by_distance.iter().filter(|&&(d, g)| !held(d, g)).map(|&(_, g)| g).collect();
    if free.is_empty() {
        free = by_distance.iter().map(|&(_, g)| g).collect();
    }
    free.truncate(count.max(1));
    free
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_peers_by_path_enter_the_local_set() {
        // a wall between p0 and p2 on the top row: p2 is 2 cells away as
        // the crow flies, 6 moves by path
        let map = Map::from_rows(&[".@..", ".@..", "...."]).unwrap();
        let at = [0, 2, 4, 8, 11];
        assert_eq!(nearest(&map, &at, 3), vec![0, 2, 3]);
        assert_eq!(nearest(&map, &at, 5), vec![0, 1, 2, 3, 4]);
        assert_eq!(nearest(&map, &at, 1), vec![0]);
        let near = |mine: &[usize]| distances(&map, mine);
        assert!(within_meet(&near(&[0]), &[8]), "2 moves");
        assert!(!within_meet(&near(&[0]), &[2]), "6 moves around the wall");
        assert!(within_meet(&near(&[0, 10]), &[2]), "from one of its places");
    }

    #[test]
    fn a_goal_claimed_by_a_nearer_robot_outside_is_left_to_it() {
        // a corridor p0..p9; goals p3 and p8; r2 on p0, r5 on p5
        let goals = [3, 8];
        let (r2, r5) = ([3, 8], [2, 3]);
        assert_eq!((options(&goals, &r2, "r2", &[], 4), options(&goals, &r5, "r5", &[], 4)), (vec![3, 8], vec![3, 8]));
        // r1, outside, heads for p3 from 2 moves away: nearer than r2 (3),
        // not than r5 (2, but r1's id sorts first)
        let c = [Claim { goal: 3, moves: 2, robot: "r1" }];
        assert_eq!((options(&goals, &r2, "r2", &c, 4), options(&goals, &r5, "r5", &c, 4)), (vec![8], vec![8]));
        let c = [Claim { goal: 3, moves: 2, robot: "r9" }];
        assert_eq!((options(&goals, &r2, "r2", &c, 1), options(&goals, &r5, "r5", &c, 1)), (vec![8], vec![3]));
        // both goals held better: every goal stays a way out
        let c = [Claim { goal: 3, moves: 0, robot: "r1" }, Claim { goal: 8, moves: 0, robot: "r0" }];
        assert_eq!(options(&goals, &r2, "r2", &c, 4), vec![3, 8]);
    }
}
