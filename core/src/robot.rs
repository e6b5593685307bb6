//! `Robot`: one robot's behavior tree and everything its IIBT nodes need,
//! as a sans-I/O state machine in the manner of quinn-proto's `Connection`.
//! Inputs come in through `handle_*`, a `tick(now)` runs the tree once, and
//! outputs go out through `poll_*`. No clock, socket or thread inside: the
//! in-process simulator and the daemons drive the same code.
//!
//! Order per step: `handle_observation` (the world's observation of this
//! step), `handle_intention` for whatever peers announced, `tick`, then
//! `poll_action`, `poll_intention` and `poll_trace` until they return
//! `None`.
//!
//! The navigation task (section 5.1) is built here each tick:
//! - positions come from a Bayes filter per robot over the cells: the last
//!   move (executed by this robot, announced by a peer), with some mass for
//!   a move the world rejected, weighed by the sensor's likelihood of the
//!   observation;
//! - each robot's candidates are its k shortest paths to every goal padded
//!   with waits; joint candidates where two robots clash are left out;
//! - a follower keeps only the candidates in which the leader (the first
//!   id) does what it announced (`follow_leader`);
//! - pi_stop (everyone waits) is offered once every robot stands on a
//!   different goal; a robot in pi_stop announces nothing more.
//!
//! What each choice fixed, found in closed-loop runs against the world:
//! raw observations let one wrong reading of its own cell send a robot
//! into its peer; waits at the start of synchronized candidates froze a
//! team that replans every tick; two independent joint decisions split on
//! near-ties (their sensors differ, so they score the same joint policy
//! differently) until followers kept to the leader's announced moves; a
//! follower's proposals, made from its view of the leader, once sent the
//! leader off the grid. With all of them, `core/tests/sim.rs` runs the
//! paper's two-robot scenario for 100 seeds without a failure.

use std::collections::BTreeMap;
use std::rc::Rc;

use crate::bt::{Forest, LoadError, Registry, Status, Tree};
use crate::infer::{Efe, Model};
use crate::node::{self, DecisionTrace, IibtEnv, Intention, TaskModel};
use crate::plan::{candidates, shortest_path};
use crate::scenario::navigation::{
    clash_free_joint_policies, joint_policies, position_likelihood, Navigation, ANY_MOVE,
};
use crate::scenario::Scenario;
use crate::world::{Action, Grid, Move, Observation};

/// Probability that a robot's move was carried out (the rest: rejected, it
/// stayed).
const MOVE_SUCCEEDS: f64 = 0.9;

/// The tree a navigation scenario runs when it names none.
pub const DEFAULT_TREE: &str =
    r#"<root BTCPP_format="4"><BehaviorTree ID="Navigate"><IIBT task="navigate"/></BehaviorTree></root>"#;

/// A Bayes filter over one robot's cell.
fn track(grid: &Grid, a: &crate::infer::Tensor, belief: &[f64], mv: Option<Move>, observed: Option<usize>) -> Vec<f64> {
    let mut prior = vec![0.0; grid.cells()];
    for (s, &p) in belief.iter().enumerate() {
        if p == 0.0 {
            continue;
        }
        let to = mv.and_then(|m| grid.step(s, m)).filter(|&q| grid.is_free(q)).unwrap_or(s);
        prior[to] += MOVE_SUCCEEDS * p;
        prior[s] += (1.0 - MOVE_SUCCEEDS) * p;
    }
    let Some(o) = observed else { return prior };
    let mut post: Vec<f64> = prior.iter().enumerate().map(|(s, &p)| p * a.at(o, s)).collect();
    if post.iter().sum::<f64>() <= 0.0 {
        // the observation contradicts the prediction: start from it
        post = (0..grid.cells()).map(|s| a.at(o, s)).collect();
    }
    let z: f64 = post.iter().sum();
    post.iter_mut().for_each(|x| *x /= z);
    post
}

fn argmax(p: &[f64]) -> usize {
    (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b })
}

/// What the IIBT nodes of a robot see.
pub struct RobotEnv {
    id: String,
    /// Team ids in factor order: this robot first, then the others by id.
    order: Vec<String>,
    /// World index of each robot in factor order.
    world_index: Vec<usize>,
    /// The scenario's map, and the map with the obstacles observed now.
    base_grid: Grid,
    grid: Grid,
    goals: Vec<usize>,
    model: Rc<Model>,
    c: Vec<Vec<f64>>,
    likelihoods: Vec<crate::infer::Tensor>,
    k: usize,
    max_delay: usize,
    horizon: Option<usize>,
    gamma: f64,
    efe: Efe,
    filters: Vec<Vec<f64>>,
    /// The move each robot (factor order) made since the last observation.
    pending_moves: Vec<Option<Move>>,
    obs: Option<Observation>,
    now_ms: u64,
    intentions: BTreeMap<String, Intention>,
    alive: usize,
    out_action: Option<Action>,
    out_intention: Option<Intention>,
    traces: Vec<DecisionTrace>,
}

