//! Simulator throughput (docs/BENCHMARKS.md): robot ticks per second on the
//! paper's four scenarios with their IIBT trees, each tick of an IIBT node
//! a full Algorithm 1 decision with the candidates planned afresh. A run
//! includes building the robots (compiling their models) and the world's
//! and robots' state machines exchanging their messages; `sim-setup`
//! measures the building alone, so that the ticks' share is the
//! difference.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use iibt::bt::Forest;
use iibt::robot::{navigation_template, Robot};
use iibt::scenario::{Scenario, TaskKind};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    for name in ["two-robot-goals", "conflict-obstacle", "factory", "manipulation"] {
        let dir = format!("{}/../scenarios", env!("CARGO_MANIFEST_DIR"));
        let path = format!("{dir}/{name}.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let scenario = Scenario::parse(&text, &path, &mut |p| Err(format!("no map {p}"))).unwrap();
        let tree = format!("{dir}/{}", scenario.trees.iibt.as_deref().unwrap());
        let xml = std::fs::read_to_string(&tree).unwrap();
        let forest = Forest::parse(&xml, &tree, &mut |p, _| Err(format!("no {p}"))).unwrap();
        let r = iibt_swarm::sim::run(&scenario, &forest).unwrap();
        assert!(r.success, "{name}");
        g.throughput(Throughput::Elements(r.ticks));
        g.bench_function(name, |b| b.iter(|| iibt_swarm::sim::run(&scenario, &forest).unwrap()));
        g.bench_function(format!("{name} setup"), |b| {
            b.iter(|| {
                let template = match scenario.task {
                    TaskKind::Navigation => Some(navigation_template(&scenario).unwrap()),
                    TaskKind::Manipulation { .. } => None,
                };
                (0..scenario.robots.len())
                    .map(|i| Robot::with_template(&scenario, i, &forest, template.as_ref()).unwrap())
                    .collect::<Vec<_>>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
