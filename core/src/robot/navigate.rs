//! The navigation task of section 5.1 as a robot builds it each tick:
//! candidates from its estimates of every robot's cell (of its joint
//! policy space: the whole team, or itself and its nearest peers in a
//! large team, `local`), the leaders' announced plans held fixed,
//! clash-free joint policies, C with the robot's remaining waypoints, and
//! pi_stop once the team is home.

use std::collections::HashMap;
use std::sync::Arc;

use super::crowd::{behind, pull, under_way, ASIDE_SPAN};
use super::env::RobotEnv;
use super::local;
use crate::infer::{Belief, Inputs, Model, Policy, Workspace};
use crate::meaning::Meaning;
use crate::node::{Intention, TaskModel};
use crate::plan::{
    self, map_key, moves_of, shortest_path, timed_candidates, Candidate, Delays, Lengths, SharedDistances,
};
use crate::scenario::navigation::{any_move, clash, clash_free_within, joint_policies};
use crate::world::{Map, Move};

/// The task's name in `<IIBT task="navigate"/>`.
pub const TASK: &str = "navigate";

/// Above this many joint candidates the robot reasons pairwise, as the
/// paper does "to reduce computational load" (R1 with R2, then R1 with R3).
const PAIRWISE_ABOVE: usize = 512;

/// Paths already planned on the current map: robots that stand still (and
/// the peers every robot plans for) ask for the same ones tick after tick.
/// Cleared whenever the blocked cells change.
#[derive(Debug, Default)]
pub struct PlanCache {
    /// The map's blocked cells ([`Map::blocked_bits`]) when it started.
    blocked: Vec<u64>,
    /// The map's key for the shared tables ([`plan::map_key`]).
    key: u64,
    /// The tables every robot of the process shares, and their generation
    /// when this cache took its handles.
    shared: Arc<SharedDistances>,
    generation: u64,
    /// Path lengths to a cell from every cell (one breadth-first search
    /// per target: goals and waypoints), shared.
    dist: HashMap<usize, Arc<Lengths>>,
    /// Path lengths from a cell to every cell (one search per robot of the
    /// joint policy space, for its ways to all the goals): shared from a
    /// free cell, its own from a blocked one.
    from: HashMap<usize, Arc<Lengths>>,
    /// The connected part of every cell (`plan::components`), shared.
    parts: Option<Arc<Vec<u32>>>,
    cands: HashMap<(usize, usize, Option<usize>), Vec<Candidate>>,
    vias: HashMap<ViaKey, Vec<Candidate>>,
    /// Path lengths from a cell to some cells around the robots standing
    /// on goals (`without`), by cell, those robots' cells (ascending) and
    /// the cells asked for.
    around: HashMap<AroundKey, Vec<u32>>,
}

/// From, waypoint, horizon, the team's arrival and the goals.
type ViaKey = (usize, usize, usize, Option<usize>, Vec<usize>);

/// From, the robots standing on goals, the cells asked for.
type AroundKey = (usize, Vec<usize>, Vec<usize>);

/// Entries kept at most before the cache starts over.
const CACHE_LIMIT: usize = 4096;

/// Path lengths kept at most from one decision to the next, in places (1
/// MB a robot): on a warehouse of 55,760 places 4 tables, on 32x32 256. A
/// robot may keep 4,096 tables of a warehouse otherwise: 900 MB. (With 4
/// MB the ticks of 100 robots on random-32-32-10 were no faster.)
pub(super) const CACHE_CELLS: usize = 1 << 18;

impl PlanCache {
    /// A cache whose path lengths from free cells are `shared`'s.
    pub(super) fn with(shared: Arc<SharedDistances>) -> PlanCache {
        PlanCache { shared, ..PlanCache::default() }
    }

    /// Starts over when the map changed, the cache is full (its own
    /// tables, not the shared ones it holds) or the shared tables started
    /// over.
    fn sync(&mut self, grid: &Map) {
        let blocked = grid.blocked_bits();
        let own = self.from.keys().filter(|&&c| !grid.is_free(c)).count();
        let handles = self.dist.len() + self.from.len();
        let full = handles + self.around.len() + self.cands.len() + self.vias.len() > CACHE_LIMIT
            || own.saturating_mul(grid.cells()) > CACHE_CELLS;
        let generation = self.shared.generation();
        if blocked != self.blocked || full || generation != self.generation || self.key == 0 {
            let key = map_key(grid, &blocked);
            let shared = std::mem::take(&mut self.shared);
            *self = PlanCache { blocked, key, shared, generation, ..PlanCache::default() };
        }
    }

    /// Path lengths to `to` from every cell.
    pub(super) fn distances_to(&mut self, grid: &Map, to: usize) -> &Lengths {
        let (shared, key) = (&self.shared, self.key);
        self.dist.entry(to).or_insert_with(|| shared.table(grid, key, to))
    }

    /// Path lengths from `from` to every cell ([`from_cell`]), shared
    /// from a free cell.
    fn table_from(&mut self, grid: &Map, from: usize) -> &Lengths {
        let (shared, key) = (&self.shared, self.key);
        self.from.entry(from).or_insert_with(|| {
            if grid.is_free(from) {
                shared.table(grid, key, from)
            } else {
                Arc::new(Lengths::new(from_cell(grid, from)))
            }
        })
    }

    /// Length in moves of the shortest path, if any. A blocked start (an
    /// obstacle appeared under the robot) can still be left, as
    /// plan::shortest_path allows; a blocked goal cannot be reached. The
    /// map's moves go both ways, so the search runs from whichever end is
    /// already searched, else from the start (the robots of a joint policy
    /// space ask for their ways to every goal: one search each).
    fn distance(&mut self, grid: &Map, from: usize, to: usize) -> Option<usize> {
        if !reachable_end(grid, to) {
            return None;
        }
        if from == to {
            return Some(0);
        }
        let found = |d: &Lengths, p: usize| Some(d.at(p)).filter(|&x| x != u32::MAX).map(|x| x as usize);
        if let Some(d) = self.dist.get(&to) {
            if grid.is_free(from) {
                return found(d, from);
            }
            return grid.neighbours(from).filter_map(|n| found(d, n)).min().map(|x| x + 1);
        }
        let d = self.table_from(grid, from);
        found(d, to)
    }