/// The cell the observation reports for each robot, in factor order
/// (`world_index[k]` is factor k's robot in the world).
fn cells_seen(obs: &Observation, world_index: &[usize]) -> Vec<Option<usize>> {
    world_index
        .iter()
        .enumerate()
        .map(|(k, &w)| if k == 0 { Some(obs.own) } else { obs.peers.iter().find(|(j, _)| *j == w).map(|&(_, c)| c) })
        .collect()
}

impl RobotEnv {
    fn estimates(&self) -> Vec<usize> {
        self.filters.iter().map(|b| argmax(b)).collect()
    }
}

impl IibtEnv for RobotEnv {
    fn robot(&self) -> String {
        self.id.clone()
    }

    fn task(&self, name: &str) -> Option<Rc<TaskModel>> {
        if name != "navigate" {
            return None;
        }
        let at = self.estimates();
        let dist =
            |p: usize| self.goals.iter().filter_map(|&g| shortest_path(&self.grid, p, g)).map(|q| q.len() - 1).max();
        let horizon = self.horizon.unwrap_or_else(|| at.iter().filter_map(|&p| dist(p)).max().unwrap_or(1)).max(1);
        let per_robot: Vec<_> =
            at.iter().map(|&p| candidates(&self.grid, p, &self.goals, self.k, self.max_delay, horizon, &[])).collect();
        let mut policies = clash_free_joint_policies(&per_robot);
        if policies.is_empty() {
            // every combination clashes (the estimates disagree with the
            // world): deciding on a clash beats deciding nothing
            policies = joint_policies(&per_robot);
        }
        let n = policies.len();
        let everyone_home = at.iter().all(|p| self.goals.contains(p)) && {
            let mut cells = at.clone();
            cells.sort_unstable();
            cells.windows(2).all(|w| w[0] != w[1])
        };
        let mut unknown = vec![Some(ANY_MOVE); self.order.len()];
        unknown[0] = None;
        Some(Rc::new(TaskModel {
            model: self.model.clone(),
            own_factor: 0,
            c: self.c.clone(),
            policies,
            prec: vec![],
            predicates: vec![],
            rules: vec![],
            // every robot's last candidate is "wait": the last joint policy waits
            stop: everyone_home.then_some(n - 1),
            stop_prec: vec![],
            wait: n - 1,
            unknown_action: unknown,
            intention_prior: 1.0,
            follow_leader: true,
            e: vec![],
            gamma: self.gamma,
            efe: self.efe,
        }))
    }

    fn now_ms(&mut self) -> u64 {
        self.now_ms
    }

    fn observe(&mut self, _task: &str) -> Vec<Option<usize>> {
        // the position modalities come first, one per robot in factor
        // order; the result modalities are not observed
        let mut out = vec![None; self.model.modality_count()];
        if let Some(o) = &self.obs {
            for (k, c) in cells_seen(o, &self.world_index).into_iter().enumerate() {
                out[k] = c;
            }
        }
        out
    }

    fn predicate(&mut self, _name: &str) -> Option<bool> {
        None
    }

    fn peer_intentions(&mut self) -> Vec<Intention> {
        self.intentions.values().cloned().collect()
    }

    fn connected_peers(&mut self) -> usize {
        self.alive
    }

    fn team_size(&self) -> usize {
        self.order.len()
    }

    fn execute(&mut self, action: &str, policy: &Intention) {
        self.out_action = Move::from_name(action).map(Action::Move);
        self.pending_moves[0] = Move::from_name(action);
        self.out_intention = Some(policy.clone());
    }

    fn trace(&mut self, decision: DecisionTrace) {
        self.traces.push(decision);
    }
}

/// One robot: its tree and its environment.
pub struct Robot {
    tree: Tree<RobotEnv>,
    env: RobotEnv,
    done: bool,
}

