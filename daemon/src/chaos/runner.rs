//! One chaos run: the world and the robots of the scenario started on the
//! lab's hosts, an observer (`iibt ctl watch --json`) on the world's host,
//! the run's faults applied at their times and healed, and what the
//! observer saw checked once the run ends.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use serde_json::Value;

use super::lab::Lab;
use super::plan::{Fault, Kind};
use super::record::{Breaches, Record};

/// What every run of a suite shares.
pub struct Setup {
    /// The iibt binary (this one).
    pub exe: PathBuf,
    /// The scenario file (none: the built-in factory).
    pub scenario: Option<PathBuf>,
    /// Its robots.
    pub ids: Vec<String>,
    /// The world's step period.
    pub period_ms: u64,
    /// How long a run may take after its last fault healed.
    pub bound_ms: u64,
    /// Where the runs' folders go.
    pub dir: PathBuf,
}

/// How one run went.
#[derive(Debug, Default)]
pub struct Outcome {
    /// The run's number.
    pub run: u64,
    /// Its faults, with why a fault was not tried.
    pub faults: Vec<(Fault, Option<String>)>,
    /// How the world ended it: success, makespan (none: not in time).
    pub finished: Option<(bool, u64)>,
    /// The world's count of rejected actions at the end.
    pub rejected: Option<u64>,
    /// The rules broken, as the observer saw the steps.
    pub breaches: Breaches,
    /// What they were checked on: steps seen with the next, and robot-steps
    /// in which a robot's tree waited.
    pub checked: (usize, usize),
    /// Log lines that tell of a panic, `daemon: line`.
    pub panics: Vec<String>,
    /// How often a robot opened its session again, finding a peer it
    /// counted alive silent (`iibt_swarm::robot::RELINK_AFTER`).
    pub relinks: usize,
    /// Who still counted whom gone at the end (none: every robot and the
    /// world counted everyone alive).
    pub alive_gap: Option<String>,
    /// Per fault tried: how long after it healed a robot moved again.
    pub progress_ms: Vec<Option<u64>>,
    /// From the last heal to the end of the run.
    pub heal_to_end_ms: Option<u64>,
    /// Partial mesh: the world's steps while the link was cut.
    pub steps_while_cut: Option<usize>,
    /// What went wrong driving the run itself.
    pub error: Option<String>,
    /// The run's folder (kept when it failed).
    pub dir: PathBuf,
}

impl Outcome {
    /// Every invariant held.
    pub fn held(&self) -> bool {
        self.broken().is_empty()
    }

    /// What the run broke, in words (nothing: every invariant held).
    pub fn broken(&self) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(e) = &self.error {
            w.push(e.clone());
        }
        match self.finished {
            Some((true, _)) => {}
            Some((false, m)) => w.push(format!("the task failed (makespan {m})")),
            None => w.push("the run did not end within the bound after the last heal".into()),
        }
        if self.rejected != Some(0) {
            w.push(format!("rejected actions: {:?}", self.rejected));
        }
        let b = &self.breaches;
        w.extend(b.vertex.iter().map(|(t, a, c)| format!("{a} and {c} on one cell at step {t}")));
        w.extend(b.edge.iter().map(|(t, a, c)| format!("{a} and {c} swapped at step {t}")));
        w.extend(b.moved_while_waiting.iter().map(|(t, r)| format!("{r} moved at step {t} while its tree waited")));
        w.extend(self.panics.iter().cloned());
        if let Some(e) = &self.alive_gap {
            w.push(format!("alive sets: {e}"));
        }
        if self.steps_while_cut == Some(0) {
            w.push("no step while two robots were cut from each other".into());
        }
        w
    }
}

/// The processes of a run, killed when dropped.
struct Daemons<'a> {
    setup: &'a Setup,
    lab: &'a Lab,
    swarm: String,
    dir: PathBuf,
    world: Option<Child>,
    robots: Vec<Option<Child>>,
    watcher: Option<Child>,
    starts: u32,
}

