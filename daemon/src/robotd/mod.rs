//! `iibt robot --scenario S --id r1`: one robot of a scenario as a daemon.
//! The same `Robot::tick` as `iibt sim`, fed from Zenoh: the world's
//! observations on `world/obs/<id>`, the peers' reports of their ticks
//! (their intentions in them), and the alive set from the liveliness
//! tokens `alive/*` (its own left out). It ticks once per observation (the
//! world paces the steps at the scenario's rate) and publishes its report
//! of the tick, its intention alone (for watchers), its summary and its
//! action request; `robot/<id>/state` answers with its whole state.
//!
//! The logic is `iibt_swarm::robot` (no network); this file moves bytes.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{anyhow, Result};
use iibt::robot::{Extensions, Robot};
use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use tokio::time::Instant;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::error::BadInput;
use crate::load::{load, setup_error, TreeKind};
use crate::net::{self, Incoming, Mode, Outgoing, Why, ZenohArgs};
use iibt_swarm::robot::{Driver, Outputs};

/// Arguments of `iibt robot`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML); default: the built-in factory scenario.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Which robot of the scenario this daemon is.
    #[arg(long)]
    id: String,
    /// Which of the scenario's trees it runs.
    #[arg(long, value_enum, default_value_t = TreeKind::Iibt)]
    tree: TreeKind,
    /// How long to wait for a silent peer's report of a step before
    /// ticking without it (milliseconds).
    #[arg(long, default_value_t = iibt_swarm::robot::DEFAULT_PEER_TIMEOUT_MS, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    peer_timeout_ms: u64,
    /// Keep serving after the world announced the end of the run (by
    /// default the daemon then exits 0).
    #[arg(long)]
    stay: bool,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs `iibt robot`.
pub fn run(args: &Args, ext: &Extensions) -> Result<ExitCode> {
    net::init_tracing("warn,iibt=info");
    let loaded = load(args.scenario.as_deref(), args.tree)?;
    let scenario = loaded.scenario;
    let Some(index) = scenario.robots.iter().position(|r| r.id == args.id) else {
        let ids: Vec<&str> = scenario.robots.iter().map(|r| r.id.as_str()).collect();
        return Err(BadInput(format!(
            "--id {}: {} has no such robot (it has {})",
            args.id,
            loaded.name,
            ids.join(", ")
        ))
        .into());
    };
    if !keys::is_valid_chunk(&args.id) {
        return Err(BadInput(format!("--id {:?}: expected a name without / * $ ? #", args.id)).into());
    }
    let robot = Robot::with(&scenario, index, &loaded.forest, ext, None).map_err(|e| setup_error(&loaded.name, e))?;
    let ids = scenario.robots.iter().map(|r| r.id.clone()).collect();
    let mut driver = Driver::new(robot, ids, scenario.map.cells(), scenario.tick_ms);
    driver.set_step_limit(scenario.max_steps);
    // the config is checked before anything starts
    args.zenoh.config(Mode::Peer)?;
    net::runtime()?.block_on(serve(args, driver))?;
    Ok(ExitCode::SUCCESS)
}

/// A summary in its envelope; one too large for the wire (a huge team's
/// decisions) loses its decisions' C and L, then its candidates, then its
/// decisions, rather than not going out: the run's record waits for it.
fn wrap_summary(out: &mut Outgoing, mut s: wire::Summary) -> Result<Vec<u8>> {
    for attempt in 0..3 {
        match out.wrap(s.clone()) {
            Ok(bytes) => return Ok(bytes),
            Err(e) if attempt == 0 => {
                tracing::warn!("{}: summary too large ({e}); sending it without C and L", s.robot);
                s.decisions.iter_mut().for_each(|d| {
                    d.c.clear();
                    d.l.clear();
                });
            }
            Err(_) if attempt == 1 => s.decisions.iter_mut().for_each(|d| d.top.truncate(1)),
            Err(_) => {}
        }
    }
    s.decisions.clear();
    s.log.clear();
    out.wrap(s)
}

fn robot_of<'a>(key: &'a str, prefix: &str) -> Option<&'a str> {
    key.strip_prefix(prefix)?.split('/').next()
}

