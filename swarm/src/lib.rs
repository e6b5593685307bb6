//! The swarm's lockstep protocol as state machines without I/O, in the
//! manner of quinn-proto: what arrives goes in through `on_*` calls, what
//! to publish comes out as values. No network, no async, no clock of its
//! own: the robot and world daemons (`iibt robot`, `iibt world`) move the
//! bytes over Zenoh and keep the time.
//!
//! - [`robot::Driver`]: one robot's side (Algorithm 1 in lockstep with its
//!   peers: the order in which intentions, the observation and the alive
//!   set reach the `Robot` before it ticks).
//! - [`world::Driver`]: the world's side (the timeline, the observations,
//!   the step once every alive robot answered).
//! - [`team`]: a whole team of those machines in one process, over an
//!   in-memory bus on a virtual clock, with drops, delays, partitions,
//!   kills and restarts.
//! - [`sim`]: `iibt sim`, a scenario run as such a team, and the record of
//!   a run that `iibt sim` and `iibt run` both report.
//! - [`end`]: the world's verdict as those who act on it check it.
//! - [`why`]: what stopped a run that failed, in words.
//! - [`decoded`]: peers' intentions decoded once for every robot of a
//!   process that hears them.
//! - [`wire`]: the conversions between the engine's types (`iibt`) and the
//!   wire's (`iibt_proto`), checked: nothing from the wire is trusted.
#![deny(missing_docs)]

pub mod decoded;
pub mod end;
mod kept;
pub mod robot;
pub mod sim;
pub mod team;
pub mod why;
pub mod wire;
pub mod world;

/// The shipped scenarios, read from `scenarios/` for the unit tests.
#[cfg(test)]
mod scenarios {
    use iibt::bt::Forest;
    use iibt::scenario::Scenario;
    use std::path::{Path, PathBuf};

    fn dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
    }

    fn read(p: &Path) -> Result<(String, String), String> {
        std::fs::read_to_string(p).map(|t| (p.display().to_string(), t)).map_err(|e| format!("{}: {e}", p.display()))
    }

    /// Scenario `name` (`factory.toml`) and its IIBT tree.
    pub fn load(name: &str) -> (Scenario, Forest) {
        let path = dir().join(name);
        let (file, text) = read(&path).unwrap();
        let s = Scenario::parse(&text, &file, &mut |m| read(&dir().join(m)).map(|(_, t)| t)).unwrap();
        let tree = dir().join(s.trees.iibt.as_deref().unwrap());
        let (file, text) = read(&tree).unwrap();
        let forest = Forest::parse(&text, &file, &mut |p, from| {
            read(&Path::new(from).parent().unwrap_or(Path::new(".")).join(p))
        })
        .unwrap();
        (s, forest)
    }
}
