//! The makespan-optimal lower bound (`plan::makespan_lower_bound`, max-flow
//! on the time-expanded network) for the coordination benchmark's
//! instances: 16 and 50 robots on random-32-32-10 (the generator's map of
//! that style), 16 on empty-8-8 (docs/COORDINATION.md); and the team's
//! plan of that makespan (`plan::makespan_optimal_plan`: the bound, the
//! flow again at T and its paths), which every robot of a large team
//! computes once at its start.

use criterion::{criterion_group, criterion_main, Criterion};
use iibt::coord::{instance, Events};
use iibt::plan::{makespan_lower_bound, makespan_optimal_plan};
use iibt::world::{generate, Map, MapStyle};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("bound");
    g.sample_size(10);
    let maps = [("random-32-32-10", generate(32, 32, MapStyle::Random(0.1), 1)), ("empty-8-8", Map::empty(8, 8))];
    for (name, grid) in &maps {
        for n in [16, 50] {
            let Some(s) = instance(name, grid, n, 0, Events::None) else { continue };
            let starts: Vec<usize> = s.robots.iter().map(|r| r.start).collect();
            let t = makespan_lower_bound(&s.map, &starts, &s.goals, s.max_steps as usize);
            assert!(t.is_some(), "{name} {n}");
            g.bench_function(format!("{name} {n} robots (T = {})", t.unwrap_or(0)), |b| {
                b.iter(|| makespan_lower_bound(&s.map, &starts, &s.goals, s.max_steps as usize))
            });
            g.bench_function(format!("{name} {n} robots, the plan"), |b| {
                b.iter(|| makespan_optimal_plan(&s.map, &starts, &s.goals, s.max_steps as usize))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
