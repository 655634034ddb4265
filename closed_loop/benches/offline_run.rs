//! Criterion benchmark: the full 40 s paper-sim1 offline run (law and plant in one process).
//! Run: `cargo bench -p closed_loop --bench offline_run`

use closed_loop::offline;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Duration;

fn offline_run(c: &mut Criterion) {
    let scenario = offline::scenario("paper-sim1").expect("known scenario");
    let mut g = c.benchmark_group("offline");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("paper_sim1_40s", |b| {
        b.iter(|| black_box(offline::run(&scenario, |_| {})))
    });
    g.finish();
}

criterion_group!(benches, offline_run);
criterion_main!(benches);
