//! Every branch of Algorithm 1, with a scripted environment: fake peers,
//! a fake clock, scripted observations. The task is the paper's
//! manipulation decision (section 6.2).

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;

use iibt::bt::{Category, FnLeaf, Forest, LeafCtx, Registry, Status, Tree};
use iibt::infer::{ModelFile, Normalize, Policy};
use iibt::node::{self, Amount, DecisionTrace, IibtEnv, Intention, Literal, Outcome, Predicate, Rule, TaskModel};

const LOC: usize = 0;
const HOLD: usize = 1;
const FREE: usize = 3;

#[derive(Default)]
struct Scripted {
    me: String,
    tasks: HashMap<String, Arc<TaskModel>>,
    clock: u64,
    clock_step: u64,
    observations: VecDeque<Vec<Option<usize>>>,
    peers: Vec<Intention>,
    connected: usize,
    executed: Vec<String>,
    traces: Vec<DecisionTrace>,
    battery_ok: bool,
}

impl IibtEnv for Scripted {
    fn robot(&self) -> String {
        if self.me.is_empty() {
            "r1".into()
        } else {
            self.me.clone()
        }
    }
    fn task(&self, name: &str) -> Option<Arc<TaskModel>> {
        self.tasks.get(name).cloned()
    }
    fn now_ms(&mut self) -> u64 {
        self.clock += self.clock_step;
        self.clock
    }
    fn observe(&mut self, _task: &str) -> Vec<Option<usize>> {
        self.observations.pop_front().unwrap_or(vec![None, None])
    }
    fn predicate(&mut self, name: &str) -> Option<bool> {
        (name == "BatteryOk").then_some(self.battery_ok)
    }
    fn peer_intentions(&mut self) -> Vec<Intention> {
        self.peers.clone()
    }
    fn connected_peers(&mut self) -> usize {
        self.connected
    }
    fn team_size(&self) -> usize {
        2
    }
    fn execute(&mut self, action: &str, policy: &Intention) {
        assert_eq!(policy.robot, self.robot());
        self.executed.push(action.to_string());
    }
    fn trace(&mut self, decision: DecisionTrace) {
        self.traces.push(decision);
    }
}

fn lit(s: &str) -> Literal {
    Literal::parse(s)
}

/// The manipulation task: R1's actions need IsReached / !IsHolding as the
/// paper's "Action specifications" table says; f_L raises the outcome that
/// makes a precondition true by max(C) + 1.
fn manipulation(policies: &[usize]) -> TaskModel {
    let file =
        ModelFile::parse(include_str!("../../scenarios/models/manipulation-stage1.json"), Normalize::Reject).unwrap();
    let all = file.inputs.policies.clone();
    let r1 = |p: &[&str]| p.iter().map(|s| lit(s)).collect::<Vec<_>>();
    TaskModel {
        own_factor: 0,
        c: vec![vec![0.0, 1.0, 0.0, 0.0], vec![0.0, 0.0, 0.0, 1.0]],
        policies: policies.iter().map(|&k| all[k].clone()).collect(),
        prec: vec![
            vec![
                r1(&["!IsReached", "BatteryOk"]),
                r1(&["IsReached", "!IsHolding"]),
                r1(&["IsReached", "IsHolding"]),
                vec![],
            ],
            vec![vec![], vec![], vec![], vec![]],
        ],
        predicates: vec![
            ("IsReached".into(), Predicate::Belief { factor: 0, states: vec![LOC], threshold: 0.5 }),
            ("IsHolding".into(), Predicate::Belief { factor: 0, states: vec![HOLD], threshold: 0.5 }),
            ("BatteryOk".into(), Predicate::External),
        ],
        rules: vec![
            Rule { literal: lit("IsReached"), modality: 0, outcome: LOC, amount: Amount::AboveMax },
            Rule { literal: lit("IsHolding"), modality: 0, outcome: HOLD, amount: Amount::AboveMax },
        ],
        stop: None,
        stop_prec: vec![],
        wait: policies.iter().position(|&k| k == 15).unwrap_or(0),
        unknown_action: vec![],
        intention_prior: 1.0,
        follow_leader: false,
        prune: false,
        underway: None,
        fresh_after_halt: false,
        e: vec![],
        gamma: 1.06,
        efe: file.inputs.efe,
        model: Arc::new(file.model),
    }
}