    /// [`PlanCache::distance`] from `from` to each of `to` (`u32::MAX`:
    /// none), from one search from `from`: the same lengths, since the
    /// map's moves go both ways.
    fn distances_from(&mut self, grid: &Map, from: usize, to: &[usize]) -> Vec<u32> {
        let d = self.table_from(grid, from);
        to.iter()
            .map(|&g| match g {
                _ if !reachable_end(grid, g) => u32::MAX,
                _ if g == from => 0,
                _ => d.at(g),
            })
            .collect()
    }

    /// Path lengths from `at` to each of `to` (`u32::MAX`: none) on
    /// `free`: the grid with the cells of `sitters` (ascending) blocked, but
    /// for `at` (`without`). The search stops once it found them all.
    fn around_from(&mut self, free: &Map, at: usize, sitters: &[usize], to: &[usize]) -> &[u32] {
        self.around.entry((at, sitters.to_vec(), to.to_vec())).or_insert_with(|| {
            let mut d = vec![u32::MAX; to.len()];
            let mut left = to.iter().filter(|&&g| reachable_end(free, g)).count();
            if left > 0 {
                plan::breadth_first(free, &[at], |c, x| {
                    for (k, _) in to.iter().enumerate().filter(|&(_, &g)| g == c) {
                        d[k] = x;
                        left -= 1;
                    }
                    left > 0
                });
            }
            d
        })
    }

    /// The longest way round from `at` to `g` worth going in a large team
    /// (around the robots standing on goals): the way through them plus an
    /// aside ([`ASIDE_SPAN`]) of the one in the way; `None` when there is
    /// no way at all.
    fn longest_way_round(&mut self, grid: &Map, at: usize, g: usize) -> Option<usize> {
        self.distance(grid, at, g).map(|through| through + ASIDE_SPAN)
    }

    /// Whether a path leads from `from` to `to` (as [`PlanCache::distance`]
    /// finds one), without searching for its length.
    fn reachable(&mut self, grid: &Map, from: usize, to: usize) -> bool {
        if !reachable_end(grid, to) {
            return false;
        }
        if from == to {
            return true;
        }
        let (shared, key) = (&self.shared, self.key);
        let parts = self.parts.get_or_insert_with(|| shared.parts(grid, key));
        let part = parts[to];
        if grid.is_free(from) {
            return parts.get(from) == Some(&part);
        }
        grid.neighbours(from).any(|n| parts[n] == part)
    }
}

/// Whether a path can end on `to`: a free cell of the map (a blocked start
/// can still be left, a blocked goal not reached).
fn reachable_end(grid: &Map, to: usize) -> bool {
    to < grid.cells() && grid.is_free(to)
}

/// Path lengths from `from` to every cell; from a blocked cell (an
/// obstacle appeared under the robot) one more than from its nearest free
/// neighbour.
fn from_cell(grid: &Map, from: usize) -> Vec<u32> {
    if grid.is_free(from) {
        return plan::distances(grid, &[from]);
    }
    let exits: Vec<usize> = grid.neighbours(from).collect();
    let mut d = plan::distances(grid, &exits);
    d.iter_mut().filter(|x| **x != u32::MAX).for_each(|x| *x += 1);
    d
}

/// The preference of a robot's position modality for a goal cell (the
/// navigation model's C, `scenario::navigation`).
const GOAL_PREFERENCE: f64 = 1.0;

/// Steps the whole team may stand still, everyone connected and in the
/// team and not home, before its robots accept arriving one by one.
pub const STILL_LIMIT: usize = 6;

/// The team's stillness as this robot sees it: its estimates at its last
/// decision, how many decisions in a row found them unchanged with every
/// peer connected, and whether the robot gave up arriving together.
///
/// Arriving together (the paper's A_result) makes one robot on a goal
/// while another is not a failure, so a team whose candidates hold no
/// joint policy in which everyone arrives at one step (one path per goal,
/// the one way of a robot through another's, a peer's place uncertain at
/// the arrival) is best off waiting, and waits for good. After
/// [`STILL_LIMIT`] still decisions the robot drops the failure of arriving
/// apart (C 0, as `arrive = "any"`) until the team is home: it arrives one
/// by one rather than never. A peer away charging or gone resets the count
/// (the team waits for it, section 6.1).
#[derive(Debug, Default)]
pub struct Stillness {
    last: Vec<usize>,
    at_ms: Option<u64>,
    still: usize,
    relaxed: bool,
}

impl Stillness {
    /// Counts the decision at `now_ms` (once per tick) and says whether
    /// the team arrives any way now.
    fn relaxed(&mut self, now_ms: u64, at: &[usize], engaged: bool, home: bool) -> bool {
        if self.at_ms != Some(now_ms) {
            self.at_ms = Some(now_ms);
            self.still = if engaged && !home && at == self.last { self.still + 1 } else { 0 };
            self.last = at.to_vec();
            self.relaxed = !home && (self.relaxed || self.still >= STILL_LIMIT);
        }
        self.relaxed
    }
}

/// A path of cells padded with waits (or cut) to `horizon` moves.
pub(super) fn padded(grid: &Map, name: String, meaning: Meaning, mut cells: Vec<usize>, horizon: usize) -> Candidate {
    cells.truncate(horizon + 1);
    let last = *cells.last().unwrap_or(&0);
    cells.resize(horizon + 1, last);
    Candidate { name, meaning, moves: moves_of(grid, &cells), cells }
}

