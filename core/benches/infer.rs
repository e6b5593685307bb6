//! Inputs time of Algorithm 2 on the three models of docs/BENCHMARKS.md:
//! (a) the paper's manipulation decision, (b) navigation on the 7x7 grid
//! (2 x 49 states, 16 joint policies of 9 steps), (c) a 32x32 grid (3 x 1024
//! states, 64 joint policies of 40 steps). Model compilation is excluded, as
//! parsing is in `iibt infer --repeat`: a robot compiles its model once and
//! decides every tick.

use criterion::{criterion_group, criterion_main, Criterion};
use iibt::infer::{Model, ModelFile, Normalize, Workspace};

mod grid_models;

fn bench(c: &mut Criterion) {
    let text = include_str!("../../scenarios/models/manipulation-stage1.json");
    let file = ModelFile::parse(text, Normalize::Reject).expect("shipped model");
    let mut ws = Workspace::default();
    c.bench_function("a_manipulation", |b| b.iter(|| file.model.infer_policies_with(&file.inputs, &mut ws)));

    for (name, grid) in
        [("b_navigation_7x7", grid_models::navigation_7x7()), ("c_grid_32x32", grid_models::grid_32x32())]
    {
        let (factors, modalities, decision) = grid.build();
        let model = Model::new(factors, modalities, Normalize::Reject).expect("generated model");
        c.bench_function(name, |b| b.iter(|| model.infer_policies_with(&decision, &mut ws)));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
