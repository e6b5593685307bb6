//! `RobotEnv`: what a robot's behavior-tree leaves see: its estimates of
//! every robot's cell, the world's last observation, peers' intentions and
//! the alive set, its battery, and the action the tick chose.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use super::extend::Extensions;
use super::filter::{Filter, Known};
use super::manipulate::{holds, lying, Manip};
use super::navigate;
use crate::infer::{Columns, Efe, Model};
use crate::node::{DecisionTrace, IibtEnv, Intention, Meaning, TaskModel};
use crate::plan::shortest_path;
use crate::world::{Action, Map, Move, Observation};

/// `i` without its first `age` steps, if any remain; at most `keep` of
/// the steps left.
pub fn shifted(i: &Intention, age: usize, keep: usize) -> Option<Intention> {
    (age < i.steps.len()).then(|| Intention {
        robot: i.robot.clone(),
        policy: i.policy.clone(),
        factors: i.factors.clone(),
        steps: i.steps[age..].iter().take(keep).cloned().collect(),
        parts: i.parts.clone(),
        assigned: i.assigned,
    })
}

/// Leaders' filters moved by their announced moves, with their factor
/// indexes.
type Moved = Vec<(usize, Filter)>;

/// The probability above which a cell counts as taken by a peer.
pub const RISK: f64 = 0.05;

/// Mass of the own filter from which a cell counts as a place the robot
/// may be ([`RobotEnv::safe_everywhere`]).
pub const PLAUSIBLE: f64 = 0.005;

/// The planner's and the inference's settings (the scenario's).
#[derive(Clone, Debug)]
pub struct Settings {
    /// Shortest paths per goal.
    pub k: usize,
    /// Waits inserted at the start of a path, at most.
    pub max_delay: usize,
    /// Whether the team is to arrive together (`[task] arrive`): then the
    /// waits are shifted towards the slowest robot's arrival
    /// ([`crate::plan::Delays`]).
    pub together: bool,
    /// Steps of a candidate (`None`: the longest path the team needs).
    pub horizon: Option<usize>,
    /// The robots in its joint policy space, at most (`[planner]
    /// interact`, no more than the team).
    pub interact: usize,
    /// Precision.
    pub gamma: f64,
    /// Which G.
    pub efe: Efe,
}

/// The robot's battery as it knows it, and its charger.
#[derive(Clone, Debug)]
pub struct Power {
    /// Full charge.
    pub capacity: f64,
    /// At or below this the robot leaves to charge.
    pub low: f64,
    /// The level last observed.
    pub level: f64,
    /// Its charger's cell.
    pub charger: Option<usize>,
    /// Set when the level went low, cleared when it is full again: the
    /// robot is away charging (detached from the team).
    pub charging: bool,
}