/// The paths through waypoint `w` to each goal: the paper's waypoints "take
/// precedence over pi_goal", so while one remains these (and wait) are the
/// robot's own candidates. Arriving together, the waits of `delays` are
/// held on the waypoint (it is ticked off on arrival, and the goal comes
/// no sooner than the team can be there).
fn via(grid: &Map, at: usize, w: usize, goals: &[usize], delays: Delays, horizon: usize) -> Vec<Candidate> {
    let Some(first) = shortest_path(grid, at, w) else { return Vec::new() };
    let mut out = Vec::new();
    for &g in goals {
        let Some(rest) = shortest_path(grid, w, g) else { continue };
        let moves = first.len() + rest.len() - 2;
        let window = if delays.arrive_by.is_some() { delays.for_path(moves) } else { 0..=0 };
        for delay in window {
            let mut cells = first.clone();
            cells.extend(std::iter::repeat_n(w, delay));
            cells.extend_from_slice(&rest[1..]);
            let meaning = Meaning::Goal { goal: g, rank: 0, waits: delay, via: Some(w) };
            let name = match delay {
                0 => format!("via {} goal {}", grid.name(w), grid.name(g)),
                d => format!("via {} wait {d} goal {}", grid.name(w), grid.name(g)),
            };
            out.push(padded(grid, name, meaning, cells, horizon));
        }
    }
    out
}

/// For a robot on a goal: step aside to a free cell at most `reach` moves
/// away (its neighbours for 1), stay there for `hold` steps and come back
/// (a robot parked in a corridor otherwise blocks the others' only way
/// for good; in a door one cell wide, a neighbour is still on the way).
fn asides(grid: &Map, at: usize, horizon: usize, reach: u32) -> Vec<Candidate> {
    let mut out = Vec::new();
    let mut cells: Vec<usize> = grid.neighbours(at).collect();
    if reach > 1 {
        // in the cells' order, as a pass over the map gives them
        let mut far: Vec<usize> = plan::within(grid, &[at], reach)
            .into_iter()
            .filter(|&(p, d)| d > 1 && grid.is_free(p))
            .map(|(p, _)| p)
            .collect();
        far.sort_unstable();
        cells.extend(far);
    }
    for n in cells {
        let Some(way) = shortest_path(grid, at, n) else { continue };
        for hold in [2, 5] {
            let mut cells = way.clone();
            cells.extend(std::iter::repeat_n(n, hold - 1));
            cells.extend(way.iter().rev().skip(1).copied());
            out.push(padded(
                grid,
                format!("aside {} {hold}", grid.name(n)),
                Meaning::Aside { cell: n, hold },
                cells,
                horizon,
            ));
        }
    }
    out
}

/// Whether robot `k` stands on a goal that lies on another robot's
/// shortest way to a goal nobody holds (it may have to step aside): to
/// any of `goals`, or in a large team (`options`, per robot of the space)
/// to the goals that robot may choose.
fn in_the_way(grid: &Map, at: &[usize], k: usize, goals: &[usize], options: Option<&[Vec<usize>]>) -> bool {
    if !goals.contains(&at[k]) {
        return false;
    }
    let free = |j: usize| -> Vec<usize> {
        let mine = options.and_then(|o| o.get(j)).map_or(goals, |o| &o[..]);
        mine.iter().copied().filter(|g| !at.contains(g)).collect()
    };
    (0..at.len()).filter(|&j| j != k && !goals.contains(&at[j])).any(|j| {
        free(j)
            .iter()
            .filter_map(|&g| shortest_path(grid, at[j], g))
            .min_by_key(Vec::len)
            .is_some_and(|p| p.contains(&at[k]))
    })
}

/// A leader's announced moves for itself from step `age` of its plan on
/// (the steps before are past), as one candidate from `at`.
pub(super) fn announced(grid: &Map, at: usize, intention: &Intention, age: usize, horizon: usize) -> Option<Candidate> {
    let k = intention.factors.iter().position(|f| *f == intention.robot)?;
    let mut cells = vec![at];
    for s in intention.steps.get(age..)? {
        let m = Move::from_name(s.get(k)?)?;
        let here = *cells.last()?;
        cells.push(grid.step(here, m).filter(|&q| grid.is_free(q)).unwrap_or(here));
    }
    // its own part of its joint policy's name comes first (the name is for
    // people; what the part is for travels typed, in `parts`)
    let own = intention.policy.split(crate::scenario::navigation::PART_SEPARATOR).next().unwrap_or(&intention.policy);
    let meaning = intention.parts.get(k).cloned().unwrap_or_default();
    Some(padded(grid, format!("{own} (announced)"), meaning, cells, horizon))
}

/// Lists a peer's best path to each goal before its second-best ones (the
/// wait last): the order of the joint candidates, and of the pairwise best
/// responses where G ties.
fn best_first(mut c: Vec<Candidate>) -> Vec<Candidate> {
    // stable: among equals the planner's order stays
    c.sort_by_key(|x| {
        let waits = x.moves.iter().filter(|&&m| m == Move::Wait).count();
        (x.meaning.is_wait(), x.meaning.rank().unwrap_or(usize::MAX), waits)
    });
    c
}

/// Where a robot's list holds its wait (by kind); a robot with no wait
/// among its candidates (a leader's announced plan) keeps its last.
fn wait_index(list: &[Candidate]) -> usize {
    list.iter().position(|c| c.meaning.is_wait()).unwrap_or(list.len().saturating_sub(1))
}

/// Peers' announced plans outside the joint policy space are
/// reservations for this robot's candidates over this many steps (the
/// robots beyond are replanned before they matter).
const RESERVE_STEPS: usize = 3;

