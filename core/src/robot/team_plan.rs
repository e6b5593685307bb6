//! The team's makespan-optimal plan (issue: swarm scale). In a team that
//! reasons locally every robot computes the same plan from the scenario's
//! starts and goals (`plan::makespan_optimal_plan`: the flow of the optimal
//! lower bound, Yu and LaValle 2013, decomposed into one path per robot),
//! offers its own path as its candidate while it stands where the plan
//! says, and predicts the peers of its joint policy space on theirs
//! (`navigate::task`): the IIBT node still chooses (Algorithm 1), among
//! candidates that make the team arrive at the bound when all keep them.
//!
//! The plan's paths enter cells that robots leave in the same step. A
//! robot may enter a peer's cell only when that peer ticks before it and
//! announced its move out (`RobotEnv::occupied`), so the plan also sets the
//! order of each step's ticks: a robot ticks after the robot whose cell its
//! path enters ([`TeamPlan::depth`]), and by id among robots of the same
//! depth: Algorithm 1's leader-follower order, which alone holds once the
//! plan's steps are over and in a team with no plan. Every robot derives
//! the same order from the same plan, so no two robots wait for each other.

use crate::plan::makespan_optimal_plan;
use crate::world::Map;

/// The largest time-expanded network planned: free cells times the steps
/// of the farthest robot's way to its nearest goal. Above it (a team on a
/// warehouse map, say) the team goes without a plan, as before: the flow
/// would cost the daemons seconds at start.
pub const PLAN_CELL_STEPS: usize = 200_000;

/// The plan of robots at `starts` (scenario order) to `goals`, within
/// `max_steps`; `None` where the network is too large ([`PLAN_CELL_STEPS`])
/// or no plan exists within the limit.
pub fn plan(map: &Map, starts: &[usize], goals: &[usize], max_steps: u64) -> Option<Vec<Vec<usize>>> {
    let to_goals = crate::plan::distances(map, goals);
    let farthest = starts.iter().map(|&s| to_goals.get(s).copied().unwrap_or(u32::MAX)).max()?;
    let free = (0..map.cells()).filter(|&c| map.is_free(c)).count();
    if farthest == u32::MAX || free.saturating_mul(farthest as usize + 1) > PLAN_CELL_STEPS {
        return None;
    }
    makespan_optimal_plan(map, starts, goals, usize::try_from(max_steps).unwrap_or(usize::MAX))
}

/// A plan as one robot holds it: the paths in its factor order (itself
/// first), and each robot's depth at each step.
#[derive(Clone, Debug)]
pub struct TeamPlan {
    paths: Vec<Vec<usize>>,
    depth: Vec<Vec<u32>>,
}

impl TeamPlan {
    /// The plan of `paths` (every path of the same length: steps 0 to T).
    pub fn new(paths: Vec<Vec<usize>>) -> TeamPlan {
        let steps = paths.first().map_or(0, |p| p.len().saturating_sub(1));
        let depth = (0..steps).map(|t| depths(&paths, t)).collect();
        TeamPlan { paths, depth }
    }

    /// T: the step at which every robot of the plan is on its goal.
    pub fn steps(&self) -> usize {
        self.depth.len()
    }

    /// Robot `k`'s cell at step `t` (its goal after T).
    pub fn cell(&self, k: usize, t: usize) -> Option<usize> {
        let p = self.paths.get(k)?;
        p.get(t).or(p.last()).copied()
    }

    /// Robot `k`'s path from step `t` to T.
    pub fn path_from(&self, k: usize, t: usize) -> &[usize] {
        self.paths.get(k).map_or(&[], |p| &p[t.min(p.len().saturating_sub(1))..])
    }

    /// How many robots ahead of robot `k` at step `t` leave the cells its
    /// path enters in turn: 0 where it stays or enters a free cell, one
    /// more than the robot whose cell it enters otherwise; 0 after T.
    pub fn depth(&self, k: usize, t: usize) -> u32 {
        self.depth.get(t).and_then(|d| d.get(k)).copied().unwrap_or(0)
    }
}