/// What the leaves of a robot's tree see and do.
pub struct RobotEnv {
    pub(super) id: String,
    /// Team ids in factor order: this robot first, then the others by id.
    pub(super) order: Vec<String>,
    /// World index of each robot in factor order.
    pub(super) world_index: Vec<usize>,
    /// The scenario's map, and the map with the obstacles observed now.
    pub(super) base_map: Map,
    pub(super) map: Map,
    pub(super) goals: Vec<usize>,
    pub(super) model: Arc<Model>,
    /// C without this robot's waypoints (added while they remain).
    pub(super) base_c: Arc<Vec<Vec<f64>>>,
    /// The sensor's likelihoods of its own cell and of a peer's, shared.
    pub(super) likelihoods: Arc<[Columns; 2]>,
    /// The team indexes of the robots in its joint policy space now
    /// (`local::nearest`, after each observation), itself first.
    pub(super) local: Vec<usize>,
    /// Whether its model is over `local`'s slots (a team larger than
    /// `[planner] interact`) rather than over the whole team.
    pub(super) local_model: bool,
    /// The goal each robot (factor order) is assigned from the scenario's
    /// starts when the model is local (`local::assignment`): its claim
    /// before it announces one, and the one it holds against any other.
    /// Target swaps change it (swap.rs): its own entry this robot's, each
    /// peer's as the peer last declared it.
    pub(super) assigned: Vec<Option<usize>>,
    /// The team's makespan-optimal plan, in factor order (team_plan.rs).
    pub(super) team_plan: Option<super::team_plan::TeamPlan>,
    pub(super) settings: Settings,
    pub(super) filters: Vec<Filter>,
    /// What is known of each robot's move (factor order) since the last
    /// observation.
    pub(super) pending: Vec<Known>,
    pub(super) obs: Option<Observation>,
    pub(super) now_ms: u64,
    /// Each peer's latest intention and its age: the observations since it
    /// arrived (0: its plan starts with the move the peer makes now; 1: it
    /// was last step's plan, which this step continues; lost or late
    /// messages make it older).
    pub(super) intentions: BTreeMap<String, (Arc<Intention>, usize)>,
    /// The plans that were in force during the last step, for the IIBT
    /// nodes' belief update: each peer's latest intention and its age then
    /// (shifted only for the peers a node asks for, `peer_moves`).
    pub(super) explained: Vec<(Arc<Intention>, usize)>,
    /// Peers connected and in the team now (countConnectedRobot).
    pub(super) alive: BTreeSet<String>,
    /// Peers whose trees are done: they stay where they are.
    pub(super) stopped: BTreeSet<String>,
    /// Leading peers whose plan for this step was announced but did not
    /// arrive (the driver gave up waiting for it): this tick they may go
    /// anywhere next to them, whatever their older plan says.
    pub(super) missing_plans: BTreeSet<String>,
    pub(super) power: Power,
    /// Every robot's charger by id (the scenario's), and the peers away
    /// charging now ([`RobotEnv::make_way`]).
    pub(super) chargers: BTreeMap<String, usize>,
    pub(super) away: BTreeSet<String>,
    /// The move it made in place of its node's wait this tick, and the one
    /// of the tick before, which the node's decision of this tick reads
    /// (`IibtEnv::replaced_action`).
    pub(super) made_way: Option<Move>,
    pub(super) made_way_before: Option<Move>,
    /// The preference of each robot's waypoints (the paper's l = 2),
    /// factor order.
    pub(super) waypoint_prefs: Vec<Vec<(usize, f64)>>,
    /// The manipulation task's roles and model (section 6.2), if that is
    /// the scenario's task.
    pub(super) manip: Option<Manip>,
    /// The IIBT task that observed last (its moveTo goes to that task's
    /// target).
    pub(super) current_task: String,
    /// Where the manipulation task's moveTo executed last tick is going.
    pub(super) walking: Option<usize>,
    /// Set while the tree ticks: what it knows does not change then, so
    /// the leaders' moved filters are found once (`moved`).
    pub(super) ticking: std::cell::Cell<bool>,
    pub(super) moved: std::cell::RefCell<Option<Moved>>,
    /// Paths planned on the current map, for the navigation task.
    pub(super) plans: std::cell::RefCell<navigate::PlanCache>,
    /// How long the whole team has stood still, for the navigation task.
    pub(super) stillness: std::cell::RefCell<navigate::Stillness>,
    /// The goal the traditional tree's SelectGoal chose.
    pub(super) claim: Option<usize>,
    /// A target swap it proposed that the peer has not answered (swap.rs).
    pub(super) proposal: Option<super::swap::Proposal>,
    /// Its searches for the swaps.
    pub(super) swap_distances: super::swap::Distances,
    /// The observations in a row each robot's estimated cell (factor
    /// order) stayed the same.
    pub(super) still: Vec<u32>,
    pub(super) out_action: Option<Action>,
    pub(super) out_intention: Option<Intention>,
    /// Its own latest announced plan and its age (as a peer's in
    /// `intentions`): an aside it started is a candidate until it is done.
    pub(super) own_plan: Option<(Intention, usize)>,
    pub(super) traces: Vec<DecisionTrace>,
    /// The user's leaves, predicates and task models.
    pub(super) ext: Extensions,
    /// Why a user's task model could not be built (for the log).
    pub(super) build_errors: std::cell::RefCell<Vec<String>>,
    /// The modalities of the user's task model built last.
    pub(super) user_modalities: std::cell::Cell<usize>,
}