impl Daemons<'_> {
    fn scenario_args(&self) -> Vec<String> {
        let mut a = vec!["--swarm".to_string(), self.swarm.clone()];
        if let Some(s) = &self.setup.scenario {
            a.extend(["--scenario".to_string(), s.display().to_string()]);
        }
        a
    }

    fn spawn(&mut self, node: usize, name: &str, args: &[String]) -> Result<Child> {
        self.starts += 1;
        let log = self.dir.join(format!("{name}-{}.log", self.starts));
        let log = std::fs::File::create(&log).with_context(|| format!("cannot create {}", log.display()))?;
        self.lab
            .command(node, &self.setup.exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .with_context(|| format!("cannot start {name}"))
    }

    fn start_world(&mut self) -> Result<()> {
        let mut a = vec!["world".to_string()];
        a.extend(self.scenario_args());
        a.extend(["--mode", "router", "--listen"].map(String::from));
        a.push(self.lab.endpoint(0));
        a.extend(["--period-ms".to_string(), self.setup.period_ms.to_string(), "--state".to_string()]);
        a.push(self.dir.join("world.json").display().to_string());
        self.world = Some(self.spawn(0, "world", &a)?);
        Ok(())
    }

    fn start_robot(&mut self, k: usize) -> Result<()> {
        let id = self.setup.ids[k].clone();
        let mut a = vec!["robot".to_string(), "--id".to_string(), id.clone()];
        a.extend(self.scenario_args());
        a.extend(["--stay".to_string(), "--listen".to_string(), self.lab.endpoint(k + 1)]);
        // a full mesh: the world and every robot before it
        for j in 0..=k {
            a.extend(["--connect".to_string(), self.lab.endpoint(j)]);
        }
        let child = self.spawn(k + 1, &id, &a)?;
        self.robots[k] = Some(child);
        Ok(())
    }

    /// `iibt ctl watch --json` on the world's host, a peer that dials the
    /// world and listens: the robots find it through the world (gossip)
    /// and link to it, as to any peer; its lines, timed. It dialled every
    /// daemon once, and its late dial to a restarted robot (its retries
    /// back off while the robot is down) landed as a second link on the
    /// transport the robot had opened to it: when a cut of that robot's
    /// link to a peer came then, the robot's Zenoh heard nothing from
    /// anyone for 2-3 s, until the cut healed (chaos run 102, about one
    /// time in two on 2026-12-22). The observer must not disturb the
    /// swarm it checks.
    fn start_watcher(&mut self, start: Instant) -> Result<Receiver<(String, u64)>> {
        let mut a = vec!["ctl".to_string(), "watch".to_string(), "--json".to_string()];
        a.extend(["--swarm".to_string(), self.swarm.clone(), "--listen".to_string()]);
        a.push(self.lab.endpoint(0).replace(":7447", ":0"));
        a.extend(["--connect".to_string(), self.lab.endpoint(0)]);
        let log = std::fs::File::create(self.dir.join("watch.log"))?;
        // what it saw, kept with the run's logs
        let mut seen = std::fs::File::create(self.dir.join("watch.jsonl"))?;
        let mut child = self
            .lab
            .command(0, &self.setup.exe)
            .args(&a)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .context("cannot start iibt ctl watch")?;
        let out = child.stdout.take().ok_or_else(|| anyhow!("iibt ctl watch has no stdout"))?;
        self.watcher = Some(child);
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines() {
                let Ok(line) = line else { break };
                let at = start.elapsed().as_millis() as u64;
                // kept with the time it came, from the run's start
                match line.strip_prefix('{') {
                    Some(rest) => writeln!(seen, "{{\"at_ms\":{at},{rest}"),
                    None => writeln!(seen, "{line}"),
                }
                .ok();
                if tx.send((line, at)).is_err() {
                    break;
                }
            }
        });
        Ok(rx)
    }

    fn kill(child: &mut Option<Child>) {
        if let Some(mut c) = child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    fn signal(child: &Option<Child>, sig: i32) {
        if let Some(c) = child {
            // SAFETY: a plain kill(2) on a child of ours that we have not
            // waited for, so its pid is still its own
            unsafe {
                libc::kill(c.id() as i32, sig);
            }
        }
    }

    /// `iibt ctl status --json` from the world's host.
    fn status(&self) -> Option<Value> {
        let mut a = vec!["ctl".to_string(), "status".to_string(), "--json".to_string()];
        a.extend(["--swarm".to_string(), self.swarm.clone(), "--connect".to_string(), self.lab.endpoint(0)]);
        let out = self.lab.output(0, &self.setup.exe, &a).ok()?;
        serde_json::from_slice(&out.stdout).ok()
    }
}