/// The local model for this tick (local.rs): the template's slots renamed
/// to the robots of `slots`, each robot's D its filter. `None` (with the
/// reason logged) if the names clash.
fn slot_model(env: &RobotEnv, slots: &[usize]) -> Option<Arc<Model>> {
    let team = env.team();
    let ids: Vec<String> = slots.iter().map(|&k| team[k].clone()).collect();
    let mut names: Vec<String> = ids.iter().map(|r| format!("pos_{r}")).collect();
    names.extend(ids[1..].iter().map(|p| format!("result_{}_{p}", ids[0])));
    let built = env.model.renamed(ids, names).and_then(|m| {
        slots.iter().enumerate().try_fold(m, |m, (f, &k)| m.with_prior_entries(f, env.filters[k].held()))
    });
    match built {
        Ok(m) => Some(Arc::new(m)),
        Err(e) => {
            env.build_errors.borrow_mut().push(format!("the local model: {e}"));
            None
        }
    }
}

/// Builds the task from the robot's view now, over the robots of its joint
/// policy space (`RobotEnv::local`: the whole team, or its nearest peers
/// in a team larger than `[planner] interact`).
pub fn task(env: &RobotEnv) -> TaskModel {
    let goals = env.goals();
    let team_at = env.estimates();
    let slots: &[usize] = &env.local;
    let at: Vec<usize> = slots.iter().map(|&k| team_at[k]).collect();
    let ids: Vec<&String> = slots.iter().map(|&k| &env.team()[k]).collect();
    // plan around the robots that stay where they are: trees done, or
    // leaders that announced to wait (parked on their goals, say)
    let mut around = env.map().clone();
    for (k, id) in env.team().iter().enumerate().skip(1) {
        let parked = env.leads(k)
            && env.intention_of(id).is_some_and(|(i, age)| {
                let f = i.factors.iter().position(|f| f == id);
                f.is_some_and(|f| i.steps[age..].iter().all(|s| s.get(f).is_some_and(|a| a == "wait")))
            });
        // (in a large team a leader parked on a goal is a sitter, which
        // around_sitters plans round or through; blocked here, the way
        // through it was gone: room-32-32-4, 50 robots, seed 17, a robot
        // went 40 moves round a door for a goal 6 moves away)
        let sitter = env.local_model && goals.contains(&team_at[k]);
        if (env.has_stopped(id) || parked && !sitter) && team_at[k] != team_at[0] {
            around.set_blocked(team_at[k], true);
        }
    }
    let grid = &around;
    let waypoints: Vec<Vec<(usize, f64)>> = slots.iter().map(|&k| env.waypoints_of(k)).collect();
    let mut cache = env.plans.borrow_mut();
    cache.sync(grid);
    // the goals each robot of the space may choose: every goal, or in a
    // local model the nearest ones no nearer peer claims (local::options)
    let options: Vec<Vec<usize>> = if env.local_model {
        let claims = claims(env, &mut cache, grid, &team_at);
        (0..at.len())
            .map(|r| {
                let moves = cache.distances_from(grid, at[r], goals);
                local::options(
                    goals,
                    &moves,
                    ids[r],
                    env.assigned.get(slots[r]).copied().flatten(),
                    &claims,
                    env.settings.interact,
                )
            })
            .collect()
    } else {
        vec![goals.to_vec(); at.len()]
    };
    let far =
        |cache: &mut PlanCache, p: usize, gs: &[usize]| gs.iter().filter_map(|&g| cache.distance(grid, p, g)).max();
    let mut horizon = (0..at.len()).filter_map(|r| far(&mut cache, at[r], &options[r])).max().unwrap_or(1);
    // in a large team, each robot of the space plans around the robots
    // standing on goals (around_sitters), the horizon long enough for the
    // way around
    let mut sitters: Vec<usize> = team_at.iter().copied().filter(|p| goals.contains(p)).collect();
    sitters.sort_unstable();
    sitters.dedup();
    let clear: Vec<Map> =
        if env.local_model { at.iter().map(|&p| without(grid, &sitters, p)).collect() } else { Vec::new() };
    for (r, free) in clear.iter().enumerate() {
        let d = cache.around_from(free, at[r], &sitters, &options[r]).to_vec();
        let way = options[r]
            .iter()
            .zip(d)
            .filter_map(|(&g, round)| {
                let round = Some(round).filter(|&x| x != u32::MAX)? as usize;
                Some(round.min(cache.longest_way_round(grid, at[r], g).unwrap_or(usize::MAX)))
            })
            .max();
        horizon = horizon.max(way.unwrap_or(0));
    }
    for (r, w) in waypoints.iter().enumerate() {
        if let Some(&(w, _)) = w.first() {
            let to_w = cache.distance(grid, at[r], w).unwrap_or(0);
            horizon = horizon.max(to_w + far(&mut cache, w, &options[r]).unwrap_or(0));
        }
    }
    // in a large team at least an aside out and back: a robot a few moves
    // from its goal, behind a parked one, is otherwise not worth letting by
    // (its arrival counts for the last steps of the horizon only)
    let least = if env.local_model { ASIDE_SPAN } else { 1 };
    // the team's plan (team_plan.rs): a robot of the space that stands
    // where the plan has it now goes on along its planned path
    let planned: Vec<Option<&[usize]>> = slots.iter().map(|&k| env.planned_path(k)).collect();
    let least = planned.iter().flatten().map(|p| p.len().saturating_sub(1)).max().unwrap_or(0).max(least);
    let horizon = env.settings.horizon.unwrap_or(horizon.max(least)).max(1);
    let s = &env.settings;
    // a team that stood still too long arrives one by one (Stillness)
    let engaged = env.team().iter().skip(1).all(|id| env.is_alive(id));
    let together_dropped =
        s.together && env.stillness.borrow_mut().relaxed(env.now_ms, &team_at, engaged, env.team_at_goals());
    // arriving together: no robot reaches a goal long before the slowest
    // one can (its shortest way, through its waypoint if it has one); a
    // team further apart than `max_delay` would otherwise only find
    // arrivals that fail, and wait for good
    let arrive_by = (s.together && !together_dropped).then(|| {
        let near =
            |cache: &mut PlanCache, p: usize, gs: &[usize]| gs.iter().filter_map(|&g| cache.distance(grid, p, g)).min();
        (0..at.len())
            .filter_map(|r| match waypoints[r].first() {
                Some(&(w, _)) => Some(cache.distance(grid, at[r], w)? + near(&mut cache, w, &options[r])?),
                None => near(&mut cache, at[r], &options[r]),
            })
            .max()
            .unwrap_or(0)
    });
    let delays = Delays { max: s.max_delay, arrive_by };
    // the goals someone of the space may choose, for the asides
    let mut wanted: Vec<usize> = Vec::new();
    for g in options.iter().flatten() {
        if !wanted.contains(g) {
            wanted.push(*g);
        }
    }
    let mut per_robot: Vec<Vec<Candidate>> = Vec::with_capacity(at.len());
    for (r, id) in ids.iter().enumerate() {
        let wait = || plan::wait(at[r], horizon);
        // a leader (it ticks before this robot, RobotEnv::leads) that
        // announced: its plan
        let leader = env.intention_of(id).filter(|_| r > 0 && env.leads(slots[r]));
        let list = if r > 0 && env.has_stopped(id) {
            vec![wait()]
        } else if let Some((i, age)) = leader {
            announced(grid, at[r], i, age, horizon).into_iter().collect()
        } else if let Some(path) = planned[r] {
            // its planned path, or (this robot) a wait; a peer is expected
            // to keep to the plan while it stands on it
            let goal = path.last().copied().unwrap_or(at[r]);
            let waits = path.windows(2).filter(|w| w[0] == w[1]).count();
            let meaning = Meaning::Goal { goal, rank: 0, waits, via: None };
            let mut list = vec![padded(grid, format!("plan {}", grid.name(goal)), meaning, path.to_vec(), horizon)];
            if r == 0 {
                list.push(wait());
            }
            list
        } else if let Some(&(w, _)) = waypoints[r].first() {
            let mut v = cache
                .vias
                .entry((at[r], w, horizon, arrive_by, options[r].clone()))
                .or_insert_with(|| via(grid, at[r], w, &options[r], delays, horizon))
                .clone();
            v.push(wait());
            v
        } else {
            let mut list = if let Some(free) = clear.get(r) {
                around_sitters(&mut cache, grid, free, at[r], &options[r], (s.k, delays, horizon))
            } else {
                cache
                    .cands
                    .entry((at[r], horizon, arrive_by))
                    .or_insert_with(|| timed_candidates(grid, at[r], &options[r], s.k, delays, horizon, &[]))
                    .clone()
            };
            if env.local_model {
                behind(grid, &mut list, &team_at, horizon);
            }
            if in_the_way(grid, &at, r, &wanted, env.local_model.then_some(&options[..])) {
                // the asides before the wait, which stays last
                let wait = list.iter().position(|c| c.meaning.is_wait()).map(|w| list.remove(w));
                // two moves in a large team: out of a door and its cells
                let reach = if env.local_model { 2 } else { 1 };
                let mut out = asides(grid, at[r], horizon, reach);
                if env.local_model {
                    // not onto a goal someone of the space may choose: the
                    // robot let by would find it there
                    out.retain(|c| !matches!(c.meaning, Meaning::Aside { cell, .. } if wanted.contains(&cell)));
                }
                list.extend(out);
                list.extend(wait);
            }
            if env.local_model {
                let plan = if r == 0 { env.own_plan.as_ref().map(|(i, a)| (i, *a)) } else { env.intention_of(id) };
                if let Some(going) = under_way(grid, at[r], plan, horizon) {
                    let wait = list.iter().position(|c| c.meaning.is_wait()).map(|w| list.remove(w));
                    if !list.iter().any(|c| c.moves == going.moves) {
                        list.push(going);
                    }
                    list.extend(wait);
                }
            }
            if r == 0 {
                list
            } else {
                best_first(list)
            }
        };
        per_robot.push(list);
    }
    // this robot's first move must be safe beyond the estimates: no leader
    // may be about to enter that cell (its filter moved by its announced
    // move) and no robot may stand there now (a follower that cannot get
    // out of the way would make the move fail); the joint candidates'
    // clash test only sees the most probable cells
    let here = at[0];
    // and the move must exist, and be as safe, wherever this robot may be
    // (RobotEnv::safe_everywhere)
    per_robot[0].retain(|cand| {
        let next = cand.cells.get(1).copied().unwrap_or(here);
        (next == here || env.clear(next)) && cand.moves.first().is_none_or(|&m| env.safe_everywhere(m))
    });
    if env.local_model {
        // the plans of the peers outside the space are reservations
        let cut = RESERVE_STEPS.min(horizon);
        let reserved = reservations(env, grid, slots, &team_at, (horizon, cut));
        per_robot[0]
            .retain(|cand| cand.meaning.is_wait() || reserved.iter().all(|p| !clash(&cand.cells[..=cut], &p[..=cut])));
    }
    // the waypoints' preferences on each robot's position modality
    let mut c = env.base_c.to_vec();
    if env.local_model {
        // in a large team a robot prefers the goals it may choose, not
        // every goal: one that sits on another's goal would otherwise stay
        // (a move off it costs its preference for the steps of the way)
        for (r, row) in c.iter_mut().enumerate().take(at.len()) {
            for &g in goals.iter().filter(|g| !options[r].contains(g)) {
                if let Some(x) = row.get_mut(g) {
                    *x -= GOAL_PREFERENCE;
                }
            }
            pull(&mut cache, grid, row, &options[r]);
        }
        // and the result modalities keep their failure (two on one goal,
        // arriving apart) but not the success of two robots on any two
        // goals, which held a robot on a goal not its own just as much
        for row in c.iter_mut().skip(at.len()) {
            if let Some(success) = row.get_mut(0) {
                *success = 0.0;
            }
        }
    }
    if together_dropped {
        // the result modalities follow the positions': failure is their
        // outcome 1 (navigation::result_likelihood)
        for row in c.iter_mut().skip(at.len()) {
            if let Some(failure) = row.get_mut(1) {
                *failure = 0.0;
            }
        }
    }
    for (r, list) in waypoints.iter().enumerate() {
        for &(w, pref) in list {
            if let Some(x) = c[r].get_mut(w) {
                *x += pref;
            }
        }
    }
    let model =
        if env.local_model { slot_model(env, slots).unwrap_or_else(|| env.model.clone()) } else { env.model.clone() };
    let product = per_robot.iter().map(Vec::len).try_fold(1usize, |p, n| p.checked_mul(n)).unwrap_or(usize::MAX);
    // in a large team the robots of the space plan again at every step,
    // as do the others whose plans are reservations (RESERVE_STEPS): a
    // clash further ahead is for a later decision, in which the parked
    // robot in the way steps aside (in a team that waits for a clash-free
    // way over the whole horizon, a robot whose only way runs through a
    // goal another robot is bound for waits for good)
    let within = if env.local_model { RESERVE_STEPS } else { usize::MAX };
    let mut policies = if product > PAIRWISE_ABOVE {
        let n = env.map.cells();
        let beliefs: Vec<Belief> =
            slots.iter().map(|&k| Belief::from_entries(n, env.filters[k].held().iter().copied())).collect();
        pairwise(env, &model, &beliefs, &per_robot, &c, within)
    } else {
        clash_free_within(&env.map, &per_robot, within)
    };
    if policies.is_empty() {
        // every combination clashes (the estimates disagree with the
        // world): deciding on a clash beats deciding nothing
        // (this robot waits, the others as they are first listed)
        let fallback: Vec<Vec<Candidate>> = per_robot
            .iter()
            .enumerate()
            .map(|(r, l)| if r == 0 { l.get(wait_index(l)).cloned().into_iter().collect() } else { l[..1].to_vec() })
            .collect();
        policies = joint_policies(&env.map, &fallback);
    }
    // pi_wait: this robot waits (the others as the first such policy says)
    let wait_action = env.map.wait_action();
    let own_waits = |p: &Policy| p.steps.iter().all(|s| s[0] == wait_action);
    let wait = match policies.iter().position(own_waits) {
        Some(w) => w,
        None => {
            policies.push(Policy {
                name: "wait".into(),
                steps: vec![vec![wait_action; at.len()]; horizon],
                parts: vec![Meaning::Wait; at.len()],
            });
            policies.len() - 1
        }
    };
    let everyone_home = env.team_at_goals();
    let mut unknown = vec![Some(any_move(&env.map)); at.len()];
    unknown[0] = None;
    TaskModel {
        model,
        own_factor: 0,
        c,
        policies,
        prec: vec![],
        predicates: vec![],
        rules: vec![],
        stop: everyone_home.then_some(wait),
        stop_prec: vec![],
        wait,
        unknown_action: unknown,
        intention_prior: 1.0,
        follow_leader: true,
        prune: false,
        underway: None,
        fresh_after_halt: env.local_model,
        e: vec![],
        gamma: s.gamma,
        efe: s.efe,
    }
}

