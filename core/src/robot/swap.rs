//! Target swaps in a large team: TSWAP's rule (Okumura, Tamura and
//! Défago, "Solving simultaneous target assignment and path planning
//! efficiently with time-independent execution", AIJ 2023) for robots whose
//! goals are interchangeable, made by two robots that only hear each other.
//!
//! A robot standing on the goal it holds ([`local::assignment`], after the
//! swaps so far) that lies on the shortest way of a waiting peer to that
//! peer's goal, a goal nobody stands on, is the peer's obstacle for good:
//! it reaches the peer's goal sooner than the peer can, and the peer
//! reaches its own sooner still. So it takes the peer's goal and leaves
//! its own to the peer. The room map's doors are where this happens: a
//! robot on a goal in a door, a peer behind it bound for the room.
//!
//! Every robot declares the goal it holds in each intention it announces
//! (`Intention::assigned`), and holds for each peer the peer's latest
//! declaration: a robot's entry is its own to change (a robot that hears
//! one peer declare another's goal counts the other as holding the goal
//! the first gave up, until the other declares). The swap is two
//! declarations. The sitter proposes by declaring the waiting robot's goal
//! (and counts the peer as holding its old one from then on); the waiting
//! robot, hearing a peer declare the goal it holds, takes the goal that
//! peer held before. The proposal stands until the peer declares again:
//! its old goal (done), the goal proposed (its intention before it heard:
//! wait), anything else (it took another robot's offer: the sitter takes
//! its own goal back). A robot that starts over from the scenario's
//! assignment (a restarted daemon) declares its first goal again, and the
//! robot holding it now takes the one the restarted robot held, so the
//! goals stay one per robot.
//!
//! [`local::assignment`]: super::local::assignment

use std::collections::HashMap;

use super::env::RobotEnv;
use crate::node::Meaning;
use crate::world::Map;

/// Moves (by `Map::heuristic`, a lower bound) within which a waiting peer
/// counts: the peers further off wait behind others, who are nearer to
/// the robot in their way (and robot `0` spares the searches).
pub const REACH: u32 = 8;

/// Observations in a row a robot's estimated cell must stay the same for
/// it to count as waiting (whatever it announced: an aside it cannot
/// make, say).
pub const STILL: u32 = 3;

/// Path lengths to a cell from every cell of the map with its obstacles,
/// for the swaps: to the goals, and to the cells of waiting peers (at most
/// [`Distances::LIMIT`] of those before it starts over). The map's moves go
/// both ways, so a way from a cell is a way to it.
#[derive(Debug, Default)]
pub struct Distances {
    /// The map's blocked cells ([`Map::blocked_bits`]) when it started.
    blocked: Vec<u64>,
    to: HashMap<usize, Vec<u32>>,
}

impl Distances {
    /// Searches kept at most.
    pub const LIMIT: usize = 256;

    fn sync(&mut self, grid: &Map) {
        let blocked = grid.blocked_bits();
        let cells = self.to.len().saturating_mul(grid.cells());
        if blocked != self.blocked || self.to.len() > Self::LIMIT || cells > super::navigate::CACHE_CELLS {
            *self = Distances { blocked, to: HashMap::new() };
        }
    }

    fn to(&mut self, grid: &Map, cell: usize) -> &[u32] {
        self.to.entry(cell).or_insert_with(|| crate::plan::distances(grid, &[cell]))
    }
}

/// A swap this robot proposed and the peer has not answered.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Proposal {
    /// The peer (factor order).
    pub with: usize,
    /// The goal it held and gave the peer.
    pub gave: usize,
    /// The peer's goal it took.
    pub took: usize,
}

