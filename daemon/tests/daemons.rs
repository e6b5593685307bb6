//! End to end: the robot and world daemons as real processes over Zenoh on
//! loopback. The paper's scenarios end as `iibt sim` says; `iibt ctl`
//! answers with real state; a SIGKILLed robot is waited for and rejoins; a
//! killed world is waited for and carries on; garbage is counted and
//! dropped.

mod swarm;

use std::process::Command;
use std::time::{Duration, Instant};

use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use serde_json::Value;
use swarm::*;

fn json(out: &std::process::Output) -> Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim())
        .unwrap_or_else(|e| panic!("not JSON ({e}): {text}\nstderr: {}", String::from_utf8_lossy(&out.stderr)))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_shipped_scenario_ends_through_the_daemons_as_the_simulator_says() {
    let _one = ONE_AT_A_TIME.lock().await;
    // the paper's four, a map that is not a grid, and 16 daemons whose
    // robots reason locally (each over its 3 nearest peers, waiting for
    // the plans of the leaders near it only)
    for name in [
        "two-robot-goals.toml",
        "conflict-obstacle.toml",
        "factory.toml",
        "manipulation.toml",
        "stations.toml",
        "crowd-16.toml",
    ] {
        let file = scenario(name);
        let sim = Command::new(bin()).arg("sim").arg(&file).arg("--json").output().unwrap();
        let run = Command::new(bin())
            .arg("run")
            .arg(&file)
            .args(["--json", "--port", "0", "--period-ms", "20", "--swarm", &format!("e2e{}", std::process::id())])
            .output()
            .unwrap();
        assert!(run.status.success(), "{name}: iibt run failed: {}", String::from_utf8_lossy(&run.stderr));
        let (sim, run) = (json(&sim), json(&run));
        assert_eq!(run["success"], true, "{name}");
        assert_eq!(run["violations"], 0, "{name}");
        // the same keys, and the same run: goals, paths, decisions
        let keys = |v: &Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
        assert_eq!(keys(&run), keys(&sim), "{name}");
        for k in ["success", "makespan", "violations", "robots", "decisions", "messages", "replans", "events"] {
            assert_eq!(run[k], sim[k], "{name}: {k} differs between iibt run and iibt sim");
        }
    }
    // and the same report, decision traces included: manipulation, none of
    // whose decisions has more than the 24 candidates a summary carries
    // (wire::Decision::TOP; the navigation scenarios' decisions, with up
    // to 2 waits before each path, have more, and a report made from the
    // daemons' summaries shows their best 24)
    let dir = std::env::temp_dir().join(format!("iibt-e2e-report-{}", std::process::id()));
    let file = scenario("manipulation.toml");
    let (a, b) = (dir.join("sim"), dir.join("run"));
    assert!(Command::new(bin()).arg("sim").arg(&file).arg("--report").arg(&a).output().unwrap().status.success());
    let run = Command::new(bin())
        .arg("run")
        .arg(&file)
        .args(["--port", "0", "--period-ms", "20", "--swarm", &format!("rep{}", std::process::id()), "--report"])
        .arg(&b)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    for f in ["trace.jsonl", "index.html", "trajectory.svg", "battery.svg"] {
        let (x, y) = (std::fs::read_to_string(a.join(f)).unwrap(), std::fs::read_to_string(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between iibt sim --report and iibt run --report");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ctl_answers_with_the_swarms_real_state_and_steers_the_world() {
    let _one = ONE_AT_A_TIME.lock().await;
    let sw = Swarm::start("factory.toml", &["r1", "r2", "r3"], 300);
    let s = sw.session().await;
    assert!(at_tick(&s, &sw.name, 2, Duration::from_secs(20)).await.is_some(), "{}", sw.logs());

    let status = json(&sw.ctl(&["status", "--json"]));
    let robots = status["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 3, "{status}");
    for r in robots {
        assert!(r["tick"].as_u64().unwrap() >= 1, "{r}");
        assert_eq!(r["world_alive"], true);
        assert_eq!(r["alive"].as_array().unwrap().len(), 2, "{r}");
    }
    assert!(status["world"]["tick"].as_u64().unwrap() >= 2);
    // a joint policy's parts are labelled with their robots, in id order
    let policies: Vec<&str> = robots.iter().filter_map(|r| r["policy"].as_str()).collect();
    assert!(policies.iter().any(|p| p.starts_with("r1: ") && p.contains(" | r2: ")), "{policies:?}");
    assert_eq!(status["missing"].as_array().unwrap().len(), 0);
    let text = sw.ctl(&["status"]);
    assert!(text.status.success());
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("r1") && text.contains("r3") && text.contains("policy"), "{text}");
    // --port N is tcp/127.0.0.1:N, as iibt run --port 0 prints it
    let by_port = Command::new(bin())
        .args(["ctl", "status", "--json", "--swarm", &sw.name, "--port", &sw.world_port.to_string()])
        .output()
        .unwrap();
    assert_eq!(json(&by_port)["robots"].as_array().unwrap().len(), 3);

    let r1 = json(&sw.ctl(&["robot", "r1", "--json"]));
    let nodes: Vec<&str> = r1["nodes"].as_array().unwrap().iter().map(|n| n["node"].as_str().unwrap()).collect();
    assert!(nodes.iter().any(|n| n.starts_with("IIBT")) && nodes.contains(&"BatteryEnough"), "{nodes:?}");
    assert_eq!(r1["beliefs"].as_object().unwrap().len(), 3);
    assert!(!r1["posterior"].as_array().unwrap().is_empty(), "{r1}");
    assert!(r1["ticks"].as_u64().unwrap() >= 1);
    assert_eq!(r1["timeouts"], 0, "nobody was silent");

    let world = sw.ctl(&["world"]);
    let drawn = String::from_utf8_lossy(&world.stdout);
    // the 7 x 7 map under its x axis, each row after its y
    assert!(drawn.contains("   x 0123456\n y 0 "), "{drawn}");
    assert!(drawn.lines().filter(|l| l.len() == 12).count() >= 8, "{drawn}");
    assert!(drawn.lines().any(|l| l.contains("= r1 at p") && l.contains("], battery")), "{drawn}");

    // commands: checked by the world, answered, visible in its state
    let add = json(&sw.ctl(&["obstacle", "add", "p48", "--json"]));
    assert_eq!(add["event"], "obstacle added at p48");
    let w = world_state(&s, &sw.name).await.unwrap();
    assert!(w.rows[6].ends_with('@'), "{:?}", w.rows);
    assert!(sw.ctl(&["obstacle", "remove", "6,6"]).status.success());
    let refused = sw.ctl(&["obstacle", "add", "p99"]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("not on the map"));
    let bad = sw.ctl(&["waypoint", "r9", "p3"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no robot \"r9\""));
    assert!(sw.ctl(&["pause"]).status.success());
    let paused_at = world_state(&s, &sw.name).await.unwrap().tick;
    tokio::time::sleep(Duration::from_millis(900)).await;
    let w = world_state(&s, &sw.name).await.unwrap();
    assert!(w.paused && w.tick <= paused_at + 1, "paused at {paused_at}, now {}", w.tick);
    assert!(sw.ctl(&["resume"]).status.success());
    assert!(at_tick(&s, &sw.name, w.tick + 2, Duration::from_secs(10)).await.is_some());

    // watch: live intentions, events and steps, bounded
    let watch = sw.ctl(&["watch", "--count", "5", "--seconds", "10", "--json"]);
    let lines: Vec<Value> =
        String::from_utf8_lossy(&watch.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 5);
    assert!(lines.iter().any(|l| l["kind"] == "step" || l["kind"] == "intention"), "{lines:?}");

    // a zenoh JSON5 configuration file, taken as it is
    let config = sw.dir.join("client.json5");
    std::fs::write(&config, format!("{{ mode: \"client\", connect: {{ endpoints: [\"{}\"] }} }}", sw.world_endpoint()))
        .unwrap();
    let via_file = Command::new(bin())
        .args(["ctl", "status", "--json", "--swarm", &sw.name, "--zenoh"])
        .arg(&config)
        .output()
        .unwrap();
    assert_eq!(json(&via_file)["robots"].as_array().unwrap().len(), 3);

    // another swarm's name: nobody answers, exit 1, no hang
    let t = Instant::now();
    let none = Command::new(bin())
        .args(["ctl", "status", "--swarm", "nobody", "--connect", &sw.world_endpoint(), "--timeout-ms", "300"])
        .output()
        .unwrap();
    assert_eq!(none.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&none.stderr).contains("no answer"));
    assert!(t.elapsed() < Duration::from_secs(10));
    s.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_robot_is_waited_for_and_rejoins_and_the_task_completes() {
    let _one = ONE_AT_A_TIME.lock().await;
    let mut sw = Swarm::start("factory.toml", &["r1", "r2", "r3"], 200);
    let s = sw.session().await;
    assert!(at_tick(&s, &sw.name, 1, Duration::from_secs(20)).await.is_some(), "{}", sw.logs());
    let before: Vec<wire::RobotState> =
        vec![robot_state(&s, &sw.name, "r2").await.unwrap(), robot_state(&s, &sw.name, "r3").await.unwrap()];
    assert!(before.iter().all(|r| r.alive.contains(&"r1".to_string())));

    let killed = Instant::now();
    let tick_at_kill = world_state(&s, &sw.name).await.unwrap().tick;
    sw.kill_robot("r1");
    // the others see the alive set shrink: before the world has stepped
    // twice (an order, not a time: the 100 ms target is `iibt bench kill`'s)
    let mut seen = Vec::new();
    for id in ["r2", "r3"] {
        let gone = wait_for(Duration::from_secs(5), || async {
            robot_state(&s, &sw.name, id).await.filter(|r| !r.alive.contains(&"r1".to_string()))
        })
        .await;
        let gone = gone.unwrap_or_else(|| panic!("{id} still counts r1\n{}", sw.logs()));
        assert!(
            gone.tick <= tick_at_kill + 2,
            "{id} saw r1 gone only at step {} (killed at {tick_at_kill})",
            gone.tick
        );
        seen.push(killed.elapsed());
    }
    // they execute wait and do not move, step after step (from the step
    // after the one they may have decided while r1 was still there)
    let now = world_state(&s, &sw.name).await.unwrap().tick;
    let w0 = at_tick(&s, &sw.name, now + 1, Duration::from_secs(10)).await.unwrap();
    let w1 = at_tick(&s, &sw.name, w0.tick + 3, Duration::from_secs(10)).await.unwrap();
    for id in ["r2", "r3"] {
        let cell = |w: &wire::WorldState| w.robots.iter().find(|r| r.0 == id).unwrap().1;
        assert_eq!(cell(&w0), cell(&w1), "{id} moved while r1 was gone");
        let r = robot_state(&s, &sw.name, id).await.unwrap();
        let b = before.iter().find(|b| b.robot == id).unwrap();
        assert!(r.waits >= b.waits + 2, "{id} waited {} times, {} before", r.waits, b.waits);
    }
    // ctl lists it as missing, its token gone
    let status = json(&sw.ctl(&["status", "--json"]));
    assert_eq!(status["robots"].as_array().unwrap().len(), 2, "{status}");
    assert_eq!(status["missing"][0]["robot"], "r1", "{status}");
    assert_eq!(status["missing"][0]["alive"], false);
    // back: it catches up from the world's observations and its peers
    sw.start_robot("r1");
    let f = succeeded(&s, &sw, Duration::from_secs(60)).await.finished.unwrap();
    eprintln!("alive set shrank after {:?} (r2) and {:?} (r3); finished at step {}", seen[0], seen[1], f.makespan);
    s.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_world_is_waited_for_and_the_run_carries_on_when_it_is_back() {
    let _one = ONE_AT_A_TIME.lock().await;
    let mut sw = Swarm::start("factory.toml", &["r1", "r2", "r3"], 200);
    let s = sw.session().await;
    assert!(at_tick(&s, &sw.name, 3, Duration::from_secs(20)).await.is_some(), "{}", sw.logs());
    sw.kill_world();
    let held =
        wait_for(Duration::from_secs(5), || async { robot_state(&s, &sw.name, "r2").await.filter(|r| !r.world_alive) })
            .await
            .expect("r2 still hears the world");
    tokio::time::sleep(Duration::from_millis(800)).await;
    let later = robot_state(&s, &sw.name, "r2").await.unwrap();
    assert_eq!(later.ticks, held.ticks, "r2 ticked without a world");
    sw.start_world();
    succeeded(&s, &sw, Duration::from_secs(60)).await;
    assert!(robot_state(&s, &sw.name, "r2").await.unwrap().world_alive);
    s.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_on_the_swarms_keys_is_counted_and_dropped() {
    let _one = ONE_AT_A_TIME.lock().await;
    let sw = Swarm::start("two-robot-goals.toml", &["r1", "r2"], 150);
    let s = sw.session().await;
    assert!(at_tick(&s, &sw.name, 1, Duration::from_secs(20)).await.is_some(), "{}", sw.logs());
    let name = sw.name.as_str();
    let valid = envelope(wire::Command::Pause);
    let mut newer = valid.clone();
    newer[0] = 9; // another protocol version
    let garbage: Vec<Vec<u8>> =
        vec![vec![0xff; 7], valid[..valid.len() - 1].to_vec(), newer, vec![0u8; 70 * 1024], b"hello".to_vec()];
    let keys = [
        keys::robot(name, "r1", RobotTopic::Ticked),
        keys::robot(name, "r2", RobotTopic::Ticked),
        keys::world_observation(name, "r1"),
        keys::robot(name, "r1", RobotTopic::Action),
        keys::world(name, "cmd"),
    ];
    // blocking, so that a burst is not thinned out by zenoh's default drop
    let block = zenoh::qos::CongestionControl::Block;
    for k in &keys {
        for g in &garbage {
            s.put(k, g.clone()).congestion_control(block).await.unwrap();
        }
    }
    // a well-formed report and intention of a robot this swarm does not have
    let plan = wire::Intention {
        robot: "r9".into(),
        tick: 0,
        policy: "x".into(),
        factors: vec!["r9".into()],
        steps: vec![],
        top: vec![],
        goal: None,
        parts: vec![],
        assigned: None,
    };
    let stranger = wire::Ticked {
        robot: "r9".into(),
        tick: 0,
        announced: true,
        status: wire::NodeStatus::Running,
        charging: false,
        intention: Some(std::sync::Arc::new(plan)),
    };
    s.put(keys::robot(name, "r9", RobotTopic::Ticked), envelope_from("r9", stranger))
        .congestion_control(block)
        .await
        .unwrap();
    // each state query can take up to 1.5 s on a loaded machine: 15 s is
    // ten rounds (a 5 s limit once ran out with the counters unread)
    let last = std::sync::Mutex::new(String::from("no state read"));
    let counted = wait_for(Duration::from_secs(15), || async {
        let (r1, r2, w) =
            (robot_state(&s, name, "r1").await, robot_state(&s, name, "r2").await, world_state(&s, name).await);
        let n = |e: Option<u64>| e.map_or("?".to_string(), |e| e.to_string());
        *last.lock().unwrap() = format!(
            "dropped: r1 {}, r2 {}, world {}",
            n(r1.as_ref().map(|r| r.dropped.total())),
            n(r2.as_ref().map(|r| r.dropped.total())),
            n(w.as_ref().map(|w| w.dropped.total()))
        );
        let (r1, r2, w) = (r1?, r2?, w?);
        (r1.dropped.total() >= 16 && r2.dropped.total() >= 11 && w.dropped.total() >= 10).then_some((r1, r2, w))
    })
    .await;
    let (r1, r2, w) =
        counted.unwrap_or_else(|| panic!("the garbage was not counted ({})\n{}", last.lock().unwrap(), sw.logs()));
    eprintln!("dropped: r1 {}, r2 {}, world {}", r1.dropped.total(), r2.dropped.total(), w.dropped.total());
    succeeded(&s, &sw, Duration::from_secs(30)).await;
    s.close().await.unwrap();
}

/// The processes whose command line mentions `needle`.
fn processes_with(needle: &str) -> Vec<(i32, String)> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|p| p.parse().ok()) else { continue };
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(needle) {
                found.push((pid, cmd));
            }
        }
    }
    found
}

/// `iibt run` of the factory on a free port as swarm `swarm`, its output
/// piped.
fn spawn_run(swarm: &str, period_ms: u64) -> std::process::Child {
    Command::new(bin())
        .arg("run")
        .arg(scenario("factory.toml"))
        .args(["--port", "0", "--period-ms", &period_ms.to_string(), "--swarm", swarm])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// The process ids of robot `id`'s daemons in swarm `swarm`.
fn robot_pids(id: &str, swarm: &str) -> Vec<i32> {
    let needle = format!("--id {id} --tree iibt");
    processes_with(&needle).into_iter().filter(|(_, c)| c.contains(swarm)).map(|(p, _)| p).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn iibt_run_stops_every_daemon_on_ctrl_c_and_goes_on_when_a_robot_dies() {
    let _one = ONE_AT_A_TIME.lock().await;
    let swarm = format!("stop{}", std::process::id());
    let mut run = spawn_run(&swarm, 300);
    // what it says, as it says it (the world's port is on the first line)
    let said = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let stderr = run.stderr.take().unwrap();
    let into = said.clone();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(stderr)).map_while(Result::ok) {
            let mut s = into.lock().unwrap();
            s.push_str(&line);
            s.push('\n');
        }
    });
    let said_now = || said.lock().unwrap().clone();
    // its children come up: the world and three robots; then the world
    // steps (a robot that dies before the first step ends the run instead)
    let r3_of = || robot_pids("r3", &swarm);
    let up = Instant::now();
    let stepped = || {
        let text = said_now();
        let Some(port) = text.split("tcp/127.0.0.1:").nth(1).and_then(|r| r.split([',', ';']).next()) else {
            return false;
        };
        let out = Command::new(bin())
            .args(["ctl", "status", "--json", "--swarm", &swarm, "--port", port, "--timeout-ms", "500"])
            .output()
            .unwrap();
        let status: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
        status["world"]["tick"].as_u64().is_some_and(|t| t >= 2)
    };
    while (processes_with(&swarm).len() < 5 || r3_of().is_empty() || !stepped())
        && up.elapsed() < Duration::from_secs(60)
    {
        if run.try_wait().unwrap().is_some() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    // a robot killed from outside: the run reports it and goes on
    let r3 = r3_of();
    if r3.len() != 1 {
        let _ = run.kill();
        let _ = run.wait();
        panic!("r3 is not running ({r3:?}); iibt run said:\n{}", said_now());
    }
    // SAFETY: kill(2) on a process of this test's own run
    unsafe {
        libc::kill(r3[0], libc::SIGKILL);
    }
    tokio::time::sleep(Duration::from_millis(800)).await;
    if let Some(status) = run.try_wait().unwrap() {
        panic!("iibt run ended ({status}) when a robot died; it said:\n{}", said_now());
    }
    // SAFETY: the pid of the child this test started, not yet reaped
    unsafe {
        libc::kill(run.id() as libc::pid_t, libc::SIGINT);
    }
    let t = Instant::now();
    let status = loop {
        if let Some(s) = run.try_wait().unwrap() {
            break s;
        }
        assert!(t.elapsed() < Duration::from_secs(10), "iibt run did not stop");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert!(!status.success());
    let left = processes_with(&format!("--swarm {swarm}"));
    assert!(left.is_empty(), "still running: {left:?}");
    reader.join().unwrap();
    let err = said_now();
    assert!(err.contains("error: interrupted; every daemon stopped (the daemons' logs are in "), "{err}");
    // an interrupted run keeps its logs; this test's are not needed
    if let Some(dir) = err.split("logs are in ").nth(1).and_then(|r| r.split(')').next()) {
        let _ = std::fs::remove_dir_all(dir);
    }
    assert!(err.contains("the r3 daemon exited"), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn daemons_shut_down_cleanly_on_sigint_and_sigterm() {
    let _one = ONE_AT_A_TIME.lock().await;
    let mut sw = Swarm::start("two-robot-goals.toml", &["r1", "r2"], 500);
    let s = sw.session().await;
    assert!(at_tick(&s, &sw.name, 1, Duration::from_secs(20)).await.is_some(), "{}", sw.logs());
    s.close().await.unwrap();
    let mut stops = Vec::new();
    let world = sw.world.take().unwrap();
    let r1 = sw.robots.remove("r1").unwrap();
    let r2 = sw.robots.remove("r2").unwrap();
    for (name, mut child, signal) in
        [("r1", r1, libc::SIGTERM), ("world", world, libc::SIGINT), ("r2", r2, libc::SIGINT)]
    {
        let t = Instant::now();
        // SAFETY: kill(2) on a child this test started and has not reaped
        unsafe {
            libc::kill(child.id() as libc::pid_t, signal);
        }
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break st;
            }
            assert!(t.elapsed() < Duration::from_secs(10), "{name} did not stop");
            tokio::time::sleep(Duration::from_millis(10)).await;
        };
        assert!(status.success(), "{name} exited with {status}\n{}", sw.logs());
        stops.push((name, t.elapsed()));
    }
    eprintln!("stopped: {stops:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixteen_robots_as_clients_of_the_world_end_as_the_simulator_says() {
    let _one = ONE_AT_A_TIME.lock().await;
    // iibt run --via-world: one link per robot, the world routes
    let file = scenario("crowd-16.toml");
    let sim = Command::new(bin()).arg("sim").arg(&file).arg("--json").output().unwrap();
    let run = Command::new(bin())
        .arg("run")
        .arg(&file)
        .args(["--json", "--port", "0", "--period-ms", "20", "--via-world"])
        .args(["--swarm", &format!("star{}", std::process::id())])
        .output()
        .unwrap();
    assert!(run.status.success(), "iibt run --via-world failed: {}", String::from_utf8_lossy(&run.stderr));
    let (sim, run) = (json(&sim), json(&run));
    assert_eq!((&run["success"], &run["violations"]), (&Value::Bool(true), &Value::from(0)));
    for k in ["success", "makespan", "violations", "robots", "decisions", "messages", "replans", "events"] {
        assert_eq!(run[k], sim[k], "{k} differs between iibt run --via-world and iibt sim");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn robots_linked_only_to_the_world_router_hear_each_other_through_it() {
    let _one = ONE_AT_A_TIME.lock().await;
    let sw = Swarm::start_with("two-robot-goals.toml", &["r1", "r2"], 50, false);
    let s = sw.session().await;
    succeeded(&s, &sw, Duration::from_secs(30)).await;
    // the follower heard the leader's intentions: no barrier timed out
    let r2 = robot_state(&s, &sw.name, "r2").await.unwrap();
    assert_eq!(r2.alive, vec!["r1".to_string()]);
    assert!(!sw.logs().contains("silent"), "{}", sw.logs());
    s.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn robot_daemons_exit_0_when_the_world_ends_the_run() {
    let _one = ONE_AT_A_TIME.lock().await;
    // (the other tests' robots have --stay: they answer queries after the end)
    let mut sw = Swarm::start_staying("two-robot-goals.toml", &["r1", "r2"], 50, true, false);
    let s = sw.session().await;
    succeeded(&s, &sw, Duration::from_secs(30)).await;
    for id in ["r1", "r2"] {
        let t = Instant::now();
        let status = loop {
            if let Some(st) = sw.robots.get_mut(id).unwrap().try_wait().unwrap() {
                break st;
            }
            assert!(t.elapsed() < Duration::from_secs(10), "{id} still runs after the end of the run\n{}", sw.logs());
            tokio::time::sleep(Duration::from_millis(20)).await;
        };
        assert!(status.success(), "{id} exited with {status}\n{}", sw.logs());
    }
    assert!(sw.logs().contains("the world ended the run (success"), "{}", sw.logs());
    s.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn iibt_run_restarts_a_killed_robot_prints_where_ctl_finds_it_and_cleans_up() {
    let _one = ONE_AT_A_TIME.lock().await;
    let swarm = format!("restart{}", std::process::id());
    let mut run = spawn_run(&swarm, 150);
    let r2_of = || robot_pids("r2", &swarm);
    let up = std::time::Instant::now();
    while r2_of().is_empty() && up.elapsed() < Duration::from_secs(30) && run.try_wait().unwrap().is_none() {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let first = r2_of();
    assert_eq!(first.len(), 1, "r2 is not running");
    // SAFETY: kill(2) on a process of this test's own run
    unsafe {
        libc::kill(first[0], libc::SIGKILL);
    }
    let out = run.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the run did not complete after the restart:\n{err}");
    assert!(err.contains("the r2 daemon exited (signal: 9"), "{err}");
    assert!(err.contains("the others wait for it; restarting it in 0.5 s"), "{err}");
    assert!(err.contains("the r2 daemon restarted (pid"), "{err}");
    assert!(!err.contains("error:"), "{err}");
    // the run's name, every daemon's pid, where ctl finds it, and the logs
    // folder, gone after a success
    let line = err.lines().find(|l| l.starts_with(&format!("run {swarm} (factory): world on tcp/127.0.0.1:")));
    let line = line.unwrap_or_else(|| {
        panic!(
            "no line naming the run:
{err}"
        )
    });
    for name in ["world", "r1", "r2", "r3"] {
        assert!(line.contains(&format!("{name} ")), "no pid of {name}: {line}");
    }
    let watch = err.lines().find(|l| l.starts_with("watch with: ")).expect("the ctl line");
    assert!(watch.ends_with(&format!("/iibt ctl --run {swarm} status")), "{watch}");
    let logs = line.split("logs in ").nth(1).unwrap().split(" (").next().unwrap();
    assert!(!std::path::Path::new(logs).exists(), "{logs} left behind after a success");
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("factory (seed 1): success"));
}

#[test]
fn iibt_run_says_what_is_wrong_with_a_tree_before_starting_anything() {
    let dir = std::env::temp_dir().join(format!("iibt-badtree-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scenario("two-robot-goals.toml")).unwrap();
    let head = text.split("[trees]").next().unwrap();
    std::fs::write(dir.join("s.toml"), format!("{head}[trees]\niibt = \"bad.xml\"\n")).unwrap();
    std::fs::write(
        dir.join("bad.xml"),
        r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><Bogus/></BehaviorTree></root>"#,
    )
    .unwrap();
    let swarm = format!("bad{}", std::process::id());
    let out = Command::new(bin())
        .arg("run")
        .arg(dir.join("s.toml"))
        .args(["--port", "0", "--swarm", &swarm])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.xml:1:48: unknown node type \"Bogus\""), "{err}");
    assert!(processes_with(&format!("--swarm {swarm}")).is_empty(), "a daemon was started");
    let _ = std::fs::remove_dir_all(&dir);
    // robots as clients of the world do not hear each other over TLS
    let out = Command::new(bin())
        .arg("run")
        .args(["--port", "0", "--swarm", &swarm, "--via-world", "--secure"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--via-world with --secure"));
    assert!(processes_with(&format!("--swarm {swarm}")).is_empty(), "a daemon was started");
}

/// `iibt world --exit` with two robots linked to it: the world's exit code
/// once the run ended (every daemon is stopped either way).
/// The exit code of `child` once it exits, or `None` (and it is killed)
/// after `limit`.
fn exit_code_within(child: &mut std::process::Child, limit: Duration) -> Option<i32> {
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st.code();
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn world_exit_code(scenario: &std::path::Path) -> Option<i32> {
    let port = iibt_daemon::ports::free_port().unwrap();
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut world = Command::new(bin())
        .arg("world")
        .arg("--scenario")
        .arg(scenario)
        .args(["--mode", "router", "--listen", &ep, "--period-ms", "30", "--exit", "--swarm", "exitcode"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let robots: Vec<_> = ["r1", "r2"]
        .iter()
        .map(|id| {
            Command::new(bin())
                .arg("robot")
                .arg("--scenario")
                .arg(scenario)
                .args(["--id", id, "--connect", &ep, "--stay", "--swarm", "exitcode"])
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    let code = exit_code_within(&mut world, Duration::from_secs(40));
    for mut r in robots {
        let _ = r.kill();
        let _ = r.wait();
    }
    code
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_world_with_exit_ends_with_the_runs_verdict() {
    let _one = ONE_AT_A_TIME.lock().await;
    assert_eq!(world_exit_code(&scenario("two-robot-goals.toml")), Some(0), "a run that succeeds");
    // the same run with too few steps to finish
    let dir = std::env::temp_dir().join(format!("iibt-exit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scenario("two-robot-goals.toml")).unwrap();
    let short: String = text
        .lines()
        .map(|l| if l.starts_with("max_steps") { "max_steps = 2" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    let file = dir.join("short.toml");
    std::fs::write(&file, short).unwrap();
    std::fs::create_dir_all(dir.join("trees")).unwrap();
    for tree in ["navigation-iibt.xml", "navigation-traditional.xml"] {
        std::fs::copy(scenario("trees").join(tree), dir.join("trees").join(tree)).unwrap();
    }
    assert_eq!(world_exit_code(&file), Some(1), "a run out of steps");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A swarm with no direct link between any two daemons: the world and the
/// robots are clients of `iibt router`, which carries everything, all
/// started at once. (It failed now and then while the world, unlike the
/// robots, gave up at once when the router did not listen yet: exit 1.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_swarm_whose_only_links_go_through_iibt_router_finishes() {
    let _one = ONE_AT_A_TIME.lock().await;
    let ep = format!("tcp/127.0.0.1:{}", iibt_daemon::ports::free_port().unwrap());
    let swarm = format!("hub{}", std::process::id());
    let file = scenario("two-robot-goals.toml");
    let logs = std::env::temp_dir().join(format!("iibt-{swarm}"));
    std::fs::create_dir_all(&logs).unwrap();
    let daemon = |args: &[&str]| {
        let id = args.iter().position(|a| *a == "--id").map_or(args[0], |k| args[k + 1]);
        let log = std::fs::File::create(logs.join(format!("{id}.log"))).unwrap();
        Command::new(bin()).args(args).args(["--swarm", &swarm]).stderr(log).spawn().unwrap()
    };
    let mut router = daemon(&["router", "--listen", &ep]);
    let file_arg = file.display().to_string();
    let mut world = daemon(&["world", "--scenario", &file_arg, "--mode", "client", "--connect", &ep, "--exit"]);
    let mut robots: Vec<_> = ["r1", "r2"]
        .iter()
        .map(|id| daemon(&["robot", "--scenario", &file_arg, "--id", id, "--mode", "client", "--connect", &ep]))
        .collect();
    let code = exit_code_within(&mut world, Duration::from_secs(40));
    for r in robots.iter_mut().chain([&mut router]) {
        let _ = r.kill();
        let _ = r.wait();
    }
    let said: String = std::fs::read_dir(&logs)
        .unwrap()
        .flatten()
        .map(|f| format!("== {}\n{}", f.path().display(), std::fs::read_to_string(f.path()).unwrap_or_default()))
        .collect();
    assert_eq!(code, Some(0), "the world's verdict through the router\n{said}");
    let _ = std::fs::remove_dir_all(&logs);
}

/// The runs whose files are in `dir`, by name (the swarm each names).
fn run_files(dir: &std::path::Path) -> Vec<String> {
    let swarm = |p: std::path::PathBuf| -> Option<String> {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
        v["swarm"].as_str().map(String::from)
    };
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .filter_map(swarm)
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_runs_on_one_host_each_have_a_ctl_that_reaches_only_their_own() {
    let _one = ONE_AT_A_TIME.lock().await;
    let runs = std::env::temp_dir().join(format!("iibt-runs-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&runs);
    // neither names a port nor a swarm: each gets its own. Each lasts
    // 10 s or more (the factory's 28 steps, two-robot-goals' 6 at 2 s),
    // so that both still run while ctl asks, however loaded the machine
    let start = |file: &str, period_ms: &str| {
        Command::new(bin())
            .arg("run")
            .arg(scenario(file))
            .args(["--json", "--period-ms", period_ms])
            .env("IIBT_RUNS_DIR", &runs)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let first = start("factory.toml", "400");
    let a = wait_for(Duration::from_secs(30), || async { run_files(&runs).pop() }).await.expect("no run file");
    let second = start("two-robot-goals.toml", "2000");
    let both = wait_for(Duration::from_secs(30), || async { Some(run_files(&runs)).filter(|f| f.len() == 2) }).await;
    let b = both.expect("no second run file").into_iter().find(|n| *n != a).unwrap();
    // the status once the run's world and its `robots` answer (its file
    // comes first, and a robot's answer may come after the world's)
    let ctl = |args: &[&str], robots: usize| {
        let until = Instant::now() + Duration::from_secs(30);
        loop {
            let out = Command::new(bin()).arg("ctl").args(args).env("IIBT_RUNS_DIR", &runs).output().unwrap();
            let v = serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap_or_default();
            let answered = v["robots"].as_array().map_or(0, Vec::len);
            if (!v["world"].is_null() && answered >= robots) || Instant::now() > until {
                assert!(out.status.success(), "ctl {args:?}: {}", String::from_utf8_lossy(&out.stderr));
                return v;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    };
    let robots = |v: &serde_json::Value| -> Vec<String> {
        v["robots"].as_array().unwrap().iter().map(|r| r["robot"].as_str().unwrap().to_string()).collect()
    };
    let of_b = ctl(&["--run", &b, "status", "--json"], 2);
    assert_eq!(
        (of_b["swarm"].as_str(), of_b["world"]["scenario"].as_str()),
        (Some(b.as_str()), Some("two-robot-goals"))
    );
    assert_eq!(robots(&of_b), ["r1", "r2"]);
    let of_a = ctl(&["--run", &a, "status", "--json"], 3);
    assert_eq!((of_a["swarm"].as_str(), of_a["world"]["scenario"].as_str()), (Some(a.as_str()), Some("factory")));
    assert_eq!(robots(&of_a), ["r1", "r2", "r3"]);
    // without --run: the newest of this user's runs, and said which
    let newest = ctl(&["status", "--json"], 0);
    assert_eq!(newest["run"]["name"].as_str(), Some(b.as_str()), "{newest}");
    for run in [first, second] {
        let out = run.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    assert!(run_files(&runs).is_empty(), "run files left: {:?}", run_files(&runs));
    let _ = std::fs::remove_dir_all(&runs);
}
