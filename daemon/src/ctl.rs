//! `iibt ctl`: query and steer a running swarm. `status`, `robot ID` and
//! `world` ask the queryables (`robot/*/state`, `world/state`) with
//! QueryTarget::All and a timeout; `obstacle`, `battery`, `waypoint`,
//! `pause` and `resume` send a command to the world as a query on
//! `world/cmd`, which answers with what it did; `watch` prints intentions,
//! events and steps as they come. Without endpoints it connects as a client
//! to tcp/127.0.0.1:7447, where `iibt run` puts the world (`--port N` for
//! another port).

use std::collections::BTreeMap;
use std::io::Write;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{anyhow, Result};
use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use iibt_proto::trust::Said;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{json, Value};
use tokio::time::Instant;
use zenoh::query::{ConsolidationMode, QueryTarget};

use crate::error::BadInput;
use crate::net::{self, Incoming, Mode, Outgoing, ZenohArgs};

/// Arguments of `iibt ctl`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Ctl,
    /// Print JSON instead of text.
    #[arg(long, global = true)]
    json: bool,
    /// How long to wait for answers, milliseconds.
    #[arg(long, default_value_t = 1000, global = true, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    timeout_ms: u64,
    /// The run of `iibt run` to reach, by the name it printed (its
    /// swarm's); by default the newest of this user's runs that is still
    /// running, found by its run file, when no --connect, --port or
    /// --zenoh says where the swarm is.
    #[arg(long, global = true, value_name = "NAME")]
    run: Option<String>,
    /// The world's port on 127.0.0.1 (the same as `--connect
    /// tcp/127.0.0.1:PORT`); with no run file and no endpoint, 7447.
    #[arg(long, global = true, value_name = "PORT")]
    port: Option<u16>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

