//! `Robot`: one robot's behavior tree and everything its IIBT nodes need,
//! as a sans-I/O state machine in the manner of quinn-proto's `Connection`.
//! Inputs come in through `handle_*`, a `tick(now)` runs the tree once, and
//! outputs go out through `poll_*`. No clock, socket or thread inside: the
//! in-process simulator and the daemons drive the same code.
//!
//! Order per step: `handle_observation` (the world's observation of this
//! step), `handle_intention` for whatever peers announced, `handle_alive`
//! (the peers connected and in the team), `tick`, then `poll_action`,
//! `poll_intention` and `poll_trace` until they return `None`.
//!
//! The parts: `filter` (where every robot is), `navigate` (the navigation
//! task of section 5.1, rebuilt each tick), `env` (what the leaves see) and
//! `leaves` (section 6.1's BatteryEnough and MoveToCharger, and the
//! traditional tree's leaves).
//!
//! The navigation task:
//! - positions come from a Bayes filter per robot over the cells: the last
//!   move (executed by this robot, announced by a peer; spread over the
//!   neighbours when a peer's move is not known), with some mass for a move
//!   the world rejected and 0.1% slack, weighed by the sensor's likelihood;
//! - each robot's candidates are its k shortest paths to every goal padded
//!   with waits (around robots that stay put), or while it has a waypoint
//!   the paths through it (the paper: waypoints "take precedence over
//!   pi_goal"), steps aside for a robot on a goal in another's way, and
//!   wait; a leader (a peer whose id sorts first) counts with its plan
//!   only, aged by the steps since it arrived; joint candidates where two
//!   robots clash are left out, and above 512 of them the robot reasons
//!   pairwise; the first move must be safe under the filters;
//! - C: goals 1, each robot's remaining waypoints their l (the team knows
//!   them all: the world hands them out), result success 1 and, when the
//!   scenario says `arrive = "together"`, failure below 0 (section 5.1's
//!   A_result: one robot on a goal while another is not fails too); then
//!   the waits before a path are shifted towards the slowest robot's
//!   arrival (`plan::Delays`), and a team that stands still for
//!   `navigate::STILL_LIMIT` decisions drops that failure until it is home;
//! - pi_stop (this robot waits) is offered once every robot stands on a
//!   different goal; a robot in pi_stop announces nothing more;
//! - in a team larger than `[planner] interact` all of the above is over
//!   the robot and its nearest peers only (`local`): the others' plans are
//!   reservations, their goals claims, and the driver waits for the plans
//!   of the leaders near it only (`Robot::awaited`).
//!
//! Two position beliefs, side by side, both fed by the same sensor
//! readings:
//! - the filters above (`RobotEnv::filters`, one per robot over the
//!   cells): they know what the IIBT node's model does not (a move the
//!   world rejected, a leader's move of this very step, a leader whose plan
//!   went missing), and they place the candidates: the estimates the paths
//!   start from, `reserved` and `occupied` for the first move, the clash
//!   tests and the pairwise G;
//! - the IIBT node's belief s^i over the navigation model's position
//!   factors (Algorithm 1 line 6: the readings as O, B of the executed
//!   step as the prior): it feeds Q, through G and F (Algorithm 2).
//!
//! The node keeps the paper's update; the filters keep the robot safe
//! between two updates. They agree on where a robot is whenever the
//! sensor is right (0.9952 for its own cell, 0.904 for a peer's).
//!
//! A robot whose battery runs low leaves the team (`is_engaged` is false)
//! while its MoveToCharger runs; its peers count one robot fewer connected
//! and their IIBT nodes execute pi_wait until it is back (section 6.1).
//!
//! What each choice fixed, found in closed-loop runs against the world:
//! raw observations let one wrong reading of its own cell send a robot
//! into its peer; waits at the start of synchronized candidates froze a
//! team that replans every tick; two independent joint decisions split on
//! near-ties (their sensors differ, so they score the same joint policy
//! differently) until followers kept to the leader's announced moves; a
//! follower's proposals, made from its view of the leader, once sent the
//! leader off the grid; a stay-put prediction for a peer that said nothing
//! (away charging) kept it on its old cell against the sensor; a lost
//! message's old plan taken as current sent a follower into its leader;
//! an obstacle appearing under a robot made its own cell impossible to its
//! filter. With all of
//! them, `swarm/tests/sim.rs` runs the paper's scenarios for many seeds
//! without a failure.