impl Drop for Daemons<'_> {
    fn drop(&mut self) {
        for r in &mut self.robots {
            Daemons::signal(r, libc::SIGCONT);
            Daemons::kill(r);
        }
        Daemons::kill(&mut self.world);
        Daemons::kill(&mut self.watcher);
    }
}

/// Whether everyone counts everyone alive: each robot its peers and the
/// world, the world every robot.
fn converged(status: &Value, ids: &[String]) -> Result<(), String> {
    let names = |v: &Value| -> Vec<String> {
        v.as_array().into_iter().flatten().filter_map(|x| x.as_str().map(String::from)).collect()
    };
    let world = names(&status["world"]["alive"]);
    let mut wrong = Vec::new();
    if let Some(m) = ids.iter().find(|id| !world.contains(id)) {
        wrong.push(format!("the world counts {m} gone"));
    }
    for id in ids {
        let Some(r) = status["robots"].as_array().into_iter().flatten().find(|r| r["robot"] == id.as_str()) else {
            wrong.push(format!("{id} did not answer"));
            continue;
        };
        let alive = names(&r["alive"]);
        if let Some(m) = ids.iter().find(|o| *o != id && !alive.contains(o)) {
            wrong.push(format!("{id} counts {m} gone"));
        }
        if r["world_alive"] != true {
            wrong.push(format!("{id} counts the world gone"));
        }
    }
    if wrong.is_empty() {
        Ok(())
    } else {
        Err(wrong.join("; "))
    }
}

/// The log lines of the run's daemons that contain `needle`, `daemon: line`.
fn log_lines(dir: &Path, needle: &str) -> Vec<String> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return out };
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_none_or(|x| x != "log") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        out.extend(text.lines().filter(|l| l.contains(needle)).map(|l| format!("{name}: {l}")));
    }
    out
}

/// Why `f` cannot be tried in `lab`, if it cannot.
fn cannot(f: &Fault, lab: &Lab) -> Option<String> {
    if f.kind.needs_network() && !lab.is_networked() {
        return Some("needs hosts of their own (network namespaces: root and iproute2)".into());
    }
    match (&lab.netem, f.kind) {
        (Err(e), Kind::Netem) => Some(format!("tc netem is not available here: {e}")),
        _ => None,
    }
}

/// Starts or heals `f`.
fn apply(d: &mut Daemons, f: &Fault, start: bool) -> Result<()> {
    let node = f.robot + 1;
    match (f.kind, start) {
        (Kind::Kill, true) => Daemons::kill(&mut d.robots[f.robot]),
        (Kind::Kill, false) => d.start_robot(f.robot)?,
        (Kind::Stop, true) => Daemons::signal(&d.robots[f.robot], libc::SIGSTOP),
        (Kind::Stop, false) => Daemons::signal(&d.robots[f.robot], libc::SIGCONT),
        (Kind::World, true) => Daemons::kill(&mut d.world),
        (Kind::World, false) => d.start_world()?,
        (Kind::Partition, up) => d.lab.link(node, !up)?,
        (Kind::Partial, on) => d.lab.cut(node, f.other + 1, on)?,
        (Kind::Loss, on) => d.lab.loss(node, on.then_some(f.percent))?,
        (Kind::Netem, on) => d.lab.netem(node, on)?,
    }
    Ok(())
}

/// Runs run `run` with `faults` in `lab`.
pub fn run(setup: &Setup, lab: &Lab, run: u64, faults: &[Fault]) -> Outcome {
    let dir = setup.dir.join(format!("run-{run}"));
    let mut out = Outcome { run, dir: dir.clone(), ..Outcome::default() };
    out.faults = faults.iter().map(|f| (f.clone(), cannot(f, lab))).collect();
    if let Err(e) = drive(setup, lab, run, &mut out) {
        out.error = Some(format!("{e:#}"));
    }
    out.panics = log_lines(&dir, "panicked");
    out.relinks = log_lines(&dir, "opening the session again").len();
    out
}