impl RobotEnv {
    /// The sensor's likelihood of robot `k`'s cell (factor order): its own
    /// for 0, a peer's else.
    pub(super) fn sensor(&self, k: usize) -> &Columns {
        &self.likelihoods[usize::from(k > 0)]
    }

    /// The factor index of robot `id` (0 for this robot; the peers follow
    /// in id order, so a search finds them).
    pub(super) fn slot(&self, id: &str) -> Option<usize> {
        if self.order.first().is_some_and(|me| me == id) {
            return Some(0);
        }
        self.order.get(1..)?.binary_search_by(|o| o.as_str().cmp(id)).ok().map(|i| i + 1)
    }

    /// Whether `id` is a peer of this robot's team.
    pub(super) fn is_peer(&self, id: &str) -> bool {
        self.slot(id).is_some_and(|k| k > 0)
    }

    /// The most probable cell of each robot, factor order.
    pub fn estimates(&self) -> Vec<usize> {
        self.filters.iter().map(Filter::best).collect()
    }

    /// This robot's cell as it believes.
    pub fn here(&self) -> usize {
        self.filters[0].best()
    }

    /// The map with the obstacles the world reports.
    pub fn map(&self) -> &Map {
        &self.map
    }

    /// The goal cells.
    pub fn goals(&self) -> &[usize] {
        &self.goals
    }

    /// The waypoints this robot still has to visit, with their preferences.
    pub fn waypoints(&self) -> Vec<(usize, f64)> {
        self.waypoints_of(0)
    }

    /// The waypoints robot `k` (factor order) still has to visit.
    pub fn waypoints_of(&self, k: usize) -> Vec<(usize, f64)> {
        let Some(o) = &self.obs else { return Vec::new() };
        let remaining = if k == 0 {
            &o.waypoints[..]
        } else {
            let w = self.world_index[k];
            o.peer_waypoints.iter().find(|(j, _)| *j == w).map_or(&[][..], |(_, v)| &v[..])
        };
        let prefs = &self.waypoint_prefs[k];
        remaining.iter().map(|&w| (w, prefs.iter().find(|(c, _)| *c == w).map_or(2.0, |&(_, p)| p))).collect()
    }

    /// The battery and charger.
    pub fn power(&mut self) -> &mut Power {
        &mut self.power
    }

    /// Its charger's cell, if it has one (the scenario's `charger`).
    pub fn charger(&self) -> Option<usize> {
        self.power.charger
    }

    /// Team ids, factor order (this robot first).
    pub fn team(&self) -> &[String] {
        &self.order
    }

    /// A peer's latest intention and how many of its steps are past (its
    /// plan from this step on is `steps[age..]`); none when all are.
    pub fn intention_of(&self, robot: &str) -> Option<(&Intention, usize)> {
        let (i, age) = self.intentions.get(robot)?;
        (*age < i.steps.len()).then_some((&**i, *age))
    }

    /// The current plans that can count in this tick's task, whose factors
    /// are the robots of the joint policy space (`local`): a leader's of
    /// the space (its moves are followed, Algorithm 1 line 32) and any that
    /// names every robot of the space (it may be a candidate, lines 8-11).
    /// In a team of at most `[planner] interact` robots, every plan.
    fn plans_for_the_space(&self) -> Vec<Intention> {
        let team = self.team();
        let space: Vec<&String> = self.local.iter().filter_map(|&k| team.get(k)).collect();
        self.intentions
            .values()
            .filter(|(i, _)| space.contains(&&i.robot) || space.iter().all(|r| i.factors.contains(r)))
            .filter_map(|(i, age)| shifted(i, *age, usize::MAX))
            .collect()
    }

    /// Whether a peer is connected and in the team.
    pub fn is_alive(&self, robot: &str) -> bool {
        self.alive.contains(robot)
    }

    /// Whether a peer's tree is done.
    pub fn has_stopped(&self, robot: &str) -> bool {
        self.stopped.contains(robot)
    }

