//! Simulator throughput (docs/BENCHMARKS.md): robot ticks per second on the
//! paper's navigation scenarios, each tick a full Algorithm 1 decision with
//! the candidates planned afresh; building the robots (compiling their
//! models) is setup, outside the measurement.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use iibt::bt::Forest;
use iibt::robot::DEFAULT_TREE;
use iibt::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let forest = Forest::parse(DEFAULT_TREE, "default.xml", &mut |p, _| Err(format!("no {p}"))).unwrap();
    let mut g = c.benchmark_group("sim");
    for name in ["two-robot-goals", "conflict-obstacle"] {
        let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let scenario = Scenario::parse(&text, &path, &mut |p| Err(format!("no map {p}"))).unwrap();
        let ticks = iibt::sim::run(&scenario, &forest).unwrap().decisions.len() as u64;
        g.throughput(Throughput::Elements(ticks));
        g.bench_function(name, |b| {
            b.iter_batched(|| iibt::sim::Sim::new(&scenario, &forest).unwrap(), |sim| sim.run(), BatchSize::SmallInput)
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
