//! Tick overhead per node (docs/BENCHMARKS.md): a Sequence of 1000
//! AlwaysSuccess, and a ReactiveSequence of 1000 conditions followed by one
//! RUNNING action (the conditions are Rust leaves, as in BT.CPP's own
//! benchmarks; a variant with ScriptCondition shows the script cost).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use iibt::bt::{Category, FnLeaf, Forest, LeafCtx, Registry, Status, Tree};

fn tree(body: String) -> Tree<()> {
    let mut reg: Registry<()> = Registry::with_builtins();
    reg.register("Ok", Category::Condition, vec![], "always true", || {
        Box::new(FnLeaf(|_: &mut LeafCtx<'_, ()>| Status::Success))
    });
    reg.register("Busy", Category::Action, vec![], "always running", || {
        Box::new(FnLeaf(|_: &mut LeafCtx<'_, ()>| Status::Running))
    });
    let xml = format!("<root BTCPP_format=\"4\"><BehaviorTree ID=\"M\">{body}</BehaviorTree></root>");
    let mut none = |p: &str, _: &str| Err(format!("no {p}"));
    Forest::parse(&xml, "bench.xml", &mut none).unwrap().instantiate(&reg, None).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("bt_tick");
    g.throughput(Throughput::Elements(1001));
    let mut seq = tree(format!("<Sequence>{}</Sequence>", "<AlwaysSuccess/>".repeat(1000)));
    let mut now = 0;
    g.bench_function("sequence_1000_always_success", |b| {
        b.iter(|| {
            now += 1;
            seq.tick_exactly_once(now, &mut ())
        })
    });
    let mut reactive = tree(format!("<ReactiveSequence>{}<Busy/></ReactiveSequence>", "<Ok/>".repeat(1000)));
    g.bench_function("reactive_1000_conditions_then_running", |b| {
        b.iter(|| {
            now += 1;
            reactive.tick_exactly_once(now, &mut ())
        })
    });
    let mut scripted = tree(format!(
        "<ReactiveSequence>{}<Busy/></ReactiveSequence>",
        "<ScriptCondition code=\"1 &lt; 2\"/>".repeat(1000)
    ));
    g.bench_function("reactive_1000_script_conditions_then_running", |b| {
        b.iter(|| {
            now += 1;
            scripted.tick_exactly_once(now, &mut ())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
