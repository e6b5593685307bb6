//! The run files of `iibt run`: one small JSON file per swarm it runs
//! (the swarm's name, the world's endpoint, the scenario, the daemons'
//! process ids and, over TLS, the configuration `ctl` needs), in a folder
//! of this user's, so that `iibt ctl` reaches the swarm of a run by itself
//! (the newest that is still running, or `--run NAME`) and never another
//! run's that happens to hold a well-known port. The file
//! (`<swarm>-<pid of iibt run>.json`) goes when the run ends: two runs
//! given the same `--swarm` keep a file each.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::error::BadInput;

/// What a run file says.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Run {
    /// The swarm's name (`--swarm`, `iibt/<swarm>/`), which is the run's.
    pub swarm: String,
    /// The world's endpoint (`tcp/127.0.0.1:PORT`, `tls/...` over TLS).
    pub endpoint: String,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file, if not the built-in one.
    pub file: Option<PathBuf>,
    /// `ctl`'s zenoh configuration over TLS.
    pub zenoh: Option<PathBuf>,
    /// The process id of `iibt run`.
    pub launcher: u32,
    /// When it started, milliseconds since the Unix epoch.
    pub started_ms: u64,
    /// Each daemon's process id, by name (`world`, the robots' ids).
    pub pids: BTreeMap<String, u32>,
}

/// The folder of this user's run files: `$IIBT_RUNS_DIR`, else
/// `$XDG_RUNTIME_DIR/iibt-runs`, else `iibt-runs-<uid>` in the temporary
/// folder.
pub fn dir() -> PathBuf {
    if let Some(d) = std::env::var_os("IIBT_RUNS_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_RUNTIME_DIR") {
        return PathBuf::from(d).join("iibt-runs");
    }
    // SAFETY: getuid(2) cannot fail and touches no memory
    let uid = unsafe { libc::getuid() };
    std::env::temp_dir().join(format!("iibt-runs-{uid}"))
}

/// A run file while its run lasts: removed when dropped. A run whose file
/// cannot be written goes on without one (said once): `ctl` then needs
/// the endpoint and swarm that `iibt run` printed.
pub struct RunFile {
    path: Option<PathBuf>,
    /// What it says.
    pub run: Run,
}

impl RunFile {
    /// Writes the file of `run` into [`dir`].
    pub fn create(run: Run) -> RunFile {
        RunFile::create_in(&dir(), run)
    }

    /// Writes the file of `run` into `d`.
    fn create_in(d: &Path, run: Run) -> RunFile {
        let mut f = RunFile { path: Some(d.join(format!("{}-{}.json", run.swarm, run.launcher))), run };
        if let Err(e) = std::fs::create_dir_all(d)
            .with_context(|| format!("cannot create {}", d.display()))
            .and_then(|()| f.write())
        {
            eprintln!(
                "no run file ({e:#}): iibt ctl reaches this run with --connect {} --swarm {}",
                f.run.endpoint, f.run.swarm
            );
            f.path = None;
        }
        f
    }

    /// The daemon `name` runs as process `pid` now (restarted).
    pub fn set_pid(&mut self, name: &str, pid: u32) -> Result<()> {
        self.run.pids.insert(name.to_string(), pid);
        self.write()
    }

    fn write(&self) -> Result<()> {
        let Some(path) = &self.path else { return Ok(()) };
        let text = serde_json::to_string_pretty(&self.run).context("the run file")?;
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
    }
}

impl Drop for RunFile {
    fn drop(&mut self) {
        if let Some(p) = &self.path {
            let _ = std::fs::remove_file(p);
        }
    }
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Every run file whose `iibt run` still runs, newest first; the files of
/// runs that died without removing theirs are removed.
pub fn running() -> Vec<Run> {
    running_in(&dir())
}

fn running_in(d: &Path) -> Vec<Run> {
    let Ok(entries) = std::fs::read_dir(d) else { return Vec::new() };
    let mut runs: Vec<Run> = Vec::new();
    for e in entries.flatten() {
        let path = e.path();
        if path.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let Some(run) = std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str::<Run>(&t).ok()) else {
            continue;
        };
        if alive(run.launcher) {
            runs.push(run);
        } else {
            let _ = std::fs::remove_file(&path);
        }
    }
    runs.sort_by(|a, b| b.started_ms.cmp(&a.started_ms).then_with(|| a.swarm.cmp(&b.swarm)));
    runs
}

/// The run named `name`, or the newest running one when `None`: an
/// unknown name is an error that lists the runs there are.
pub fn find(name: Option<&str>) -> Result<Option<Run>> {
    let runs = running();
    match name {
        None => Ok(runs.into_iter().next()),
        Some(n) => match runs.iter().position(|r| r.swarm == n) {
            Some(k) => Ok(Some(runs[k].clone())),
            None => {
                let known: Vec<&str> = runs.iter().map(|r| r.swarm.as_str()).collect();
                let there = if known.is_empty() { "none is running".to_string() } else { known.join(", ") };
                Err(BadInput(format!("--run {n}: no such run of this user ({there}; {})", dir().display())).into())
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(swarm: &str, launcher: u32, started_ms: u64) -> Run {
        Run {
            swarm: swarm.into(),
            endpoint: "tcp/127.0.0.1:1".into(),
            scenario: "factory".into(),
            file: None,
            zenoh: None,
            launcher,
            started_ms,
            pids: BTreeMap::new(),
        }
    }

    #[test]
    fn two_runs_of_one_swarm_name_keep_a_file_each() {
        let d = std::env::temp_dir().join(format!("iibt-runfile-test-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        // both launchers alive: this process, and its parent
        let (me, parent) = (std::process::id(), std::os::unix::process::parent_id());
        let first = RunFile::create_in(&d, run("same", me, 1));
        let second = RunFile::create_in(&d, run("same", parent, 2));
        let newest: Vec<u64> = running_in(&d).iter().map(|r| r.started_ms).collect();
        assert_eq!(newest, [2, 1]);
        drop(first);
        let left: Vec<u32> = running_in(&d).iter().map(|r| r.launcher).collect();
        assert_eq!(left, [parent], "the first run's end leaves the second's file");
        drop(second);
        assert!(running_in(&d).is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }
}
