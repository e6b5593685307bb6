//! A real-size map (issue: real-size maps): ten robots on MovingAI's
//! warehouse-20-40-10-2-2 (340 x 164, 38,756 free places) finish with no
//! rejected move, and the process stays within a memory cap. A robot's
//! model was dense over the map's places and this did not fit in 24 GB.
//! Its own test binary, so that the peak memory is this run's alone.

use std::path::Path;

use iibt::bt::Forest;
use iibt::coord::{instance, Events};
use iibt::world::Map;
use iibt_swarm::sim::run;

/// The cap: the run measured 0.24 GB in the debug build (2026-12-22, evening).
const CAP_MB: f64 = 1024.0;

/// The process's peak resident memory, MB (`VmHWM`), where Linux says.
fn peak_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1024.0)
}

#[test]
fn ten_robots_finish_on_the_warehouse_map_within_the_memory_cap() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/maps/warehouse-20-40-10-2-2.map");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("SKIPPED: {} is not here (the MovingAI maps are not part of the project)", path.display());
        return;
    };
    let grid = Map::parse_movingai(&text).unwrap();
    assert_eq!(grid.cells(), 340 * 164);
    let forest =
        Forest::parse(include_str!("../../scenarios/trees/factory-iibt.xml"), "factory-iibt.xml", &mut |_, _| {
            Err("no includes".into())
        })
        .unwrap();
    let s = instance("warehouse-20-40-10-2-2", &grid, 10, 0, Events::None).unwrap();
    let r = run(&s, &forest).unwrap();
    assert!(r.success, "{} robots: makespan {}, {} violations", s.robots.len(), r.makespan, r.violations);
    assert_eq!(r.violations, 0);
    let peak = peak_mb().expect("Linux's /proc/self/status");
    assert!(peak < CAP_MB, "peak memory {peak:.0} MB, the cap {CAP_MB} MB");
    eprintln!("makespan {}, peak memory {peak:.0} MB", r.makespan);
}