mod crowd;
mod env;
mod extend;
mod filter;
mod leaves;
pub mod local;
mod manipulate;
mod navigate;
mod swap;
mod team_plan;

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use env::Settings;
pub use env::{Power, RobotEnv};
pub use extend::{BuildError, Extensions, Task};
use filter::{Filter, Known};
pub use leaves::declare as declare_leaves;

use crate::bt::{Forest, LoadError, Registry, Status, Tree};
use crate::node::{self, DecisionTrace, Intention};
use crate::plan::shortest_path;
use crate::scenario::navigation::{position_likelihood, Navigation, NavigationModel};
use crate::scenario::{Scenario, TaskKind};
use crate::world::Place;
use crate::world::{Action, Move, Observation};
use manipulate::Manip;

/// The tree a navigation scenario runs when it names none.
pub const DEFAULT_TREE: &str =
    r#"<root BTCPP_format="4"><BehaviorTree ID="Navigate"><IIBT task="navigate"/></BehaviorTree></root>"#;

/// The cell the observation reports for each robot, in factor order
/// (`world_index[k]` is factor k's robot in the world).
fn cells_seen(obs: &Observation, world_index: &[usize]) -> Vec<Option<usize>> {
    world_index
        .iter()
        .enumerate()
        .map(|(k, &w)| if k == 0 { Some(obs.own) } else { obs.peers.iter().find(|(j, _)| *j == w).map(|&(_, c)| c) })
        .collect()
}

/// The roles of section 6.2: the first robot places the first object onto
/// the second, which the second robot holds at the rendezvous; the placer
/// stands on the free neighbour of the rendezvous nearest to its object.
fn manipulation(scenario: &Scenario, index: usize, rendezvous: usize) -> Result<Manip, SetupError> {
    let (Some(r), Some(o)) = (scenario.robots.get(..2), scenario.objects.get(..2)) else {
        return Err(SetupError::Scenario("task: a manipulation task needs two robots and two objects".into()));
    };
    let g = &scenario.map;
    let from = match o[0].at {
        Place::Cell(c) => c,
        _ => r[0].start,
    };
    let side = g
        .neighbours(rendezvous)
        .filter_map(|n| shortest_path(g, from, n).map(|p| (p.len(), n)))
        .min()
        .map(|(_, n)| n)
        .ok_or_else(|| {
            SetupError::Scenario(format!("task.rendezvous: no free cell next to p{rendezvous} is reachable"))
        })?;
    let ids = [r[0].id.clone(), r[1].id.clone()];
    let model = manipulate::model(&ids).map_err(SetupError::Model)?;
    Ok(Manip {
        role: index.min(1),
        world: [0, 1],
        objects: [o[0].name.clone(), o[1].name.clone()],
        meet: [side, rendezvous],
        model: Arc::new(model),
    })
}

/// The navigation model of a scenario's team, compiled once (factors named
/// `f0`, `f1`, ...) for [`Robot::with_template`]: over the whole team, or
/// over `[planner] interact` robots in a larger team (local.rs).
pub fn navigation_template(scenario: &Scenario) -> Result<NavigationModel, SetupError> {
    navigation_model(scenario, scenario.robots.len().min(scenario.interact.max(1)))
}

/// The navigation model over `slots` robots named `f0`, `f1`, ...
fn navigation_model(scenario: &Scenario, slots: usize) -> Result<NavigationModel, SetupError> {
    let nav = Navigation {
        map: &scenario.map,
        robots: (0..slots).map(|k| format!("f{k}")).collect(),
        goals: scenario.goals.clone(),
        obstacles: vec![],
        // added per tick while they remain (RobotEnv::waypoints)
        waypoints: vec![],
        sensors: scenario.sensors,
        arrival: scenario.arrival,
    };
    let mut built = nav.build().map_err(SetupError::Model)?;
    if slots < scenario.robots.len() {
        let starts: Vec<usize> = scenario.robots.iter().map(|r| r.start).collect();
        let plan =
            scenario.team_plan.then(|| team_plan::plan(&scenario.map, &starts, &scenario.goals, scenario.max_steps));
        match plan.flatten() {
            // the plan's goals are the assignment: the claims and the
            // swaps keep each robot on the goal its path ends on
            Some(plan) => {
                built.assigned = plan.iter().map(|p| p.last().copied()).collect();
                built.plan = plan.into();
            }
            None => built.assigned = local::assignment(&scenario.map, &starts, &scenario.goals).into(),
        }
    }
    Ok(built)
}