fn env_with(task: TaskModel) -> Scripted {
    task.check().unwrap();
    Scripted {
        tasks: HashMap::from([("manip".to_string(), Arc::new(task))]),
        connected: 1,
        battery_ok: true,
        ..Scripted::default()
    }
}

fn tree(xml_body: &str) -> Tree<Scripted> {
    let mut reg = Registry::with_builtins();
    node::register(&mut reg);
    reg.register("BatteryEnough", Category::Condition, vec![], "battery above threshold", || {
        Box::new(FnLeaf(
            |ctx: &mut LeafCtx<'_, Scripted>| if ctx.env().battery_ok { Status::Success } else { Status::Failure },
        ))
    });
    reg.register("MoveToCharger", Category::Action, vec![], "go and charge", || {
        Box::new(FnLeaf(|ctx: &mut LeafCtx<'_, Scripted>| {
            ctx.env().executed.push("charge".into());
            Status::Running
        }))
    });
    let xml = format!("<root BTCPP_format=\"4\"><BehaviorTree ID=\"Main\">{xml_body}</BehaviorTree></root>");
    let mut none = |p: &str, _: &str| Err(format!("no {p}"));
    Forest::parse(&xml, "t.xml", &mut none).unwrap().instantiate(&reg, None).unwrap()
}

fn all16() -> Vec<usize> {
    (0..16).collect()
}

#[test]
fn precondition_loop_adds_l_then_rolls_it_back() {
    let mut env = env_with(manipulation(&all16()));
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(LOC), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    // tick 1: pick is preferred but needs IsReached: f_L adds max(C)+1 = 2 at loc
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Running);
    let d = &env.traces[0];
    assert_eq!(d.rounds, 1);
    assert_eq!(d.l[0].to_dense(), vec![2.0, 0.0, 0.0, 0.0]);
    assert_eq!(d.c[0].to_dense(), vec![2.0, 1.0, 0.0, 0.0]);
    assert_eq!(d.chosen, "pi3", "paper: pi3 = (moveTo, idle)");
    assert!((d.q[3] - 0.255).abs() < 0.005, "paper: 0.255, got {}", d.q[3]);
    assert_eq!(d.outcome, Outcome::Execute);
    assert_eq!(env.executed, ["moveTo"]);
    // tick 2: at loc, C is the baseline again (rolled back): pick
    assert_eq!(t.tick_exactly_once(100, &mut env), Status::Running);
    let d = &env.traces[1];
    assert_eq!(d.rounds, 0);
    assert_eq!(d.c[0].to_dense(), vec![0.0, 1.0, 0.0, 0.0], "C -= L after the execution");
    assert_eq!(d.chosen, "pi7", "paper: pi7 = (pick, idle)");
    assert!((d.q[7] - 0.205).abs() < 0.005, "paper: 0.205, got {}", d.q[7]);
    assert!(d.holds.contains(&"IsReached".to_string()));
    assert_eq!(env.executed, ["moveTo", "pick"]);
}

#[test]
fn waits_while_a_peer_is_missing() {
    let mut env = env_with(manipulation(&all16()));
    env.connected = 0;
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Running);
    assert_eq!(env.executed, ["idle"], "pi_wait's own action");
    assert_eq!(env.traces[0].outcome, Outcome::Wait);
    assert_eq!(env.traces[0].chosen, "pi3", "the decision is made, not executed");
}

#[test]
fn times_out_when_no_rule_can_meet_a_precondition() {
    // moveTo also needs BatteryOk, which no f_L rule can bring about
    let mut env = env_with(manipulation(&all16()));
    env.battery_ok = false;
    env.clock_step = 10;
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip" timeout_ms="25"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Failure);
    let d = env.traces.last().unwrap();
    assert_eq!(d.outcome, Outcome::Timeout);
    assert!(d.rounds >= 2);
    assert!(env.executed.is_empty());
}

