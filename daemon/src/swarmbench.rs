//! The swarm benchmarks of docs/BENCHMARKS.md:
//! - `latency`: an intention from one robot's session to another's over
//!   loopback TCP (encode, put, subscriber, decode, check: the daemons'
//!   path) against a raw Zenoh put of as many bytes to a subscriber, as
//!   round trips measured alternately in one run;
//! - `kill`: from SIGKILL of a robot daemon to its peers counting it gone
//!   and to their executing pi_wait (a scenario where nobody leaves to
//!   charge, so that every pi_wait is the kill's);
//! - `cpu`: the CPU time of N robot daemons (and of the world) while they
//!   tick at the scenario's rate.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, Context, Result};
use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use iibt_swarm::wire::intention_in;
use serde_json::json;
use tokio::time::Instant;
use zenoh::query::QueryTarget;

use crate::launch::{free_port, launch, Launch, Plan};
use crate::load::{load, TreeKind};
use crate::net::{self, Incoming, Outgoing};

fn peer_config(listen: Option<u16>, connect: &[String]) -> Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let z = |e: zenoh::Error| anyhow!("zenoh config: {e}");
    c.insert_json5("mode", "\"peer\"").map_err(z)?;
    c.insert_json5("scouting/multicast/enabled", "false").map_err(z)?;
    // loopback only: zenoh's default would listen on every interface
    let p = listen.unwrap_or(0);
    c.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{p}\"]")).map_err(z)?;
    if !connect.is_empty() {
        c.insert_json5("connect/endpoints", &serde_json::to_string(connect)?).map_err(z)?;
    }
    Ok(c)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// A factory-sized intention: three factors, eight steps, the top five.
fn sample_intention(robot: &str, tick: u64) -> wire::Intention {
    let factors: Vec<String> = ["r1", "r2", "r3"].iter().map(|s| s.to_string()).collect();
    wire::Intention {
        robot: robot.into(),
        tick,
        policy: "via p4 goal p26 | goal p32 path 0 | via p35 goal p24".into(),
        steps: (0..8).map(|_| vec!["right".into(), "wait".into(), "up".into()]).collect(),
        factors,
        top: (0..5).map(|k| (format!("via p4 goal p26 | goal p32 path {k} | wait"), 0.2)).collect(),
        goal: Some(26),
        parts: vec![
            wire::Meaning::Goal { goal: 26, rank: 0, waits: 0, via: Some(4) },
            wire::Meaning::Goal { goal: 32, rank: 0, waits: 0, via: None },
            wire::Meaning::Goal { goal: 24, rank: 0, waits: 0, via: Some(35) },
        ],
        assigned: Some(26),
    }
}