/// The robot `0` of `at` (estimated cells, factor order) swaps goals
/// with, `None` for none: the nearest to its goal (ties to the lower id,
/// `ids`) of the waiting peers (`waiting[k]`) whose goal (`held[k]`) no
/// other robot stands on, whose shortest way to it passes robot `0`, and
/// - robot `0` stands on its own goal, before any other robot standing on
///   its own on that way (TSWAP's swap with a robot at its target), or
/// - robot `0` waits too, off its goal, the peer stands on robot `0`'s
///   shortest way to its own goal, and the longer of the two ways after
///   the swap is shorter than the longer before (TSWAP's deadlock of two,
///   each in the other's way: rotating their targets).
///
/// `dist(a, b)`: path length in moves, `None` when there is no way; it
/// is asked only for ways to a goal or to a waiting peer's cell (one
/// search from each, `Distances`). `bound(a, b)`: a lower bound on it
/// (`Map::heuristic`): peers more than [`REACH`] from robot `0` by it do
/// not count, and it spares the searches from the peers too far off for
/// robot `0` to be on their way.
pub fn partner(
    at: &[usize],
    held: &[Option<usize>],
    waiting: &[bool],
    ids: &[&str],
    mut dist: impl FnMut(usize, usize) -> Option<u32>,
    bound: impl Fn(usize, usize) -> u32,
) -> Option<usize> {
    let sits = |k: usize| held.get(k).copied().flatten() == Some(at[k]);
    let mine = held.first().copied().flatten()?;
    let waits = |k: usize| waiting.get(k).copied().unwrap_or(false);
    if !sits(0) && !waits(0) {
        return None;
    }
    let mut best: Option<(u32, &str, usize)> = None;
    for w in 1..at.len() {
        let Some(goal) = held.get(w).copied().flatten() else { continue };
        if !waits(w) || at[1..].contains(&goal) || at[w] == at[0] || goal == mine || bound(at[0], at[w]) > REACH {
            continue;
        }
        let Some(way) = dist(at[w], goal) else { continue };
        match dist(at[0], goal) {
            Some(rest) if rest < way && bound(at[0], at[w]) + rest <= way => {}
            _ => continue,
        }
        // robot k's distance from w along a shortest way of w's, if on one
        let mut along = |k: usize| {
            let (a, b) = (dist(at[k], at[w])?, dist(at[k], goal)?);
            (a + b == way).then_some(a)
        };
        let Some(from_w) = along(0) else { continue };
        let fits = if sits(0) {
            (1..at.len())
                .filter(|&k| k != w && sits(k))
                .all(|k| along(k).is_none_or(|a| (from_w, ids[0]) < (a, ids[k])))
        } else {
            let ways = (dist(at[0], mine), dist(at[0], goal), dist(at[w], mine), dist(at[0], at[w]));
            // (all to a goal or to w's cell)
            let (Some(own), Some(to_goal), Some(to_mine), Some(apart)) = ways else { continue };
            apart + to_mine == own && to_goal.max(to_mine) < own.max(way)
        };
        if fits && best.is_none_or(|(d, id, _)| (way, ids[w]) < (d, id)) {
            best = Some((way, ids[w], w));
        }
    }
    best.map(|(_, _, w)| w)
}

impl RobotEnv {
    /// Before a tick in a large team: a swap with a waiting peer whose way
    /// this robot blocks, on its goal or waiting in the peer's way as the
    /// peer waits in its own ([`partner`]), if it has no proposal
    /// unanswered; it declares the peer's goal from this tick on.
    pub(super) fn propose_swap(&mut self) {
        if !self.local_model || self.proposal.is_some() || self.power.charging || self.assigned.is_empty() {
            return;
        }
        let at = self.estimates();
        let waiting: Vec<bool> = self
            .order
            .iter()
            .enumerate()
            .map(|(k, id)| {
                // a robot keeping to the team's plan waits as the plan
                // says, not for good: the plan lets it by in time
                if self.planned_path(k).is_some() {
                    return false;
                }
                let still = self.still.get(k).is_some_and(|&s| s >= STILL);
                if k == 0 {
                    return still;
                }
                self.is_alive(id)
                    && !self.has_stopped(id)
                    && !self.away.contains(id)
                    && (still || self.intention_of(id).is_some_and(|(i, _)| i.own_part() == Some(&Meaning::Wait)))
            })
            .collect();
        if !waiting.iter().skip(1).any(|&w| w) {
            return;
        }
        let ids: Vec<&str> = self.order.iter().map(String::as_str).collect();
        let grid = &self.map;
        let cache = &mut self.swap_distances;
        cache.sync(grid);
        let dist = |a: usize, b: usize| cache.to(grid, b).get(a).copied().filter(|&d| d != u32::MAX);
        let bound = |a: usize, b: usize| grid.heuristic(a, b) as u32;
        let Some(w) = partner(&at, &self.assigned, &waiting, &ids, dist, bound) else { return };
        let (Some(gave), Some(took)) = (self.assigned[0], self.assigned[w]) else { return };
        self.assigned[0] = Some(took);
        self.assigned[w] = Some(gave);
        self.proposal = Some(Proposal { with: w, gave, took });
    }