/// `grid` with the cells of `sitters` blocked, but for `at`.
fn without(grid: &Map, sitters: &[usize], at: usize) -> Map {
    let mut free = grid.clone();
    for &p in sitters.iter().filter(|&&p| p != at) {
        free.set_blocked(p, true);
    }
    free
}

/// In a large team, the paths from `at` to `goals` on `free`, the grid
/// with the robots that stand on goals blocked (a path through one clashes
/// with every way it has of staying home), and on `grid`, through them,
/// to a goal it cannot reach otherwise or only by a way round longer than
/// an aside ([`ASIDE_SPAN`]) of the robot in the way; then the wait.
/// `plan`: paths per goal, the waits, the horizon.
fn around_sitters(
    cache: &mut PlanCache,
    grid: &Map,
    free: &Map,
    at: usize,
    goals: &[usize],
    plan: (usize, Delays, usize),
) -> Vec<Candidate> {
    let (paths, delays, horizon) = plan;
    let mut list = timed_candidates(free, at, goals, paths, delays, horizon, &[]);
    // its wait (last) comes again with the paths through the sitters, or
    // at the end
    let wait = list.pop();
    let short = |c: &Candidate, g: usize, cache: &mut PlanCache| {
        let round = c.cells.iter().rposition(|&p| p != g).map_or(0, |i| i + 1);
        cache.longest_way_round(grid, at, g).is_some_and(|most| round <= most)
    };
    let mut reached: Vec<usize> = Vec::new();
    for c in &list {
        if let Some(g) = c.meaning.goal() {
            if !reached.contains(&g) && short(c, g, cache) {
                reached.push(g);
            }
        }
    }
    let rest: Vec<usize> = goals.iter().copied().filter(|g| !reached.contains(g)).collect();
    if rest.is_empty() {
        list.extend(wait);
    } else {
        list.extend(timed_candidates(grid, at, &rest, paths, delays, horizon, &[]));
    }
    list
}