    /// Sends `action` to the world this step; a move is remembered for the
    /// filter of this robot's cell.
    pub fn act(&mut self, action: Action) {
        if let Action::Move(m) = action {
            self.pending[0] = Known::Move(m);
        }
        self.out_action = Some(action);
    }

    /// Whether every robot stands on a different goal (as estimated).
    pub fn team_at_goals(&self) -> bool {
        let mut at = self.estimates();
        at.sort_unstable();
        at.iter().all(|p| self.goals.contains(p)) && at.windows(2).all(|w| w[0] != w[1])
    }

    /// The first move of a shortest path to `to` around the peers' cells
    /// (through them when there is no other way); `None` when unreachable
    /// or already there.
    pub fn step_towards(&self, to: usize) -> Option<Move> {
        let path = self.path_to(to)?;
        (path.len() >= 2).then(|| self.map.move_between(path[0], path[1])).flatten()
    }

    fn path_to(&self, to: usize) -> Option<Vec<usize>> {
        let here = self.here();
        let mut around = self.map.clone();
        for &p in &self.estimates()[1..] {
            if p != to && p != here {
                around.set_blocked(p, true);
            }
        }
        shortest_path(&around, here, to).or_else(|| shortest_path(&self.map, here, to))
    }

    /// Whether a leading peer (it ticks before this robot, [`RobotEnv::leads`]) plans to enter
    /// `next` this step, or to swap cells with this robot: its filter moved
    /// by its announced move puts more than [`RISK`] on `next` (or on this
    /// robot's cell while it may stand on `next`). A leader in the team
    /// whose plan for this step did not arrive (none heard, or one it
    /// announced was lost) may go anywhere next to it.
    pub fn reserved(&self, next: usize) -> bool {
        let here = self.here();
        self.with_moved(|moved| {
            moved
                .iter()
                .any(|(k, after)| after.p(next) > RISK || (after.p(here) > RISK && self.filters[*k].p(next) > RISK))
        })
    }

    /// `f` of the leaders' moved filters (found once per tick).
    fn with_moved<T>(&self, f: impl FnOnce(&[(usize, Filter)]) -> T) -> T {
        if !self.ticking.get() {
            return f(&self.leaders_moved());
        }
        let mut cache = self.moved.borrow_mut();
        f(cache.get_or_insert_with(|| self.leaders_moved()))
    }

    /// Whether this robot may enter a cell a leader leaves in the same
    /// step: in a team with a plan (team_plan.rs), whose paths do. The
    /// paper's teams keep off any cell a peer stands on.
    pub(super) fn follows_into_cells_left(&self) -> bool {
        self.team_plan.is_some()
    }

    /// The probability that a robot's known move was carried out, for the
    /// position filters ([`filter::MOVE_SUCCEEDS_PLANNED`] in a team with a
    /// plan).
    pub(super) fn move_succeeds(&self) -> f64 {
        if self.follows_into_cells_left() {
            super::filter::MOVE_SUCCEEDS_PLANNED
        } else {
            super::filter::MOVE_SUCCEEDS
        }
    }

    /// Robot `k`'s (factor order) path of the team's plan from this step
    /// on, while it keeps to the plan: the plan's steps are not over, its
    /// filter finds the plan's cell of this step plausible (one wrong
    /// reading of a robot's own cell made it believe its move failed and
    /// wait, off the plan for good; its first move is checked from every
    /// plausible cell all the same), it has no waypoint to visit and no
    /// obstacle stands on the path.
    pub(super) fn planned_path(&self, k: usize) -> Option<&[usize]> {
        let t = self.step();
        let plan = self.team_plan.as_ref().filter(|p| t < p.steps())?;
        let here = plan.cell(k, t)?;
        let path = plan.path_from(k, t);
        let on = self.filters.get(k)?.p(here) >= PLAUSIBLE && self.waypoints_of(k).is_empty();
        (on && path.iter().all(|&c| self.map.is_free(c))).then_some(path)
    }

    /// The world's step of the last observation (0 before any).
    pub(super) fn step(&self) -> usize {
        self.obs.as_ref().map_or(0, |o| usize::try_from(o.step).unwrap_or(usize::MAX))
    }