    /// Peer `k` (factor order) declares that it holds `goal` (a cell that
    /// is no goal of the scenario is not heard).
    pub(super) fn hear_assigned(&mut self, k: usize, goal: usize) {
        if !self.local_model || k == 0 || k >= self.assigned.len() || !self.goals.contains(&goal) {
            return;
        }
        if let Some(p) = self.proposal.clone().filter(|p| p.with == k) {
            if goal == p.took {
                // its plan before it heard the proposal
                return;
            }
            self.proposal = None;
            if goal != p.gave {
                // it took another robot's offer: this robot's goal is its
                // own again
                self.assigned[0] = Some(p.gave);
            }
            self.assigned[k] = Some(goal);
            return;
        }
        let before = self.assigned[k];
        if before == Some(goal) {
            return;
        }
        if self.assigned[0] == Some(goal) {
            // its offer: the goal it held is this robot's now
            self.assigned[0] = before;
        } else if let Some(q) = (1..self.assigned.len()).find(|&q| q != k && self.assigned[q] == Some(goal)) {
            // a swap between two others: until the other one declares, it
            // holds the goal this one gave up (which would look free)
            self.assigned[q] = before;
        }
        self.assigned[k] = Some(goal);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bt::Forest;
    use crate::node::Intention;
    use crate::robot::filter::Filter;
    use crate::robot::{Robot, DEFAULT_TREE};
    use crate::scenario::Scenario;

    /// Robot `index` of three on a corridor p0..p6 (r1 on p3, r2 on p5, r3
    /// on p6, goals p0, p3 and p6), each reasoning over itself and one
    /// peer, so that its model is local; without the team's plan (robots
    /// keeping to it do not count as waiting).
    fn corridor(index: usize) -> Robot {
        let text = "name = \"t\"\ngoals = [0, 3, 6]\n[map]\nrows = [\".......\"]\n\
                    [[robots]]\nid = \"r1\"\nstart = 3\n[[robots]]\nid = \"r2\"\nstart = 5\n\
                    [[robots]]\nid = \"r3\"\nstart = 6\n[task]\nkind = \"navigation\"\n[planner]\ninteract = 2\nteam_plan = false\n";
        let s = Scenario::parse(text, "t.toml", &mut |_| Err("no map".into())).unwrap();
        let forest = Forest::parse(DEFAULT_TREE, "t.xml", &mut |_, _| Err("no include".into())).unwrap();
        let mut r = Robot::new(&s, index, &forest).unwrap();
        r.handle_alive(&["r1".to_string(), "r2".to_string(), "r3".to_string()]);
        r
    }

    fn declares(robot: &str, part: Meaning, goal: usize) -> Intention {
        let steps = vec![vec!["wait".to_string()]];
        Intention {
            robot: robot.into(),
            policy: "p".into(),
            factors: vec![robot.into()],
            steps,
            parts: vec![part],
            assigned: Some(goal),
        }
    }

    #[test]
    fn a_swap_is_two_declarations() {
        // r1 sits on its goal p3; r2 waits on p5 for its goal p0 behind r1
        let mut r1 = corridor(0);
        let env = &mut r1.env;
        assert!(env.local_model);
        env.assigned = vec![Some(3), Some(0), Some(6)];
        for (k, at) in [3, 5, 6].into_iter().enumerate() {
            env.filters[k] = Filter::at(7, at);
        }
        r1.handle_intention(declares("r2", Meaning::Goal { goal: 0, rank: 0, waits: 0, via: None }, 0));
        r1.env.propose_swap();
        assert_eq!(r1.env.proposal, None, "r2 is under way, not waiting");
        r1.handle_intention(declares("r2", Meaning::Wait, 0));
        r1.env.propose_swap();
        let env = &mut r1.env;
        assert_eq!(env.proposal, Some(Proposal { with: 1, gave: 3, took: 0 }));
        assert_eq!(env.assigned, vec![Some(0), Some(3), Some(6)]);
        env.announce(declares("r1", Meaning::Wait, 99));
        assert_eq!(env.out_intention.as_ref().and_then(|i| i.assigned), Some(0), "it declares the goal it took");
        // r2's plan of before it heard: still p0, the proposal stands
        r1.handle_intention(declares("r2", Meaning::Wait, 0));
        assert_eq!((r1.env.assigned[0], r1.env.proposal.is_some()), (Some(0), true));
        // r2 declares p3: done
        r1.handle_intention(declares("r2", Meaning::Goal { goal: 3, rank: 0, waits: 0, via: None }, 3));
        assert_eq!((r1.env.assigned.clone(), r1.env.proposal.clone()), (vec![Some(0), Some(3), Some(6)], None));

        // r2's side: r1 declares r2's goal, so r2 takes r1's
        let mut r2 = corridor(1);
        r2.env.assigned = vec![Some(0), Some(3), Some(6)];
        r2.handle_intention(declares("r1", Meaning::Wait, 0));
        assert_eq!(r2.env.assigned, vec![Some(3), Some(0), Some(6)]);
        // r1 restarts and declares its first goal again: r2 takes the one
        // r1 held
        r2.handle_intention(declares("r1", Meaning::Wait, 3));
        assert_eq!(r2.env.assigned, vec![Some(0), Some(3), Some(6)]);

        // r3 hears r1 take p0: until r2 declares, r2 holds p3 (else p3
        // would look free to r3)
        let mut r3 = corridor(2);
        r3.env.assigned = vec![Some(6), Some(3), Some(0)];
        r3.handle_intention(declares("r1", Meaning::Wait, 0));
        assert_eq!(r3.env.assigned, vec![Some(6), Some(0), Some(3)]);
        r3.handle_intention(declares("r2", Meaning::Wait, 3));
        assert_eq!(r3.env.assigned, vec![Some(6), Some(0), Some(3)]);
    }

    #[test]
    fn a_proposal_the_peer_turns_down_gives_the_goal_back() {
        let mut r1 = corridor(0);
        r1.env.assigned = vec![Some(3), Some(0), Some(6)];
        for (k, at) in [3, 5, 6].into_iter().enumerate() {
            r1.env.filters[k] = Filter::at(7, at);
        }
        r1.handle_intention(declares("r2", Meaning::Wait, 0));
        r1.env.propose_swap();
        assert_eq!(r1.env.assigned[0], Some(0));
        // a declared cell that is no goal is not heard
        r1.handle_intention(declares("r2", Meaning::Wait, 4));
        assert_eq!((r1.env.assigned[1], r1.env.proposal.is_some()), (Some(3), true));
        // r2 took r3's offer of p6 instead
        r1.handle_intention(declares("r2", Meaning::Wait, 6));
        assert_eq!((r1.env.assigned[0], r1.env.assigned[1], r1.env.proposal.clone()), (Some(3), Some(6), None));
        // in a team of at most `interact` nobody swaps or declares
        let mut whole = corridor(0);
        whole.env.local_model = false;
        let before = whole.env.assigned.clone();
        whole.handle_intention(declares("r2", Meaning::Wait, before[0].unwrap_or(0)));
        assert_eq!(whole.env.assigned, before);
        whole.env.announce(declares("r1", Meaning::Wait, 0));
        assert_eq!(whole.env.out_intention.as_ref().map(|i| i.assigned), Some(None));
    }

    fn on(map: &Map) -> impl FnMut(usize, usize) -> Option<u32> + '_ {
        |a, b| crate::plan::shortest_path(map, a, b).map(|p| p.len() as u32 - 1)
    }

