//! `iibt run [SCENARIO]`: the whole swarm on this machine in one command.
//! It starts the world daemon (a Zenoh router on 127.0.0.1) and one robot
//! daemon per robot as child processes, linked by explicit loopback
//! endpoints (robots in a full mesh of peers, so that nothing depends on
//! multicast or on relaying), follows the run on `world/step`,
//! `world/event` and the robots' summaries, and ends with the same summary
//! (and `--json` keys) as `iibt sim`. Every child is stopped when the run
//! ends, on Ctrl-C or SIGTERM, or when the world dies. A robot daemon that
//! dies (killed to watch the swarm cope) is reported, the others wait for
//! it (Algorithm 1 lines 31-36), and it is started again with its own
//! command line after a short backoff (`--no-restart`: it stays down).

use std::collections::BTreeMap;
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{anyhow, Result};
use iibt::robot::{navigation_template, Extensions, Robot};
use iibt::scenario::{Scenario, TaskKind};
use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use iibt_swarm::sim::Record;
use tokio::time::Instant;

use crate::error::BadInput;
use crate::launch::{launch, Children, Launch, Plan};
use crate::load::{load, setup_error, TreeKind};
use crate::net::{self, Incoming, Mode, Why, ZenohArgs};
use crate::progress::Progress;
use crate::runfile::{Run, RunFile};

/// Arguments of `iibt run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML); default: the paper's factory scenario,
    /// built in.
    scenario: Option<PathBuf>,
    /// Which of the scenario's trees every robot runs.
    #[arg(long, value_enum, default_value_t = TreeKind::Iibt)]
    tree: TreeKind,
    /// Seed of the world's sensor noise (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Print one JSON object, with the keys of `iibt sim --json`.
    #[arg(long)]
    json: bool,
    /// Also write a report into this folder, as `iibt sim --report` does
    /// (each decision's chart shows its 24 most probable candidates).
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// The world's port on 127.0.0.1 (default: a free one; 0 too). `iibt
    /// ctl` finds the run without it, by its run file.
    #[arg(long)]
    port: Option<u16>,
    /// The swarm's name, the key prefix `iibt/<swarm>/` (default: one of
    /// its own, `<scenario>-<pid>`, so that two runs on one host never
    /// hear each other); `iibt ctl --run NAME` reaches it by that name.
    #[arg(long)]
    swarm: Option<String>,
    /// Shortest time between two world steps, milliseconds (default: the
    /// scenario's `tick_ms`).
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    period_ms: Option<u64>,
    /// Folder for the daemons' logs, kept (default: a new folder in the
    /// system's temporary folder, removed when the run succeeds).
    #[arg(long, value_name = "DIR")]
    logs: Option<PathBuf>,
    /// Leave a robot daemon that died down instead of starting it again
    /// (the others then wait until it is restarted by hand).
    #[arg(long)]
    no_restart: bool,
    /// Over mutual TLS with access control: a CA and a certificate per
    /// daemon are made for this run in the logs folder (as `iibt certs`
    /// makes them, without the CA's key), each daemon runs with its own,
    /// and a robot may publish only under its own keys (docs/SECURITY.md).
    /// Without it the swarm is plain TCP on 127.0.0.1: anyone on this
    /// machine who reaches the port can command it.
    #[arg(long)]
    secure: bool,
    /// The robots as Zenoh clients of the world, which routes their
    /// messages (one link each), instead of a full mesh of peers: for
    /// large teams, where the mesh's links and keep-alives take the
    /// machine (docs/BENCHMARKS.md).
    #[arg(long)]
    via_world: bool,
    /// Give up when the world has not stepped for this long, seconds.
    #[arg(long, default_value_t = 30, value_name = "S", value_parser = clap::value_parser!(u64).range(1..))]
    stall_timeout: u64,
}