/// Why a robot could not be set up.
#[derive(Debug)]
pub enum SetupError {
    /// The tree did not load.
    Tree(LoadError),
    /// The robot is not in the scenario, or its model could not be built.
    Model(String),
}

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetupError::Tree(e) => write!(f, "{e}"),
            SetupError::Model(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for SetupError {}

impl Robot {
    /// Robot `index` of a navigation scenario, running the tree of `forest`.
    pub fn new(scenario: &Scenario, index: usize, forest: &Forest) -> Result<Robot, SetupError> {
        if scenario.task != crate::scenario::TaskKind::Navigation {
            return Err(SetupError::Model(format!(
                "scenario {:?} is a {:?} task; the Robot runs navigation tasks so far",
                scenario.name, scenario.task
            )));
        }
        let Some(me) = scenario.robots.get(index) else {
            return Err(SetupError::Model(format!("the scenario has no robot {index}")));
        };
        let mut world_index: Vec<usize> = (0..scenario.robots.len()).filter(|&j| j != index).collect();
        world_index.sort_by(|&a, &b| scenario.robots[a].id.cmp(&scenario.robots[b].id));
        world_index.insert(0, index);
        let order: Vec<String> = world_index.iter().map(|&j| scenario.robots[j].id.clone()).collect();
        let sensors = scenario.sensors;
        let nav = Navigation {
            grid: &scenario.grid,
            robots: order.clone(),
            goals: scenario.goals.clone(),
            obstacles: vec![],
            waypoints: me.waypoints.iter().map(|&(c, _)| c).collect(),
            sensors,
        };
        let built = nav.build().map_err(|e| SetupError::Model(e.to_string()))?;
        let likelihoods = (0..order.len())
            .map(|k| position_likelihood(&scenario.grid, if k == 0 { sensors.own } else { sensors.peer }))
            .collect();
        let filters = world_index
            .iter()
            .map(|&j| {
                let mut b = vec![0.0; scenario.grid.cells()];
                b[scenario.robots[j].start] = 1.0;
                b
            })
            .collect();
        let mut registry = Registry::with_builtins();
        node::register(&mut registry);
        let tree = forest.instantiate(&registry, None).map_err(SetupError::Tree)?;
        let env = RobotEnv {
            id: me.id.clone(),
            pending_moves: vec![None; order.len()],
            order,
            world_index,
            base_grid: scenario.grid.clone(),
            grid: scenario.grid.clone(),
            goals: scenario.goals.clone(),
            model: Rc::new(built.model),
            c: built.c,
            likelihoods,
            k: scenario.k,
            max_delay: scenario.max_delay,
            horizon: scenario.horizon,
            gamma: scenario.gamma,
            efe: scenario.efe,
            filters,
            obs: None,
            now_ms: 0,
            intentions: BTreeMap::new(),
            alive: scenario.robots.len() - 1,
            out_action: None,
            out_intention: None,
            traces: Vec::new(),
        };
        Ok(Robot { tree, env, done: false })
    }

    /// Its id.
    pub fn id(&self) -> &str {
        &self.env.id
    }

    /// Whether its tree has finished (SUCCESS).
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Where it believes each robot (factor order: itself first) is.
    pub fn estimates(&self) -> Vec<(String, usize)> {
        self.env.order.iter().cloned().zip(self.env.estimates()).collect()
    }

    /// The world's observation of this step: the position filters move by
    /// the moves made since the last one and weigh the observation.
    pub fn handle_observation(&mut self, obs: Observation) {
        let env = &mut self.env;
        // plan around the obstacles the world reports (the paper's pi_obs)
        env.grid = env.base_grid.clone();
        for &c in &obs.obstacles {
            env.grid.set_blocked(c, true);
        }
        for (k, seen) in cells_seen(&obs, &env.world_index).into_iter().enumerate() {
            env.filters[k] = track(&env.grid, &env.likelihoods[k], &env.filters[k], env.pending_moves[k], seen);
            env.pending_moves[k] = None;
        }
        env.obs = Some(obs);
    }

    /// A peer's announced policy; its first step is the move it makes now.
    pub fn handle_intention(&mut self, intention: Intention) {
        let env = &mut self.env;
        if let Some(k) = env.order.iter().position(|id| *id == intention.robot) {
            if k > 0 {
                env.pending_moves[k] = intention
                    .factors
                    .iter()
                    .position(|f| *f == intention.robot)
                    .and_then(|f| intention.steps.first().and_then(|s| s.get(f)))
                    .and_then(|a| Move::from_name(a));
                env.intentions.insert(intention.robot.clone(), intention);
            }
        }
    }

    /// A peer has stopped (its tree is done): it announces nothing more and
    /// stays where it is.
    pub fn handle_peer_stopped(&mut self, robot: &str) {
        self.env.intentions.remove(robot);
    }

    /// How many peers are alive now (countConnectedRobot).
    pub fn handle_alive(&mut self, peers: usize) {
        self.env.alive = peers;
    }

    /// Ticks the tree once at `now_ms`.
    pub fn tick(&mut self, now_ms: u64) -> Status {
        if self.done {
            return Status::Success;
        }
        self.env.now_ms = now_ms;
        let s = self.tree.tick_exactly_once(now_ms, &mut self.env);
        self.done = s == Status::Success;
        if self.done {
            self.env.out_intention = None;
        }
        s
    }

    /// The action for the world, if the tick chose one.
    pub fn poll_action(&mut self) -> Option<Action> {
        self.env.out_action.take()
    }

    /// The intention to announce, if the tick made one.
    pub fn poll_intention(&mut self) -> Option<Intention> {
        self.env.out_intention.take()
    }

    /// The decisions of the tick.
    pub fn poll_trace(&mut self) -> Option<DecisionTrace> {
        if self.env.traces.is_empty() {
            None
        } else {
            Some(self.env.traces.remove(0))
        }
    }

    /// Why nodes failed in the last ticks.
    pub fn take_log(&mut self) -> Vec<String> {
        self.tree.take_log().into_iter().map(|l| l.message).collect()
    }
}
