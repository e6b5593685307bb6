//! A swarm of real daemon processes for the end-to-end tests: the world
//! (a router) and one robot daemon per robot, on loopback ports of their
//! own and a swarm name of their own, killed when dropped. The tests talk
//! to it over their own Zenoh session (a peer linked to every daemon).

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use iibt_proto::{decode, encode, Envelope, PROTOCOL_VERSION};
use zenoh::query::QueryTarget;

/// One test at a time runs daemons: they are timed by a world that paces
/// its steps, and two cores are few.
pub static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_iibt")
}

pub fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name)
}

fn free_port() -> u16 {
    iibt_daemon::ports::free_port().unwrap()
}

static NEXT: AtomicU32 = AtomicU32::new(0);

pub struct Swarm {
    pub name: String,
    pub scenario: PathBuf,
    pub ids: Vec<String>,
    pub period_ms: u64,
    pub world_port: u16,
    pub robot_ports: BTreeMap<String, u16>,
    pub dir: PathBuf,
    pub world: Option<Child>,
    pub robots: BTreeMap<String, Child>,
    /// Robots link to each other too (else only to the world, a router).
    pub mesh: bool,
    /// Robots keep serving after the end of the run (`--stay`), so that
    /// the tests can query them then; on by default.
    pub stay: bool,
    /// Mutual TLS and access control with the certificates `iibt certs`
    /// made in this folder (`tls/` endpoints); none: plain TCP.
    pub certs: Option<PathBuf>,
    restarts: u32,
}

impl Swarm {
    /// Starts the world and every robot of `scenario` (robot ids given).
    pub fn start(scenario_file: &str, ids: &[&str], period_ms: u64) -> Swarm {
        Swarm::start_with(scenario_file, ids, period_ms, true)
    }

    /// Like [`Swarm::start`]; without `mesh` every robot links to the world
    /// only.
    pub fn start_with(scenario_file: &str, ids: &[&str], period_ms: u64, mesh: bool) -> Swarm {
        Swarm::start_staying(scenario_file, ids, period_ms, mesh, true)
    }

    /// Like [`Swarm::start_with`]; without `stay` the robots exit when the
    /// world ends the run.
    pub fn start_staying(scenario_file: &str, ids: &[&str], period_ms: u64, mesh: bool, stay: bool) -> Swarm {
        Swarm::start_full(scenario_file, ids, period_ms, mesh, stay, false)
    }

    /// Like [`Swarm::start`], over mutual TLS with access control: the
    /// certificates of `iibt certs` for this swarm in `dir/certs`.
    pub fn start_secure(scenario_file: &str, ids: &[&str], period_ms: u64) -> Swarm {
        Swarm::start_full(scenario_file, ids, period_ms, true, true, true)
    }

    /// Like [`Swarm::start_secure`], with a `ctl-admin` session (which may
    /// read everything) once the world stepped twice.
    pub async fn start_secure_watched(scenario_file: &str, ids: &[&str], period_ms: u64) -> (Swarm, zenoh::Session) {
        let sw = Swarm::start_secure(scenario_file, ids, period_ms);
        let admin = sw.session_with(&sw.certs.as_ref().unwrap().join("ctl-admin.json5")).await;
        assert!(at_tick(&admin, &sw.name, 2, Duration::from_secs(30)).await.is_some(), "{}", sw.logs());
        (sw, admin)
    }

