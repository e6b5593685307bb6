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

use rustc_hash::FxHashMap;

use crate::plan::{assign_bottleneck, breadth_first, distances, within};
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
    if at.len() <= k || k == 1 {
        return (0..at.len().min(k)).collect();
    }
    // the peers on each cell; the search ends with the level on which the
    // k - 1 nearest are all found (the peers it did not reach are further)
    let mut on: FxHashMap<usize, Vec<usize>> = FxHashMap::default();
    for (j, &p) in at.iter().enumerate().skip(1) {
        on.entry(p).or_default().push(j);
    }
    let mut found: Vec<(u32, usize)> = Vec::new();
    let mut last = None;
    breadth_first(map, &at[..1], |c, d| {
        if last.is_some_and(|l| d > l) {
            return false;
        }
        if let Some(js) = on.get(&c) {
            found.extend(js.iter().map(|&j| (d, j)));
            if found.len() >= k - 1 {
                last = Some(d);
            }
        }
        true
    });
    // a peer not reached comes last, ties to the lower index
    let reached: Vec<usize> = found.iter().map(|&(_, j)| j).collect();
    found.extend((1..at.len()).filter(|j| !reached.contains(j)).map(|j| (u32::MAX, j)));
    found.sort_unstable();
    let mut peers: Vec<usize> = found.into_iter().take(k - 1).map(|(_, j)| j).collect();
    peers.sort_unstable();
    std::iter::once(0).chain(peers).collect()
}

/// Whether a peer that may be on any of `theirs` is within [`MEET`] moves
/// of a robot whose cells within [`MEET`] moves of its places are `near`
/// ([`near_cells`]): a peer with no place it may be on counts as near.
pub fn within_meet(near: &FxHashMap<usize, u32>, theirs: &[usize]) -> bool {
    theirs.is_empty() || theirs.iter().any(|p| near.get(p).is_some_and(|&x| x <= MEET))
}

/// The cells within [`MEET`] moves of any of `mine` (on `map`), for
/// [`within_meet`].
pub fn near_cells(map: &Map, mine: &[usize]) -> FxHashMap<usize, u32> {
    within(map, mine, MEET)
}

/// The goal of each robot from `starts` (`None` for all when some robot
/// reaches none, or there are fewer goals than robots): the bottleneck
/// assignment on the map's path lengths (`plan::assign_bottleneck`). Every
/// robot of a team finds the same from the scenario, so that the goals are
/// settled before anyone moves, with no message: the longest way is as
/// short as the map allows, where the nearest-first bids of [`options`]
/// alone leave the last robot the goal nobody took, however far.
pub fn assignment(map: &Map, starts: &[usize], goals: &[usize]) -> Vec<Option<usize>> {
    let unreachable = i64::from(u32::MAX);
    let from_goal: Vec<Vec<u32>> = goals.iter().map(|&g| distances(map, &[g])).collect();
    let lengths: Vec<Vec<i64>> = starts
        .iter()
        .map(|&s| from_goal.iter().map(|d| d.get(s).map_or(unreachable, |&x| i64::from(x))).collect())
        .collect();
    match assign_bottleneck(&lengths, unreachable) {
        Some(a) => a.iter().map(|&g| Some(goals[g])).collect(),
        None => vec![None; starts.len()],
    }
}

/// A goal a peer holds or heads for: the goal its announced plan is for
/// (or the one it stopped on, or the one it is assigned before it
/// announced any), how far it is from it, its id.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim<'a> {
    /// The goal cell.
    pub goal: usize,
    /// The claimant's path length to it (0 once it stopped there; not
    /// counted for an assigned claim, which comes first whatever its
    /// length: one robot is assigned each goal).
    pub moves: u32,
    /// Its id.
    pub robot: &'a str,
    /// Whether it is the claimant's assigned goal ([`assignment`]) and it
    /// can reach it.
    pub assigned: bool,
}

impl Claim<'_> {
    /// The claim's precedence, least first: an assigned claimant, then the
    /// nearer, then the lower id.
    fn rank(&self) -> (bool, u32, &str) {
        (!self.assigned, if self.assigned { 0 } else { self.moves }, self.robot)
    }
}