/// Each robot's depth at step `t` (see [`TeamPlan::depth`]): the plan
/// holds no cycle of robots moving together (`makespan_optimal_plan`), so
/// every chain ends at a robot that stays or enters a free cell.
fn depths(paths: &[Vec<usize>], t: usize) -> Vec<u32> {
    let ahead = |k: usize| {
        let (here, next) = (paths[k][t], paths[k][t + 1]);
        (next != here).then(|| paths.iter().position(|p| p[t] == next)).flatten()
    };
    let mut depth: Vec<Option<u32>> = vec![None; paths.len()];
    for k in 0..paths.len() {
        let mut chain = vec![k];
        let mut at = k;
        // walk to the chain's front (or a robot already counted), at most
        // one robot each: a cycle, which the plan has none of, would stop
        let base = loop {
            if let Some(d) = depth[at] {
                chain.pop();
                break d + 1;
            }
            match ahead(at) {
                Some(j) if !chain.contains(&j) && chain.len() <= paths.len() => {
                    chain.push(j);
                    at = j;
                }
                _ => break 0,
            }
        };
        for (i, &r) in chain.iter().rev().enumerate() {
            depth[r] = Some(base + i as u32);
        }
    }
    depth.into_iter().map(|d| d.unwrap_or(0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_robot_ticks_after_the_one_whose_cell_it_enters() {
        // a row of five: robots on 0, 1, 2 shift right, a robot on 4 stays
        let plan = TeamPlan::new(vec![vec![0, 1], vec![1, 2], vec![2, 3], vec![4, 4]]);
        assert_eq!((0..4).map(|k| plan.depth(k, 0)).collect::<Vec<_>>(), vec![2, 1, 0, 0]);
        assert_eq!(plan.depth(0, 1), 0, "after the plan's steps: by id");
        assert_eq!(plan.steps(), 1);
        assert_eq!(plan.cell(2, 5), Some(3), "on its goal after T");
        assert_eq!(plan.path_from(1, 0), &[1, 2]);
    }

    #[test]
    fn a_robot_follows_a_robot_with_a_later_id_into_the_cell_it_leaves() {
        use crate::bt::Forest;
        use crate::robot::{Robot, DEFAULT_TREE};
        use crate::scenario::Scenario;
        use crate::world::{Action, Move};
        // a corridor p0..p4: r1 on p0 and r2 on p1 bound for p1 and p2, r3
        // on its goal p4; each reasons over itself and one peer (a plan).
        // The plan moves both right at once: r1 enters the cell r2 leaves
        let text = "name = \"t\"\ngoals = [1, 2, 4]\n[map]\nrows = [\".....\"]\n\
                    [[robots]]\nid = \"r1\"\nstart = 0\n[[robots]]\nid = \"r2\"\nstart = 1\n\
                    [[robots]]\nid = \"r3\"\nstart = 4\n[task]\nkind = \"navigation\"\n[planner]\ninteract = 2\n";
        let s = Scenario::parse(text, "t.toml", &mut |_| Err("no map".into())).unwrap();
        let forest = Forest::parse(DEFAULT_TREE, "t.xml", &mut |_, _| Err("no include".into())).unwrap();
        let world = s.world();
        let ids: Vec<String> = ["r1", "r2", "r3"].iter().map(|s| s.to_string()).collect();
        let mut robots: Vec<Robot> = (0..3).map(|i| Robot::new(&s, i, &forest).unwrap()).collect();
        for (i, r) in robots.iter_mut().enumerate() {
            r.handle_alive(&ids);
            r.handle_observation(world.observe_state(i));
        }
        // r2 leads r1 at this step (it leaves the cell r1 enters), not by id
        assert_eq!(robots[0].awaited(), vec!["r2".to_string()]);
        assert!(!robots[1].awaited().contains(&"r1".to_string()), "{:?}", robots[1].awaited());
        robots[1].tick(0);
        assert_eq!(robots[1].poll_action(), Some(Action::Move(Move::Right)));
        let announced = robots[1].poll_intention().expect("r2 announces its move");
        robots[0].handle_intention(announced);
        robots[0].tick(0);
        assert_eq!(robots[0].poll_action(), Some(Action::Move(Move::Right)), "r1 follows r2 in the same step");
    }

    #[test]
    fn a_network_too_large_for_a_plan_has_none() {
        let map = Map::empty(8, 8);
        assert!(plan(&map, &[0, 9], &[63, 54], 100).is_some());
        let big = Map::empty(500, 500);
        assert!(plan(&big, &[0], &[249_999], 2000).is_none(), "250 000 cells, 998 steps");
    }
}