#[test]
fn stops_when_pi_stop_is_chosen() {
    let mut task = manipulation(&all16());
    task.stop = Some(15); // (idle, idle)
    task.c = vec![vec![0.0, 0.0, 0.0, 1.0], vec![0.0, 0.0, 0.0, 1.0]]; // both prefer free
    let mut env = env_with(task);
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Success);
    assert_eq!(env.traces[0].outcome, Outcome::Stop);
    assert!(env.executed.is_empty());
}

#[test]
fn termination_guard_promotes_to_stop() {
    let mut task = manipulation(&all16());
    task.stop = Some(15);
    task.stop_prec = vec![7]; // once (pick, idle) is executed the task is done
    let mut env = env_with(task);
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(LOC), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Running);
    assert_eq!(t.tick_exactly_once(100, &mut env), Status::Running);
    assert_eq!(env.executed, ["moveTo", "pick"]);
    assert_eq!(t.tick_exactly_once(200, &mut env), Status::Success, "promoted on the previous tick");
    assert_eq!(env.traces[2].outcome, Outcome::Stop);
}

#[test]
fn peer_intentions_enter_the_candidate_set() {
    // the task offers only (moveTo, idle) and (idle, idle); the peer announces (pick, idle)
    let mut env = env_with(manipulation(&[3, 15]));
    env.peers =
        // r2 orders its joint model with itself first: (r2 idle, r1 pick) is (pick, idle) here
        vec![Intention {
            robot: "r2".into(),
            policy: "pi13".into(),
            factors: vec!["r2".into(), "r1".into()],
            steps: vec![vec!["idle".into(), "pick".into()]],
            parts: vec![],
            assigned: None,
        }];
    env.observations =
        VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(LOC), Some(FREE)], vec![Some(LOC), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Running);
    assert_eq!(env.traces[0].candidates, ["pi3", "pi15", "r2:pi13"]);
    assert_eq!(env.traces[0].chosen, "pi3", "R1 is not at the goal yet: the peer's pick fails its precondition");
    assert_eq!(t.tick_exactly_once(100, &mut env), Status::Running);
    assert_eq!(env.traces[1].chosen, "r2:pi13");
    assert_eq!(env.executed, ["moveTo", "pick"]);
    // an intention this model cannot express is ignored
    env.peers = vec![Intention {
        robot: "r2".into(),
        policy: "x".into(),
        factors: vec!["r1".into(), "r2".into()],
        steps: vec![vec!["fly".into(), "idle".into()]],
        parts: vec![],
        assigned: None,
    }];
    t.tick_exactly_once(200, &mut env);
    assert_eq!(env.traces[2].candidates, ["pi3", "pi15"]);
}

#[test]
fn fallback_runs_the_charger_branch_on_low_battery() {
    let mut env = env_with(manipulation(&all16()));
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)]]);
    let mut t = tree(
        r#"<ReactiveFallback>
             <ReactiveSequence><BatteryEnough/><IIBT task="manip"/></ReactiveSequence>
             <MoveToCharger/>
           </ReactiveFallback>"#,
    );
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Running);
    assert_eq!(env.executed, ["moveTo"]);
    env.battery_ok = false;
    assert_eq!(t.tick_exactly_once(100, &mut env), Status::Running);
    assert_eq!(env.executed, ["moveTo", "charge"]);
}

