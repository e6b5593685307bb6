//! `iibt world --scenario S`: the scenario's World as a daemon. Each step
//! it publishes every robot's observation on `world/obs/<id>`, waits for
//! the action requests of the robots that are alive (no faster than the
//! scenario's rate), steps, and publishes the events on `world/event` and
//! the robots' cells on `world/step`. It runs the scenario's timeline,
//! answers `world/state`, and takes commands on `world/cmd` (as a query, it
//! answers with what it did). Its liveliness token `world/alive` tells the
//! robots whether it is there; with `--state FILE` it carries on after a
//! restart where it stood.
//!
//! The logic is `iibt_swarm::world` (no network); this file moves bytes.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{anyhow, Context, Result};
use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use tokio::time::Instant;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::error::BadInput;
use crate::load::{load, TreeKind};
use crate::net::{self, Incoming, Mode, Outgoing, ZenohArgs};
use iibt_swarm::world::{Driver, Saved, Timing, Transmit};

/// Arguments of `iibt world`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML); default: the built-in factory scenario.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Seed of the sensor noise (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Shortest time between two steps, milliseconds (default: the
    /// scenario's `tick_ms`).
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    period_ms: Option<u64>,
    /// How long to wait for an alive robot's action request before
    /// stepping without it, milliseconds.
    #[arg(long, default_value_t = iibt_swarm::world::DEFAULT_ACTION_TIMEOUT_MS, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    action_timeout_ms: u64,
    /// Keep the world's state in this file (JSON, rewritten each step) and
    /// carry on from it when the file exists.
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
    /// After carrying on from `--state`: how long to wait for every robot
    /// to be back before stepping without the missing ones, milliseconds.
    #[arg(long, default_value_t = iibt_swarm::world::DEFAULT_REJOIN_TIMEOUT_MS, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    rejoin_timeout_ms: u64,
    /// Exit when the run ends, a second later (so that the last messages
    /// go out): 0 when it succeeded, 1 when not. For containers and
    /// scripts; by default the world keeps serving its state.
    #[arg(long)]
    exit: bool,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn read_saved(path: &Path) -> Result<Option<Saved>> {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let saved = serde_json::from_str(&text).map_err(|e| {
                BadInput(format!("{}: line {} column {}: not a saved world: {e}", path.display(), e.line(), e.column()))
            })?;
            Ok(Some(saved))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(BadInput(format!("{}: cannot read: {e}", path.display())).into()),
    }
}

fn write_saved(path: &Path, saved: &Saved) -> Result<()> {
    let tmp = path.with_extension("tmp");
    let text = serde_json::to_string(saved).context("cannot encode the world's state")?;
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))
}

/// Sends one message; one that cannot be encoded is logged, not fatal.
async fn send<T: serde::Serialize>(p: &zenoh::pubsub::Publisher<'_>, out: &mut Outgoing, body: T) -> Result<()> {
    match out.wrap(body) {
        Ok(bytes) => p.put(bytes).await.map_err(|e| anyhow!("zenoh: {}", net::brief(&e))),
        Err(e) => {
            tracing::error!("world: message not sent: {e}");
            Ok(())
        }
    }
}

/// Runs `iibt world`.
pub fn run(args: &Args) -> Result<ExitCode> {
    net::init_tracing("warn,iibt=info");
    let loaded = load(args.scenario.as_deref(), TreeKind::Iibt)?;
    let mut scenario = loaded.scenario;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let period = Duration::from_millis(args.period_ms.unwrap_or(scenario.tick_ms));
    let saved = match &args.state {
        Some(p) => read_saved(p)?,
        None => None,
    };
    let resumed = saved.is_some();
    let driver = Driver::new(scenario, saved)
        .map_err(|e| BadInput(format!("{}: {e}", args.state.as_deref().unwrap_or(Path::new("")).display())))?;
    if resumed {
        tracing::info!("world: carrying on from step {}", driver.tick());
    }
    args.zenoh.config(Mode::Peer)?;
    let ended = net::runtime()?.block_on(serve(args, driver, period))?;
    Ok(match ended {
        Some(false) => ExitCode::from(1),
        _ => ExitCode::SUCCESS,
    })
}

