//! Two robots with IIBT trees in a closed loop with the world (the paper's
//! section 5.1 set-up, 100 world seeds): each tick a robot estimates where
//! both robots are, rebuilds its joint candidates from there, decides by
//! Algorithm 1 and moves. Every run must end with both robots on different
//! goals, both trees in pi_stop, and no violation.
//!
//! What makes a team out of two deciders (found the hard way; the simulator
//! and the daemons should do the same):
//! - positions from a Bayes filter over cells (the executed or last move,
//!   some mass for a rejected move, the sensor's likelihood), not from the
//!   raw observation: one wrong reading of its own cell sent a robot into
//!   its peer;
//! - candidates that arrive early (the k shortest paths padded with
//!   waits), and joint candidates with a vertex or edge clash left out;
//! - the follower keeps only the candidates in which the leader (the first
//!   id) does what it announced (`follow_leader`), and the leader's peer is
//!   predicted with the move it made;
//! - pi_stop is offered only once both stand on different goals; a robot
//!   in pi_stop announces nothing more.

use std::collections::BTreeMap;
use std::rc::Rc;

use iibt::bt::{Forest, Registry, Status, Tree};
use iibt::infer::{Efe, Model};
use iibt::node::{self, DecisionTrace, IibtEnv, Intention, TaskModel};
use iibt::plan::{candidates, shortest_path};
use iibt::scenario::navigation::{clash_free_joint_policies, joint_policies, position_likelihood, Navigation};
use iibt::world::{Action, Battery, Grid, Move, Observation, Robot, Sensors, World};

struct NavEnv {
    id: String,
    grid: Grid,
    goals: Vec<usize>,
    model: Rc<Model>,
    c: Vec<Vec<f64>>,
    obs: Option<Observation>,
    peer_intention: Option<Intention>,
    intention: Option<Intention>,
    moved: Option<Move>,
    traces: Vec<DecisionTrace>,
    /// Where this robot and its peer most likely are (the filters' MAP).
    estimate: Option<(usize, usize)>,
    peer_belief: Option<Vec<f64>>,
    own_belief: Option<Vec<f64>>,
}

/// A Bayes filter over a robot's cell: the belief moved by the robot's last
/// move, then weighed by the sensor's likelihood of the observation.
fn track(grid: &Grid, belief: &[f64], mv: Option<Move>, observed: usize, accuracy: f64) -> Vec<f64> {
    let a = position_likelihood(grid, accuracy);
    // a move may be rejected by the world (a conflict): keep some mass
    // where the robot was
    let mut prior = vec![0.0; grid.cells()];
    for (s, &p) in belief.iter().enumerate() {
        let to = mv.and_then(|m| grid.step(s, m)).filter(|&q| grid.is_free(q)).unwrap_or(s);
        prior[to] += 0.9 * p;
        prior[s] += 0.1 * p;
    }
    let mut post: Vec<f64> = prior.iter().enumerate().map(|(s, &p)| p * a.at(observed, s)).collect();
    let z: f64 = post.iter().sum();
    if z <= 0.0 {
        // the observation contradicts the prediction: start from it
        post = (0..grid.cells()).map(|s| a.at(observed, s)).collect();
        let z: f64 = post.iter().sum();
        post.iter_mut().for_each(|x| *x /= z);
    } else {
        post.iter_mut().for_each(|x| *x /= z);
    }
    post
}

fn argmax(p: &[f64]) -> usize {
    (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b })
}

