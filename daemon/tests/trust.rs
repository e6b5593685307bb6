//! Trust what arrives (docs/SECURITY.md, "What was tried, and what holds"): an attacker's
//! session, in Rust over the same Zenoh, against `iibt run` and the daemons,
//! plain and over mutual TLS. A forged end of the run is not believed by
//! the robots nor by `iibt run`; a reply naming another robot than its key
//! is not shown by `ctl`; a member's messages captured and sent again are
//! dropped and counted; a refused command says so; a robot's certificate
//! reads no other robot's observation.

mod swarm;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use serde_json::Value;
use swarm::*;

fn json(out: &std::process::Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!("not JSON ({e}): {}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
    })
}

/// A client session of the world at `endpoint`, plain or with `config`
/// (a configuration `iibt certs` wrote).
async fn attacker(endpoint: &str, config: Option<&Path>) -> zenoh::Session {
    let mut c = match config {
        Some(p) => zenoh::Config::from_file(p).unwrap(),
        None => zenoh::Config::default(),
    };
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("connect/endpoints", &serde_json::to_string(&[endpoint]).unwrap()).unwrap();
    // the world may not listen yet: try for a while
    for _ in 0..100 {
        if let Ok(s) = zenoh::open(c.clone()).await {
            return s;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("cannot reach {endpoint}");
}

type Steps = zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

/// The world's steps as they come.
async fn steps(s: &zenoh::Session, swarm: &str) -> Steps {
    s.declare_subscriber(keys::world(swarm, "step")).await.unwrap()
}

/// The first step at or after `tick`.
async fn step_at(rx: &mut Steps, tick: u64) -> wire::Step {
    let wait = async {
        loop {
            let sample = rx.recv_async().await.unwrap();
            if let Ok(e) = iibt_proto::decode::<wire::Step>(&sample.payload().to_bytes()) {
                if e.body.tick >= tick {
                    return e.body;
                }
            }
        }
    };
    tokio::time::timeout(Duration::from_secs(60), wait).await.expect("the world did not reach the step")
}

/// The world's end of the run at `step`, as a forger writes it: success,
/// at the step it saw, with the robots where that step put them.
fn forged_end(step: &wire::Step) -> wire::Step {
    wire::Step { finished: Some(wire::Finished { success: true, makespan: step.tick }), ..step.clone() }
}

/// `iibt run SCENARIO` with `args` as a child, its output piped.
fn iibt_run(scenario_file: &str, port: u16, swarm: &str, args: &[&str]) -> std::process::Child {
    Command::new(bin())
        .arg("run")
        .arg(scenario(scenario_file))
        .args(["--json", "--port", &port.to_string(), "--swarm", swarm])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn sim(scenario_file: &str) -> Value {
    json(&Command::new(bin()).arg("sim").arg(scenario(scenario_file)).arg("--json").output().unwrap())
}

fn same_run(run: &std::process::Output, sim: &Value, what: &str) {
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{what}: iibt run failed: {stderr}");
    let run = json(run);
    for k in ["success", "makespan", "violations", "robots", "decisions", "messages"] {
        if run[k] != sim[k] {
            // the first entry that differs, not two whole records
            let (a, b) = (run[k].as_array(), sim[k].as_array());
            let first = a.zip(b).and_then(|(a, b)| (0..a.len().max(b.len())).find(|&i| a.get(i) != b.get(i)));
            let at = |v: Option<&Vec<Value>>, i: usize| v.and_then(|v| v.get(i)).cloned().unwrap_or(Value::Null);
            match first {
                Some(i) => panic!("{what}: {k}[{i}] differs: run {} sim {}\n{stderr}", at(a, i), at(b, i)),
                None => panic!("{what}: {k} differs: run {} sim {}\n{stderr}", run[k], sim[k]),
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_forged_end_does_not_end_a_plain_run() {
    let _one = ONE_AT_A_TIME.lock().await;
    let port = iibt_daemon::ports::free_port().unwrap();
    let swarm = format!("forged{}", std::process::id());
    let expected = sim("factory.toml");
    let child = iibt_run("factory.toml", port, &swarm, &["--period-ms", "120"]);
    let s = attacker(&format!("tcp/127.0.0.1:{port}"), None).await;
    let mut rx = steps(&s, &swarm).await;
    let seen = step_at(&mut rx, 3).await;
    // one message from anyone who reaches the port, named as the world's
    s.put(keys::world(&swarm, "step"), envelope_from("world", forged_end(&seen))).await.unwrap();
    let run = tokio::task::spawn_blocking(move || child.wait_with_output()).await.unwrap().unwrap();
    s.close().await.unwrap();
    same_run(&run, &expected, "a forged end");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("refused a step that says the run ended"), "{stderr}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn robots_do_not_leave_on_a_forged_end() {
    let _one = ONE_AT_A_TIME.lock().await;
    // the robots exit when they believe the run ended (no --stay)
    let mut sw = Swarm::start_staying("two-robot-goals.toml", &["r1", "r2"], 200, true, false);
    let s = sw.session().await;
    let mut rx = steps(&s, &sw.name).await;
    let seen = step_at(&mut rx, 1).await;
    let step_key = keys::world(&sw.name, "step");
    s.put(&step_key, envelope_from("world", forged_end(&seen))).await.unwrap();
    // a failure before the step limit is not believed either
    let failed = wire::Step { finished: Some(wire::Finished { success: false, makespan: seen.tick }), ..seen.clone() };
    s.put(&step_key, envelope_from("world", failed)).await.unwrap();
    let counted = wait_for(Duration::from_secs(10), || async {
        let r1 = robot_state(&s, &sw.name, "r1").await?;
        (r1.dropped.false_ends >= 2).then_some(r1)
    })
    .await;
    assert!(counted.is_some(), "r1 did not count the false ends\n{}", sw.logs());
    let left: Vec<String> =
        sw.robots.iter_mut().filter_map(|(id, c)| c.try_wait().unwrap().map(|_| id.clone())).collect();
    assert!(left.is_empty(), "{left:?} left on a forged end\n{}", sw.logs());
    succeeded(&s, &sw, Duration::from_secs(30)).await;
    s.close().await.unwrap();
}

/// The swarm's steps captured while a run goes on, to send again later.
type Captured = Arc<Mutex<Vec<(String, Vec<u8>)>>>;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replayed_messages_are_dropped_and_the_record_is_the_simulators() {
    let _one = ONE_AT_A_TIME.lock().await;
    let port = iibt_daemon::ports::free_port().unwrap();
    let swarm = format!("replay{}", std::process::id());
    let logs = std::env::temp_dir().join(format!("iibt-trust-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&logs);
    let expected = sim("factory.toml");
    let logs_arg = logs.display().to_string();
    let child = iibt_run("factory.toml", port, &swarm, &["--secure", "--period-ms", "150", "--logs", &logs_arg]);
    let certs: PathBuf = logs.join("certs");
    let endpoint = format!("tls/127.0.0.1:{port}");
    // the certificates appear once iibt run made them
    let ctl = certs.join("ctl.json5");
    assert!(wait_for(Duration::from_secs(30), || async { ctl.exists().then_some(()) }).await.is_some());
    assert!(!certs.join("ca.key").exists(), "the CA's key is left in the run's folder");
    let reader = attacker(&endpoint, Some(&ctl)).await;
    let mut rx = steps(&reader, &swarm).await;
    let captured: Captured = Arc::default();
    let c = captured.clone();
    let sub = reader
        .declare_subscriber(format!("iibt/{swarm}/robot/r1/*"))
        .callback(move |sample| {
            c.lock().unwrap().push((sample.key_expr().to_string(), sample.payload().to_bytes().into_owned()));
        })
        .await
        .unwrap();
    step_at(&mut rx, 5).await;
    drop(sub);
    let taken: Vec<(String, Vec<u8>)> = captured.lock().unwrap().clone();
    assert!(taken.len() >= 6, "captured {} of r1's messages", taken.len());
    step_at(&mut rx, 9).await;
    // sent again, three times, with r1's own certificate: let through by
    // the access rules (r1 may publish there), dropped by the receivers
    let r1 = attacker(&endpoint, Some(&certs.join("r1.json5"))).await;
    for _ in 0..3 {
        for (key, bytes) in &taken {
            r1.put(key, bytes.clone()).congestion_control(zenoh::qos::CongestionControl::Block).await.unwrap();
        }
    }
    let replayed = wait_for(Duration::from_secs(10), || async {
        let r2 = robot_state(&reader, &swarm, "r2").await?;
        (r2.dropped.replayed > 0).then_some(r2.dropped)
    })
    .await;
    let run = tokio::task::spawn_blocking(move || child.wait_with_output()).await.unwrap().unwrap();
    for s in [reader, r1] {
        s.close().await.unwrap();
    }
    let replayed = replayed.unwrap_or_else(|| panic!("r2 counted no replay\n{}", String::from_utf8_lossy(&run.stderr)));
    assert_eq!((replayed.misattributed, replayed.garbage), (0, 0), "{replayed:?}");
    same_run(&run, &expected, "a replay");
    let _ = std::fs::remove_dir_all(&logs);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_forged_state_reply_and_a_refused_command_are_said() {
    let _one = ONE_AT_A_TIME.lock().await;
    let (sw, admin) = Swarm::start_secure_watched("factory.toml", &["r1", "r2", "r3"], 300).await;
    let certs = sw.certs.clone().unwrap();
    let name = sw.name.clone();

    // r2's certificate answers its own state query with a body that names r1
    let insider = sw.session_with(&certs.join("r2.json5")).await;
    let reply_key = keys::robot(&name, "r2", RobotTopic::State);
    let fake = robot_state(&admin, &name, "r1").await.unwrap();
    let fake = wire::RobotState { policy: Some("FORGED".into()), ..fake };
    let body = envelope_from("r2", fake);
    let key = reply_key.clone();
    let _queryable = insider
        .declare_queryable(&reply_key)
        .callback(move |q| {
            let (key, body) = (key.clone(), body.clone());
            tokio::spawn(async move {
                let _ = q.reply(&key, body).await;
            });
        })
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let status = sw.ctl_as(&certs.join("ctl.json5"), &["status", "--json"]);
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(status.status.success(), "ctl status: {stderr}");
    let v = json(&status);
    let robots: Vec<&str> = v["robots"].as_array().unwrap().iter().map(|r| r["robot"].as_str().unwrap()).collect();
    assert_eq!(robots, ["r1", "r2", "r3"], "{v}");
    assert!(!v.to_string().contains("FORGED"), "ctl showed the forged reply: {v}");
    assert!(stderr.contains("dropped 1 answer(s)") && stderr.contains("on robot \"r2\"'s key"), "{stderr}");

    // r2's certificate says the run ended, as the world: denied at every
    // daemon it reaches, counted there, and the run goes on
    let mut rx = steps(&admin, &name).await;
    let seen = step_at(&mut rx, 3).await;
    let block = zenoh::qos::CongestionControl::Block;
    let before = robot_state(&admin, &name, "r1").await.unwrap().dropped.denied;
    let forged = envelope_from("world", forged_end(&seen));
    insider.put(keys::world(&name, "step"), forged).congestion_control(block).await.unwrap();
    let counted = wait_for(Duration::from_secs(10), || async {
        let r1 = robot_state(&admin, &name, "r1").await?;
        (r1.dropped.denied > before).then_some(r1)
    })
    .await;
    let r1 = counted.unwrap_or_else(|| panic!("r1 did not count the denied end\n{}", sw.logs()));
    assert_eq!(r1.dropped.false_ends, 0, "the forged end reached r1");

    // a robot's certificate reads its own observation, not another's
    let counter = |n: &Arc<AtomicU64>| {
        let n = n.clone();
        move |_: zenoh::sample::Sample| {
            n.fetch_add(1, Ordering::Relaxed);
        }
    };
    let (of_r1, of_r2) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let _o1 = insider.declare_subscriber(keys::world_observation(&name, "r1")).callback(counter(&of_r1)).await.unwrap();
    let _o2 = insider.declare_subscriber(keys::world_observation(&name, "r2")).callback(counter(&of_r2)).await.unwrap();
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert!(of_r2.load(Ordering::Relaxed) > 0, "r2's certificate did not hear its own observation\n{}", sw.logs());
    assert_eq!(of_r1.load(Ordering::Relaxed), 0, "r2's certificate read r1's observation");

    // a read-only ctl's command: refused, and said so; the world counts it
    let denied = sw.ctl_as(&certs.join("ctl.json5"), &["pause"]);
    let said = String::from_utf8_lossy(&denied.stderr);
    assert!(!denied.status.success(), "a read-only ctl paused the world");
    assert!(said.contains("refused") && said.contains("ctl-admin"), "{said}");
    let w = wait_for(Duration::from_secs(10), || async {
        world_state(&admin, &name).await.filter(|w| w.dropped.denied > 0)
    })
    .await;
    assert!(w.is_some_and(|w| !w.paused), "the world did not count the denial\n{}", sw.logs());
    assert!(sw.logs().contains("the access rules denied"), "no denial in the logs\n{}", sw.logs());
    let status = sw.ctl_as(&certs.join("ctl.json5"), &["status"]);
    assert!(String::from_utf8_lossy(&status.stdout).contains("denied by the access rules"));

    succeeded(&admin, &sw, Duration::from_secs(60)).await;
    for s in [insider, admin] {
        s.close().await.unwrap();
    }
}