/// Runs `iibt run`.
pub fn run(args: &Args, ext: &Extensions) -> Result<ExitCode> {
    let loaded = load(args.scenario.as_deref(), args.tree)?;
    let mut scenario = loaded.scenario;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let swarm = args.swarm.clone().unwrap_or_else(|| own_swarm(&scenario.name));
    if !keys::is_valid_chunk(&swarm) {
        return Err(BadInput(format!("--swarm {swarm:?}: expected a name without / * $ ? #")).into());
    }
    if args.via_world && args.secure {
        // docs/DEPLOY.md: over TLS, robots linked to the world's router
        // only heard nothing from each other
        return Err(BadInput(
            "--via-world with --secure: over TLS the robots need their full mesh (docs/DEPLOY.md); \
             pass one of the two"
                .into(),
        )
        .into());
    }
    // what would stop a robot daemon at its start is said here, as iibt sim
    // says it (exit 2 for a tree that does not load)
    let template = match scenario.task {
        TaskKind::Navigation => Some(navigation_template(&scenario).map_err(|e| setup_error(&loaded.name, e))?),
        TaskKind::Manipulation { .. } => None,
    };
    for i in 0..scenario.robots.len() {
        Robot::with(&scenario, i, &loaded.forest, ext, template.as_ref()).map_err(|e| setup_error(&loaded.name, e))?;
    }
    let logs = match &args.logs {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("iibt-run-{}", std::process::id())),
    };
    let certs = match args.secure {
        true => {
            let who = crate::certs::Members {
                robots: scenario.robots.iter().map(|r| r.id.clone()).collect(),
                routers: Vec::new(),
            };
            let dir = logs.join("certs");
            let _ = std::fs::remove_dir_all(&dir);
            Some(crate::certs::issue(&dir, &who, &swarm, &[], None, 30, false)?)
        }
        false => None,
    };
    let plan = Plan {
        scenario: args.scenario.as_deref(),
        ids: scenario.robots.iter().map(|r| r.id.clone()).collect(),
        swarm: &swarm,
        port: args.port.unwrap_or(0),
        seed: args.seed,
        period_ms: args.period_ms,
        tree: args.tree,
        logs: &logs,
        certs: certs.as_ref(),
        via_world: args.via_world,
    };
    let Launch { mut children, port, world_endpoint: world_ep, .. } = launch(&plan)?;
    let pids: BTreeMap<String, u32> = children.pids().into_iter().collect();
    let mut runfile = RunFile::create(Run {
        swarm: swarm.clone(),
        endpoint: world_ep.clone(),
        scenario: scenario.name.clone(),
        file: args.scenario.clone(),
        zenoh: certs.as_ref().map(|c| c.config(crate::certs::CTL)),
        launcher: std::process::id(),
        started_ms: net::now_ms(),
        pids: pids.clone(),
    });
    // what another terminal needs: which run this is, its processes, and
    // the ctl that reaches it (the newest run's, by its run file)
    let procs: Vec<String> = pids.iter().map(|(name, pid)| format!("{name} {pid}")).collect();
    eprintln!(
        "run {swarm} ({}): world on {world_ep}; pids {}; logs in {}{}",
        scenario.name,
        procs.join(", "),
        logs.display(),
        if args.logs.is_some() { "" } else { " (removed if the run succeeds)" }
    );
    eprintln!("watch with: {} ctl --run {swarm} status", crate::launch::command_path());
    let mut supervise = Supervise {
        restart: !args.no_restart,
        by_hand: by_hand(args, &swarm, &world_ep, certs.as_ref()),
        stall: args.stall_timeout,
        robots: BTreeMap::new(),
    };
    let zenoh = ZenohArgs {
        swarm: swarm.clone(),
        zenoh: certs.as_ref().map(|c| c.config(crate::certs::CTL)),
        mode: Some(Mode::Client),
        listen: Vec::new(),
        connect: vec![world_ep],
        lease_ms: None,
        multicast: false,
    };
    let heard = net::runtime()?.block_on(follow(&zenoh, &scenario, port, &mut children, &mut supervise, &mut runfile));
    children.stop();
    drop(runfile);
    let heard = match heard {
        Ok(h) => h,
        Err(e) => return Err(anyhow!("{e:#} (the daemons' logs are in {})", logs.display())),
    };
    let r = heard.result();
    crate::sim::print(&scenario, &r, args.json)?;
    if let Some(dir) = &args.report {
        crate::report::write(dir, &scenario, &r)?;
        eprintln!("report: {}", dir.join("index.html").display());
    }
    if !r.success {
        eprintln!("the daemons' logs are in {}", logs.display());
    } else if args.logs.is_none() {
        // a run that went well leaves nothing behind unless asked to
        if let Err(e) = std::fs::remove_dir_all(&logs) {
            eprintln!("cannot remove {}: {e}", logs.display());
        }
    }
    Ok(if r.success { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// A swarm name of the run's own: the scenario's name (what a key chunk
/// may hold of it) and this process's id.
fn own_swarm(scenario: &str) -> String {
    let name: String =
        scenario.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("{}-{}", if name.is_empty() { "run" } else { &name }, std::process::id())
}

/// How `follow` treats the children.
struct Supervise {
    /// Start a robot daemon that died again.
    restart: bool,
    /// The command that restarts a robot by hand (`{id}` for its id).
    by_hand: String,
    /// Seconds without a world step before the run gives up.
    stall: u64,
    /// Each robot daemon restarted so far: how often, and when it is due
    /// to start again if it is down.
    robots: BTreeMap<String, (u32, Option<Instant>)>,
}

impl Supervise {
    /// Robot daemon `name` exited with `status`: what happens to it, in
    /// words (a restart after a backoff, or why not).
    fn exited(&mut self, name: &str, status: std::process::ExitStatus) -> String {
        let (count, due) = self.robots.entry(name.to_string()).or_default();
        let by_hand = self.by_hand.replace("{id}", name);
        if status.success() {
            // a clean exit (SIGTERM, or the end of the run) is meant
            format!("it exited cleanly, so it is not restarted: {by_hand}")
        } else if !self.restart {
            format!("restart it by hand: {by_hand}")
        } else if *count >= MAX_RESTARTS {
            format!("it was restarted {MAX_RESTARTS} times already: it stays down")
        } else {
            let wait = backoff(*count + 1);
            *due = Some(Instant::now() + wait);
            format!("restarting it in {:.1} s", wait.as_secs_f64())
        }
    }

    /// Starts the robot daemons whose backoff is over, with their new
    /// process ids in the run file; a line to report for each.
    fn start_due(&mut self, children: &mut Children, runfile: &mut RunFile) -> Vec<String> {
        let now = Instant::now();
        let mut lines = Vec::new();
        for (name, (count, due)) in &mut self.robots {
            if due.is_none_or(|at| at > now) {
                continue;
            }
            *due = None;
            *count += 1;
            let line = match children.restart(name) {
                Ok(pid) => {
                    let noted = runfile.set_pid(name, pid).err().map(|e| format!("; {e:#}")).unwrap_or_default();
                    format!("the {name} daemon restarted (pid {pid}, restart {count} of at most {MAX_RESTARTS}){noted}")
                }
                Err(e) => format!("the {name} daemon could not be restarted: {e:#}"),
            };
            lines.push(line);
        }
        lines
    }
}

/// How often a robot daemon is restarted in one run, at most.
const MAX_RESTARTS: u32 = 10;

/// The wait before restart `n` (1-based): 0.5 s, doubling, at most 4 s.
fn backoff(n: u32) -> Duration {
    Duration::from_millis(500u64 << n.saturating_sub(1).min(3))
}

/// The command line that restarts a robot of this run by hand (`{id}`
/// stands for its id): linked to the world's router only, which relays
/// between it and its peers.
fn by_hand(args: &Args, swarm: &str, world_ep: &str, certs: Option<&crate::certs::Issued>) -> String {
    let mut cmd = format!("{} robot --id {{id}}", crate::launch::command_path());
    if let Some(s) = &args.scenario {
        cmd.push_str(&format!(" --scenario {}", s.display()));
    }
    if args.tree != TreeKind::Iibt {
        cmd.push_str(&format!(" --tree {}", args.tree.as_str()));
    }
    if swarm != "default" {
        cmd.push_str(&format!(" --swarm {swarm}"));
    }
    cmd.push_str(&format!(" --connect {world_ep}"));
    if let Some(c) = certs {
        cmd.push_str(&format!(" --zenoh {}", c.dir.join("{id}.json5").display()));
    }
    cmd
}

/// A summary that fits the run: on its robot's own key, of a robot of the
/// team (anything else is counted and dropped).
fn open_summary(incoming: &mut Incoming, s: &zenoh::sample::Sample, scenario: &Scenario) -> Option<wire::Summary> {
    let key = s.key_expr().as_str();
    let summary = incoming.open::<wire::Summary>(key, &s.payload().to_bytes())?.body;
    if !scenario.robots.iter().any(|r| r.id == summary.robot) {
        incoming.drop_message(Why::Mismatched, key, &format!("a summary of {:?}, not of the team", summary.robot));
        return None;
    }
    Some(summary)
}

/// How long a step that says the run ended waits for the robots' reports
/// to bear it out before it is refused (`Record::check_end`).
const END_GRACE: Duration = Duration::from_secs(3);

/// Waits for the world's port, then follows the run to its end, restarting
/// robot daemons that die when `supervise` says so.
async fn follow(
    zenoh: &ZenohArgs,
    scenario: &Scenario,
    port: u16,
    children: &mut Children,
    supervise: &mut Supervise,
    runfile: &mut RunFile,
) -> Result<Record> {
    let stall = supervise.stall;
    let addr = SocketAddr::from(([127, 0, 0, 1], port));
    let up_by = Instant::now() + Duration::from_secs(20);
    while TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_err() {
        if let Some((name, status)) = children.exited() {
            return Err(anyhow!("the {name} daemon exited ({status}) before the run began"));
        }
        if Instant::now() > up_by {
            return Err(anyhow!("the world daemon did not listen on {addr} within 20 s"));
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let session = zenoh.open(Mode::Client).await?;
    let z = |e: zenoh::Error| anyhow!("zenoh: {}", net::brief(&e));
    let swarm = zenoh.swarm.as_str();
    let steps = session.declare_subscriber(keys::world(swarm, "step")).await.map_err(z)?;
    let events = session.declare_subscriber(keys::world(swarm, "event")).await.map_err(z)?;
    let summaries = session.declare_subscriber(keys::robot(swarm, "*", RobotTopic::Summary)).await.map_err(z)?;
    let mut bar = Progress::new(scenario, format!("{} ({} robot daemons)", scenario.name, scenario.robots.len()));
    let mut heard = Record::new(scenario);
    let mut incoming = Incoming::default();
    let mut last_step = Instant::now();
    // a step that says the run ended and waits for the reports that bear it
    // out; when it is to be said refused (once; a late report may still
    // bear it out)
    let mut ending: Option<(wire::Step, Option<Instant>)> = None;
    let mut paused = false;
    let mut check = tokio::time::interval(Duration::from_millis(100));
    let shutdown = net::shutdown_signal();
    tokio::pin!(shutdown);
    let result = loop {
        tokio::select! {
            _ = &mut shutdown => break Err(anyhow!("interrupted; every daemon stopped")),
            s = steps.recv_async() => {
                let Ok(s) = s else { break Err(anyhow!("the session closed")) };
                if let Some(e) = incoming.open::<wire::Step>(s.key_expr().as_str(), &s.payload().to_bytes()) {
                    last_step = Instant::now();
                    if e.body.finished.is_some() {
                        // believed once it agrees with what was heard; the
                        // robots' last reports may still be on their way
                        if heard.check_end(&e.body).is_ok() {
                            heard.step(&e.body);
                            break Ok(());
                        }
                        ending = Some((e.body, Some(Instant::now() + END_GRACE)));
                    } else {
                        bar.step(e.body.tick, e.body.robots.iter().map(|(_, c, _)| *c as usize));
                        heard.step(&e.body);
                    }
                }
            }
            s = events.recv_async() => {
                let Ok(s) = s else { break Err(anyhow!("the session closed")) };
                if let Some(e) = incoming.open::<wire::WorldEvent>(s.key_expr().as_str(), &s.payload().to_bytes()) {
                    // a paused world is not stalled
                    match e.body.kind {
                        wire::EventKind::Paused => paused = true,
                        wire::EventKind::Resumed => {
                            paused = false;
                            last_step = Instant::now();
                        }
                        _ => {}
                    }
                    heard.event(&e.body);
                }
            }
            s = summaries.recv_async() => {
                let Ok(s) = s else { break Err(anyhow!("the session closed")) };
                if let Some(e) = open_summary(&mut incoming, &s, scenario) {
                    heard.summary(&e, Vec::new());
                }
                if let Some((end, _)) = ending.as_ref().filter(|(end, _)| heard.check_end(end).is_ok()) {
                    heard.step(end);
                    break Ok(());
                }
            }
            _ = check.tick() => {
                if let Some((end, say)) = ending.as_mut().filter(|(_, by)| by.is_some_and(|by| Instant::now() >= by)) {
                    *say = None;
                    let why = heard.check_end(end).err().unwrap_or_default();
                    let key = keys::world(swarm, "step");
                    incoming.drop_message(Why::FalseEnd, &key, &why);
                    bar.suspend(|| eprintln!("refused a step that says the run ended, not the world's verdict: {why}; following on"));
                }
                if let Some((name, status)) = children.exited() {
                    if name == "world" {
                        break Err(anyhow!("the world daemon exited ({status}) during the run"));
                    }
                    if !heard.has_steps() {
                        break Err(anyhow!("the {name} daemon exited ({status}) before the first step"));
                    }
                    // a robot killed from outside: the others wait for it
                    // (it is not in their alive set) until it is back
                    let then = supervise.exited(&name, status);
                    bar.suspend(|| eprintln!("the {name} daemon exited ({status}); the others wait for it; {then}"));
                }
                for line in supervise.start_due(children, runfile) {
                    bar.suspend(|| eprintln!("{line}"));
                }
                if paused {
                    last_step = Instant::now();
                }
                if last_step.elapsed() > Duration::from_secs(stall) {
                    if let Some(why) = ending.as_ref().and_then(|(end, _)| heard.check_end(end).err()) {
                        break Err(anyhow!(
                            "the world has not stepped for {stall} s since a step that says the run ended, which \
                             what the robots reported does not bear out: {why}"
                        ));
                    }
                    break Err(anyhow!("the world has not stepped for {stall} s"));
                }
            }
        }
    };
    bar.finish();
    // the summaries of the last step may still be on their way: read on
    // until none came for 300 ms (a loaded machine delays some by more
    // than the 200 ms this once waited in all), 3 s at most
    let grace = Instant::now() + Duration::from_secs(3);
    loop {
        let quiet = (Instant::now() + Duration::from_millis(300)).min(grace);
        let Ok(Ok(s)) = tokio::time::timeout_at(quiet, summaries.recv_async()).await else { break };
        if let Some(e) = open_summary(&mut incoming, &s, scenario) {
            heard.summary(&e, Vec::new());
        }
    }
    net::close(session, Duration::from_millis(1000)).await;
    result.map(|()| heard)
}
