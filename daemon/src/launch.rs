//! Starting a swarm on this machine: the world daemon (a Zenoh router on
//! 127.0.0.1) and one robot daemon per robot as child processes, each robot
//! listening on a loopback port of its own and connecting to the world and
//! to every robot started before it (a full mesh: peers do not relay), or
//! (`Plan::via_world`) as Zenoh clients of the world, which routes their
//! messages. For `iibt run` and the swarm benchmarks.

use std::fs::File;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{anyhow, Context, Result};

use crate::certs::Issued;
use crate::load::TreeKind;

/// What to start.
pub struct Plan<'a> {
    /// The scenario file (none: the built-in factory).
    pub scenario: Option<&'a Path>,
    /// Its robots' ids.
    pub ids: Vec<String>,
    /// The swarm's name.
    pub swarm: &'a str,
    /// The world's port on 127.0.0.1 (0: any free one).
    pub port: u16,
    /// Seed of the world's sensor noise.
    pub seed: Option<u64>,
    /// Shortest time between two world steps.
    pub period_ms: Option<u64>,
    /// The robots' tree.
    pub tree: TreeKind,
    /// Folder of the logs and of the world's state file.
    pub logs: &'a Path,
    /// Mutual TLS and access control with these certificates (`tls/`
    /// endpoints, each daemon's zenoh configuration); none: plain TCP.
    pub certs: Option<&'a Issued>,
    /// The robots as clients of the world (a star: one link each, the
    /// world routes) instead of a full mesh of peers.
    pub via_world: bool,
}

/// A started swarm.
pub struct Launch {
    /// Its processes.
    pub children: Children,
    /// The world's port.
    pub port: u16,
    /// `tcp/127.0.0.1:<port>` (`tls/` with certificates).
    pub world_endpoint: String,
    /// Each robot's endpoint, scenario order (none via the world).
    pub robot_endpoints: Vec<String>,
}

/// The name this command was started under (`iibt`, or the binary of an
/// embedder that calls `iibt_daemon::main_with`), for the commands it
/// prints.
pub fn command_name() -> String {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "iibt".to_string())
}

/// This command's binary, as a path a user can paste into a shell (after
/// `cargo run` the binary is not on PATH).
pub fn command_path() -> String {
    std::env::current_exe().map(|p| p.display().to_string()).unwrap_or_else(|_| command_name())
}

/// A free TCP port on 127.0.0.1 (see `crate::ports`).
pub fn free_port() -> Result<u16> {
    crate::ports::free_port().context("cannot find a free port on 127.0.0.1")
}

/// Starts the world and the robots of `plan`.
pub fn launch(plan: &Plan) -> Result<Launch> {
    let port = if plan.port == 0 { free_port()? } else { plan.port };
    if TcpListener::bind(("127.0.0.1", port)).is_err() {
        return Err(anyhow!("port {port} on 127.0.0.1 is taken (another run?): pass --port 0 or another port"));
    }
    std::fs::create_dir_all(plan.logs).with_context(|| format!("cannot create {}", plan.logs.display()))?;
    let exe = std::env::current_exe().context("cannot find the iibt binary")?;
    let scheme = if plan.certs.is_some() { "tls" } else { "tcp" };
    let world_ep = format!("{scheme}/127.0.0.1:{port}");
    let config = |name: &str| -> Vec<String> {
        plan.certs.map(|c| vec!["--zenoh".into(), c.config(name).display().to_string()]).unwrap_or_default()
    };
    let mut common: Vec<String> = vec!["--swarm".into(), plan.swarm.to_string()];
    if let Some(p) = plan.scenario {
        common.extend(["--scenario".into(), p.display().to_string()]);
    }
    let mut children = Children { exe, list: Vec::new(), reported: Vec::new() };
    let start = |name: &str, mut argv: Vec<String>, children: &mut Children| -> Result<()> {
        argv.extend(common.iter().cloned());
        let spec = Spec { name: name.to_string(), argv, log: plan.logs.join(format!("{name}.log")) };
        let child = spawn(&children.exe, &spec, false)?;
        children.list.push((spec, child));
        Ok(())
    };
    let state: PathBuf = plan.logs.join("world-state.json");
    let _ = std::fs::remove_file(&state);
    let mut world_args: Vec<String> =
        vec!["world".into(), "--mode".into(), "router".into(), "--listen".into(), world_ep.clone()];
    world_args.extend(["--state".into(), state.display().to_string()]);
    world_args.extend(config(crate::certs::WORLD));
    if let Some(seed) = plan.seed {
        world_args.extend(["--seed".into(), seed.to_string()]);
    }
    if let Some(ms) = plan.period_ms {
        world_args.extend(["--period-ms".into(), ms.to_string()]);
    }
    start("world", world_args, &mut children)?;
    let mut robot_eps: Vec<String> = Vec::new();
    for id in &plan.ids {
        let mut argv: Vec<String> =
            vec!["robot".into(), "--id".into(), id.clone(), "--tree".into(), plan.tree.as_str().into()];
        argv.extend(config(id));
        if plan.via_world {
            argv.extend(["--mode".into(), "client".into(), "--connect".into(), world_ep.clone()]);
            start(id, argv, &mut children)?;
        } else {
            let ep = format!("{scheme}/127.0.0.1:{}", free_port()?);
            argv.extend(["--listen".into(), ep.clone(), "--connect".into(), world_ep.clone()]);
            for other in &robot_eps {
                argv.extend(["--connect".into(), other.clone()]);
            }
            start(id, argv, &mut children)?;
            robot_eps.push(ep);
        }
    }
    Ok(Launch { children, port, world_endpoint: world_ep, robot_endpoints: robot_eps })
}