    /// Whether peer `k` (factor order) is a leader: it ticks before this
    /// robot at this step. Algorithm 1's order is by id; in a team with a
    /// plan, a robot ticks after the robot whose cell its planned path
    /// enters at this step ([`TeamPlan::depth`](super::team_plan::TeamPlan::depth)),
    /// by id at the same depth.
    pub(super) fn leads(&self, k: usize) -> bool {
        let (Some(id), Some(me)) = (self.order.get(k), self.order.first()) else { return false };
        match &self.team_plan {
            Some(plan) => {
                let t = self.step();
                (plan.depth(k, t), id) < (plan.depth(0, t), me)
            }
            None => id < me,
        }
    }

    /// [`RobotEnv::leads`] by the peer's id.
    pub(super) fn leads_id(&self, id: &str) -> bool {
        self.slot(id).is_some_and(|k| k > 0 && self.leads(k))
    }

    /// Each leader's filter moved by the move it announced for this step
    /// (any move when its plan is missing), with its factor index.
    fn leaders_moved(&self) -> Moved {
        let leaders = self.order.iter().enumerate().skip(1).filter(|&(k, _)| self.leads(k));
        leaders
            .filter_map(|(k, id)| {
                let known = match self.intention_of(id) {
                    _ if self.missing_plans.contains(id) => Known::Unknown,
                    Some((i, age)) => Known::Move(
                        i.factors
                            .iter()
                            .position(|f| f == id)
                            .and_then(|f| i.steps.get(age)?.get(f))
                            .and_then(|a| Move::from_name(a))
                            .unwrap_or(Move::Wait),
                    ),
                    None if self.alive.contains(id) && !self.stopped.contains(id) => Known::Unknown,
                    None => return None,
                };
                // (the move carried out where the robots follow into cells
                // left, else perhaps rejected: the leader may still be there)
                let after = match known {
                    Known::Move(m) if self.follows_into_cells_left() => self.filters[k].shifted(&self.base_map, m),
                    _ => self.filters[k].track(&self.base_map, self.sensor(k), known, None),
                };
                Some((k, after))
            })
            .collect()
    }

    /// Whether a peer may stand on `cell` now (its filter puts more than
    /// [`RISK`] there).
    pub fn occupied(&self, cell: usize) -> bool {
        self.filters[1..].iter().any(|b| b.p(cell) > RISK)
    }

    /// Like [`RobotEnv::occupied`], leaving out the leaders whose moves of
    /// this step are known: where they go is what [`RobotEnv::reserved`]
    /// checks, and the world lets a robot enter a cell being left. A
    /// follower has not moved yet, so its cell counts. Only with
    /// `reserved`.
    fn held(&self, cell: usize) -> bool {
        self.with_moved(|moved| {
            let known = |k: usize| moved.iter().any(|(j, _)| *j == k);
            self.filters.iter().enumerate().skip(1).any(|(k, b)| b.p(cell) > RISK && !known(k))
        })
    }

    /// Whether a move onto `cell` is clear of peers: no leader goes there
    /// or swaps with this robot ([`RobotEnv::reserved`]), and no peer
    /// stands there, but in a team with a plan a leader that announced its
    /// move out of it ([`RobotEnv::held`]: the plan's paths enter cells
    /// being left, and its order of ticks puts the robot ahead first).
    pub fn clear(&self, cell: usize) -> bool {
        let held = if self.follows_into_cells_left() { self.held(cell) } else { self.occupied(cell) };
        !self.reserved(cell) && !held
    }

    /// Whether the move's target is free of peers and reservations, from
    /// the most probable cell and from every other the own filter finds
    /// plausible ([`RobotEnv::safe_everywhere`]).
    pub fn free_move(&self, m: Move) -> bool {
        let here = self.here();
        let from_here = match self.map.step(here, m) {
            Some(next) if next != here => self.clear(next),
            _ => true,
        };
        from_here && self.safe_everywhere(m)
    }