/// Round trips (microseconds) of raw puts and of intentions, alternately.
pub async fn latency(messages: usize) -> Result<(Vec<f64>, Vec<f64>, usize)> {
    let z = |e: zenoh::Error| anyhow!("zenoh: {}", net::brief(&e));
    let port = free_port()?;
    let a = zenoh::open(peer_config(Some(port), &[])?).await.map_err(z)?;
    let b = zenoh::open(peer_config(None, &[format!("tcp/127.0.0.1:{port}")])?).await.map_err(z)?;
    let swarm = format!("bench{}", std::process::id());
    let (raw_ping, raw_pong) = (format!("iibt/{swarm}/raw/ping"), format!("iibt/{swarm}/raw/pong"));
    let (ping_key, pong_key) =
        (keys::robot(&swarm, "r1", RobotTopic::Intention), keys::robot(&swarm, "r2", RobotTopic::Intention));
    let size = Outgoing::new("r1").wrap(sample_intention("r1", 0))?.len();

    // b echoes: raw bytes back as they are; an intention decoded, checked
    // and answered with its own, as a robot daemon reads and announces
    let b_raw = b.declare_subscriber(&raw_ping).await.map_err(z)?;
    let b_int = b.declare_subscriber(&ping_key).await.map_err(z)?;
    let b_raw_pub = b.declare_publisher(raw_pong.clone()).await.map_err(z)?;
    // as the robot daemons declare theirs
    let block = zenoh::qos::CongestionControl::Block;
    let b_int_pub = b.declare_publisher(pong_key.clone()).congestion_control(block).await.map_err(z)?;
    let echo = tokio::spawn(async move {
        let mut out = Outgoing::new("r2");
        let mut incoming = Incoming::default();
        loop {
            tokio::select! {
                s = b_raw.recv_async() => {
                    let Ok(s) = s else { break };
                    if b_raw_pub.put(s.payload().to_bytes().into_owned()).await.is_err() { break }
                }
                s = b_int.recv_async() => {
                    let Ok(s) = s else { break };
                    let Some(e) = incoming.open::<wire::Intention>(s.key_expr().as_str(), &s.payload().to_bytes()) else { continue };
                    let tick = e.body.tick;
                    if intention_in(e.body, 49).is_err() { continue }
                    let Ok(bytes) = out.wrap(sample_intention("r2", tick)) else { break };
                    if b_int_pub.put(bytes).await.is_err() { break }
                }
            }
        }
    });
    let a_raw = a.declare_subscriber(&raw_pong).await.map_err(z)?;
    let a_int = a.declare_subscriber(&pong_key).await.map_err(z)?;
    let a_raw_pub = a.declare_publisher(&raw_ping).await.map_err(z)?;
    let a_int_pub = a.declare_publisher(&ping_key).congestion_control(block).await.map_err(z)?;
    // until b's subscribers are known to a
    let ready = Instant::now() + Duration::from_secs(10);
    loop {
        a_raw_pub.put(vec![0u8; size]).await.map_err(z)?;
        if tokio::time::timeout(Duration::from_millis(100), a_raw.recv_async()).await.is_ok() {
            break;
        }
        if Instant::now() > ready {
            return Err(anyhow!("the two sessions did not connect within 10 s"));
        }
    }
    let mut out = Outgoing::new("r1");
    let mut incoming = Incoming::default();
    let (mut raw, mut ours) = (Vec::with_capacity(messages), Vec::with_capacity(messages));
    let limit = Duration::from_secs(2);
    for k in 0..messages + messages / 10 {
        let warm = k < messages / 10;
        let t = Instant::now();
        a_raw_pub.put(vec![k as u8; size]).await.map_err(z)?;
        tokio::time::timeout(limit, a_raw.recv_async())
            .await
            .context("a raw pong was lost")?
            .map_err(|e| anyhow!("{e}"))?;
        let dt = t.elapsed();
        if !warm {
            raw.push(dt.as_secs_f64() * 1e6);
        }
        let t = Instant::now();
        a_int_pub.put(out.wrap(sample_intention("r1", k as u64))?).await.map_err(z)?;
        let s = tokio::time::timeout(limit, a_int.recv_async())
            .await
            .context("an intention's answer was lost")?
            .map_err(|e| anyhow!("{e}"))?;
        let e = incoming.open::<wire::Intention>(s.key_expr().as_str(), &s.payload().to_bytes());
        let ok = e.map(|e| intention_in(e.body, 49).is_ok()).unwrap_or(false);
        let dt = t.elapsed();
        if !ok {
            return Err(anyhow!("an answer did not decode"));
        }
        if !warm {
            ours.push(dt.as_secs_f64() * 1e6);
        }
    }
    echo.abort();
    net::close(a, Duration::from_secs(1)).await;
    net::close(b, Duration::from_secs(1)).await;
    Ok((raw, ours, size))
}

/// Prints the latency table (or JSON).
pub fn print_latency(messages: usize, json_out: bool) -> Result<()> {
    let (mut raw, mut ours, size) = net::runtime()?.block_on(latency(messages))?;
    raw.sort_by(f64::total_cmp);
    ours.sort_by(f64::total_cmp);
    // one way: half a round trip
    let stat = |v: &[f64], p: f64| percentile(v, p) / 2.0;
    let ratio = stat(&ours, 0.5) / stat(&raw, 0.5);
    let mut out = std::io::stdout().lock();
    if json_out {
        let row = |v: &[f64]| json!({"p50_us": stat(v, 0.5), "p90_us": stat(v, 0.9), "p99_us": stat(v, 0.99)});
        writeln!(
            out,
            "{}",
            json!({"messages": messages, "bytes": size, "raw": row(&raw), "intention": row(&ours), "ratio_p50": ratio})
        )?;
    } else {
        writeln!(out, "one way, loopback TCP, {messages} round trips each, {size}-byte messages, alternating")?;
        writeln!(out, "| path | p50 µs | p90 µs | p99 µs |")?;
        writeln!(out, "|---|---|---|---|")?;
        for (name, v) in [("raw zenoh put -> subscriber", &raw), ("intention (envelope, postcard, checks)", &ours)] {
            writeln!(out, "| {name} | {:.1} | {:.1} | {:.1} |", stat(v, 0.5), stat(v, 0.9), stat(v, 0.99))?;
        }
        writeln!(out, "ratio of medians: {ratio:.3}")?;
    }
    Ok(())
}