/// The registry a robot's trees are built with: BT.CPP's nodes, the IIBT
/// node and the robot's leaves.
pub fn registry() -> Registry<RobotEnv> {
    let mut registry = Registry::with_builtins();
    node::register(&mut registry);
    leaves::register(&mut registry);
    registry
}

/// What the scenario and the tree ask of each other that they cannot
/// give, found before the run plays out: an `<IIBT task="...">` that names
/// no task model of the scenario's kind (Algorithm 1 line 3 would fail at
/// every tick), and a `set_battery` event for a robot whose tree has no
/// battery branch (no `BatteryEnough`: section 6.1's drop would go
/// unnoticed).
fn check_tree(tree: &Tree<RobotEnv>, scenario: &Scenario, index: usize, tasks: &[&str]) -> Result<(), SetupError> {
    let nodes = (0..tree.len()).map(|id| (id, tree.node(id)));
    let mut battery_branch = false;
    for (id, node) in nodes {
        battery_branch |= node.type_id == "BatteryEnough";
        if node.type_id != node::NODE_ID {
            continue;
        }
        if let Some(task) = tree.literal_port(id, "task").filter(|t| !tasks.contains(t)) {
            let kind = match scenario.task {
                TaskKind::Navigation => "a navigation",
                TaskKind::Manipulation { .. } => "this manipulation",
            };
            return Err(SetupError::Tree(LoadError {
                file: node.file.to_string(),
                line: node.line,
                column: 1,
                message: format!(
                    "<{} task={task:?}>: {kind} scenario has no task model {task:?} for {}; its tasks are {}",
                    node::NODE_ID,
                    scenario.robots[index].id,
                    tasks.iter().map(|t| format!("{t:?}")).collect::<Vec<_>>().join(", ")
                ),
            }));
        }
    }
    let drop =
        scenario.events.iter().position(|(_, e)| matches!(e, crate::world::Event::SetBattery(r, _) if *r == index));
    if let (Some(k), false) = (drop, battery_branch) {
        let id = &scenario.robots[index].id;
        let file = tree.node(tree.root()).file;
        return Err(SetupError::Scenario(format!(
            "events[{k}].set_battery: {id}'s tree ({file}) has no battery branch (no BatteryEnough condition), \
             so the drop would go unnoticed; give {id} a tree with one (scenarios/trees/factory-iibt.xml) or \
             remove the event"
        )));
    }
    Ok(())
}

/// One robot: its tree and its environment. It is `Send`, so that an
/// embedder can run it on a task or thread of its own.
pub struct Robot {
    tree: Tree<RobotEnv>,
    env: RobotEnv,
    done: bool,
}

/// Why a robot could not be set up. `Tree` and `Scenario` are bad input
/// (the command exits 2); `Model` is a failure to build a model from a
/// valid scenario (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The tree did not load (file, line and column).
    #[error("{0}")]
    Tree(LoadError),
    /// The robot's model could not be built.
    #[error("the robot's model: {0}")]
    Model(crate::infer::Error),
    /// The scenario cannot give the robot what it needs, or asks of its
    /// tree what the tree cannot do (a battery event for a tree without a
    /// battery branch); the message names the scenario's key, the caller
    /// the scenario's file.
    #[error("{0}")]
    Scenario(String),
}

impl Robot {
    /// Robot `index` of a scenario, running the tree of `forest` whose ID
    /// is the robot's id if there is one, else the main tree.
    pub fn new(scenario: &Scenario, index: usize, forest: &Forest) -> Result<Robot, SetupError> {
        Robot::with_template(scenario, index, forest, None)
    }

    /// Like [`Robot::new`], the navigation model renamed from `template`
    /// (see [`navigation_template`]) instead of compiled again: every robot
    /// of a team has the same model up to the names of its factors.
    pub fn with_template(
        scenario: &Scenario,
        index: usize,
        forest: &Forest,
        template: Option<&NavigationModel>,
    ) -> Result<Robot, SetupError> {
        Robot::with(scenario, index, forest, &Extensions::default(), template)
    }