    /// The move off the way of a peer away charging that this robot stands
    /// on (its charger, or a cell of its shortest path there from where
    /// this robot believes it is), and the peer: the first free neighbour
    /// (in the map's order of moves) on no such way, else, where every
    /// neighbour is on it (a door, a corridor), the next cell of the way
    /// ahead of the peer (not its charger). The team waits while
    /// a robot charges (section 6.1's pi_wait), and the charging robot
    /// waits where its way is blocked: a waiting robot on its charger held
    /// both for good (empty-8-8, 16 robots, seed 19 with events), and so
    /// did one in the door on its way (room-32-32-4, 8 robots, seed 18).
    /// As PIBT's push, the robot that must move first makes the other step
    /// away. `None` when it is on no such way or can move neither off it
    /// nor along it (in a dead end whose last cell is the charger it stops
    /// next to the charger, and the peer waits for it as before).
    pub(super) fn make_way(&self) -> Option<(Move, String)> {
        // (every waiting robot asks: nothing to compute while nobody charges)
        if self.away.is_empty() {
            return None;
        }
        let here = self.here();
        let at = self.estimates();
        let way = |p: &String| -> Vec<usize> {
            let (Some(&c), Some(k)) = (self.chargers.get(p), self.slot(p)) else {
                return Vec::new();
            };
            // the peer on its charger already charges: no way to clear
            if at[k] == c {
                return Vec::new();
            }
            shortest_path(&self.map, at[k], c).map(|w| w[1..].to_vec()).unwrap_or_else(|| vec![c])
        };
        let ways: Vec<(String, Vec<usize>)> = self.away.iter().map(|p| (p.clone(), way(p))).collect();
        let (peer, way) = ways.iter().find(|(_, w)| w.contains(&here))?;
        let needed = |c: usize| ways.iter().any(|(_, w)| w.contains(&c));
        let aside = Move::ALL
            .into_iter()
            .filter(|&m| m != Move::Wait)
            .find(|&m| self.map.step(here, m).is_some_and(|q| q != here && !needed(q)) && self.free_move(m));
        // in a door or a corridor every neighbour is on the way: the robot
        // goes on ahead of the peer, along its way (not onto its charger),
        // to a cell it can step off from (room-32-32-4, 32 robots, seed 3
        // with events: a robot in a one-cell door held the one coming to
        // charge through it, and the team waited for good)
        let ahead = || {
            let next = *way.get(way.iter().position(|&c| c == here)? + 1)?;
            let m = self.map.move_between(here, next)?;
            (Some(&next) != way.last() && self.free_move(m)).then_some(m)
        };
        Some((aside.or_else(ahead)?, peer.clone()))
    }

    /// The cells the own filter gives at least [`PLAUSIBLE`].
    pub fn plausible_places(&self) -> Vec<usize> {
        self.filters[0].cells_from(PLAUSIBLE)
    }

    /// Whether `m` exists, and leads into no wall, obstacle, peer or
    /// reserved cell, from every place this robot may be: after a wrong
    /// reading of its own place its filter is split, and a move planned
    /// from the wrong place can be one the world has not from the right one
    /// (on a graph a move to a station exists only from its neighbours; on
    /// a grid a direction can lead into a wall), or one that leads from the
    /// right place into a peer (a reading of the cell it just left once
    /// sent a robot "up" from the cell below a waiting peer: the chaos
    /// suite, docs/RELIABILITY.md). A wait is always safe.
    pub fn safe_everywhere(&self, m: Move) -> bool {
        self.plausible_places().into_iter().all(|p| match self.map.step(p, m) {
            Some(q) if q == p => true,
            Some(q) => self.map.is_free(q) && self.clear(q),
            None => false,
        })
    }