    /// The corridors' lower bound: cells apart on the top row.
    fn far(a: usize, b: usize) -> u32 {
        (a % 7).abs_diff(b % 7) as u32
    }

    #[test]
    fn the_robot_on_its_goal_in_a_waiting_robots_way_takes_that_goal() {
        // a corridor p0..p6: r1 sits on its goal p3, r2 waits on p5 for
        // its goal p0 beyond r1
        let map = Map::from_rows(&[".......", "@@@@@@."]).unwrap();
        let ids = ["r1", "r2"];
        let held = [Some(3), Some(0)];
        assert_eq!(partner(&[3, 5], &held, &[false, true], &ids, on(&map), far), Some(1));
        // not while r2 moves, nor when r1 is off its goal
        assert_eq!(partner(&[3, 5], &held, &[false, false], &ids, on(&map), far), None);
        assert_eq!(partner(&[2, 5], &held, &[false, true], &ids, on(&map), far), None);
        // r2's goal is behind r2, not r1: r1 is not in its way
        assert_eq!(partner(&[3, 5], &[Some(3), Some(6)], &[false, true], &ids, on(&map), far), None);
        // somebody stands on r2's goal: it is not free to give
        let three = ["r1", "r2", "r3"];
        let held3 = [Some(3), Some(0), Some(1)];
        assert_eq!(partner(&[3, 5, 0], &held3, &[false, true, false], &three, on(&map), far), None);
    }