/// How a child is started: its name, its command line after the binary,
/// and its log file.
struct Spec {
    name: String,
    argv: Vec<String>,
    log: PathBuf,
}

/// Starts `spec`, its stderr into its log (appended to on a restart).
fn spawn(exe: &Path, spec: &Spec, append: bool) -> Result<Child> {
    let log = if append {
        std::fs::OpenOptions::new().append(true).create(true).open(&spec.log)
    } else {
        File::create(&spec.log)
    }
    .with_context(|| format!("cannot create {}", spec.log.display()))?;
    let mut cmd = Command::new(exe);
    cmd.args(&spec.argv).stdin(Stdio::null()).stdout(Stdio::null()).stderr(log);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // a launcher killed before it can stop its children takes them
        // along: no daemon is left holding the port
        // SAFETY: prctl is async-signal-safe, and nothing else runs
        // between fork and exec
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
    }
    cmd.spawn().with_context(|| format!("cannot start the {} daemon", spec.name))
}

/// The child processes, stopped (SIGTERM, then SIGKILL after 2 s) when
/// dropped.
pub struct Children {
    exe: PathBuf,
    list: Vec<(Spec, Child)>,
    /// Those whose exit was reported (and not restarted since).
    reported: Vec<String>,
}

impl Children {
    /// A child that exited since the last call, and how.
    pub fn exited(&mut self) -> Option<(String, std::process::ExitStatus)> {
        let reported = &self.reported;
        let found = self
            .list
            .iter_mut()
            .filter(|(spec, _)| !reported.contains(&spec.name))
            .find_map(|(spec, c)| c.try_wait().ok().flatten().map(|s| (spec.name.clone(), s)));
        if let Some((name, _)) = &found {
            self.reported.push(name.clone());
        }
        found
    }

    pub fn stop(&mut self) {
        for (_, c) in &mut self.list {
            if c.try_wait().ok().flatten().is_none() {
                // SAFETY: kill(2) on a child's pid this process started and
                // has not reaped yet
                unsafe {
                    libc::kill(c.id() as libc::pid_t, libc::SIGTERM);
                }
            }
        }
        let until = std::time::Instant::now() + Duration::from_secs(2);
        for (_, c) in &mut self.list {
            while c.try_wait().ok().flatten().is_none() && std::time::Instant::now() < until {
                std::thread::sleep(Duration::from_millis(20));
            }
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
        self.list.clear();
    }
}

impl Children {
    /// Every child's name and process id.
    pub fn pids(&self) -> Vec<(String, u32)> {
        self.list.iter().map(|(s, c)| (s.name.clone(), c.id())).collect()
    }

    /// Starts the named child again, which exited, with its own command
    /// line; its log goes on in the same file. Returns its process id.
    pub fn restart(&mut self, name: &str) -> Result<u32> {
        let exe = self.exe.clone();
        let (spec, c) = self.list.iter_mut().find(|(s, _)| s.name == name).ok_or_else(|| anyhow!("no child {name}"))?;
        if c.try_wait().ok().flatten().is_none() {
            return Err(anyhow!("the {name} daemon is still running"));
        }
        *c = spawn(&exe, spec, true)?;
        let pid = c.id();
        self.reported.retain(|n| n != name);
        Ok(pid)
    }

    /// SIGKILLs the named child: no goodbye.
    pub fn kill(&mut self, name: &str) -> Result<()> {
        let (_, c) = self.list.iter_mut().find(|(s, _)| s.name == name).ok_or_else(|| anyhow!("no child {name}"))?;
        c.kill().with_context(|| format!("cannot kill {name}"))?;
        c.wait()?;
        self.reported.push(name.to_string());
        Ok(())
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.stop();
    }
}
