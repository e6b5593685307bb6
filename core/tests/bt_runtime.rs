//! The runtime beyond what the BT.CPP goldens cover: injected time (Sleep,
//! Timeout, Delay), Rust leaves with ports, stateful halts, status changes,
//! the tick_once re-tick, and load errors with file, line and column.

use std::sync::{Arc, Mutex};

use iibt::bt::{
    Blackboards, Category, FnLeaf, Forest, LeafCtx, PortSpec, Registry, Stateful, StatefulLeaf, Status, Tree, Value,
    ValueType,
};

fn wrap(body: &str) -> String {
    format!("<root BTCPP_format=\"4\"><BehaviorTree ID=\"Main\">{body}</BehaviorTree></root>")
}

fn no_include(path: &str, _: &str) -> Result<(String, String), String> {
    Err(format!("no file {path}"))
}

fn load<E>(xml: &str, registry: &Registry<E>) -> Tree<E> {
    Forest::parse(xml, "t.xml", &mut no_include)
        .and_then(|f| f.instantiate(registry, None))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn load_err(xml: &str) -> String {
    match Forest::parse(xml, "t.xml", &mut no_include)
        .and_then(|f| f.instantiate(&Registry::<()>::with_builtins(), None))
    {
        Ok(_) => panic!("expected a load error"),
        Err(e) => e.to_string(),
    }
}

fn ticks<E>(tree: &mut Tree<E>, env: &mut E, times: &[u64]) -> Vec<Status> {
    times.iter().map(|&t| tree.tick_exactly_once(t, env)).collect()
}

use Status::{Failure as F, Running as R, Skipped as K, Success as S};

#[test]
fn sleep_follows_the_injected_clock() {
    let mut t = load(&wrap(r#"<Sleep msec="100"/>"#), &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut t, &mut (), &[0, 50, 99, 100, 100, 150, 200]), [R, R, R, S, R, R, S]);
    let mut t = load(&wrap(r#"<Sleep msec="0"/>"#), &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut t, &mut (), &[0]), [S]);
}

#[test]
fn timeout_halts_a_slow_child() {
    let xml = wrap(r#"<Timeout msec="100"><Sleep msec="1000" _onHalted="halted := 1"/></Timeout>"#);
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut t, &mut (), &[0, 60, 99, 100]), [R, R, R, F]);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "halted"), Some(&Value::Int(1)));
    // started again: a fresh 100 ms
    assert_eq!(ticks(&mut t, &mut (), &[1000, 1099, 1100]), [R, R, F]);
    let mut fast = load(&wrap(r#"<Timeout msec="100"><Sleep msec="50"/></Timeout>"#), &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut fast, &mut (), &[0, 50]), [R, S]);
}

#[test]
fn delay_waits_before_the_child() {
    let xml = wrap(r#"<Delay delay_msec="30"><Script code="ran := 1"/></Delay>"#);
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut t, &mut (), &[0, 10, 29]), [R, R, R]);
    assert!(t.blackboards().get(Blackboards::ROOT, "ran").is_none());
    assert_eq!(ticks(&mut t, &mut (), &[30]), [S]);
    assert_eq!(ticks(&mut t, &mut (), &[31, 61]), [R, S], "a completed Delay starts over");
}

#[test]
fn tick_once_finishes_yielding_nodes_in_one_call() {
    let xml = wrap(r#"<Repeat num_cycles="3"><Script code="n := 1"/></Repeat>"#);
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(t.tick_once(0, &mut ()), S);
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut t, &mut (), &[0, 0, 0]), [R, R, S]);
    // forever over an always-succeeding child stops at the cap
    let mut t = load(&wrap(r#"<Repeat num_cycles="-1"><AlwaysSuccess/></Repeat>"#), &Registry::<()>::with_builtins());
    assert_eq!(t.tick_once(0, &mut ()), R);
}

/// A robot-like environment for Rust leaves.
#[derive(Default)]
struct Env {
    battery: i64,
    moves: Vec<i64>,
    halted: usize,
}

struct MoveTo {
    left: i64,
}

impl Stateful<Env> for MoveTo {
    fn on_start(&mut self, ctx: &mut LeafCtx<'_, Env>) -> Status {
        match ctx.input_i64("steps") {
            Ok(n) => {
                self.left = n;
                self.on_running(ctx)
            }
            Err(e) => {
                ctx.log(e);
                Status::Failure
            }
        }
    }
    fn on_running(&mut self, ctx: &mut LeafCtx<'_, Env>) -> Status {
        let now = ctx.now_ms() as i64;
        ctx.env().moves.push(now);
        self.left -= 1;
        if self.left > 0 {
            return Status::Running;
        }
        let _ = ctx.output("arrived", Value::Int(now));
        Status::Success
    }
    fn on_halted(&mut self, ctx: &mut LeafCtx<'_, Env>) {
        ctx.env().halted += 1;
    }
}

fn robot_registry() -> Registry<Env> {
    let mut r = Registry::with_builtins();
    r.register(
        "BatteryEnough",
        Category::Condition,
        vec![PortSpec::input("min", ValueType::Int, "lowest acceptable level").with_default("20")],
        "SUCCESS while the battery is at least min",
        || {
            Box::new(FnLeaf(|ctx: &mut LeafCtx<'_, Env>| {
                let min = ctx.input_i64("min").unwrap_or(20);
                if ctx.env().battery >= min {
                    Status::Success
                } else {
                    Status::Failure
                }
            }))
        },
    );
    r.register(
        "MoveTo",
        Category::Action,
        vec![
            PortSpec::input("steps", ValueType::Int, "ticks the move takes"),
            PortSpec::output("arrived", ValueType::Int, "time of arrival"),
        ],
        "moves for `steps` ticks",
        || Box::new(StatefulLeaf(MoveTo { left: 0 })),
    );
    r
}

#[test]
fn rust_leaves_read_ports_reach_the_env_and_are_halted() {
    let xml = wrap(
        r#"<ReactiveSequence>
             <BatteryEnough min="{min_level}"/>
             <MoveTo steps="3" arrived="{t_arrived}"/>
           </ReactiveSequence>"#,
    );
    let registry = robot_registry();
    let mut t = load(&xml, &registry);
    t.blackboards_mut().set(Blackboards::ROOT, "min_level", Value::Str("20".into()));
    let mut env = Env { battery: 50, ..Env::default() };
    assert_eq!(ticks(&mut t, &mut env, &[0, 10, 20]), [R, R, S]);
    assert_eq!(env.moves, vec![0, 10, 20]);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "t_arrived"), Some(&Value::Int(20)));
    // battery drops mid-move: the condition fails and the move is halted
    assert_eq!(ticks(&mut t, &mut env, &[30]), [R]);
    env.battery = 5;
    assert_eq!(ticks(&mut t, &mut env, &[40]), [F]);
    assert_eq!(env.halted, 1);
}

#[test]
fn a_missing_entry_is_a_logged_failure_not_a_panic() {
    let registry = robot_registry();
    let mut t = load(&wrap(r#"<MoveTo steps="{nope}"/>"#), &registry);
    assert_eq!(t.tick_exactly_once(0, &mut Env::default()), F);
    let log = t.take_log();
    assert!(log[0].message.contains("[nope]"), "{log:?}");
    let mut t = load(&wrap(r#"<ScriptCondition code="ghost > 1"/>"#), &Registry::<()>::with_builtins());
    assert_eq!(t.tick_exactly_once(0, &mut ()), F);
    assert!(t.take_log()[0].message.contains("variable not found: ghost"));
    let mut t = load(&wrap(r#"<Repeat num_cycles="{k}"><AlwaysSuccess/></Repeat>"#), &Registry::<()>::with_builtins());
    t.blackboards_mut().set(Blackboards::ROOT, "k", Value::Str("many".into()));
    assert_eq!(t.tick_exactly_once(0, &mut ()), F);
    assert!(t.take_log()[0].message.contains("not a int"));
}

#[test]
fn status_changes_can_be_recorded() {
    let mut t =
        load(&wrap(r#"<Sequence><AlwaysSuccess/><Sleep msec="10"/></Sequence>"#), &Registry::<()>::with_builtins());
    t.record_changes(true);
    t.tick_exactly_once(0, &mut ());
    let changes = t.take_changes();
    let seen: Vec<(&str, Status, Status)> = changes.iter().map(|c| (t.node(c.node).type_id, c.from, c.to)).collect();
    assert_eq!(seen, [("Sequence", Status::Idle, R), ("AlwaysSuccess", Status::Idle, S), ("Sleep", Status::Idle, R),]);
    t.tick_exactly_once(10, &mut ());
    let last: Vec<(&str, Status)> = t.take_changes().iter().map(|c| (t.node(c.node).type_id, c.to)).collect();
    assert_eq!(
        last,
        [
            ("Sleep", S),
            ("AlwaysSuccess", Status::Idle),
            ("Sleep", Status::Idle),
            ("Sequence", S),
            ("Sequence", Status::Idle)
        ]
    );
}

#[test]
fn halting_the_tree_runs_on_halted_of_running_nodes() {
    let mut t = load(
        &wrap(r#"<Sequence _onHalted="h := 1"><Sleep msec="10" _onHalted="hs := 1"/></Sequence>"#),
        &Registry::<()>::with_builtins(),
    );
    assert_eq!(t.tick_exactly_once(0, &mut ()), R);
    t.halt(5, &mut ());
    assert_eq!(t.node(t.root()).status, Status::Idle);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "h"), Some(&Value::Int(1)));
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "hs"), Some(&Value::Int(1)));
}

#[test]
fn skipped_root_and_run_once() {
    let mut t = load(&wrap(r#"<AlwaysSuccess _skipIf="1 == 1"/>"#), &Registry::<()>::with_builtins());
    assert_eq!(ticks(&mut t, &mut (), &[0, 1]), [K, K]);
}

#[test]
fn includes_are_read_through_the_callback() {
    let main = r#"<root BTCPP_format="4" main_tree_to_execute="Main">
        <include path="sub/lib.xml"/>
        <BehaviorTree ID="Main"><SubTree ID="Lib" v="{out}"/></BehaviorTree></root>"#;
    let mut asked = Vec::new();
    let mut include = |path: &str, from: &str| {
        asked.push((path.to_string(), from.to_string()));
        Ok(("sub/lib.xml".to_string(), wrap_lib()))
    };
    fn wrap_lib() -> String {
        r#"<root BTCPP_format="4"><BehaviorTree ID="Lib"><Script code="v := 'from lib'"/></BehaviorTree></root>"#.into()
    }
    let forest = Forest::parse(main, "main.xml", &mut include).unwrap();
    assert_eq!(asked, [("sub/lib.xml".to_string(), "main.xml".to_string())]);
    let mut t = forest.instantiate(&Registry::<()>::with_builtins(), None).unwrap();
    assert_eq!(t.tick_exactly_once(0, &mut ()), S);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "out"), Some(&Value::Str("from lib".into())));
}

#[test]
fn load_errors_name_file_line_and_column() {
    let e =
        load_err("<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"Main\">\n    <Sequnce/>\n  </BehaviorTree>\n</root>");
    assert_eq!(e, "t.xml:3:5: unknown node type \"Sequnce\"");
    let e = load_err(&wrap(r#"<Repeat num_cycle="3"><AlwaysSuccess/></Repeat>"#));
    assert!(e.contains("\"num_cycle\" is not a port of Repeat; its ports are: num_cycles"), "{e}");
    let e = load_err(&wrap(r#"<Repeat><AlwaysSuccess/></Repeat>"#));
    assert!(e.contains("Repeat needs the port \"num_cycles\""), "{e}");
    let e = load_err(&wrap(r#"<Repeat num_cycles="x"><AlwaysSuccess/></Repeat>"#));
    assert!(e.contains("\"x\", which is not a int"), "{e}");
    let e = load_err(&wrap(r#"<Inverter/>"#));
    assert!(e.contains("has 0 children, expected exactly 1"), "{e}");
    let e = load_err(&wrap(r#"<Sequence/>"#));
    assert!(e.contains("no children"), "{e}");
    let e = load_err(&wrap(r#"<AlwaysSuccess><AlwaysSuccess/></AlwaysSuccess>"#));
    assert!(e.contains("is a leaf"), "{e}");
    let e = load_err(&wrap(r#"<Script code="a := "/>"#));
    assert!(e.contains("code=\"a := \""), "{e}");
    let e = load_err(&wrap(r#"<AlwaysSuccess _skipIf="(1"/>"#));
    assert!(e.contains("_skipIf"), "{e}");
    let e = load_err("<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"Main\">\n<Sequence>\n</BehaviorTree></root>");
    assert!(e.starts_with("t.xml:4:"), "{e}");
    let e = load_err(r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><SubTree ID="Main"/></BehaviorTree></root>"#);
    assert!(e.contains("includes itself"), "{e}");
    let e = load_err(
        r#"<root BTCPP_format="4"><BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree><BehaviorTree ID="B"><AlwaysSuccess/></BehaviorTree></root>"#,
    );
    assert!(e.contains("several trees (A, B)"), "{e}");
    let e = load_err(r#"<root BTCPP_format="3"><BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree></root>"#);
    assert!(e.contains("version 4"), "{e}");
    let e = load_err(r#"<tree/>"#);
    assert!(e.contains("expected <root>"), "{e}");
    let e = load_err(&wrap(r#"<Precondition if="1" else="MAYBE"><AlwaysSuccess/></Precondition>"#));
    assert!(e.contains("else is \"MAYBE\""), "{e}");
    // a raw & on a line shifts nothing: the column is the user's
    let e = load_err("<root BTCPP_format=\"4\"><BehaviorTree ID=\"Main\"><Sequence><ScriptCondition code=\"1 && 1\"/><Nope/></Sequence></BehaviorTree></root>");
    assert!(e.starts_with("t.xml:1:90: unknown node type \"Nope\""), "{e}");
}

#[test]
fn subtree_model_defaults_and_mandatory_ports() {
    let xml = r#"<root BTCPP_format="4" main_tree_to_execute="Main">
      <BehaviorTree ID="Main"><SubTree ID="S"/></BehaviorTree>
      <BehaviorTree ID="S"><Script code="res := inp"/></BehaviorTree>
      <TreeNodesModel><SubTree ID="S"><input_port name="inp" default="dflt"/><output_port name="res" default="{r}"/></SubTree></TreeNodesModel>
    </root>"#;
    let mut t = load(xml, &Registry::<()>::with_builtins());
    assert_eq!(t.tick_exactly_once(0, &mut ()), S);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "r"), Some(&Value::Str("dflt".into())));
    let e = load_err(&xml.replace(" default=\"dflt\"", ""));
    assert!(e.contains("declares the port \"inp\" without a default"), "{e}");
}

#[test]
fn halts_reach_rust_leaves_inside_subtrees() {
    let counter = Arc::new(Mutex::new(0));
    let c2 = counter.clone();
    let mut r: Registry<()> = Registry::with_builtins();
    r.register("Spin", Category::Action, vec![], "RUNNING forever", move || {
        let c = c2.clone();
        struct Spin(Arc<Mutex<i32>>);
        impl Stateful<()> for Spin {
            fn on_start(&mut self, _: &mut LeafCtx<'_, ()>) -> Status {
                Status::Running
            }
            fn on_running(&mut self, _: &mut LeafCtx<'_, ()>) -> Status {
                Status::Running
            }
            fn on_halted(&mut self, _: &mut LeafCtx<'_, ()>) {
                *self.0.lock().unwrap() += 1;
            }
        }
        Box::new(StatefulLeaf(Spin(c)))
    });
    let xml = r#"<root BTCPP_format="4" main_tree_to_execute="Main">
      <BehaviorTree ID="Main"><ReactiveSequence><ScriptCondition code="@go == 1"/><SubTree ID="S"/></ReactiveSequence></BehaviorTree>
      <BehaviorTree ID="S"><Spin/></BehaviorTree></root>"#;
    let mut t = load(xml, &r);
    t.blackboards_mut().set(Blackboards::ROOT, "go", Value::Int(1));
    assert_eq!(t.tick_exactly_once(0, &mut ()), R);
    t.blackboards_mut().set(Blackboards::ROOT, "go", Value::Int(0));
    assert_eq!(t.tick_exactly_once(1, &mut ()), F);
    assert_eq!(*counter.lock().unwrap(), 1);
    assert_eq!(t.node(t.root()).path, "ReactiveSequence");
    let leaf = (0..t.len()).find(|&i| t.node(i).type_id == "Spin").unwrap();
    assert_eq!(t.node(leaf).path, "ReactiveSequence/S/Spin");
}

#[test]
fn a_running_node_that_fails_on_an_error_halts_what_runs_below_it() {
    // the inner Sequence's _while errors on the second tick: its Sleep must
    // not stay RUNNING, and the third tick starts the inner Sequence over
    let xml = wrap(
        r#"<Sequence>
             <RunOnce><Script code="w := '1'; runs := 0"/></RunOnce>
             <Sequence _while="w == 1">
               <Script code="runs += 1"/>
               <Sleep msec="1000" _onHalted="w := 'oops'"/>
             </Sequence>
           </Sequence>"#,
    );
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(t.tick_exactly_once(0, &mut ()), R);
    t.blackboards_mut().set(Blackboards::ROOT, "w", Value::Str("not a number".into()));
    assert_eq!(t.tick_exactly_once(10, &mut ()), F);
    assert!(t.take_log().iter().any(|l| l.message.contains("_while")));
    let sleep = (0..t.len()).find(|&i| t.node(i).type_id == "Sleep").unwrap();
    assert_eq!(t.node(sleep).status, Status::Idle, "halted, not left RUNNING");
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "w"), Some(&Value::Str("oops".into())), "its _onHalted ran");
    t.blackboards_mut().set(Blackboards::ROOT, "w", Value::Str("1".into()));
    assert_eq!(t.tick_exactly_once(20, &mut ()), R);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "runs"), Some(&Value::Int(2)), "started over");
}

#[test]
fn halting_the_tree_runs_on_halted_of_idle_nodes_too() {
    let mut t = load(
        &wrap(r#"<Sequence><AlwaysSuccess _onHalted="a := 1"/><Sleep msec="10"/></Sequence>"#),
        &Registry::<()>::with_builtins(),
    );
    t.tick_exactly_once(0, &mut ());
    t.halt(1, &mut ());
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "a"), Some(&Value::Int(1)));
}

#[test]
fn deep_or_empty_input_is_a_load_error_not_a_crash() {
    let deep = wrap(&format!("{}<AlwaysSuccess/>{}", "<Inverter>".repeat(3000), "</Inverter>".repeat(3000)));
    assert!(load_err(&deep).contains("nested deeper than 256"));
    let code = format!("x := {}1{}", "(".repeat(3000), ")".repeat(3000));
    assert!(load_err(&wrap(&format!(r#"<Script code="{code}"/>"#))).contains("nested deeper"));
    assert!(load_err(&wrap(r#"<AlwaysSuccess _skipIf=""/>"#)).contains("_skipIf is an empty script"));
    assert!(load_err(&wrap(r#"<Script code=" "/>"#)).contains("code is an empty script"));
}

#[test]
fn switch_cases_may_be_left_out() {
    let xml = wrap(r#"<Switch2 variable="1" case_2="2"><AlwaysFailure/><AlwaysFailure/><AlwaysSuccess/></Switch2>"#);
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(t.tick_exactly_once(0, &mut ()), S, "no case matches: the default");
}

#[test]
fn retry_reads_num_attempts_again_after_each_failure() {
    // the child itself raises the limit: BT.CPP re-reads the port
    let xml = wrap(
        r#"<Sequence>
             <Script code="n := 1; tries := 0"/>
             <RetryUntilSuccessful num_attempts="{n}">
               <ScriptCondition code="tries += 1; n := 3; tries >= 3"/>
             </RetryUntilSuccessful>
           </Sequence>"#,
    );
    let mut t = load(&xml, &Registry::<()>::with_builtins());
    assert_eq!(t.tick_once(0, &mut ()), S);
    assert_eq!(t.blackboards().get(Blackboards::ROOT, "tries"), Some(&Value::Int(3)));
}