async fn ask<T: serde::de::DeserializeOwned>(s: &zenoh::Session, key: &str) -> Option<T> {
    let replies = s.get(key).target(QueryTarget::All).timeout(Duration::from_millis(500)).await.ok()?;
    let reply = replies.recv_async().await.ok()?;
    let sample = reply.result().ok()?;
    iibt_proto::decode::<T>(&sample.payload().to_bytes()).ok().map(|e| e.body)
}

fn plan_for<'a>(
    scenario: Option<&'a Path>,
    ids: Vec<String>,
    swarm: &'a str,
    period_ms: u64,
    tree: TreeKind,
    logs: &'a Path,
) -> Plan<'a> {
    Plan {
        scenario,
        ids,
        swarm,
        port: 0,
        seed: None,
        period_ms: Some(period_ms),
        tree,
        logs,
        certs: None,
        via_world: false,
    }
}

/// One SIGKILL: milliseconds until each peer counts the robot gone and
/// until each executes pi_wait.
async fn one_kill(scenario: &Path, period_ms: u64, run: u32) -> Result<Vec<(String, f64, f64)>> {
    let loaded = load(Some(scenario), TreeKind::Iibt)?;
    let ids: Vec<String> = loaded.scenario.robots.iter().map(|r| r.id.clone()).collect();
    let swarm = format!("kill{}x{run}", std::process::id());
    let logs = std::env::temp_dir().join(format!("iibt-bench-{swarm}"));
    let Launch { mut children, world_endpoint, robot_endpoints, .. } =
        launch(&plan_for(Some(scenario), ids.clone(), &swarm, period_ms, TreeKind::Iibt, &logs))?;
    let mut eps = vec![world_endpoint];
    eps.extend(robot_endpoints);
    let s = zenoh::open(peer_config(None, &eps)?).await.map_err(|e| anyhow!("zenoh: {e}"))?;
    let started = Instant::now();
    let victim = ids[0].clone();
    let peers: Vec<String> = ids[1..].to_vec();
    // the peers' waits before the kill, read first, so that the kill comes
    // right after the run is under way (a late kill in a short scenario
    // finds the peers done, with nothing left to wait for)
    let mut before = Vec::new();
    for p in &peers {
        let r = loop {
            if let Some(r) = ask::<wire::RobotState>(&s, &keys::robot(&swarm, p, RobotTopic::State)).await {
                break r;
            }
            if started.elapsed() > Duration::from_secs(30) {
                return Err(anyhow!("{p} did not answer (logs in {})", logs.display()));
            }
            tokio::time::sleep(Duration::from_millis(5)).await;
        };
        before.push(r.waits);
    }
    loop {
        let w: Option<wire::WorldState> = ask(&s, &keys::world(&swarm, "state")).await;
        if w.is_some_and(|w| w.tick >= 1) {
            break;
        }
        if started.elapsed() > Duration::from_secs(30) {
            return Err(anyhow!("the swarm did not start (logs in {})", logs.display()));
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let t0 = Instant::now();
    children.kill(&victim)?;
    let mut out: Vec<(String, Option<f64>, Option<f64>)> = peers.iter().map(|p| (p.clone(), None, None)).collect();
    while out.iter().any(|(_, a, w)| a.is_none() || w.is_none()) && t0.elapsed() < Duration::from_secs(10) {
        for (k, (p, gone, waited)) in out.iter_mut().enumerate() {
            if gone.is_some() && waited.is_some() {
                continue;
            }
            let Some(r) = ask::<wire::RobotState>(&s, &keys::robot(&swarm, p, RobotTopic::State)).await else {
                continue;
            };
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            if gone.is_none() && !r.alive.contains(&victim) {
                *gone = Some(ms);
            }
            if waited.is_none() && r.waits > before[k] {
                *waited = Some(ms);
            }
        }
    }
    children.stop();
    net::close(s, Duration::from_secs(1)).await;
    let _ = std::fs::remove_dir_all(&logs);
    out.into_iter()
        .map(|(p, a, w)| match (a, w) {
            (Some(a), Some(w)) => Ok((p, a, w)),
            _ => Err(anyhow!("{p} did not notice within 10 s")),
        })
        .collect()
}

/// Prints the SIGKILL-to-wait table.
pub fn print_kill(scenario: &Path, runs: u32, period_ms: u64, json_out: bool) -> Result<()> {
    let rt = net::runtime()?;
    let mut rows = Vec::new();
    for run in 0..runs {
        for (peer, gone, waited) in rt.block_on(one_kill(scenario, period_ms, run))? {
            rows.push((run, peer, gone, waited));
        }
    }
    let mut gone: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let mut waited: Vec<f64> = rows.iter().map(|r| r.3).collect();
    gone.sort_by(f64::total_cmp);
    waited.sort_by(f64::total_cmp);
    let mut out = std::io::stdout().lock();
    if json_out {
        let list: Vec<_> =
            rows.iter().map(|r| json!({"run": r.0, "peer": r.1, "gone_ms": r.2, "wait_ms": r.3})).collect();
        writeln!(
            out,
            "{}",
            json!({"period_ms": period_ms, "runs": list,
            "gone_ms": {"p50": percentile(&gone, 0.5), "max": percentile(&gone, 1.0)},
            "wait_ms": {"p50": percentile(&waited, 0.5), "max": percentile(&waited, 1.0)}})
        )?;
    } else {
        let peers: Vec<&str> = rows.iter().filter(|r| r.0 == 0).map(|r| r.1.as_str()).collect();
        writeln!(
            out,
            "{}, its first robot SIGKILLed at step 1, world period {period_ms} ms, {runs} runs, peers {}",
            scenario.display(),
            peers.join(", ")
        )?;
        writeln!(out, "| | p50 ms | max ms |")?;
        writeln!(out, "|---|---|---|")?;
        writeln!(out, "| alive set without it | {:.1} | {:.1} |", percentile(&gone, 0.5), percentile(&gone, 1.0))?;
        writeln!(out, "| executing pi_wait | {:.1} | {:.1} |", percentile(&waited, 0.5), percentile(&waited, 1.0))?;
    }
    Ok(())
}

/// Utime + stime of a process, seconds.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // the fields after the command name, which is in parentheses
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf has no preconditions
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    Some(ticks / if hz > 0 { hz as f64 } else { 100.0 })
}

/// CPU of the robot daemons and of the world while a run goes on.
pub fn print_cpu(scenario: &Path, tree: TreeKind, seconds: u64, via_world: bool, json_out: bool) -> Result<()> {
    let loaded = load(Some(scenario), tree)?;
    let ids: Vec<String> = loaded.scenario.robots.iter().map(|r| r.id.clone()).collect();
    let period = loaded.scenario.tick_ms;
    let swarm = format!("cpu{}", std::process::id());
    let logs: PathBuf = std::env::temp_dir().join(format!("iibt-bench-{swarm}"));
    let rt = net::runtime()?;
    let plan = Plan { via_world, ..plan_for(Some(scenario), ids.clone(), &swarm, period, tree, &logs) };
    let Launch { mut children, world_endpoint, .. } = launch(&plan)?;
    let measured = rt.block_on(async {
        let s = zenoh::open(peer_config(None, &[world_endpoint])?).await.map_err(|e| anyhow!("zenoh: {e}"))?;
        // the world's own step messages time the window: polling its state
        // added the query's latency to the window's end (a 23-step run
        // read 9.2 steps/s where the world kept its 10)
        let steps = s.declare_subscriber(keys::world(&swarm, "step")).await.map_err(|e| anyhow!("zenoh: {e}"))?;
        let pids = children.pids();
        let cpu = || -> Vec<f64> { pids.iter().map(|(_, p)| cpu_seconds(*p).unwrap_or(0.0)).collect() };
        let mut incoming = Incoming::default();
        let started = Instant::now();
        // (step, when it arrived, the daemons' CPU then): the first from
        // step 2 on (past the start), and the latest
        let mut first: Option<(u64, Instant, Vec<f64>)> = None;
        let mut last: Option<(u64, Instant, Vec<f64>)> = None;
        let mut ended = None;
        // the time between consecutive steps, milliseconds
        let mut gaps: Vec<f64> = Vec::new();
        loop {
            // the window lasts `seconds`, and until a second step came
            // (a loaded machine may step slower than the window): 60 s at most
            let limit = match (&first, &last) {
                (Some((_, t0, _)), Some(_)) => *t0 + Duration::from_secs(seconds),
                (Some((_, t0, _)), None) => *t0 + Duration::from_secs(seconds.max(60)),
                (None, _) => started + Duration::from_secs(60),
            };
            let Ok(Ok(sample)) = tokio::time::timeout_at(limit, steps.recv_async()).await else { break };
            let key = sample.key_expr().as_str().to_string();
            let Some(e) = incoming.open::<wire::Step>(&key, &sample.payload().to_bytes()) else { continue };
            if e.body.finished.is_some() {
                // the end comes a period after the last step, on its tick
                ended = e.body.finished;
                break;
            }
            let now = (e.body.tick, Instant::now(), cpu());
            if e.body.tick < 2 {
                continue;
            }
            if let Some((_, t, _)) = last.as_ref().or(first.as_ref()) {
                gaps.push((now.1 - *t).as_secs_f64() * 1e3);
            }
            if first.is_none() {
                first = Some(now);
            } else {
                last = Some(now);
            }
        }
        net::close(s, Duration::from_secs(1)).await;
        let (Some((k0, t0, cpu0)), Some((k1, t1, cpu1))) = (first, last) else {
            return Err(anyhow!("the swarm did not take two steps past its start (logs in {})", logs.display()));
        };
        let used: Vec<(String, f64)> =
            pids.iter().zip(cpu0.iter().zip(&cpu1)).map(|((n, _), (a, b))| (n.clone(), b - a)).collect();
        gaps.sort_by(f64::total_cmp);
        Ok::<_, anyhow::Error>((used, (t1 - t0).as_secs_f64(), k1 - k0, ended, gaps))
    });
    children.stop();
    let _ = std::fs::remove_dir_all(&logs);
    let (used, wall, steps, ended, gaps) = measured?;
    let robots: f64 = used.iter().filter(|(n, _)| n != "world").map(|(_, c)| c).sum();
    let world: f64 = used.iter().filter(|(n, _)| n == "world").map(|(_, c)| c).sum();
    let mut out = std::io::stdout().lock();
    let name = scenario.display();
    if json_out {
        writeln!(
            out,
            "{}",
            json!({"scenario": name.to_string(), "tree": tree.as_str(), "robots": ids.len(), "period_ms": period,
            "wall_s": wall, "steps": steps, "steps_per_s": steps as f64 / wall,
            "step_ms": {"p50": percentile(&gaps, 0.5), "p90": percentile(&gaps, 0.9), "max": percentile(&gaps, 1.0)},
            "via_world": via_world, "robot_cores": robots / wall, "world_cores": world / wall,
            "finished_in_window": ended.is_some(), "success": ended.as_ref().map(|f| f.success),
            "makespan": ended.as_ref().map(|f| f.makespan)})
        )?;
    } else {
        let how = if via_world { "clients of the world" } else { "a full mesh" };
        writeln!(out, "{name}, {} robot daemons ({how}), {} tree, world period {period} ms", ids.len(), tree.as_str())?;
        let end = match &ended {
            Some(f) => {
                format!(
                    ", the run ended in the window ({}, makespan {})",
                    if f.success { "success" } else { "failed" },
                    f.makespan
                )
            }
            None => String::new(),
        };
        writeln!(out, "over {wall:.1} s: {steps} steps ({:.1} per s){end}", steps as f64 / wall)?;
        writeln!(
            out,
            "a step: p50 {:.1} ms, p90 {:.1} ms, longest {:.1} ms",
            percentile(&gaps, 0.5),
            percentile(&gaps, 0.9),
            percentile(&gaps, 1.0)
        )?;
        writeln!(
            out,
            "robot daemons: {:.3} cores in total ({:.4} each); world: {:.3} cores",
            robots / wall,
            robots / wall / ids.len() as f64,
            world / wall
        )?;
    }
    Ok(())
}
