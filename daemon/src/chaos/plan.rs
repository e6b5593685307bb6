//! The faults of one chaos run, drawn from the suite's seed and the run's
//! number: what, to whom, when and for how long. No I/O: the same seed
//! gives the same faults on every machine (`iibt chaos --only K`).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A kind of fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// SIGKILL a robot daemon, start it again after the fault's length.
    Kill,
    /// SIGSTOP a robot daemon for longer than the link lease, then SIGCONT.
    Stop,
    /// SIGKILL the world daemon, start it again on its state file.
    World,
    /// A robot's link goes down without a word (no FIN, no RST), then up.
    Partition,
    /// Two robots cannot reach each other while both still reach the
    /// world (a router): the swarm must keep stepping through it.
    Partial,
    /// A robot's packets are dropped at random (TCP turns loss into delay
    /// and bursts).
    Loss,
    /// Delay and reordering by `tc netem` (where the kernel has it).
    Netem,
}

impl Kind {
    /// Every kind, in the table's order.
    pub const ALL: [Kind; 7] =
        [Kind::Kill, Kind::Stop, Kind::World, Kind::Partition, Kind::Partial, Kind::Loss, Kind::Netem];

    /// The kind's name in the table and the logs.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Kill => "kill",
            Kind::Stop => "stop",
            Kind::World => "world restart",
            Kind::Partition => "partition",
            Kind::Partial => "partial mesh",
            Kind::Loss => "loss",
            Kind::Netem => "netem",
        }
    }

    /// Whether it needs hosts of their own (network namespaces).
    pub fn needs_network(self) -> bool {
        matches!(self, Kind::Partition | Kind::Partial | Kind::Loss | Kind::Netem)
    }
}

/// One fault of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    /// What.
    pub kind: Kind,
    /// The robot (scenario order); for `Partial`, one end of the cut link.
    pub robot: usize,
    /// `Partial`: the other end.
    pub other: usize,
    /// When it starts, milliseconds after the run's first step.
    pub at_ms: u64,
    /// How long until it heals (the restart, SIGCONT, link up).
    pub for_ms: u64,
    /// `Loss`: the percentage of packets dropped.
    pub percent: u32,
}

impl Fault {
    /// When it heals, milliseconds after the run's first step.
    pub fn heal_ms(&self) -> u64 {
        self.at_ms + self.for_ms
    }

    /// Whether it is under way at some time while `o` is too.
    pub fn overlaps(&self, o: &Fault) -> bool {
        self.at_ms < o.heal_ms() && o.at_ms < self.heal_ms()
    }

    /// A line for the logs: `kill r2 at 1200 ms for 800 ms`.
    pub fn describe(&self, ids: &[String]) -> String {
        let id = |k: usize| ids.get(k).map_or("?", |s| s.as_str());
        let whom = match self.kind {
            Kind::World => "the world".to_string(),
            Kind::Partial => format!("{}-{}", id(self.robot), id(self.other)),
            _ => id(self.robot).to_string(),
        };
        let extra = if self.kind == Kind::Loss { format!(" ({}%)", self.percent) } else { String::new() };
        format!("{} {whom}{extra} at {} ms for {} ms", self.kind.name(), self.at_ms, self.for_ms)
    }
}

/// The second fault of run `k` (every run kills and restarts a robot):
/// the kinds take turns, so that a suite of 7n runs has n of each and n
/// with the kill alone.
pub fn second_kind(run: u64) -> Option<Kind> {
    [
        None,
        Some(Kind::Partition),
        Some(Kind::Stop),
        Some(Kind::World),
        Some(Kind::Partial),
        Some(Kind::Loss),
        Some(Kind::Netem),
    ][(run % 7) as usize]
}

/// The faults of run `run` of the suite seeded `seed`, for `robots`
/// robots: a robot killed and restarted, and the run's second fault,
/// each at a time of its own (so some overlap and some do not).
pub fn draw(seed: u64, run: u64, robots: usize) -> Vec<Fault> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ run);
    let robots = robots.max(1);
    let mut faults = vec![Fault {
        kind: Kind::Kill,
        robot: rng.random_range(0..robots),
        other: 0,
        at_ms: rng.random_range(0..2500),
        for_ms: rng.random_range(100..2000),
        percent: 0,
    }];
    if let Some(kind) = second_kind(run) {
        let robot = rng.random_range(0..robots);
        // a link's two ends: another robot
        let other = (robot + rng.random_range(1..robots.max(2))) % robots;
        let (at, len) = match kind {
            // longer than the 1 s lease, so that peers count it gone
            Kind::Stop | Kind::Partition => (rng.random_range(0..2500), rng.random_range(1300..3000)),
            Kind::World => (rng.random_range(300..2500), rng.random_range(200..1500)),
            _ => (rng.random_range(0..2000), rng.random_range(1000..3000)),
        };
        let percent = if kind == Kind::Loss { rng.random_range(5..25) } else { 0 };
        faults.push(Fault { kind, robot, other, at_ms: at, for_ms: len, percent });
    }
    faults
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_faults_and_runs_differ() {
        assert_eq!(draw(7, 3, 3), draw(7, 3, 3));
        assert_ne!(draw(7, 3, 3), draw(7, 10, 3));
        assert_ne!(draw(7, 3, 3), draw(8, 3, 3));
    }

    #[test]
    fn every_run_kills_a_robot_and_the_second_faults_take_turns() {
        let mut counts = std::collections::BTreeMap::new();
        for run in 0..140 {
            let f = draw(1, run, 3);
            assert_eq!(f[0].kind, Kind::Kill);
            assert!(f.iter().all(|f| f.robot < 3 && f.other < 3));
            for x in &f[1..] {
                *counts.entry(x.kind).or_insert(0) += 1;
                if x.kind == Kind::Partial {
                    assert_ne!(x.robot, x.other, "a link has two ends");
                }
                if matches!(x.kind, Kind::Stop | Kind::Partition) {
                    assert!(x.for_ms > 1000, "longer than the lease");
                }
            }
        }
        assert_eq!(counts.len(), 6);
        assert!(counts.values().all(|&n| n == 20), "{counts:?}");
    }

    #[test]
    fn overlap_is_symmetric_and_touching_is_not_overlap() {
        let f = |at, len| Fault { kind: Kind::Kill, robot: 0, other: 1, at_ms: at, for_ms: len, percent: 0 };
        assert!(f(0, 100).overlaps(&f(50, 100)) && f(50, 100).overlaps(&f(0, 100)));
        assert!(!f(0, 100).overlaps(&f(100, 10)));
    }
}