    /// Announces the path to `to` (its own moves only) under `name`, for
    /// what `meaning` says.
    pub fn announce_path(&mut self, name: String, meaning: Meaning, to: usize) {
        let path = self.path_to(to).unwrap_or_else(|| vec![self.here()]);
        let me = self.order[0].clone();
        let mut steps: Vec<Vec<String>> = path
            .windows(2)
            .map(|w| vec![self.map.move_between(w[0], w[1]).unwrap_or(Move::Wait).name().to_string()])
            .collect();
        if let Some(Action::Move(Move::Wait)) = self.out_action {
            steps.insert(0, vec!["wait".into()]);
        }
        if steps.is_empty() {
            steps.push(vec!["wait".into()]);
        }
        self.announce(Intention {
            robot: me.clone(),
            policy: name,
            factors: vec![me],
            steps,
            parts: vec![meaning],
            assigned: None,
        });
    }

    /// The objects as last observed.
    pub fn objects(&self) -> &[crate::world::Object] {
        self.obs.as_ref().map_or(&[][..], |o| &o.objects[..])
    }

    /// The estimated cell of the robot with world index `w`.
    fn cell_of_world(&self, w: usize) -> Option<usize> {
        let k = self.world_index.iter().position(|&j| j == w)?;
        Some(self.filters[k].best())
    }

    /// Where `at` is for this robot: `meet` (its rendezvous cell) or
    /// `object` (where its object lies).
    pub fn target(&self, at: &str) -> Result<Option<usize>, String> {
        let Some(m) = &self.manip else { return Err("this scenario has no manipulation task".into()) };
        match at {
            "meet" => Ok(Some(m.meet[m.role])),
            "object" => Ok(lying(self.objects(), &m.objects[m.role])),
            other => Err(format!("at is {other:?}, expected \"meet\" or \"object\"")),
        }
    }

    /// Whether this robot holds its object.
    pub fn holding_own(&self) -> bool {
        self.manip.as_ref().is_some_and(|m| holds(self.objects(), &m.objects[m.role], m.world[m.role]))
    }

    /// Whether the placement is done.
    pub fn placed(&self) -> bool {
        self.manip.as_ref().is_some_and(|m| m.placed(self.objects()))
    }

    /// Whether the receiver holds its object at the rendezvous.
    pub fn peer_ready(&self) -> bool {
        self.manip.as_ref().is_some_and(|m| {
            holds(self.objects(), &m.objects[1], m.world[1]) && self.cell_of_world(m.world[1]) == Some(m.meet[1])
        })
    }

    fn manip_action(&self, action: &str) -> Option<Action> {
        let m = self.manip.as_ref()?;
        Some(match action {
            "moveTo" => {
                let at = if self.current_task == "hold" { "object" } else { "meet" };
                let to = self.target(at).ok().flatten();
                Action::Move(to.and_then(|t| self.step_towards(t).filter(|&m| self.free_move(m))).unwrap_or(Move::Wait))
            }
            "pick" => Action::Pick(m.objects[m.role].clone()),
            "place" if m.role == 0 => Action::PlaceOn(m.objects[1].clone()),
            "place" => Action::Place,
            _ => Action::Move(Move::Wait),
        })
    }

    /// Announces a plan to the peers.
    pub fn announce(&mut self, mut intention: Intention) {
        // in a large team, the goal it holds (swap.rs)
        intention.assigned = self.assigned.first().copied().flatten().filter(|_| self.local_model);
        self.own_plan = Some((intention.clone(), 0));
        self.out_intention = Some(intention);
    }
}

impl IibtEnv for RobotEnv {
    fn robot(&self) -> String {
        self.id.clone()
    }

    fn leads(&self, robot: &str) -> bool {
        self.leads_id(robot)
    }

    fn task(&self, name: &str) -> Option<Arc<TaskModel>> {
        if let Some(t) = self.ext.find_task(name) {
            return match t.build(self) {
                Ok(m) => {
                    self.user_modalities.set(m.model.modality_count());
                    Some(Arc::new(m))
                }
                Err(e) => {
                    // the node then fails with "no task model": say why
                    self.build_errors.borrow_mut().push(format!("task model {name:?}: {e}"));
                    None
                }
            };
        }
        match &self.manip {
            Some(m) => {
                let done = if name == "hold" { self.holding_own() } else { self.placed() };
                m.task(name, done, self.settings.gamma, self.settings.efe).map(Arc::new)
            }
            None => (name == navigate::TASK).then(|| Arc::new(navigate::task(self))),
        }
    }