impl IibtEnv for NavEnv {
    fn robot(&self) -> String {
        self.id.clone()
    }
    fn task(&self, _: &str) -> Option<Rc<TaskModel>> {
        let obs = self.obs.as_ref()?;
        let (own, peer) = self.estimate.unwrap_or((obs.own, obs.peers[0].1));
        let dist =
            |p: usize| self.goals.iter().filter_map(|&g| shortest_path(&self.grid, p, g)).map(|q| q.len() - 1).max();
        let horizon = dist(own).max(dist(peer)).unwrap_or(1).max(1);
        let per_robot = vec![
            candidates(&self.grid, own, &self.goals, 2, 0, horizon, &[]),
            candidates(&self.grid, peer, &self.goals, 2, 0, horizon, &[]),
        ];
        // joint candidates in which the two robots would collide are left
        // out, unless all of them would be (the estimates disagree with the
        // world): deciding on a clash beats deciding nothing
        let mut policies = clash_free_joint_policies(&per_robot);
        if policies.is_empty() {
            policies = joint_policies(&per_robot);
        }
        let n = policies.len();
        Some(Rc::new(TaskModel {
            model: self.model.clone(),
            own_factor: 0,
            c: self.c.clone(),
            policies,
            prec: vec![],
            predicates: vec![],
            rules: vec![],
            // pi_stop, (wait, wait), is a candidate outcome only once both
            // stand on different goals (its precondition IsArrived(goal))
            stop: (self.goals.contains(&own) && self.goals.contains(&peer) && own != peer).then_some(n - 1),
            stop_prec: vec![],
            wait: n - 1,
            unknown_action: vec![None, Some(iibt::scenario::navigation::ANY_MOVE)],
            intention_prior: 1.0,
            follow_leader: true,
            e: vec![],
            gamma: 4.0,
            efe: Efe::Standard,
        }))
    }
    fn now_ms(&mut self) -> u64 {
        self.obs.as_ref().map_or(0, |o| o.step * 100)
    }
    fn observe(&mut self, _: &str) -> Vec<Option<usize>> {
        let o = self.obs.as_ref().expect("observed before ticking");
        vec![Some(o.own), Some(o.peers[0].1), None]
    }
    fn predicate(&mut self, _: &str) -> Option<bool> {
        None
    }
    fn peer_intentions(&mut self) -> Vec<Intention> {
        self.peer_intention.iter().cloned().collect()
    }
    fn connected_peers(&mut self) -> usize {
        1
    }
    fn team_size(&self) -> usize {
        2
    }
    fn execute(&mut self, action: &str, policy: &Intention) {
        self.moved = Move::from_name(action);
        self.intention = Some(policy.clone());
    }
    fn trace(&mut self, d: DecisionTrace) {
        self.traces.push(d);
    }
}

fn robot(id: &str, at: usize) -> Robot {
    Robot {
        id: id.into(),
        at,
        battery: Battery { capacity: 100.0, level: 100.0, drain_per_move: 1.0, low: 10.0, charge_per_step: 10.0 },
        charger: None,
        holding: None,
        waypoints: vec![],
    }
}