    #[test]
    fn only_the_first_robot_sitting_on_the_way_swaps() {
        // r1 on its goal p3, r3 on its goal p4, r2 waits on p6 for p0: r3
        // is first on r2's way, so r3 swaps and r1 does not
        let map = Map::from_rows(&[".......", "@@@@@@."]).unwrap();
        let held = [Some(3), Some(0), Some(4)];
        let waiting = [false, true, false];
        assert_eq!(partner(&[3, 6, 4], &held, &waiting, &["r1", "r2", "r3"], on(&map), far), None);
        // r3's own view (itself first): it is the one
        let held = [Some(4), Some(0), Some(3)];
        assert_eq!(partner(&[4, 6, 3], &held, &waiting, &["r3", "r2", "r1"], on(&map), far), Some(1));
        // a robot standing on a goal not its own is no sitter
        let held = [Some(3), Some(0), Some(5)];
        assert_eq!(partner(&[3, 6, 4], &held, &waiting, &["r1", "r2", "r3"], on(&map), far), Some(1));
    }

    #[test]
    fn two_waiting_robots_each_in_the_others_way_swap() {
        // a corridor p0..p6: r1 on p2 bound for p5, r2 on p3 bound for p1
        let map = Map::from_rows(&[".......", "@@@@@@."]).unwrap();
        let ids = ["r1", "r2"];
        let held = [Some(5), Some(1)];
        assert_eq!(partner(&[2, 3], &held, &[true, true], &ids, on(&map), far), Some(1));
        // only if both wait
        assert_eq!(partner(&[2, 3], &held, &[false, true], &ids, on(&map), far), None);
        // each in the other's way: r1 on p2 bound for p1 is in r2's way
        // (p3 to p0), r2 not in r1's
        assert_eq!(partner(&[2, 3], &[Some(1), Some(0)], &[true, true], &ids, on(&map), far), None);
        // r1 stands on r2's goal, r2 in r1's way out (room-32-32-4, 50
        // robots, seed 13): r1 takes the goal it stands on
        assert_eq!(partner(&[3, 4], &[Some(6), Some(3)], &[true, true], &ids, on(&map), far), Some(1));
    }

    #[test]
    fn of_two_waiting_robots_the_one_nearer_its_goal() {
        // r1 on p3; r2 on p5 bound for p1, r3 on p6 bound for p0
        let map = Map::from_rows(&[".......", "@@@@@@."]).unwrap();
        let held = [Some(3), Some(1), Some(0)];
        let ids = ["r1", "r2", "r3"];
        assert_eq!(partner(&[3, 5, 6], &held, &[false, true, true], &ids, on(&map), far), Some(1));
        assert_eq!(partner(&[3, 5, 6], &held, &[false, false, true], &ids, on(&map), far), Some(2));
    }
}