/// Serves the world until shut down, or with `--exit` until the run ended;
/// whether the run succeeded, if it ended.
async fn serve(args: &Args, mut driver: Driver, period: Duration) -> Result<Option<bool>> {
    let swarm = args.zenoh.swarm.as_str();
    // a world that is a client of a router started beside it tries again
    let session = net::open_patiently(&args.zenoh, Mode::Peer, "world").await?;
    let z = |e: zenoh::Error| anyhow!("zenoh: {}", net::brief(&e));
    let actions = session.declare_subscriber(keys::robot(swarm, "*", RobotTopic::Action)).await.map_err(z)?;
    let cmd_key = keys::world(swarm, "cmd");
    let commands = session.declare_subscriber(&cmd_key).await.map_err(z)?;
    let command_queries = session.declare_queryable(&cmd_key).await.map_err(z)?;
    let state_key = keys::world(swarm, "state");
    let state_queries = session.declare_queryable(&state_key).await.map_err(z)?;
    let alive = session.liveliness().declare_subscriber(keys::alive_all(swarm)).history(true).await.map_err(z)?;
    // lockstep messages are not to be dropped under congestion
    let mut pub_obs = Vec::new();
    for id in driver.ids() {
        let key = keys::world_observation(swarm, id);
        pub_obs.push(session.declare_publisher(key).congestion_control(CongestionControl::Block).await.map_err(z)?);
    }
    // the record of the run (iibt run's summary and report) either
    let block = CongestionControl::Block;
    let pub_event =
        session.declare_publisher(keys::world(swarm, "event")).congestion_control(block).await.map_err(z)?;
    let pub_step = session.declare_publisher(keys::world(swarm, "step")).congestion_control(block).await.map_err(z)?;
    let token = session.liveliness().declare_token(keys::world_alive(swarm)).await.map_err(z)?;
    tracing::info!("world up in swarm {swarm}, waiting for {}", driver.ids().join(", "));

    let alive_prefix = format!("iibt/{swarm}/alive/");
    driver.set_timing(Timing {
        period_ms: period.as_millis() as u64,
        action_timeout_ms: args.action_timeout_ms,
        resend_ms: iibt_swarm::world::DEFAULT_RESEND_MS,
        rejoin_timeout_ms: args.rejoin_timeout_ms,
    });
    // the driver's clock: milliseconds since the daemon started
    let t0 = Instant::now();
    let now = || t0.elapsed().as_millis() as u64;
    let mut out = Outgoing::new("world");
    let mut incoming = Incoming::default();
    let shutdown = net::shutdown_signal();
    tokio::pin!(shutdown);
    // with --exit: how the run ended and when to go
    let mut ended: Option<(bool, Instant)> = None;
    loop {
        for t in driver.poll(now()) {
            match t {
                Transmit::Observation(i, o) => {
                    tracing::debug!("world: observation of step {} to robot {i}", o.tick);
                    send(&pub_obs[i], &mut out, o).await?
                }
                Transmit::Event(e) => send(&pub_event, &mut out, e).await?,
                Transmit::Step(step) => {
                    if let Some(f) = &step.finished {
                        tracing::info!("world: run finished at step {}: success {}", f.makespan, f.success);
                        if args.exit && ended.is_none() {
                            ended = Some((f.success, Instant::now() + Duration::from_secs(1)));
                        }
                    }
                    send(&pub_step, &mut out, step).await?;
                    if let Some(p) = &args.state {
                        // a full disk loses the restart, not the run
                        if let Err(e) = write_saved(p, &driver.saved()) {
                            tracing::error!("world: {e:#}");
                        }
                    }
                }
            }
        }
        if let Some((_, at)) = ended {
            if Instant::now() >= at {
                break;
            }
        }
        let wake = driver.poll_timeout().map(|at| t0 + Duration::from_millis(at));
        let wake = match (wake, ended) {
            (Some(w), Some((_, at))) => Some(w.min(at)),
            (w, e) => w.or(e.map(|(_, at)| at)),
        };
        tokio::select! {
            _ = &mut shutdown => break,
            s = actions.recv_async() => {
                let Ok(s) = s else { break };
                let key = s.key_expr().as_str();
                if let Some(e) = incoming.open::<wire::ActionRequest>(key, &s.payload().to_bytes()) {
                    tracing::debug!("world: {}'s request of step {}", e.body.robot, e.body.tick);
                    driver.on_request(e.body);
                }
            }
            s = commands.recv_async() => {
                let Ok(s) = s else { break };
                if let Some(e) = incoming.open::<wire::Command>(s.key_expr().as_str(), &s.payload().to_bytes()) {
                    match driver.on_command(e.body) {
                        Ok(evs) => {
                            for ev in evs {
                                send(&pub_event, &mut out, ev).await?;
                            }
                        }
                        Err(why) => tracing::warn!("world: command from {} refused: {why}", e.sender),
                    }
                }
            }
            q = command_queries.recv_async() => {
                let Ok(q) = q else { break };
                let bytes = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
                let done = match incoming.open::<wire::Command>(&cmd_key, &bytes) {
                    Some(e) => driver.on_command(e.body),
                    None => Err("not a command of this protocol".to_string()),
                };
                let reply: wire::CommandReply = match done {
                    Ok(evs) => {
                        for ev in &evs {
                            send(&pub_event, &mut out, ev.clone()).await?;
                        }
                        evs.into_iter().next().ok_or_else(|| "the world did nothing".to_string())
                    }
                    Err(e) => Err(e),
                };
                if let Err(e) = q.reply(&cmd_key, out.wrap(reply)?).await {
                    tracing::warn!("world: cannot answer a command: {e}");
                }
            }
            q = state_queries.recv_async() => {
                let Ok(q) = q else { break };
                let mut state = driver.state(&incoming.dropped());
                let bytes = out.wrap(state.clone()).or_else(|_| {
                    // a map too large for one message goes without its rows
                    state.rows.clear();
                    out.wrap(state)
                })?;
                if let Err(e) = q.reply(&state_key, bytes).await {
                    tracing::warn!("world: cannot answer a state query: {e}");
                }
            }
            s = alive.recv_async() => {
                let Ok(s) = s else { break };
                let key = s.key_expr().as_str();
                if let Some(r) = key.strip_prefix(&alive_prefix) {
                    let up = s.kind() == SampleKind::Put;
                    tracing::info!("world: {r} {}", if up { "is alive" } else { "is gone" });
                    // a robot that joins mid-step gets the step's observation
                    if let Some((_, o)) = driver.on_alive(r, up).and_then(|i| driver.observation(i)) {
                        if let Some(i) = driver.ids().iter().position(|id| id == r) {
                            send(&pub_obs[i], &mut out, o).await?;
                        }
                    }
                }
            }
            _ = tokio::time::sleep_until(wake.unwrap_or_else(Instant::now)), if wake.is_some() => {}
        }
    }
    tracing::info!("world shutting down");
    drop(token);
    net::close(session, Duration::from_millis(1500)).await;
    Ok(ended.map(|(success, _)| success))
}