/// One run; the steps it took, or what went wrong.
fn run(seed: u64) -> Result<u64, String> {
    let grid = Grid::empty(7, 7);
    let goals = vec![24, 26];
    let sensors = Sensors { own: 0.9952, peer: 0.904 };
    let ids = ["r1", "r2"];
    let starts = [28, 2];
    let mut world = World::new(grid.clone(), vec![robot("r1", 28), robot("r2", 2)], vec![], vec![], sensors, seed);
    let mut registry: Registry<NavEnv> = Registry::with_builtins();
    node::register(&mut registry);
    let xml = r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><IIBT task="navigate"/></BehaviorTree></root>"#;
    let mut none = |p: &str, _: &str| Err(format!("no {p}"));
    let forest = Forest::parse(xml, "nav.xml", &mut none).unwrap();
    let mut robots: Vec<(Tree<NavEnv>, NavEnv)> = (0..2)
        .map(|i| {
            let nav = Navigation {
                grid: &grid,
                robots: vec![ids[i].to_string(), ids[1 - i].to_string()],
                goals: goals.clone(),
                obstacles: vec![],
                waypoints: vec![],
                sensors,
            };
            let built = nav.build().unwrap();
            let env = NavEnv {
                id: ids[i].into(),
                grid: grid.clone(),
                goals: goals.clone(),
                model: Rc::new(built.model),
                c: built.c,
                obs: None,
                peer_intention: None,
                intention: None,
                moved: None,
                traces: vec![],
                estimate: None,
                peer_belief: None,
                own_belief: None,
            };
            (forest.instantiate(&registry, None).unwrap(), env)
        })
        .collect();
    let mut obs: Vec<Observation> = (0..2).map(|i| world.observe(i)).collect();
    let mut done = [false; 2];
    let mut moves_made: [Option<Move>; 2] = [None, None];
    let mut paths: BTreeMap<&str, Vec<usize>> = ids.iter().zip(starts).map(|(&id, s)| (id, vec![s])).collect();
    for step in 0..20 {
        // robots tick in id order and the bus delivers at once: r2 sees the
        // intention r1 announced this step, r1 the one r2 announced last step
        let mut actions = Vec::new();
        let last_moves = moves_made;
        for i in 0..2 {
            let peer_intention = robots[1 - i].1.intention.clone();
            let (tree, env) = &mut robots[i];
            let o = obs[i].clone();
            // the own sensor (0.9952) is trusted; the peer (0.904) is
            // filtered with the move it made in the last step
            let start = env.peer_belief.clone().unwrap_or_else(|| {
                let mut b = vec![0.0; env.grid.cells()];
                b[starts[1 - i]] = 1.0;
                b
            });
            let belief = track(&env.grid, &start, last_moves[1 - i], o.peers[0].1, sensors.peer);
            let own_start = env.own_belief.clone().unwrap_or_else(|| {
                let mut b = vec![0.0; env.grid.cells()];
                b[starts[i]] = 1.0;
                b
            });
            let own_belief = track(&env.grid, &own_start, last_moves[i], o.own, sensors.own);
            env.estimate = Some((argmax(&own_belief), argmax(&belief)));
            env.peer_belief = Some(belief);
            env.own_belief = Some(own_belief);
            env.obs = Some(o);
            env.peer_intention = peer_intention;
            env.moved = None;
            if !done[i] {
                let s = tree.tick_exactly_once(step * 100, env);
                let log = tree.take_log();
                if !log.is_empty() {
                    return Err(format!("step {step}: {:?}", log.iter().map(|l| &l.message).collect::<Vec<_>>()));
                }
                done[i] = s == Status::Success;
                if done[i] {
                    // a robot in pi_stop announces nothing more: it stays
                    env.intention = None;
                }
            }
            actions.push(env.moved.map(Action::Move));
        }
        if done.iter().all(|&d| d) {
            break;
        }
        moves_made = [0, 1].map(|i| match actions[i] {
            Some(Action::Move(m)) => Some(m),
            _ => None,
        });
        let (o, _) = world.step(&actions);
        obs = o;
        for (i, r) in world.robots().iter().enumerate() {
            paths.get_mut(ids[i]).unwrap().push(r.at);
        }
    }
    let ends: Vec<usize> = world.robots().iter().map(|r| r.at).collect();
    if world.violations() > 0 {
        return Err(format!("{} violations: {paths:?}", world.violations()));
    }
    if !done.iter().all(|&d| d) {
        return Err(format!("not both in pi_stop ({done:?}): {paths:?}"));
    }
    if !(goals.contains(&ends[0]) && goals.contains(&ends[1]) && ends[0] != ends[1]) {
        return Err(format!("not on different goals: {ends:?}"));
    }
    Ok(world.steps())
}

#[test]
fn two_robots_reach_different_goals_without_conflicts() {
    let mut failures = Vec::new();
    let mut steps = Vec::new();
    for seed in 0..100 {
        match run(seed) {
            Ok(s) => steps.push(s),
            Err(e) => failures.push(format!("seed {seed}: {e}")),
        }
    }
    println!("{} of 100 succeed, steps {:?}", steps.len(), steps);
    assert!(failures.is_empty(), "{failures:#?}");
}