/// The goals the robots hold or head for (local::Claim): each robot's
/// assigned goal (after the swaps, swap.rs) if it can reach it, and a
/// stopped peer's cell if it is a goal, else the goal the peer's announced
/// plan is for when that is another.
fn claims<'a>(env: &'a RobotEnv, cache: &mut PlanCache, grid: &Map, team_at: &[usize]) -> Vec<local::Claim<'a>> {
    let mut out = Vec::new();
    // its own: the peers' options it weighs are the goals it leaves them
    // (an assigned claim comes first whatever its length: no search)
    if let Some(g) = env.assigned.first().copied().flatten() {
        if cache.reachable(grid, team_at[0], g) {
            out.push(local::Claim { goal: g, moves: 0, robot: &env.team()[0], assigned: true });
        }
    }
    for (k, id) in env.team().iter().enumerate().skip(1) {
        let stopped = env.has_stopped(id);
        let own = env.assigned.get(k).copied().flatten();
        // its assigned goal holds whatever its plan is for (a plan from
        // before a swap, say: the goal it gave up would otherwise look
        // free, the robots near it would turn to it and leave theirs)
        let holds = own.filter(|&g| !stopped && cache.reachable(grid, team_at[k], g));
        if let Some(g) = holds {
            out.push(local::Claim { goal: g, moves: 0, robot: id, assigned: true });
        }
        let goal = if stopped {
            Some(team_at[k]).filter(|p| env.goals().contains(p))
        } else {
            env.intention_of(id).and_then(|(i, _)| i.own_part()?.goal()).or(own)
        };
        if let Some(g) = goal.filter(|&g| Some(g) != holds) {
            let (moves, assigned) = if stopped {
                (0, own == Some(g))
            } else {
                (cache.distance(grid, team_at[k], g).map_or(u32::MAX, |d| d as u32), false)
            };
            out.push(local::Claim { goal: g, moves, robot: id, assigned });
        }
    }
    out
}