    /// Like [`Robot::with_template`], with the user's leaves, predicates
    /// and task models (`ext`) beside the built-in ones.
    pub fn with(
        scenario: &Scenario,
        index: usize,
        forest: &Forest,
        ext: &Extensions,
        template: Option<&NavigationModel>,
    ) -> Result<Robot, SetupError> {
        let Some(me) = scenario.robots.get(index) else {
            return Err(SetupError::Scenario(format!("robots: there is no robot {index}")));
        };
        let mut world_index: Vec<usize> = (0..scenario.robots.len()).filter(|&j| j != index).collect();
        world_index.sort_by(|&a, &b| scenario.robots[a].id.cmp(&scenario.robots[b].id));
        world_index.insert(0, index);
        let order: Vec<String> = world_index.iter().map(|&j| scenario.robots[j].id.clone()).collect();
        let sensors = scenario.sensors;
        // a team larger than `interact` reasons locally (local.rs): the
        // model's factors are slots f0, f1, ... renamed at each tick
        let slots = order.len().min(scenario.interact.max(1));
        let local_model = slots < order.len();
        let (model, base_c, manip, likelihoods, assigned, plan, distances) = match scenario.task {
            TaskKind::Navigation => {
                let built = match template.filter(|t| t.model.factor_count() == slots) {
                    Some(t) => t.clone(),
                    None => navigation_model(scenario, slots)?,
                };
                let model = if local_model {
                    built.model
                } else {
                    let mut names: Vec<String> = order.iter().map(|r| format!("pos_{r}")).collect();
                    names.extend(order[1..].iter().map(|p| format!("result_{}_{p}", order[0])));
                    built.model.renamed(order.clone(), names).map_err(SetupError::Model)?
                };
                let assigned = world_index.iter().map(|&j| built.assigned.get(j).copied().flatten()).collect();
                // the team's plan in this robot's factor order
                let plan = (built.plan.len() == scenario.robots.len())
                    .then(|| team_plan::TeamPlan::new(world_index.iter().map(|&j| built.plan[j].clone()).collect()));
                (Arc::new(model), built.c, None, built.sensors, assigned, plan, built.distances)
            }
            TaskKind::Manipulation { rendezvous } => {
                let m = manipulation(scenario, index, rendezvous)?;
                let sensors = Arc::new([
                    position_likelihood(&scenario.map, sensors.own),
                    position_likelihood(&scenario.map, sensors.peer),
                ]);
                (m.model.clone(), Arc::default(), Some(m), sensors, Vec::new(), None, Arc::default())
            }
        };
        let filters = world_index.iter().map(|&j| Filter::at(scenario.map.cells(), scenario.robots[j].start)).collect();
        let own_tree = forest.tree_ids().contains(&me.id.as_str()).then_some(me.id.as_str());
        let mut reg = registry();
        ext.register(&mut reg);
        let tree = forest.instantiate(&reg, own_tree).map_err(SetupError::Tree)?;
        let mut tasks: Vec<&str> = match &manip {
            Some(m) => m.task_names().to_vec(),
            None => vec![navigate::TASK],
        };
        tasks.extend(ext.task_names());
        check_tree(&tree, scenario, index, &tasks)?;
        let waypoint_prefs = world_index.iter().map(|&j| scenario.robots[j].waypoints.clone()).collect();
        let starts: Vec<usize> = world_index.iter().map(|&j| scenario.robots[j].start).collect();
        let local = local::nearest(&scenario.map, &starts, slots);
        let env = RobotEnv {
            id: me.id.clone(),
            pending: vec![Known::Move(Move::Wait); order.len()],
            alive: order[1..].iter().cloned().collect(),
            order,
            world_index,
            base_map: scenario.map.clone(),
            map: scenario.map.clone(),
            goals: scenario.goals.clone(),
            model,
            base_c,
            manip,
            current_task: String::new(),
            walking: None,
            ticking: Default::default(),
            moved: Default::default(),
            plans: std::cell::RefCell::new(navigate::PlanCache::with(distances)),
            stillness: Default::default(),
            likelihoods,
            local,
            local_model,
            assigned,
            team_plan: plan,
            settings: Settings {
                k: scenario.k,
                max_delay: scenario.max_delay,
                together: scenario.arrival != crate::scenario::navigation::Arrival::Any,
                horizon: scenario.horizon,
                interact: slots,
                gamma: scenario.gamma,
                efe: scenario.efe,
            },
            filters,
            obs: None,
            now_ms: 0,
            intentions: BTreeMap::new(),
            explained: Vec::new(),
            stopped: BTreeSet::new(),
            missing_plans: BTreeSet::new(),
            power: Power {
                capacity: me.battery.capacity,
                low: me.battery.low,
                level: me.battery.level,
                charger: me.charger,
                charging: false,
            },
            chargers: scenario.robots.iter().filter_map(|r| Some((r.id.clone(), r.charger?))).collect(),
            away: BTreeSet::new(),
            made_way: None,
            made_way_before: None,
            waypoint_prefs,
            claim: None,
            proposal: None,
            swap_distances: Default::default(),
            still: vec![0; scenario.robots.len()],
            out_action: None,
            out_intention: None,
            own_plan: None,
            traces: Vec::new(),
            ext: ext.clone(),
            build_errors: Default::default(),
            user_modalities: Default::default(),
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
        env.map = env.base_map.clone();
        for &c in &obs.obstacles {
            env.map.set_blocked(c, true);
        }
        // the filters move on the map without the event obstacles: an
        // obstacle can appear under a robot, which then still stands there
        for (k, seen) in cells_seen(&obs, &env.world_index).into_iter().enumerate() {
            let before = env.filters[k].best();
            let succeeds = env.move_succeeds();
            env.filters[k] = env.filters[k].track_with(&env.base_map, env.sensor(k), env.pending[k], seen, succeeds);
            env.still[k] = if env.filters[k].best() == before { env.still[k].saturating_add(1) } else { 0 };
            // until told otherwise: this robot stays, a stopped peer stays,
            // any other peer's move is unknown
            env.pending[k] =
                if k == 0 || env.stopped.contains(&env.order[k]) { Known::Move(Move::Wait) } else { Known::Unknown };
        }
        env.power.level = obs.battery;
        env.obs = Some(obs);
        env.local = local::nearest(&env.map, &env.estimates(), env.settings.interact);
        // a step has passed: every plan is a step older; what was in force
        // during that step explains this observation
        // (the first step of each is the move the belief update needs)
        env.explained = env.intentions.values().map(|(i, age)| (i.clone(), *age)).collect();
        for (_, age) in env.intentions.values_mut() {
            *age += 1;
        }
        if let Some((_, age)) = env.own_plan.as_mut() {
            *age += 1;
        }
    }

    /// Starts the position filters over from an observation, for a robot
    /// that joins a run under way (a daemon restarted mid-run): with no
    /// idea where anyone is, each belief is the sensor's likelihood of what
    /// it reported (a uniform prior times A, section 5.1). Call it before
    /// [`Robot::handle_observation`] with the same observation.
    pub fn resync(&mut self, obs: &Observation) {
        let env = &mut self.env;
        for (k, seen) in cells_seen(obs, &env.world_index).into_iter().enumerate() {
            let Some(o) = seen.filter(|&o| o < env.base_map.cells()) else { continue };
            let a = env.sensor(k);
            let mut b: Vec<f64> = (0..env.base_map.cells()).map(|s| a.at(o, s)).collect();
            let z: f64 = b.iter().sum();
            if z > 0.0 {
                b.iter_mut().for_each(|x| *x /= z);
                env.filters[k] = Filter::new(&b);
            }
            env.pending[k] = Known::Move(Move::Wait);
        }
    }

    /// Its belief of each robot's cell (factor order), the `top` most
    /// probable cells first.
    pub fn beliefs(&self, top: usize) -> Vec<(String, Vec<(usize, f64)>)> {
        self.env
            .order
            .iter()
            .zip(&self.env.filters)
            .map(|(id, b)| {
                let mut cells: Vec<(usize, f64)> = b.held().to_vec();
                cells.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
                cells.truncate(top);
                (id.clone(), cells)
            })
            .collect()
    }

    /// Every node of its tree, depth first: its type and name, and what it
    /// returned last.
    pub fn nodes(&self) -> Vec<(String, Status)> {
        (0..self.tree.len())
            .map(|id| {
                let n = self.tree.node(id);
                let label = if n.name.is_empty() || n.name == n.type_id {
                    n.type_id.to_string()
                } else {
                    format!("{} \"{}\"", n.type_id, n.name)
                };
                (label, n.status)
            })
            .collect()
    }

    /// A peer's announced policy; its first step is the move it makes now.
    /// Kept as given: robots of one process may share one (the swarm's
    /// `Decoded`).
    pub fn handle_intention(&mut self, intention: impl Into<Arc<Intention>>) {
        let intention: Arc<Intention> = intention.into();
        let env = &mut self.env;
        if let Some(k) = env.slot(&intention.robot) {
            if k > 0 {
                let first = intention
                    .factors
                    .iter()
                    .position(|f| *f == intention.robot)
                    .and_then(|f| intention.steps.first().and_then(|s| s.get(f)))
                    .and_then(|a| Move::from_name(a));
                if let Some(m) = first {
                    env.pending[k] = Known::Move(m);
                }
                if let Some(g) = intention.assigned {
                    env.hear_assigned(k, g);
                }
                env.intentions.insert(intention.robot.clone(), (intention, 0));
            }
        }
    }

    /// The peers whose plans of this step it must hear before it ticks
    /// (the driver waits for them): the peers that tick before it at this
    /// step (leaders, Algorithm 1 line 32 on both sides: by id, or in a
    /// team with a plan by the plan's order, `RobotEnv::leads`) that are in its
    /// joint policy space now (local.rs; the whole team in a team of at
    /// most `[planner] interact`) or may be within [`local::MEET`] moves of
    /// it. The others' plans of the last step do (aged by a step), so that
    /// robots far apart tick at the same time. Ask after
    /// [`Robot::handle_observation`].
    pub fn awaited(&self) -> Vec<String> {
        let env = &self.env;
        // unsure of its own place (no cell it may be on): every leader is near
        let mine = env.plausible_places();
        let near = (!mine.is_empty()).then(|| local::near_cells(&env.base_map, &mine));
        (1..env.order.len())
            .filter(|&k| env.leads(k))
            .filter(|&k| {
                env.local.contains(&k)
                    || near.as_ref().is_none_or(|d| local::within_meet(d, &env.filters[k].cells_from(env::PLAUSIBLE)))
            })
            .map(|k| env.order[k].clone())
            .collect()
    }

    /// A peer has stopped (its tree is done): it announces nothing more and
    /// stays where it is.
    pub fn handle_peer_stopped(&mut self, robot: &str) {
        self.env.intentions.remove(robot);
        self.env.stopped.insert(robot.to_string());
        if let Some(k) = self.env.slot(robot) {
            self.env.pending[k] = Known::Move(Move::Wait);
        }
    }

    /// A leading peer announced a plan for this step that did not arrive
    /// (lost, or too late): at this tick it may go anywhere next to it, so
    /// the moves into its reach are refused (Algorithm 1 line 32 without
    /// the leader's intention). Cleared by the tick.
    pub fn handle_plan_missing(&mut self, robot: &str) {
        if self.env.is_peer(robot) {
            self.env.missing_plans.insert(robot.to_string());
        }
    }

    /// A peer that had stopped runs again (its daemon restarted): it moves
    /// and announces again.
    pub fn handle_peer_resumed(&mut self, robot: &str) {
        self.env.stopped.remove(robot);
    }

    /// The peers connected and in the team now (countConnectedRobot): the
    /// intentions of the others are dropped (they are not acting on them).
    pub fn handle_alive(&mut self, peers: &[String]) {
        let env = &mut self.env;
        // (told every tick, mostly the same peers in id order: no new set
        // then)
        if !peers.iter().eq(env.alive.iter()) {
            env.alive = peers.iter().filter(|p| env.is_peer(p)).cloned().collect();
        }
        let alive = &env.alive;
        env.intentions.retain(|id, _| alive.contains(id));
    }

    /// The peers away charging now (out of the team, not in
    /// [`Robot::handle_alive`]'s set): a robot waiting on one's way to its
    /// charger steps off it, or along it ahead of the peer where it cannot
    /// step off (`RobotEnv::make_way`).
    pub fn handle_away(&mut self, peers: &[String]) {
        self.env.away = peers.iter().filter(|p| self.env.is_peer(p)).cloned().collect();
    }

    /// Whether it is in the team: false while it is away charging (the
    /// paper's disconnection), so that its peers wait.
    pub fn is_engaged(&self) -> bool {
        !self.env.power.charging
    }

    /// Its battery level, as last observed.
    pub fn battery(&self) -> f64 {
        self.env.power.level
    }

    /// Ticks the tree once at `now_ms`; in a large team it first swaps
    /// goals with a waiting peer in its way if it should (swap.rs).
    pub fn tick(&mut self, now_ms: u64) -> Status {
        if self.done {
            return Status::Success;
        }
        self.env.now_ms = now_ms;
        self.env.propose_swap();
        self.env.made_way_before = self.env.made_way.take();
        self.env.ticking.set(true);
        self.env.moved.replace(None);
        let s = self.tree.tick_exactly_once(now_ms, &mut self.env);
        self.env.ticking.set(false);
        self.env.moved.replace(None);
        self.env.missing_plans.clear();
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
        let mut log: Vec<String> = std::mem::take(&mut *self.env.build_errors.borrow_mut());
        log.extend(self.tree.take_log().into_iter().map(|l| l.message));
        log
    }
}

/// `Robot` moves between threads (a compile-time check).
const _: () = {
    const fn send<T: Send>() {}
    send::<Robot>();
};