    fn start_full(scenario_file: &str, ids: &[&str], period_ms: u64, mesh: bool, stay: bool, secure: bool) -> Swarm {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let name = format!("test{}x{n}", std::process::id());
        let dir = std::env::temp_dir().join(format!("iibt-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = Swarm {
            name,
            scenario: scenario(scenario_file),
            ids: ids.iter().map(|s| s.to_string()).collect(),
            period_ms,
            world_port: free_port(),
            robot_ports: ids.iter().map(|id| (id.to_string(), free_port())).collect(),
            dir,
            world: None,
            robots: BTreeMap::new(),
            mesh,
            stay,
            certs: None,
            restarts: 0,
        };
        if secure {
            let certs = s.dir.join("certs");
            make_certs(&s.scenario, &s.name, &certs);
            s.certs = Some(certs);
        }
        s.start_world();
        for id in ids {
            s.start_robot(id);
        }
        s
    }

    pub fn world_endpoint(&self) -> String {
        self.endpoint(self.world_port)
    }

    fn endpoint(&self, port: u16) -> String {
        format!("{}/127.0.0.1:{port}", if self.certs.is_some() { "tls" } else { "tcp" })
    }

    /// `--zenoh <name>.json5` when secure.
    fn zenoh_args(&self, name: &str) -> Vec<String> {
        match &self.certs {
            Some(dir) => vec!["--zenoh".into(), dir.join(format!("{name}.json5")).display().to_string()],
            None => vec![],
        }
    }

    fn log(&mut self, name: &str) -> std::fs::File {
        self.restarts += 1;
        std::fs::File::create(self.dir.join(format!("{name}-{}.log", self.restarts))).unwrap()
    }

    pub fn start_world(&mut self) {
        let log = self.log("world");
        let child = Command::new(bin())
            .args(["world", "--scenario"])
            .arg(&self.scenario)
            .args(["--swarm", &self.name, "--mode", "router", "--listen", &self.world_endpoint()])
            .args(["--period-ms", &self.period_ms.to_string(), "--state"])
            .arg(self.dir.join("world.json"))
            .args(self.zenoh_args("world"))
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap();
        self.world = Some(child);
    }

    pub fn start_robot(&mut self, id: &str) {
        let log = self.log(id);
        let mut cmd = Command::new(bin());
        cmd.args(["robot", "--scenario"])
            .arg(&self.scenario)
            .args(["--id", id, "--swarm", &self.name])
            .args(["--listen", &self.endpoint(self.robot_ports[id])])
            .args(["--connect", &self.world_endpoint()])
            .args(self.zenoh_args(id));
        if self.stay {
            cmd.arg("--stay");
        }
        for (other, port) in &self.robot_ports {
            if self.mesh && other.as_str() < id {
                cmd.args(["--connect", &self.endpoint(*port)]);
            }
        }
        let child = cmd.stdout(Stdio::null()).stderr(log).spawn().unwrap();
        self.robots.insert(id.to_string(), child);
    }

    /// SIGKILL: no goodbye, the token vanishes with the process.
    pub fn kill_robot(&mut self, id: &str) {
        if let Some(mut c) = self.robots.remove(id) {
            c.kill().unwrap();
            c.wait().unwrap();
        }
    }

    pub fn kill_world(&mut self) {
        if let Some(mut c) = self.world.take() {
            c.kill().unwrap();
            c.wait().unwrap();
        }
    }

    /// The test's own session: a peer linked to every daemon.
    pub async fn session(&self) -> zenoh::Session {
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", "\"peer\"").unwrap();
        c.insert_json5("scouting/multicast/enabled", "false").unwrap();
        // loopback only: zenoh's default would listen on every interface
        c.insert_json5("listen/endpoints", "[\"tcp/127.0.0.1:0\"]").unwrap();
        let mut eps = vec![self.world_endpoint()];
        eps.extend(self.robot_ports.values().map(|p| format!("tcp/127.0.0.1:{p}")));
        c.insert_json5("connect/endpoints", &serde_json::to_string(&eps).unwrap()).unwrap();
        zenoh::open(c).await.unwrap()
    }

    /// A session with `config` (a zenoh configuration file, such as one
    /// that `iibt certs` wrote), a peer linked to every daemon.
    pub async fn session_with(&self, config: &Path) -> zenoh::Session {
        let mut c = zenoh::Config::from_file(config).unwrap();
        c.insert_json5("mode", "\"peer\"").unwrap();
        c.insert_json5("scouting/multicast/enabled", "false").unwrap();
        c.insert_json5("listen/endpoints", "[]").unwrap();
        let mut eps = vec![self.world_endpoint()];
        eps.extend(self.robot_ports.values().map(|&p| self.endpoint(p)));
        c.insert_json5("connect/endpoints", &serde_json::to_string(&eps).unwrap()).unwrap();
        zenoh::open(c).await.unwrap()
    }

    /// `iibt ctl` as `name` (its certificate's configuration).
    pub fn ctl_as(&self, config: &Path, args: &[&str]) -> std::process::Output {
        Command::new(bin())
            .arg("ctl")
            .args(args)
            .args(["--swarm", &self.name, "--connect", &self.world_endpoint(), "--zenoh"])
            .arg(config)
            .output()
            .unwrap()
    }