#[test]
fn bad_task_names_and_observations_fail_with_a_reason() {
    let mut env = env_with(manipulation(&all16()));
    let mut t = tree(r#"<IIBT task="nope"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Failure);
    assert!(t.take_log()[0].message.contains("no task model named \"nope\""));
    env.observations = VecDeque::from([vec![Some(9), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Failure);
    assert!(t.take_log()[0].message.contains("observation"));
}

#[test]
fn followers_lean_to_a_leaders_intention() {
    // r0 sorts before r1, so r1 follows: r0 announced (idle, idle) in r1's
    // frame; at loc, r1 would pick (pi7), but with intention_prior 50 the
    // leader's plan wins; with 1 (the paper's plain union) it does not
    let leader = Intention {
        robot: "r0".into(),
        policy: "hold".into(),
        factors: vec!["r1".into(), "r2".into()],
        steps: vec![vec!["idle".into(), "idle".into()]],
        parts: vec![],
        assigned: None,
    };
    for (prior, expect) in [(1.0, "pi7"), (50.0, "pi15")] {
        let mut task = manipulation(&all16());
        task.intention_prior = prior;
        let mut env = env_with(task);
        env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(LOC), Some(FREE)]]);
        let mut t = tree(r#"<IIBT task="manip"/>"#);
        t.tick_exactly_once(0, &mut env);
        env.peers = vec![leader.clone()];
        t.tick_exactly_once(100, &mut env);
        assert_eq!(env.traces[1].chosen, expect, "intention_prior {prior}");
    }
}

#[test]
fn a_follower_keeps_the_candidates_where_the_leader_does_what_it_announced() {
    // r2 decides; r1 (the leader by id) announced it moves. With
    // follow_leader only joint policies with r1 moving remain.
    let mut task = manipulation(&all16());
    task.follow_leader = true;
    let mut env = env_with(task);
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)]]);
    env.peers = vec![Intention {
        robot: "r0".into(),
        policy: "go".into(),
        factors: vec!["r0".into()],
        steps: vec![vec!["moveTo".into()]],
        parts: vec![],
        assigned: None,
    }];
    // "r0" names no factor of this model: nothing is filtered
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    t.tick_exactly_once(0, &mut env);
    assert_eq!(env.traces[0].candidates.len(), 16);
    // r1 is the robot of this env, so build a task where r2 decides:
    // factors (r1, r2) with own_factor 1 and the leader r1 announcing pick
    let mut task = manipulation(&all16());
    task.follow_leader = true;
    task.own_factor = 1;
    let mut env = env_with(task);
    env.me = "r2".into();
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)]]);
    env.peers = vec![Intention {
        robot: "r1".into(),
        policy: "pick".into(),
        factors: vec!["r1".into(), "r2".into()],
        steps: vec![vec!["moveTo".into(), "idle".into()]],
        parts: vec![],
        assigned: None,
    }];
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    t.tick_exactly_once(0, &mut env);
    let d = &env.traces[0];
    assert_eq!(d.candidates, ["pi0", "pi1", "pi2", "pi3"], "r1 moves in each");
}

#[test]
fn a_peer_is_predicted_with_the_action_it_announced() {
    let mut task = manipulation(&all16());
    task.predicates.push(("PeerHolding".into(), Predicate::Belief { factor: 1, states: vec![HOLD], threshold: 0.5 }));
    let picks = Intention {
        robot: "r2".into(),
        policy: "pi13".into(),
        factors: vec!["r2".into(), "r1".into()],
        steps: vec![vec!["pick".into(), "idle".into()]],
        parts: vec![],
        assigned: None,
    };
    // r1's executed joint step assumed r2 idle; r2 said it picks: r2 is
    // predicted to hold, though nothing observes it on the second tick
    let mut env = env_with(task.clone());
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(LOC), None]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    t.tick_exactly_once(0, &mut env);
    env.peers = vec![picks];
    t.tick_exactly_once(100, &mut env);
    assert!(env.traces[1].holds.contains(&"PeerHolding".to_string()), "{:?}", env.traces[1].holds);
    // without an intention, the joint step's assumption (idle) stands
    let mut env = env_with(task);
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(LOC), None]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    t.tick_exactly_once(0, &mut env);
    t.tick_exactly_once(100, &mut env);
    assert!(!env.traces[1].holds.contains(&"PeerHolding".to_string()));
}

#[test]
fn an_inconsistent_task_model_fails_the_tick_instead_of_panicking() {
    let mut task = manipulation(&all16());
    task.wait = 99;
    let mut env =
        Scripted { tasks: HashMap::from([("manip".to_string(), Arc::new(task))]), connected: 1, ..Scripted::default() };
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Failure);
    assert!(t.take_log()[0].message.contains("task model \"manip\""));
}

#[test]
fn check_rejects_inconsistent_tasks() {
    let mut task = manipulation(&all16());
    task.wait = 99;
    assert!(task.check().is_err());
    let mut task = manipulation(&all16());
    task.policies.push(Policy { name: "bad".into(), steps: vec![vec![0]], parts: Vec::new() });
    assert!(task.check().unwrap_err().to_string().contains("bad"));
}