    fn now_ms(&mut self) -> u64 {
        self.now_ms
    }

    fn observe(&mut self, task: &str) -> Vec<Option<usize>> {
        self.current_task = task.to_string();
        if let Some(t) = self.ext.find_task(task) {
            return t.observed(self, self.user_modalities.get());
        }
        if let Some(m) = &self.manip {
            // each robot's state as the task names it, from the cells and
            // where the objects are
            return (0..2)
                .map(|k| self.cell_of_world(m.world[k]).map(|c| m.state(task, k, c, self.objects())))
                .collect();
        }
        // the position modalities come first, one per robot of the joint
        // policy space in factor order; the result modalities are not
        // observed
        let mut out = vec![None; self.model.modality_count()];
        if let Some(o) = &self.obs {
            let seen = super::cells_seen(o, &self.world_index);
            for (slot, &k) in self.local.iter().enumerate() {
                out[slot] = seen[k];
            }
        }
        out
    }

    fn predicate(&mut self, name: &str) -> Option<bool> {
        match name {
            "IsHolding" => Some(self.holding_own()),
            "PeerReady" => Some(self.peer_ready()),
            "Never" => Some(false),
            _ => self.ext.holds(name, self),
        }
    }

    fn peer_intentions(&mut self) -> Vec<Intention> {
        self.plans_for_the_space()
    }

    fn peer_moves(&mut self, peers: &[&str]) -> Vec<Intention> {
        self.explained
            .iter()
            .filter(|(i, _)| peers.contains(&i.robot.as_str()))
            .filter_map(|(i, age)| shifted(i, *age, 1))
            .collect()
    }

    fn connected_peers(&mut self) -> usize {
        self.alive.len()
    }

    fn team_size(&self) -> usize {
        self.order.len()
    }

    fn underway(&mut self) -> bool {
        self.walking.is_some_and(|t| self.here() != t)
    }

    fn replaced_action(&mut self) -> Option<String> {
        self.made_way_before.take().map(|m| m.name().to_string())
    }

    fn execute(&mut self, action: &str, policy: &Intention) {
        if let Some(t) = self.ext.find_task(&self.current_task) {
            // a user's task acts in the world through its own mapping, and
            // the peers hear the move it made (their safety checks read
            // world moves, not the task's actions)
            let a = t.action(self, action);
            let step = match &a {
                Some(Action::Move(m)) => m.name().to_string(),
                _ => "wait".to_string(),
            };
            if let Some(a) = a {
                self.act(a);
            }
            let me = self.order[0].clone();
            let own = policy.own_part().cloned().unwrap_or_default();
            self.announce(Intention {
                robot: me.clone(),
                policy: policy.policy.clone(),
                factors: vec![me],
                steps: vec![vec![step]],
                parts: vec![own],
                assigned: None,
            });
            return;
        }
        self.walking = None;
        if let (true, Some((m, peer))) = (action == "wait", self.make_way()) {
            // pi_wait, on the way of a peer away charging: one step
            // off it (or along it, ahead of the peer), announced as the
            // move it is
            self.act(Action::Move(m));
            self.made_way = Some(m);
            let me = self.order[0].clone();
            let cell = self.map.step(self.here(), m).unwrap_or(self.here());
            self.announce(Intention {
                robot: me.clone(),
                policy: format!("make way for {peer}"),
                factors: vec![me],
                steps: vec![vec![m.name().to_string()]],
                parts: vec![Meaning::Aside { cell, hold: 0 }],
                assigned: None,
            });
            return;
        }
        if action == "moveTo" && self.manip.is_some() {
            let at = if self.current_task == "hold" { "object" } else { "meet" };
            self.walking = self.target(at).ok().flatten();
        }
        if let Some(a) = self.manip_action(action) {
            self.act(a);
        } else if let Some(m) = Move::from_name(action) {
            self.act(Action::Move(m));
        }
        self.announce(policy.clone());
    }

    fn trace(&mut self, decision: DecisionTrace) {
        self.traces.push(decision);
    }
}
