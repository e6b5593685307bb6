//! Hosts, not processes: the world and each robot in a network namespace of
//! its own (created by this test, joined by veth pairs to a bridge in one
//! more namespace), talking over 10.77.x.0/24. A robot's link is then cut
//! without a word (the interface goes down): its peers count it gone when
//! the 1 s lease runs out, wait, and the run completes once the link is
//! back.
//!
//! Needs root and `ip` (iproute2). Without them the test says so and passes,
//! unless IIBT_REQUIRE_NETNS=1 (as `.ci/run` sets), which makes it fail.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_iibt")
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip").args(args).output().map_err(|e| format!("ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

/// The namespaces and daemons of one test, removed when dropped.
struct Lab {
    tag: String,
    hub: String,
    nodes: Vec<String>,
    subnet: u32,
    children: Vec<(String, Child)>,
    dir: std::path::PathBuf,
}

impl Lab {
    /// A hub namespace with a bridge, and one namespace per node, each at
    /// 10.77.<subnet>.<k + 1>.
    fn new(names: &[&str]) -> Result<Lab, String> {
        let tag = format!("{}", std::process::id() % 100_000);
        let subnet = std::process::id() % 200 + 20;
        let dir = std::env::temp_dir().join(format!("iibt-netns-{tag}"));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let hub = format!("ibh{tag}");
        let mut lab = Lab { tag, hub: hub.clone(), nodes: Vec::new(), subnet, children: Vec::new(), dir };
        ip(&["netns", "add", &hub])?;
        ip(&["-n", &hub, "link", "set", "lo", "up"])?;
        ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &hub, "link", "set", "br0", "up"])?;
        for (k, name) in names.iter().enumerate() {
            let ns = format!("ib{k}{}{name}", lab.tag);
            ip(&["netns", "add", &ns])?;
            lab.nodes.push(ns.clone());
            let (a, b) = (format!("v{k}a{}", lab.tag), format!("v{k}b{}", lab.tag));
            ip(&["link", "add", &a, "type", "veth", "peer", "name", &b])?;
            ip(&["link", "set", &a, "netns", &ns])?;
            ip(&["link", "set", &b, "netns", &hub])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
            ip(&["-n", &ns, "addr", "add", &format!("{}/24", lab.addr(k)), "dev", &a])?;
            ip(&["-n", &ns, "link", "set", &a, "up"])?;
            ip(&["-n", &hub, "link", "set", &b, "master", "br0"])?;
            ip(&["-n", &hub, "link", "set", &b, "up"])?;
        }
        Ok(lab)
    }

    fn addr(&self, k: usize) -> String {
        format!("10.77.{}.{}", self.subnet, k + 1)
    }

    fn endpoint(&self, k: usize) -> String {
        format!("tcp/{}:7447", self.addr(k))
    }

    /// Cuts (or restores) node k's link at the bridge: no FIN, no RST.
    fn link(&self, k: usize, up: bool) -> Result<(), String> {
        ip(&["-n", &self.hub, "link", "set", &format!("v{k}b{}", self.tag), if up { "up" } else { "down" }])
    }

    fn spawn(&mut self, k: usize, name: &str, args: &[String]) {
        let log = std::fs::File::create(self.dir.join(format!("{name}.log"))).unwrap();
        let child = Command::new("ip")
            .args(["netns", "exec", &self.nodes[k], bin()])
            .args(args)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap();
        self.children.push((name.to_string(), child));
    }

    /// `iibt ctl ... --json` from the world's namespace.
    fn ctl(&self, swarm: &str, args: &[&str]) -> Option<Value> {
        let out = Command::new("ip")
            .args(["netns", "exec", &self.nodes[0], bin(), "ctl"])
            .args(args)
            .args(["--json", "--swarm", swarm, "--connect", &self.endpoint(0)])
            .output()
            .ok()?;
        serde_json::from_slice(&out.stdout).ok()
    }

    fn logs(&self) -> String {
        let mut out = String::new();
        for (name, _) in &self.children {
            let text = std::fs::read_to_string(self.dir.join(format!("{name}.log"))).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(12).collect();
            out += &format!("--- {name}\n{}\n", tail.into_iter().rev().collect::<Vec<_>>().join("\n"));
        }
        out
    }
}