#[test]
fn a_task_whose_preconditions_cannot_hold_yet_holds_then_times_out_on_the_clock() {
    // moveTo needs BatteryOk, which no f_L rule brings about: no candidate
    // can be executed. The node holds (pi_wait) across ticks and fails once
    // timeout_ms has passed since the first such tick (lines 26-28), on the
    // clock the driver gives it
    let task = manipulation(&[3, 15]);
    let mut env = env_with(task);
    env.battery_ok = false;
    let mut t = tree(r#"<IIBT task="manip" timeout_ms="250"/>"#);
    for at in [0, 100, 200] {
        env.clock = at;
        env.observations.push_back(vec![Some(FREE), Some(FREE)]);
        assert_eq!(t.tick_exactly_once(at, &mut env), Status::Running, "at {at} ms");
        assert_eq!(env.traces.last().unwrap().outcome, Outcome::Hold, "at {at} ms");
    }
    assert_eq!(env.executed, ["idle", "idle", "idle"], "pi_wait while it holds");
    env.clock = 300;
    env.observations.push_back(vec![Some(FREE), Some(FREE)]);
    assert_eq!(t.tick_exactly_once(300, &mut env), Status::Failure);
    assert_eq!(env.traces.last().unwrap().outcome, Outcome::Timeout);
    // the battery back before the timeout: the clock starts over
    let mut env = env_with(manipulation(&[3, 15]));
    env.battery_ok = false;
    let mut t = tree(r#"<IIBT task="manip" timeout_ms="250"/>"#);
    for (at, ok) in [(0, false), (200, true), (400, false)] {
        env.clock = at;
        env.battery_ok = ok;
        env.observations.push_back(vec![Some(FREE), Some(FREE)]);
        assert_eq!(t.tick_exactly_once(at, &mut env), Status::Running, "at {at} ms, 400 ms after the first hold");
    }
    let outcomes: Vec<Outcome> = env.traces.iter().map(|d| d.outcome).collect();
    assert_eq!(outcomes[..2], [Outcome::Hold, Outcome::Execute]);
}

#[test]
fn f_is_the_free_energy_of_the_belief_given_this_ticks_observation() {
    let task = manipulation(&all16());
    let model = task.model.clone();
    let mut env = env_with(task);
    let obs = vec![Some(FREE), Some(FREE)];
    env.observations = VecDeque::from([obs.clone()]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    t.tick_exactly_once(0, &mut env);
    let prior: Vec<Vec<f64>> = (0..model.factor_count()).map(|f| model.prior(f).to_vec()).collect();
    let post = model.infer_states(&prior, &obs).unwrap();
    let want = model.free_energy(&post.beliefs, &obs);
    let f = env.traces[0].f;
    assert!((f - want).abs() < 1e-9, "F {f}, expected {want} (Algorithm 2 line 8 with O)");
    assert!((f - model.free_energy(&post.beliefs, &[None, None])).abs() > 1e-6, "the observation counts");
}

#[test]
fn a_tick_that_waits_for_a_missing_peer_does_not_promote_to_stop() {
    // beyond the paper's line 37: only an executed policy promotes
    let mut task = manipulation(&all16());
    task.stop = Some(15);
    task.stop_prec = vec![3]; // (moveTo, idle), chosen at the first tick
    let mut env = env_with(task);
    env.connected = 0;
    env.observations = VecDeque::from([vec![Some(FREE), Some(FREE)], vec![Some(FREE), Some(FREE)]]);
    let mut t = tree(r#"<IIBT task="manip"/>"#);
    assert_eq!(t.tick_exactly_once(0, &mut env), Status::Running);
    assert_eq!((env.traces[0].chosen.as_str(), env.traces[0].outcome), ("pi3", Outcome::Wait));
    assert_eq!(t.tick_exactly_once(100, &mut env), Status::Running, "not promoted while the peer was missing");
    assert_ne!(env.traces[1].outcome, Outcome::Stop);
}
