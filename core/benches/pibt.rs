//! The PIBT baseline (`coord::run_pibt`: Kuhn-Munkres goal assignment,
//! then PIBT one step at a time until every robot is on its goal) on the
//! coordination benchmark's instances without events: 16, 50 and 100
//! robots on the generator's random-32-32-10 (docs/COORDINATION.md; the
//! field's PIBT plans 100 agents in about 11 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use iibt::coord::{instance, run_pibt, Events};
use iibt::world::{generate, MapStyle};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("pibt");
    g.sample_size(10);
    let grid = generate(32, 32, MapStyle::Random(0.1), 1);
    for n in [16, 50, 100] {
        let Some(s) = instance("random-32-32-10", &grid, n, 0, Events::None) else { continue };
        let score = run_pibt(&s);
        assert!(score.success && score.violations == 0, "{n} robots: {score:?}");
        g.bench_function(format!("random-32-32-10 {n} robots (makespan {})", score.makespan), |b| {
            b.iter(|| run_pibt(&s))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