impl Drop for Lab {
    fn drop(&mut self) {
        for (_, c) in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
        for ns in self.nodes.iter().chain(std::iter::once(&self.hub)) {
            let _ = ip(&["netns", "del", ns]);
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn wait_for<T>(limit: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let until = Instant::now() + limit;
    while Instant::now() < until {
        if let Some(v) = f() {
            return Some(v);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

#[test]
fn a_swarm_across_namespaces_survives_a_silent_link_cut() {
    let required = std::env::var("IIBT_REQUIRE_NETNS").is_ok_and(|v| v == "1");
    let names = ["world", "r1", "r2", "r3"];
    let mut lab = match Lab::new(&names) {
        Ok(l) => l,
        Err(e) if !required => {
            eprintln!("SKIPPED: network namespaces are not available here ({e}); IIBT_REQUIRE_NETNS=1 makes this fail");
            return;
        }
        Err(e) => panic!("network namespaces are required: {e}"),
    };
    let scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/factory.toml");
    let scenario = scenario.to_str().unwrap().to_string();
    let swarm = format!("ns{}", lab.tag);
    let common = |extra: &[String]| -> Vec<String> {
        let mut v: Vec<String> = vec!["--scenario".into(), scenario.clone(), "--swarm".into(), swarm.clone()];
        v.extend(extra.iter().cloned());
        v
    };
    let world_args = common(&[
        "--mode".into(),
        "router".into(),
        "--listen".into(),
        lab.endpoint(0),
        "--period-ms".into(),
        "200".into(),
    ]);
    let mut w = vec!["world".to_string()];
    w.extend(world_args);
    lab.spawn(0, "world", &w);
    for (k, id) in names.iter().enumerate().skip(1) {
        let mut own = vec!["--id".to_string(), id.to_string(), "--listen".into(), lab.endpoint(k)];
        for j in 0..k {
            own.extend(["--connect".to_string(), lab.endpoint(j)]);
        }
        let mut a = vec!["robot".to_string()];
        a.extend(common(&own));
        lab.spawn(k, id, &a);
    }
    let tick = |lab: &Lab| lab.ctl(&swarm, &["status"]).and_then(|v| v["world"]["tick"].as_u64());
    let started = wait_for(Duration::from_secs(30), || tick(&lab).filter(|t| *t >= 1));
    assert!(started.is_some(), "the swarm did not start across namespaces\n{}", lab.logs());

    // r1's link goes down without a word: only the lease tells
    lab.link(1, false).unwrap();
    let cut = Instant::now();
    // caps, not timings: each wait returns as soon as what it waits for
    // happens, and a loaded machine may take long (the lease is 1 s)
    let gone = wait_for(Duration::from_secs(30), || {
        lab.ctl(&swarm, &["robot", "r2"])
            .filter(|r| r["alive"].as_array().is_some_and(|a| !a.contains(&Value::from("r1"))))
            .map(|_| ())
    });
    assert!(gone.is_some(), "r2 still counts r1 after the cut\n{}", lab.logs());
    let noticed = cut.elapsed();
    // r2 and r3 wait while r1 is away: from the step after the one they may
    // have decided before they knew, their cells stay
    let cells = |lab: &Lab| {
        lab.ctl(&swarm, &["world"])
            .map(|w| w["robots"].as_array().unwrap().iter().map(|r| r["cell"].as_u64().unwrap()).collect::<Vec<_>>())
    };
    let t = tick(&lab).unwrap();
    wait_for(Duration::from_secs(30), || tick(&lab).filter(|x| *x > t)).expect("the world stopped stepping");
    let before = cells(&lab).unwrap();
    let t0 = tick(&lab).unwrap();
    wait_for(Duration::from_secs(30), || tick(&lab).filter(|x| *x >= t0 + 3)).expect("the world stopped stepping");
    let after = cells(&lab).unwrap();
    assert_eq!(before[1..], after[1..], "r2 and r3 moved while r1 was cut off");

    // the link is back: r1 reconnects, rejoins, the task completes
    lab.link(1, true).unwrap();
    let end = wait_for(Duration::from_secs(90), || {
        lab.ctl(&swarm, &["status"]).filter(|v| !v["world"]["finished"].is_null())
    });
    let end = end.unwrap_or_else(|| panic!("the run did not finish after the link came back\n{}", lab.logs()));
    assert_eq!(end["world"]["finished"]["success"], true, "{end}\n{}", lab.logs());
    assert_eq!(end["world"]["violations"], 0);
    eprintln!("r1's silent cut noticed by r2 after {noticed:?}; run finished: {}", end["world"]["finished"]);
}