fn drive(setup: &Setup, lab: &Lab, run: u64, out: &mut Outcome) -> Result<()> {
    let _ = std::fs::remove_dir_all(&out.dir);
    std::fs::create_dir_all(&out.dir).with_context(|| format!("cannot create {}", out.dir.display()))?;
    let mut d = Daemons {
        setup,
        lab,
        swarm: format!("chaos{}r{run}", std::process::id()),
        dir: out.dir.clone(),
        world: None,
        robots: (0..setup.ids.len()).map(|_| None).collect(),
        watcher: None,
        starts: 0,
    };
    let start = Instant::now();
    let ms = || start.elapsed().as_millis() as u64;
    d.start_world()?;
    for k in 0..setup.ids.len() {
        d.start_robot(k)?;
    }
    let lines = d.start_watcher(start)?;
    let mut rec = Record::default();
    let drain = |rec: &mut Record| {
        while let Ok((line, at)) = lines.try_recv() {
            rec.take(&line, at);
        }
    };
    // the first step: the faults' clock starts
    let t0 = loop {
        drain(&mut rec);
        if let Some(&at) = rec.seen_at.values().next() {
            break at;
        }
        if ms() > 30_000 {
            return Err(anyhow!("the swarm made no step within 30 s"));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut events: Vec<(u64, usize, bool)> = Vec::new();
    for (k, (f, why)) in out.faults.iter().enumerate() {
        if why.is_none() {
            events.push((t0 + f.at_ms, k, true));
            events.push((t0 + f.heal_ms(), k, false));
        }
    }
    events.sort();
    // when each fault began and healed, on the clock of watch.jsonl's at_ms
    let mut timeline = std::fs::File::create(d.dir.join("faults.log"))?;
    writeln!(timeline, "{t0} ms: the first step").ok();
    for &(at, k, begin) in &events {
        while ms() < at {
            drain(&mut rec);
            std::thread::sleep(Duration::from_millis(5).min(Duration::from_millis(at.saturating_sub(ms()))));
        }
        let f = out.faults[k].0.clone();
        apply(&mut d, &f, begin).with_context(|| f.describe(&setup.ids))?;
        let what = if begin { "began" } else { "healed" };
        writeln!(timeline, "{} ms: {} {what}", ms(), f.describe(&setup.ids)).ok();
    }
    let last_heal = events.iter().map(|e| e.0).max().unwrap_or(t0);
    while rec.finished.is_none() && ms() < last_heal + setup.bound_ms {
        drain(&mut rec);
        std::thread::sleep(Duration::from_millis(20));
    }
    drain(&mut rec);
    out.finished = rec.finished;
    if out.finished.is_some() {
        out.heal_to_end_ms = rec.seen_at.values().last().map(|&end| end.saturating_sub(last_heal));
    }
    // everyone counts everyone again, within a few seconds
    let until = Instant::now() + Duration::from_secs(8);
    out.alive_gap = Some("no answer to iibt ctl status".into());
    while Instant::now() < until {
        if let Some(s) = d.status() {
            out.rejected = s["world"]["violations"].as_u64();
            out.alive_gap = converged(&s, &setup.ids).err();
            if out.alive_gap.is_none() {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    drain(&mut rec);
    out.breaches = rec.breaches();
    out.checked = rec.checked();
    for (f, why) in &out.faults {
        if why.is_none() {
            out.progress_ms.push(rec.progress_after(t0 + f.heal_ms()));
            if f.kind == Kind::Partial {
                let ended = rec.seen_at.values().last().copied().unwrap_or(0);
                // counted from a lease after the cut (the direct link's
                // end is noticed then), when that leaves a second and the
                // run was still going
                // and no other fault was under way meanwhile (a robot
                // killed or stopped holds the team whatever the links)
                let alone = !out.faults.iter().any(|(g, w)| w.is_none() && g != f && g.overlaps(f));
                if alone && f.for_ms >= 2000 && ended > t0 + f.heal_ms() {
                    out.steps_while_cut = Some(rec.steps_between(t0 + f.at_ms + 1000, t0 + f.heal_ms()));
                }
            }
        }
    }
    Ok(())
}