/// The goals robot `id` may choose, `moves[i]` being its path length to
/// `goals[i]` (`u32::MAX` if none) and `mine` its assigned goal
/// ([`assignment`]): those no other robot's claim holds better (see
/// [`Claim`]: an assigned claimant first, then the nearer, then the lower
/// id), its assigned one first, then nearest first, at most `count`; all
/// goals so ordered when every one is held better. A robot's assigned goal
/// is its own: the others turn to the goals no one is assigned or that
/// their robots gave up (they cannot reach them), and among those the
/// claims settle goals as a greedy matching settles a bid: the nearer
/// robot keeps the goal, the other one turns to its next nearest free one.
/// Between robots of one joint policy space that want the same free goal,
/// their result modalities decide (section 5.1).
pub fn options(
    goals: &[usize],
    moves: &[u32],
    id: &str,
    mine: Option<usize>,
    claims: &[Claim<'_>],
    count: usize,
) -> Vec<usize> {
    let mut ranked: Vec<(bool, u32, usize)> = moves
        .iter()
        .copied()
        .zip(goals.iter().copied())
        .map(|(d, g)| (!(mine == Some(g) && d != u32::MAX), d, g))
        .collect();
    ranked.sort_unstable();
    let held = |&(other, d, g): &(bool, u32, usize)| {
        claims.iter().any(|c| c.goal == g && c.robot != id && c.rank() < (other, d, id))
    };
    let mut free: Vec<usize> = ranked.iter().filter(|r| !held(r)).map(|&(_, _, g)| g).collect();
    if free.is_empty() {
        free = ranked.iter().map(|&(_, _, g)| g).collect();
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
        let near = |mine: &[usize]| near_cells(&map, mine);
        assert!(within_meet(&near(&[0]), &[8]), "2 moves");
        assert!(!within_meet(&near(&[0]), &[2]), "6 moves around the wall");
        assert!(within_meet(&near(&[0, 10]), &[2]), "from one of its places");
    }

    #[test]
    fn a_goal_claimed_by_a_nearer_robot_outside_is_left_to_it() {
        // a corridor p0..p9; goals p3 and p8; r2 on p0, r5 on p5
        let goals = [3, 8];
        let (r2, r5) = ([3, 8], [2, 3]);
        let opt = |m: &[u32], id: &str, c: &[Claim<'_>], n: usize| options(&goals, m, id, None, c, n);
        assert_eq!((opt(&r2, "r2", &[], 4), opt(&r5, "r5", &[], 4)), (vec![3, 8], vec![3, 8]));
        // r1, outside, heads for p3 from 2 moves away: nearer than r2 (3),
        // not than r5 (2, but r1's id sorts first)
        let claim = |goal, moves, robot| Claim { goal, moves, robot, assigned: false };
        let c = [claim(3, 2, "r1")];
        assert_eq!((opt(&r2, "r2", &c, 4), opt(&r5, "r5", &c, 4)), (vec![8], vec![8]));
        let c = [claim(3, 2, "r9")];
        assert_eq!((opt(&r2, "r2", &c, 1), opt(&r5, "r5", &c, 1)), (vec![8], vec![3]));
        // both goals held better: every goal stays a way out
        let c = [claim(3, 0, "r1"), claim(8, 0, "r0")];
        assert_eq!(opt(&r2, "r2", &c, 4), vec![3, 8]);
        // r9 is assigned p3: it holds it against r1 standing there, and
        // r5, assigned p8, puts p8 first though p3 is nearer
        let c = [claim(3, 0, "r1"), Claim { goal: 3, moves: 6, robot: "r9", assigned: true }];
        assert_eq!(options(&goals, &r5, "r5", Some(8), &c, 4), vec![8]);
        assert_eq!(options(&goals, &r5, "r5", Some(8), &[], 4), vec![8, 3]);
        // an assigned goal it cannot reach is no better than any other
        assert_eq!(options(&goals, &[2, u32::MAX], "r5", Some(8), &[], 4), vec![3, 8]);
    }

    #[test]
    fn the_assignment_keeps_the_longest_way_short() {
        // a corridor p0..p7, robots ra on p2 and rb on p5, goals p0 and
        // p3: bids nearest first give p3 to ra (1 move) and leave rb p0 (5
        // moves); the bottleneck sends ra to p0 and rb to p3 (2 each)
        let map = Map::from_rows(&["........"]).unwrap();
        let goals = [0, 3];
        let bid = [Claim { goal: 3, moves: 1, robot: "ra", assigned: false }];
        assert_eq!(options(&goals, &[2, 1], "ra", None, &[], 4), vec![3, 0]);
        assert_eq!(options(&goals, &[5, 2], "rb", None, &bid, 4), vec![0]);
        assert_eq!(assignment(&map, &[2, 5], &goals), vec![Some(0), Some(3)]);
        assert_eq!(assignment(&map, &[5, 2], &goals), vec![Some(3), Some(0)]);
        // among assignments of the same longest way, the least total
        assert_eq!(assignment(&map, &[2, 3], &[1, 7]), vec![Some(1), Some(7)]);
        // a wall cuts p7 off: nobody can have it, so no assignment
        let map = Map::from_rows(&["......@."]).unwrap();
        assert_eq!(assignment(&map, &[1, 2], &[0, 7]), vec![None, None]);
    }
}