async fn serve(args: &Args, mut driver: Driver) -> Result<()> {
    let swarm = args.zenoh.swarm.as_str();
    let id = driver.id().to_string();
    let alive_prefix = format!("iibt/{swarm}/alive/");
    driver.set_peer_timeout(args.peer_timeout_ms);
    // the driver's clock: milliseconds since the daemon started
    let t0 = Instant::now();
    let now = || t0.elapsed().as_millis() as u64;
    let mut out = Outgoing::new(&id);
    let mut incoming = Incoming::default();
    let shutdown = net::shutdown_signal();
    tokio::pin!(shutdown);
    // what the driver said while the session was being opened again
    let mut carried: Vec<Outputs> = Vec::new();
    let z = |e: zenoh::Error| anyhow!("zenoh: {}", net::brief(&e));
    loop {
        let session = net::open_patiently(&args.zenoh, Mode::Peer, &args.id).await?;
        // subscribers first, so that whoever sees the token can reach them
        let observations = session.declare_subscriber(keys::world_observation(swarm, &id)).await.map_err(z)?;
        // the peers' reports of their ticks, their intentions in them; their
        // summaries are for the run's record (a summary holds beliefs of the
        // whole team), their intentions alone for whoever watches
        let ticks = session.declare_subscriber(keys::robot(swarm, "*", RobotTopic::Ticked)).await.map_err(z)?;
        let alive = session.liveliness().declare_subscriber(keys::alive_all(swarm)).history(true).await.map_err(z)?;
        let world = session.liveliness().declare_subscriber(keys::world_alive(swarm)).history(true).await.map_err(z)?;
        let steps = session.declare_subscriber(keys::world(swarm, "step")).await.map_err(z)?;
        let state_key = keys::robot(swarm, &id, RobotTopic::State);
        let queries = session.declare_queryable(&state_key).await.map_err(z)?;
        // lockstep messages are not to be dropped under congestion: nothing
        // asks for them again
        let block = CongestionControl::Block;
        let pub_intention = session
            .declare_publisher(keys::robot(swarm, &id, RobotTopic::Intention))
            .congestion_control(block)
            .await
            .map_err(z)?;
        let pub_summary = session
            .declare_publisher(keys::robot(swarm, &id, RobotTopic::Summary))
            .congestion_control(block)
            .await
            .map_err(z)?;
        let pub_ticked = session
            .declare_publisher(keys::robot(swarm, &id, RobotTopic::Ticked))
            .congestion_control(block)
            .await
            .map_err(z)?;
        let pub_action = session
            .declare_publisher(keys::robot(swarm, &id, RobotTopic::Action))
            .congestion_control(block)
            .await
            .map_err(z)?;
        let token = session.liveliness().declare_token(keys::alive(swarm, &id)).await.map_err(z)?;
        tracing::info!(
            "robot {id} up in swarm {swarm}; waiting for the world (iibt world) on {}",
            keys::world_alive(swarm)
        );
        let mut deadline: Option<Instant> = driver.poll_timeout(now()).map(|at| t0 + Duration::from_millis(at));
        let relink = loop {
            let outputs: Outputs = if let Some(o) = carried.pop() {
                o
            } else {
                tokio::select! {
                    _ = &mut shutdown => break false,
                    s = observations.recv_async() => {
                        let Ok(s) = s else { break false };
                        let key = s.key_expr().as_str().to_string();
                        match incoming.open::<wire::Observation>(&key, &s.payload().to_bytes()) {
                            Some(e) => {
                                tracing::debug!("{id}: observation of step {}", e.body.tick);
                                driver.on_observation(e.body)
                            }
                            None => Outputs::default(),
                        }
                    }
                    s = ticks.recv_async() => {
                        let Ok(s) = s else { break false };
                        let key = s.key_expr().as_str();
                        match incoming.open::<wire::Ticked>(key, &s.payload().to_bytes()) {
                            Some(e) => {
                                tracing::debug!("{id}: {}'s report of step {}", e.body.robot, e.body.tick);
                                driver.on_ticked(e.body)
                            }
                            None => Outputs::default(),
                        }
                    }
                    s = alive.recv_async() => {
                        let Ok(s) = s else { break false };
                        match robot_of(s.key_expr().as_str(), &alive_prefix) {
                            Some(r) if r != id => {
                                let up = s.kind() == SampleKind::Put;
                                tracing::info!("{id}: {r} {}", if up { "is alive" } else { "is gone" });
                                driver.on_alive(r, up)
                            }
                            _ => Outputs::default(),
                        }
                    }
                    s = world.recv_async() => {
                        let Ok(s) = s else { break false };
                        let up = s.kind() == SampleKind::Put;
                        if up {
                            tracing::info!("{id}: the world is up");
                        } else {
                            tracing::warn!(
                                "{id}: the world is gone: holding in place, waiting for a world on {} \
                                 (a world restarted with its --state file carries on the run)",
                                keys::world_alive(swarm)
                            );
                        }
                        driver.on_world_alive(up);
                        Outputs::default()
                    }
                    s = steps.recv_async() => {
                        let Ok(s) = s else { break false };
                        let key = s.key_expr().as_str().to_string();
                        if let Some(e) = incoming.open::<wire::Step>(&key, &s.payload().to_bytes()) {
                            match driver.on_step(&e.body) {
                                Ok(Some(f)) => {
                                    let how = if f.success { "success" } else { "failed" };
                                    let (m, then) = (f.makespan, if args.stay { "staying (--stay)" } else { "exiting" });
                                    tracing::info!("{id}: the world ended the run ({how}, makespan {m}); {then}");
                                    if !args.stay {
                                        break false;
                                    }
                                }
                                Ok(None) => {}
                                Err(why) => incoming.drop_message(
                                    Why::FalseEnd,
                                    &key,
                                    &format!("a step that says the run ended, not the world's verdict: {why}; going on"),
                                ),
                            }
                        }
                        Outputs::default()
                    }
                    q = queries.recv_async() => {
                        let Ok(q) = q else { break false };
                        match out.wrap(driver.state(&incoming.dropped())) {
                            Ok(bytes) => {
                                if let Err(e) = q.reply(&state_key, bytes).await {
                                    tracing::warn!("{id}: cannot answer a state query: {e}");
                                }
                            }
                            Err(e) => tracing::warn!("{id}: {e}"),
                        }
                        Outputs::default()
                    }
                    _ = tokio::time::sleep_until(deadline.unwrap_or_else(Instant::now)), if deadline.is_some() => {
                        driver.handle_timeout(now())
                    }
                }
            };
            // a put blocks while a link's queue is full (CongestionControl::
            // Block): say so when it lasts, so that a robot its peers find
            // silent tells why
            let sent = Instant::now();
            if let Some(t) = outputs.ticked() {
                match out.wrap(t) {
                    Ok(bytes) => pub_ticked.put(bytes).await.map_err(z)?,
                    Err(e) => tracing::error!("{id}: report of the tick not sent: {e}"),
                }
            }
            if let Some(i) = outputs.intention {
                match out.wrap(i) {
                    Ok(bytes) => pub_intention.put(bytes).await.map_err(z)?,
                    Err(e) => tracing::error!("{id}: intention not sent: {e}"),
                }
            }
            if let Some(s) = outputs.summary {
                match wrap_summary(&mut out, s) {
                    Ok(bytes) => pub_summary.put(bytes).await.map_err(z)?,
                    Err(e) => tracing::error!("{id}: summary not sent: {e}"),
                }
            }
            if let Some(a) = outputs.action {
                tracing::debug!(
                    "{id}: request of step {} after {} ms of publishing",
                    a.tick,
                    sent.elapsed().as_millis()
                );
                match out.wrap(a) {
                    Ok(bytes) => pub_action.put(bytes).await.map_err(z)?,
                    Err(e) => tracing::error!("{id}: action request not sent: {e}"),
                }
            }
            if sent.elapsed() > Duration::from_millis(500) {
                tracing::warn!("{id}: publishing took {} ms (a link's queue was full)", sent.elapsed().as_millis());
            }
            deadline = driver.poll_timeout(now()).map(|at| t0 + Duration::from_millis(at));
            if outputs.relink {
                break true;
            }
        };
        drop(token);
        if !relink {
            tracing::info!("robot {id} shutting down");
            net::close(session, Duration::from_millis(1500)).await;
            return Ok(());
        }
        // a fresh session: every link and declaration made anew. Until its
        // tokens arrive, nobody is counted alive (a peer gone meanwhile sends
        // no goodbye to the new session)
        net::close(session, Duration::from_millis(1500)).await;
        for peer in driver.state(&incoming.dropped()).alive {
            carried.push(driver.on_alive(&peer, false));
        }
        driver.on_world_alive(false);
        carried.reverse();
    }
}