    pub fn logs(&self) -> String {
        let mut out = String::new();
        let mut files: Vec<_> = std::fs::read_dir(&self.dir).unwrap().flatten().map(|e| e.path()).collect();
        files.sort();
        for p in files.into_iter().filter(|p| p.extension().is_some_and(|e| e == "log")) {
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(15).collect();
            out += &format!("--- {}\n", p.display());
            for l in tail.into_iter().rev() {
                out += l;
                out += "\n";
            }
        }
        out
    }

    pub fn ctl(&self, args: &[&str]) -> std::process::Output {
        Command::new(bin())
            .arg("ctl")
            .args(args)
            .args(["--swarm", &self.name, "--connect", &self.world_endpoint()])
            .output()
            .unwrap()
    }
}

impl Drop for Swarm {
    fn drop(&mut self) {
        for (_, mut c) in std::mem::take(&mut self.robots) {
            let _ = c.kill();
            let _ = c.wait();
        }
        self.kill_world();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// `iibt certs SCENARIO --out DIR --swarm NAME`.
pub fn make_certs(scenario: &Path, swarm: &str, dir: &Path) {
    let out =
        Command::new(bin()).arg("certs").arg(scenario).args(["--swarm", swarm, "--out"]).arg(dir).output().unwrap();
    assert!(out.status.success(), "iibt certs: {}", String::from_utf8_lossy(&out.stderr));
}

async fn ask<T: serde::de::DeserializeOwned>(s: &zenoh::Session, key: &str) -> Vec<T> {
    let replies = s.get(key).target(QueryTarget::All).timeout(Duration::from_millis(500)).await.unwrap();
    let mut out = Vec::new();
    while let Ok(r) = replies.recv_async().await {
        if let Ok(sample) = r.result() {
            if let Ok(e) = decode::<T>(&sample.payload().to_bytes()) {
                out.push(e.body);
            }
        }
    }
    out
}

/// The first reply to a query, asked up to three times: on a loaded
/// machine one query's 500 ms can pass before a busy daemon answers.
async fn ask_first<T: serde::de::DeserializeOwned>(s: &zenoh::Session, key: &str) -> Option<T> {
    for _ in 0..3 {
        if let Some(v) = ask(s, key).await.into_iter().next() {
            return Some(v);
        }
    }
    None
}

pub async fn robot_state(s: &zenoh::Session, swarm: &str, id: &str) -> Option<wire::RobotState> {
    ask_first(s, &keys::robot(swarm, id, RobotTopic::State)).await
}

pub async fn world_state(s: &zenoh::Session, swarm: &str) -> Option<wire::WorldState> {
    ask_first(s, &keys::world(swarm, "state")).await
}

/// Polls `f` every 20 ms until it returns Some, for at most `limit`.
pub async fn wait_for<T, F, Fut>(limit: Duration, mut f: F) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Option<T>>,
{
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if let Some(v) = f().await {
            return Some(v);
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    None
}

/// The world's state once it reached `tick`.
pub async fn at_tick(s: &zenoh::Session, swarm: &str, tick: u64, limit: Duration) -> Option<wire::WorldState> {
    wait_for(limit, || async { world_state(s, swarm).await.filter(|w| w.tick >= tick) }).await
}

/// The world's state once the run finished.
pub async fn finished(s: &zenoh::Session, swarm: &str, limit: Duration) -> Option<wire::WorldState> {
    wait_for(limit, || async { world_state(s, swarm).await.filter(|w| w.finished.is_some()) }).await
}

/// The world's state at the end of a run that must succeed with no
/// violation; the daemons' logs when it does not.
pub async fn succeeded(s: &zenoh::Session, sw: &Swarm, limit: Duration) -> wire::WorldState {
    let end = finished(s, &sw.name, limit).await;
    let end = end.unwrap_or_else(|| panic!("the run did not finish\n{}", sw.logs()));
    let f = end.finished.clone().unwrap();
    assert!(f.success, "{end:?}\n{}", sw.logs());
    assert_eq!(end.violations, 0, "{end:?}");
    end
}

/// `body` in an envelope from `test`.
pub fn envelope<T: serde::Serialize>(body: T) -> Vec<u8> {
    envelope_from("test", body)
}

/// `body` in an envelope from `sender`, in a session that starts now.
pub fn envelope_from<T: serde::Serialize>(sender: &str, body: T) -> Vec<u8> {
    let session = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_micros() as u64;
    let sender = sender.to_string();
    encode(&Envelope { version: PROTOCOL_VERSION, sender, session, seq: 1, timestamp_ms: 0, body }).unwrap()
}