#[derive(clap::Subcommand, Debug)]
enum Ctl {
    /// Who is alive, each robot's goal, policy, tree status and battery.
    Status,
    /// One robot's whole state: tree, C, beliefs, posterior, counters.
    Robot {
        /// The robot's id.
        id: String,
    },
    /// The world's grid, drawn in the terminal.
    World,
    /// Add or remove an obstacle.
    Obstacle {
        /// add or remove.
        #[arg(value_enum)]
        op: ObstacleOp,
        /// The cell: p30, 30, or x,y.
        cell: String,
    },
    /// Set a robot's battery level.
    Battery {
        /// The robot's id.
        id: String,
        /// The new level, 0 to the robot's battery capacity.
        #[arg(allow_negative_numbers = true)]
        level: f64,
    },
    /// Give a robot a waypoint.
    Waypoint {
        /// The robot's id.
        id: String,
        /// The cell: p30, 30, or x,y.
        cell: String,
    },
    /// Stop the world's steps.
    Pause,
    /// Let the world step again.
    Resume,
    /// Print intentions, events and steps as they come (Ctrl-C ends).
    Watch {
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
        /// Stop after this many seconds.
        #[arg(long)]
        seconds: Option<u64>,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum ObstacleOp {
    Add,
    Remove,
}

/// A cell as users write it: `p30`, `30`, or `x,y` (needs the map's width,
/// asked of the world).
enum CellArg {
    Index(u32),
    Xy(u32, u32),
}

fn parse_cell(s: &str) -> Result<CellArg, BadInput> {
    let bad = || BadInput(format!("cell {s:?}: expected p30, 30 or x,y"));
    if let Some((x, y)) = s.split_once(',') {
        let x = x.trim().parse().map_err(|_| bad())?;
        let y = y.trim().parse().map_err(|_| bad())?;
        return Ok(CellArg::Xy(x, y));
    }
    s.trim_start_matches('p').parse().map(CellArg::Index).map_err(|_| bad())
}

/// Runs `iibt ctl`.
pub fn run(args: &Args) -> Result<ExitCode> {
    net::init_tracing("error,iibt=warn,zenoh=off");
    // what can be checked here is checked before any network
    if let Ctl::Obstacle { cell, .. } | Ctl::Waypoint { cell, .. } = &args.command {
        parse_cell(cell)?;
    }
    if let Ctl::Battery { level, .. } = &args.command {
        if !level.is_finite() || *level < 0.0 {
            return Err(BadInput(format!("battery level {level}: expected a number >= 0")).into());
        }
    }
    if let Ctl::Robot { id } | Ctl::Battery { id, .. } | Ctl::Waypoint { id, .. } = &args.command {
        if !keys::is_valid_chunk(id) {
            return Err(BadInput(format!("robot id {id:?}: expected a name without / * $ ? #")).into());
        }
    }
    let mut zenoh = args.zenoh.clone();
    let told = args.port.is_some() || zenoh.zenoh.is_some() || !zenoh.connect.is_empty() || !zenoh.listen.is_empty();
    let run = if args.run.is_some() || !(told || zenoh.multicast) {
        crate::runfile::find(args.run.as_deref())?
    } else {
        None
    };
    if let Some(r) = &run {
        // the run's own swarm, endpoint and, over TLS, ctl's configuration
        zenoh.connect = vec![r.endpoint.clone()];
        zenoh.swarm = r.swarm.clone();
        if zenoh.zenoh.is_none() {
            zenoh.zenoh = r.zenoh.clone();
        }
    } else if let Some(port) = args.port {
        zenoh.connect.push(format!("tcp/127.0.0.1:{port}"));
    } else if !(told || zenoh.multicast) {
        zenoh.connect.push("tcp/127.0.0.1:7447".into());
    }
    let mode = if zenoh.listen.is_empty() { Mode::Client } else { Mode::Peer };
    zenoh.config(mode)?;
    net::runtime()?.block_on(async move {
        let session = zenoh.open(mode).await.map_err(|e| {
            anyhow!(
                "no swarm reachable at {}: is one running (iibt run)?{} ({e:#})",
                zenoh.connect.join(", "),
                tls_hint(&zenoh)
            )
        })?;
        let code = command(args, &zenoh, &session, run.as_ref()).await;
        net::close(session, Duration::from_millis(500)).await;
        code
    })
}

/// Asks `key` and decodes every answer (what does not decode is counted).
async fn ask<T: DeserializeOwned + Said>(
    session: &zenoh::Session,
    key: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
) -> Result<Vec<T>> {
    // every answer, not zenoh's latest per key: two daemons answering on
    // one robot's key (a forger with its certificate, say) are both seen
    let mut get = session.get(key).target(QueryTarget::All).consolidation(ConsolidationMode::None).timeout(timeout);
    if let Some(p) = payload {
        get = get.payload(p);
    }
    let replies = get.await.map_err(|e| anyhow!("cannot ask {key}: {e}"))?;
    let mut incoming = Incoming::default();
    let mut out = Vec::new();
    let until = Instant::now() + timeout + Duration::from_millis(200);
    while let Ok(Ok(reply)) = tokio::time::timeout_at(until, replies.recv_async()).await {
        if let Ok(sample) = reply.result() {
            if let Some(e) = incoming.open::<T>(sample.key_expr().as_str(), &sample.payload().to_bytes()) {
                out.push(e.body);
            }
        }
    }
    // a reply whose body is not its key's (a robot answering as another)
    // is not shown, and said
    let dropped = incoming.dropped().total();
    if dropped > 0 {
        let why = incoming.last_drop().unwrap_or_default();
        eprintln!("iibt ctl: dropped {dropped} answer(s) to {key}, the last: {why}");
    }
    Ok(out)
}

/// The robots' answers, one per robot (by id); a robot answered for by
/// two daemons at once (a second process with its certificate, or one
/// left over) is said, and its first answer shown.
fn one_per_robot(mut robots: Vec<wire::RobotState>) -> Vec<wire::RobotState> {
    robots.sort_by(|a, b| a.robot.cmp(&b.robot));
    let n = robots.len();
    robots.dedup_by(|b, a| a.robot == b.robot);
    if robots.len() < n {
        eprintln!("iibt ctl: {} answer(s) came from a second daemon answering for the same robot", n - robots.len());
    }
    robots
}

fn no_answer(what: &str, swarm: &str, zenoh: &ZenohArgs, timeout: Duration) -> anyhow::Error {
    let at = if zenoh.connect.is_empty() { "the network".to_string() } else { zenoh.connect.join(", ") };
    anyhow!(
        "no answer from {what} of swarm {swarm:?} via {at} within {} ms: is it running, with this --swarm?{}",
        timeout.as_millis(),
        tls_hint(zenoh)
    )
}

/// What to try when a swarm does not answer and it may be over TLS:
/// a `tls/` endpoint without a certificate, or a plain one at all.
fn tls_hint(zenoh: &ZenohArgs) -> &'static str {
    let tls = zenoh.connect.iter().any(|e| e.starts_with("tls/"));
    match (tls, zenoh.zenoh.is_some()) {
        (true, false) => " A tls/ endpoint needs this ctl's certificate: --zenoh DIR/ctl.json5 (iibt certs, iibt run --secure print it).",
        (false, false) => " A swarm over mutual TLS answers only a ctl with its certificate: --zenoh DIR/ctl.json5 and a tls/ endpoint.",
        _ => "",
    }
}

fn print_json<T: Serialize>(v: &T) -> Result<()> {
    writeln!(std::io::stdout().lock(), "{}", serde_json::to_string(v)?)?;
    Ok(())
}

async fn command(
    args: &Args,
    zenoh: &ZenohArgs,
    session: &zenoh::Session,
    run: Option<&crate::runfile::Run>,
) -> Result<ExitCode> {
    let swarm = zenoh.swarm.as_str();
    let timeout = Duration::from_millis(args.timeout_ms.max(1));
    let mut out = std::io::stdout().lock();
    match &args.command {
        Ctl::Status => {
            let worlds: Vec<wire::WorldState> = ask(session, &keys::world(swarm, "state"), None, timeout).await?;
            let robots = one_per_robot(ask(session, &keys::robot(swarm, "*", RobotTopic::State), None, timeout).await?);
            if worlds.is_empty() && robots.is_empty() {
                return Err(no_answer("the world or any robot", swarm, zenoh, timeout));
            }
            let world = worlds.into_iter().next();
            if args.json {
                // the world's robots that did not answer, and whether their token is up
                let missing: Vec<Value> = world
                    .iter()
                    .flat_map(|w| w.robots.iter().map(move |r| (w, r)))
                    .filter(|(_, (id, _, _))| !robots.iter().any(|r| &r.robot == id))
                    .map(|(w, (id, cell, battery))| json!({"robot": id, "cell": cell, "battery": battery, "alive": w.alive.contains(id)}))
                    .collect();
                let robots: Vec<Value> = robots.iter().map(status_json).collect();
                let world = world.as_ref().map(|w| {
                    json!({"scenario": w.scenario, "tick": w.tick, "alive": w.alive, "done": w.done, "violations": w.violations,
                           "paused": w.paused, "finished": w.finished.as_ref().map(|f| json!({"success": f.success, "makespan": f.makespan})),
                           "dropped": dropped_json(&w.dropped)})
                });
                let run = run
                    .map(|r| json!({"name": r.swarm, "scenario": r.scenario, "endpoint": r.endpoint, "pids": r.pids}));
                print_json(&json!({"swarm": swarm, "run": run, "world": world, "robots": robots, "missing": missing}))?;
                return Ok(ExitCode::SUCCESS);
            }
            match &world {
                Some(w) => {
                    let end = match &w.finished {
                        Some(f) => format!(
                            ", finished at step {}: {}",
                            f.makespan,
                            if f.success { "success" } else { "FAILED" }
                        ),
                        None if w.paused => ", paused".to_string(),
                        None => String::new(),
                    };
                    let of = match run {
                        Some(r) => format!("run {swarm} of iibt run (pid {})", r.launcher),
                        None => format!("swarm {swarm}"),
                    };
                    writeln!(
                        out,
                        "{of}, scenario {}: world at step {}, {} violations{end}; dropped {}",
                        w.scenario,
                        w.tick,
                        w.violations,
                        dropped_text(&w.dropped)
                    )?;
                }
                None => writeln!(out, "swarm {swarm}: the world does not answer")?,
            }
            writeln!(
                out,
                "{:<8} {:>5} {:>12} {:>8} {:>8} {:<9} {:>7} policy",
                "robot", "tick", "goal", "battery", "peers", "tree", "dropped"
            )?;
            // the world's roster: a robot whose daemon is gone is listed too
            if let Some(w) = &world {
                for (id, cell, battery) in w.robots.iter().filter(|(id, _, _)| !robots.iter().any(|r| &r.robot == id)) {
                    let state = if w.alive.contains(id) { "silent" } else { "GONE" };
                    writeln!(
                        out,
                        "{id:<8} {:>5} {:>12} {battery:>8.1} {:>8} {state:<9} {:>7} (at {})",
                        "-",
                        "-",
                        "-",
                        "-",
                        cell_text(*cell, w)
                    )?;
                }
            }
            for r in &robots {
                let goal = match (r.goal, &world) {
                    (Some(g), Some(w)) => cell_text(g, w),
                    (Some(g), None) => format!("p{g}"),
                    (None, _) => "-".to_string(),
                };
                let tree = if r.charging { "charging".to_string() } else { format!("{:?}", r.status).to_lowercase() };
                writeln!(
                    out,
                    "{:<8} {:>5} {:>12} {:>8.1} {:>8} {:<9} {:>7} {}",
                    r.robot,
                    r.tick,
                    goal,
                    r.battery,
                    r.alive.len(),
                    tree,
                    r.dropped.total() + r.dropped.denied,
                    r.policy.as_deref().unwrap_or("-")
                )?;
            }
            for r in robots.iter().filter(|r| r.dropped.total() + r.dropped.denied > 0) {
                writeln!(out, "{} dropped {}", r.robot, dropped_text(&r.dropped))?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Ctl::Robot { id } => {
            let states: Vec<wire::RobotState> =
                ask(session, &keys::robot(swarm, id, RobotTopic::State), None, timeout).await?;
            let Some(r) = states.into_iter().next() else {
                return Err(no_answer(&format!("robot {id}"), swarm, zenoh, timeout));
            };
            if args.json {
                print_json(&robot_json(&r))?;
                return Ok(ExitCode::SUCCESS);
            }
            writeln!(
                out,
                "robot {} at step {} ({} ticks, {} waits, {} peer timeouts; dropped {})",
                r.robot,
                r.tick,
                r.ticks,
                r.waits,
                r.timeouts,
                dropped_text(&r.dropped)
            )?;
            writeln!(
                out,
                "  battery {:.1}{}, world {}",
                r.battery,
                if r.charging { " (charging)" } else { "" },
                if r.world_alive { "up" } else { "gone" }
            )?;
            writeln!(
                out,
                "  peers alive: {}",
                if r.alive.is_empty() { "none".to_string() } else { r.alive.join(", ") }
            )?;
            writeln!(
                out,
                "  goal {}, policy {}",
                r.goal.map_or("-".into(), |g| format!("p{g}")),
                r.policy.as_deref().unwrap_or("-")
            )?;
            writeln!(out, "  tree:")?;
            for (n, s) in &r.nodes {
                writeln!(out, "    {:<9} {n}", format!("{s:?}").to_lowercase())?;
            }
            writeln!(out, "  beliefs (most probable cells):")?;
            for (id, b) in &r.beliefs {
                let cells: Vec<String> = b.iter().map(|(c, p)| format!("p{c} {p:.3}")).collect();
                writeln!(out, "    {id}: {}", cells.join(", "))?;
            }
            writeln!(out, "  last posterior Q(pi):")?;
            for (pi, q) in &r.posterior {
                writeln!(out, "    {q:.4}  {pi}")?;
            }
            for (m, c) in r.c.iter().enumerate() {
                let nonzero: Vec<String> =
                    c.entries.iter().filter(|(_, v)| *v != 0.0).map(|(o, v)| format!("{o}:{v}")).collect();
                writeln!(out, "  C[{m}]: {}", if nonzero.is_empty() { "0".to_string() } else { nonzero.join(" ") })?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Ctl::World => {
            let worlds: Vec<wire::WorldState> = ask(session, &keys::world(swarm, "state"), None, timeout).await?;
            let Some(w) = worlds.into_iter().next() else {
                return Err(no_answer("the world", swarm, zenoh, timeout));
            };
            if args.json {
                print_json(&world_json(&w))?;
                return Ok(ExitCode::SUCCESS);
            }
            writeln!(out, "step {}, {} violations{}", w.tick, w.violations, if w.paused { ", paused" } else { "" })?;
            if w.rows.is_empty() {
                writeln!(
                    out,
                    "  (no picture: the map is a roadmap of stations, or a {}x{} grid too large to send in one message)",
                    w.width, w.height
                )?;
            }
            for line in draw(&w) {
                writeln!(out, "{line}")?;
            }
            for (k, (id, c, b)) in w.robots.iter().enumerate() {
                writeln!(out, "  {} = {id} at {}, battery {b:.1}", label(k), cell_text(*c, &w))?;
            }
            writeln!(out, "  G = goal, @ = wall or obstacle")?;
            Ok(ExitCode::SUCCESS)
        }
        Ctl::Obstacle { op, cell } => {
            let p = resolve(session, swarm, zenoh, timeout, cell).await?;
            let c = match op {
                ObstacleOp::Add => wire::Command::AddObstacle(p),
                ObstacleOp::Remove => wire::Command::RemoveObstacle(p),
            };
            send(args, zenoh, session, c, timeout).await
        }
        Ctl::Battery { id, level } => {
            send(args, zenoh, session, wire::Command::SetBattery { robot: id.clone(), level: *level }, timeout).await
        }
        Ctl::Waypoint { id, cell } => {
            let p = resolve(session, swarm, zenoh, timeout, cell).await?;
            send(args, zenoh, session, wire::Command::AddWaypoint { robot: id.clone(), cell: p }, timeout).await
        }
        Ctl::Pause => send(args, zenoh, session, wire::Command::Pause, timeout).await,
        Ctl::Resume => send(args, zenoh, session, wire::Command::Resume, timeout).await,
        Ctl::Watch { count, seconds } => {
            drop(out);
            watch(args.json, swarm, session, *count, *seconds).await
        }
    }
}

fn label(k: usize) -> char {
    char::from_digit(((k + 1) % 36) as u32, 36).unwrap_or('?')
}

/// The grid with robots (1, 2, ...), goals (G), walls and obstacles (@).
fn draw(w: &wire::WorldState) -> Vec<String> {
    let mut grid: Vec<Vec<char>> = w.rows.iter().map(|r| r.chars().collect()).collect();
    let width = w.width.max(1) as usize;
    let mut put = |c: u32, ch: char| {
        let (x, y) = (c as usize % width, c as usize / width);
        if let Some(cell) = grid.get_mut(y).and_then(|row| row.get_mut(x)) {
            *cell = ch;
        }
    };
    for &g in &w.goals {
        put(g, 'G');
    }
    for (k, (_, c, _)) in w.robots.iter().enumerate() {
        put(*c, label(k));
    }
    if grid.is_empty() {
        return Vec::new();
    }
    // the axes: x across (its tens above its units when the map is wider
    // than ten), y down, as cells are written [x, y]
    let mut lines = Vec::new();
    if width > 10 {
        let tens: String =
            (0..width).map(|x| if x % 10 == 0 { char::from(b'0' + (x / 10 % 10) as u8) } else { ' ' }).collect();
        lines.push(format!("     {tens}"));
    }
    let units: String = (0..width).map(|x| char::from(b'0' + (x % 10) as u8)).collect();
    lines.push(format!("   x {units}"));
    for (y, row) in grid.into_iter().enumerate() {
        let row: String = row.into_iter().collect();
        lines.push(format!("{:>4} {row}", if y == 0 { format!("y {y}") } else { y.to_string() }));
    }
    lines
}

/// `p24 [3, 3]`: a cell as the wire names it, with its coordinates on the
/// world's grid (a roadmap's stations, or a grid too large to send, have
/// none here).
fn cell_text(c: u32, w: &wire::WorldState) -> String {
    if w.rows.is_empty() {
        return format!("p{c}");
    }
    let width = w.width.max(1);
    format!("p{c} [{}, {}]", c % width, c / width)
}

async fn resolve(
    session: &zenoh::Session,
    swarm: &str,
    zenoh: &ZenohArgs,
    timeout: Duration,
    cell: &str,
) -> Result<u32> {
    match parse_cell(cell)? {
        CellArg::Index(p) => Ok(p),
        CellArg::Xy(x, y) => {
            let worlds: Vec<wire::WorldState> = ask(session, &keys::world(swarm, "state"), None, timeout).await?;
            let w = worlds.into_iter().next().ok_or_else(|| no_answer("the world", swarm, zenoh, timeout))?;
            if x >= w.width || y >= w.height {
                return Err(BadInput(format!("cell {x},{y} is off the {}x{} map", w.width, w.height)).into());
            }
            Ok(y * w.width + x)
        }
    }
}

async fn send(
    args: &Args,
    zenoh: &ZenohArgs,
    session: &zenoh::Session,
    c: wire::Command,
    timeout: Duration,
) -> Result<ExitCode> {
    let swarm = zenoh.swarm.as_str();
    // a sender of its own: the world takes each sender's commands in order
    // (`trust::Freshness`), and two ctl may command at once
    let payload = Outgoing::new(&format!("ctl-{}", std::process::id())).wrap(c)?;
    let replies: Vec<wire::CommandReply> = ask(session, &keys::world(swarm, "cmd"), Some(payload), timeout).await?;
    let Some(reply) = replies.into_iter().next() else {
        // the access rules drop a command without a word: say so when this
        // certificate is not one that may command
        let name = zenoh.zenoh.as_deref().and_then(crate::certs::common_name);
        if let (Some(name), Some(config)) = (name.filter(|n| n != crate::certs::CTL_ADMIN), &zenoh.zenoh) {
            return Err(BadInput(format!(
                "refused: this certificate ({name}, {}) may not command the world: the swarm's access rules let \
                 only ctl-admin do that (iibt certs writes ctl-admin.json5 beside it)",
                config.display()
            ))
            .into());
        }
        let state: Vec<wire::WorldState> = ask(session, &keys::world(swarm, "state"), None, timeout).await?;
        if !state.is_empty() {
            return Err(anyhow!(
                "the world answers state queries but did not answer the command within {} ms: refused by its \
                 access rules, or busy (--timeout-ms)",
                timeout.as_millis()
            ));
        }
        return Err(no_answer("the world", swarm, zenoh, timeout));
    };
    match reply {
        Ok(ev) => {
            if args.json {
                print_json(&json!({"ok": true, "step": ev.tick, "event": ev.text}))?;
            } else {
                writeln!(std::io::stdout().lock(), "step {}: {}", ev.tick, ev.text)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(why) => {
            if args.json {
                print_json(&json!({"ok": false, "error": why}))?;
            }
            Err(BadInput(format!("the world refused: {why}")).into())
        }
    }
}

async fn watch(
    json: bool,
    swarm: &str,
    session: &zenoh::Session,
    count: Option<u64>,
    seconds: Option<u64>,
) -> Result<ExitCode> {
    let z = |e: zenoh::Error| anyhow!("zenoh: {}", net::brief(&e));
    let intentions = session.declare_subscriber(keys::robot(swarm, "*", RobotTopic::Intention)).await.map_err(z)?;
    let events = session.declare_subscriber(keys::world(swarm, "event")).await.map_err(z)?;
    let steps = session.declare_subscriber(keys::world(swarm, "step")).await.map_err(z)?;
    let alive = session.liveliness().declare_subscriber(keys::alive_all(swarm)).history(true).await.map_err(z)?;
    let until = seconds.map(|s| Instant::now() + Duration::from_secs(s));
    let mut seen = 0u64;
    let mut incoming = Incoming::default();
    let mut last: BTreeMap<String, String> = BTreeMap::new();
    let shutdown = net::shutdown_signal();
    tokio::pin!(shutdown);
    while count.is_none_or(|c| seen < c) {
        let line: Option<Value> = tokio::select! {
            _ = &mut shutdown => break,
            _ = tokio::time::sleep_until(until.unwrap_or_else(Instant::now)), if until.is_some() => break,
            s = intentions.recv_async() => {
                let Ok(s) = s else { break };
                incoming.open::<wire::Intention>(s.key_expr().as_str(), &s.payload().to_bytes()).map(|e| {
                    let i = e.body;
                    let changed = last.insert(i.robot.clone(), i.policy.clone()).is_none_or(|p| p != i.policy);
                    // what the robot does now: its own first action
                    let own = i.factors.iter().position(|f| *f == i.robot);
                    let action = own.and_then(|k| i.steps.first().and_then(|s| s.get(k)));
                    json!({"kind": "intention", "robot": i.robot, "tick": i.tick, "policy": i.policy,
                           "action": action, "p": i.top.first().map(|t| t.1), "goal": i.goal, "changed": changed})
                })
            }
            s = events.recv_async() => {
                let Ok(s) = s else { break };
                incoming.open::<wire::WorldEvent>(s.key_expr().as_str(), &s.payload().to_bytes())
                    .map(|e| json!({"kind": "event", "tick": e.body.tick, "event": e.body.text}))
            }
            s = steps.recv_async() => {
                let Ok(s) = s else { break };
                incoming.open::<wire::Step>(s.key_expr().as_str(), &s.payload().to_bytes()).map(|e| {
                    let cells: Vec<Value> = e.body.robots.iter().map(|(id, c, _)| json!([id, c])).collect();
                    json!({"kind": "step", "tick": e.body.tick, "robots": cells,
                           "finished": e.body.finished.map(|f| json!({"success": f.success, "makespan": f.makespan}))})
                })
            }
            s = alive.recv_async() => {
                let Ok(s) = s else { break };
                let id = s.key_expr().as_str().rsplit('/').next().unwrap_or("").to_string();
                let up = s.kind() == zenoh::sample::SampleKind::Put;
                Some(json!({"kind": "alive", "robot": id, "up": up}))
            }
        };
        let Some(v) = line else { continue };
        seen += 1;
        let mut out = std::io::stdout().lock();
        if json {
            writeln!(out, "{v}")?;
        } else {
            writeln!(out, "{}", watch_line(&v))?;
        }
        out.flush()?;
    }
    Ok(ExitCode::SUCCESS)
}

fn watch_line(v: &Value) -> String {
    let s = |k: &str| v[k].as_str().unwrap_or("").to_string();
    match v["kind"].as_str() {
        Some("intention") => {
            let p = v["p"].as_f64().map_or(String::new(), |p| format!(" (Q {p:.3})"));
            format!("step {:>4}  {:<6} {}{p}", v["tick"], s("robot"), s("policy"))
        }
        Some("event") => format!("step {:>4}  world  {}", v["tick"], s("event")),
        Some("step") => {
            let cells: Vec<String> = v["robots"]
                .as_array()
                .map(|a| a.iter().map(|x| format!("{}@p{}", x[0].as_str().unwrap_or(""), x[1])).collect())
                .unwrap_or_default();
            let end = if v["finished"].is_null() { String::new() } else { format!("  finished: {}", v["finished"]) };
            format!("step {:>4}  moved  {}{end}", v["tick"], cells.join(" "))
        }
        Some("alive") => {
            format!("           {:<6} {}", s("robot"), if v["up"].as_bool() == Some(true) { "alive" } else { "GONE" })
        }
        _ => v.to_string(),
    }
}

fn status_json(r: &wire::RobotState) -> Value {
    json!({"robot": r.robot, "tick": r.tick, "goal": r.goal, "policy": r.policy, "status": format!("{:?}", r.status).to_lowercase(),
           "battery": r.battery, "charging": r.charging, "done": r.done, "alive": r.alive, "world_alive": r.world_alive,
           "dropped": dropped_json(&r.dropped)})
}

fn robot_json(r: &wire::RobotState) -> Value {
    let mut v = status_json(r);
    v["nodes"] = r.nodes.iter().map(|(n, s)| json!({"node": n, "status": format!("{s:?}").to_lowercase()})).collect();
    v["c"] = json!(r.c);
    v["beliefs"] = r.beliefs.iter().map(|(id, b)| (id.clone(), json!(b))).collect::<serde_json::Map<_, _>>().into();
    v["posterior"] = r.posterior.iter().map(|(p, q)| json!({"policy": p, "q": q})).collect();
    v["ticks"] = json!(r.ticks);
    v["waits"] = json!(r.waits);
    v["timeouts"] = json!(r.timeouts);
    v
}

fn dropped_json(d: &wire::Dropped) -> Value {
    json!({"garbage": d.garbage, "misattributed": d.misattributed, "replayed": d.replayed,
           "mismatched": d.mismatched, "false_ends": d.false_ends, "denied": d.denied, "total": d.total()})
}

/// `none`, or each nonzero count with its reason.
fn dropped_text(d: &wire::Dropped) -> String {
    let parts: Vec<String> = [
        (d.garbage, "garbage"),
        (d.misattributed, "misattributed"),
        (d.replayed, "replayed"),
        (d.mismatched, "not of this swarm"),
        (d.false_ends, "false ends"),
        (d.denied, "denied by the access rules"),
    ]
    .iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{n} {what}"))
    .collect();
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
}

fn world_json(w: &wire::WorldState) -> Value {
    json!({"scenario": w.scenario, "tick": w.tick, "width": w.width, "height": w.height, "rows": w.rows,
           "robots": w.robots.iter().map(|(id, c, b)| json!({"robot": id, "cell": c, "battery": b})).collect::<Vec<_>>(),
           "goals": w.goals, "violations": w.violations, "paused": w.paused, "alive": w.alive, "done": w.done,
           "finished": w.finished.as_ref().map(|f| json!({"success": f.success, "makespan": f.makespan})),
           "dropped": dropped_json(&w.dropped)})
}