/// The cells the announced plans of the peers outside the joint policy
/// space hold over the horizon, from their estimated cells: of the peers
/// that can meet this robot within `cut` steps (two paths of `cut` steps
/// from cells further apart than `2 * cut` moves never share a cell or
/// swap; `Map::heuristic` is a lower bound on the moves).
fn reservations(
    env: &RobotEnv,
    grid: &Map,
    slots: &[usize],
    team_at: &[usize],
    (horizon, cut): (usize, usize),
) -> Vec<Vec<usize>> {
    env.team()
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(k, _)| !slots.contains(k) && grid.heuristic(team_at[0], team_at[*k]) <= 2 * cut)
        .filter_map(|(k, id)| {
            let (i, age) = env.intention_of(id)?;
            announced(grid, team_at[k], i, age, horizon).map(|c| c.cells)
        })
        .collect()
}

/// The pairwise joint candidates: for each of this robot's candidates, each
/// follower (a peer that has not announced) takes its best response to it,
/// scored by G over the pair's modalities with the other followers waiting
/// (the result modalities are pairwise, so the pair's terms decide); a
/// response that clashes with this robot, a leader or an earlier
/// follower's response is passed over (a clash within `within` steps).
/// For each own candidate one joint
/// policy, and one more for each follower that this leaves waiting against
/// its best response, fitted first (the same ones merged).
fn pairwise(
    env: &RobotEnv,
    model: &Model,
    beliefs: &[Belief],
    per_robot: &[Vec<Candidate>],
    c: &[Vec<f64>],
    within: usize,
) -> Vec<Policy> {
    let n = per_robot.len();
    let single = |choice: &[usize]| {
        joint_policies(
            &env.map,
            &choice.iter().enumerate().map(|(r, &k)| vec![per_robot[r][k].clone()]).collect::<Vec<_>>(),
        )
        .pop()
    };
    let free: Vec<usize> = (1..n).filter(|&r| per_robot[r].len() > 1).collect();
    let waiting: Vec<usize> = per_robot.iter().map(|l| wait_index(l)).collect();
    let mut g = vec![Vec::new(); n];
    // one scratch for every follower: the same C, its ln softmax once
    let mut ws = Workspace::default();
    for &j in &free {
        let mut pols = Vec::new();
        for a in 0..per_robot[0].len() {
            for b in 0..per_robot[j].len() {
                let mut choice = waiting.clone();
                choice[0] = a;
                choice[j] = b;
                pols.extend(single(&choice));
            }
        }
        let d = Inputs {
            beliefs: Vec::new(),
            c: Vec::new(),
            observations: vec![None; model.modality_count()],
            policies: pols,
            e: Vec::new(),
            gamma: env.settings.gamma,
            efe: env.settings.efe,
        };
        // a model that cannot score the pair leaves the follower waiting
        g[j] = model.infer_policies_over(beliefs, c, &d, &mut ws).map(|r| r.g).unwrap_or_default();
    }
    let cells = |r: usize, k: usize| {
        let c = &per_robot[r][k].cells;
        &c[..c.len().min(within.saturating_add(1))]
    };
    let fixed: Vec<usize> = (0..n).filter(|r| !free.contains(r)).collect();
    let mut chosen: Vec<Vec<usize>> = Vec::new();
    for a in 0..per_robot[0].len() {
        if fixed.iter().any(|&r| r > 0 && clash(cells(0, a), cells(r, 0))) {
            continue;
        }
        // the followers fitted in turn in id order; then again for each
        // follower left with the wait although it had a better response,
        // that one first: a follower whose only way runs behind another's
        // is served when it comes first (fitted in one order only, the
        // earlier one may take a response that leaves it nothing but the
        // wait)
        let fit = |first: Option<usize>| {
            let mut choice = waiting.clone();
            choice[0] = a;
            let mut taken = fixed.clone();
            let mut starved = Vec::new();
            for &j in first.iter().chain(free.iter().filter(|&&j| Some(j) != first)) {
                let m = per_robot[j].len();
                let mut order: Vec<usize> = (0..m).collect();
                order.sort_by(|&x, &y| {
                    let gx = g[j].get(a * m + x).copied().unwrap_or(f64::INFINITY);
                    let gy = g[j].get(a * m + y).copied().unwrap_or(f64::INFINITY);
                    gx.total_cmp(&gy)
                });
                let fits = |b: usize| taken.iter().all(|&r| !clash(cells(r, choice[r]), cells(j, b)));
                let best = order.first().copied();
                choice[j] = order.into_iter().find(|&b| fits(b)).unwrap_or(waiting[j]);
                if choice[j] == waiting[j] && best != Some(waiting[j]) {
                    starved.push(j);
                }
                taken.push(j);
            }
            (choice, starved)
        };
        let (choice, starved) = fit(None);
        let again: Vec<Vec<usize>> = starved.into_iter().map(|j| fit(Some(j)).0).collect();
        for choice in std::iter::once(choice).chain(again) {
            if !chosen.contains(&choice) {
                chosen.push(choice);
            }
        }
    }
    chosen.iter().filter_map(|choice| single(choice)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bt::Forest;
    use crate::robot::filter::Filter;
    use crate::robot::{Robot, DEFAULT_TREE};
    use crate::scenario::Scenario;

    /// Robot r2 of a two-robot navigation on a 3x3 grid of `rows`, r1
    /// starting on `r1_at`, r2 on p7, the goals `goals` (TOML).
    fn r2_on(rows: &str, goals: &str, r1_at: usize) -> Robot {
        let text = format!(
            "name = \"t\"\ngoals = {goals}\n[map]\nrows = {rows}\n[[robots]]\nid = \"r1\"\nstart = {r1_at}\n\
             [[robots]]\nid = \"r2\"\nstart = 7\n[task]\nkind = \"navigation\"\n"
        );
        let s = Scenario::parse(&text, "t.toml", &mut |_| Err("no map".into())).unwrap();
        let forest = Forest::parse(DEFAULT_TREE, "t.xml", &mut |_, _| Err("no include".into())).unwrap();
        Robot::new(&s, 1, &forest).unwrap()
    }

    /// r2's first moves in the policies of its task, with its own filter
    /// `own` (cell, probability) and r1 parked on p1 of a 3x3 grid.
    fn first_moves(own: &[(usize, f64)]) -> Vec<String> {
        let mut r2 = r2_on(r#"["...", "...", "..."]"#, "[1, 3]", 1);
        let env = &mut r2.env;
        env.filters[0] = Filter::from_cells(9, own);
        env.filters[1] = Filter::at(9, 1);
        // r1's tree is done: it stays on p1
        env.stopped.insert("r1".to_string());
        let t = task(env);
        let names = t.model.actions(t.own_factor);
        let mut moves: Vec<String> = t.policies.iter().map(|p| names[p.steps[0][t.own_factor]].clone()).collect();
        moves.sort();
        moves.dedup();
        moves
    }

    #[test]
    fn a_move_is_safe_only_if_it_is_safe_from_every_plausible_place() {
        // a wall on p1 above the centre p4 of a 3x3 grid, nobody else near
        let mut r2 = r2_on(r#"[".@.", "...", "..."]"#, "[0, 2]", 0);
        let env = &mut r2.env;
        env.filters[1] = Filter::at(9, 0);
        env.filters[0] = Filter::at(9, 7);
        assert!(env.safe_everywhere(Move::Up) && env.free_move(Move::Up), "sure of p7: up to p4 is free");
        // a wrong reading: perhaps on p4, from which up is the wall
        env.filters[0] = Filter::from_cells(9, &[(7, 0.989), (4, 0.011)]);
        assert!(!env.safe_everywhere(Move::Up) && !env.free_move(Move::Up));
        assert!(env.safe_everywhere(Move::Right) && env.safe_everywhere(Move::Wait));
        // below the threshold a place does not count
        env.filters[0] = Filter::from_cells(9, &[(7, 0.997), (4, 0.003)]);
        assert!(env.safe_everywhere(Move::Up));
    }

    #[test]
    fn a_first_move_into_a_peer_from_any_plausible_place_is_no_candidate() {
        // sure of p7: up to p4 is a way to the free goal p3
        let sure = first_moves(&[(7, 1.0)]);
        assert!(sure.contains(&"up".to_string()), "{sure:?}");
        // most likely p7, but perhaps p4 (a wrong reading after a move up):
        // from p4, up enters r1 on p1
        let split = first_moves(&[(7, 0.989), (4, 0.011)]);
        assert!(!split.contains(&"up".to_string()), "{split:?}");
        assert!(split.contains(&"left".to_string()), "left is safe from both: {split:?}");
    }

    #[test]
    fn a_way_is_as_long_searched_from_either_end() {
        use crate::world::{generate, MapStyle};
        // the one definition: a search from the goal, a blocked start
        // leaving by a free neighbour
        let to_goal = |g: &Map, from: usize, to: usize| {
            let d = plan::distances(g, &[to]);
            let at = |p: usize| d.get(p).copied().filter(|&x| x != u32::MAX).map(|x| x as usize);
            if from == to || g.is_free(from) {
                at(from)
            } else {
                g.neighbours(from).filter_map(at).min().map(|x| x + 1)
            }
        };
        // walls at 30% (starts and goals on walls), and a wall that cuts
        // the map in two
        let mut maps: Vec<Map> = (0..4).map(|seed| generate(9, 7, MapStyle::Random(0.3), seed)).collect();
        maps.push(Map::from_rows(&["..@....", "..@.@..", "..@....", "@@@...."]).unwrap());
        for (seed, g) in maps.iter().enumerate() {
            let mut cache = PlanCache::default();
            cache.sync(g);
            for from in (0..g.cells()).step_by(5) {
                for to in (0..g.cells()).step_by(3) {
                    if to % 2 == 0 {
                        // searched from the goal already (as for the pull)
                        cache.distances_to(g, to);
                    }
                    let want = to_goal(g, from, to);
                    assert_eq!(cache.distance(g, from, to), want, "map {seed}: p{from} to p{to}");
                    assert_eq!(cache.reachable(g, from, to), want.is_some(), "map {seed}: p{from} to p{to}");
                }
            }
        }
    }
}
