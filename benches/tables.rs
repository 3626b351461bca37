//! Bake cost of the dual-scattering tables at the default resolution and at the 4× finer one the tests
//! compare against, for both fibre models (single thread: the bake runs on one async-compute task).

use criterion::{Criterion, criterion_group, criterion_main};
use hair_lookdev::dual::{TableDims, bake_tables};
use hair_lookdev::fiber::{ChiangLobes, FiberModel, FiberParams};
use std::hint::black_box;

fn bake(c: &mut Criterion) {
    let marschner = FiberParams::default();
    let chiang = FiberParams {
        model: FiberModel::Chiang(ChiangLobes::default()),
        ..FiberParams::default()
    };
    let d = TableDims::default();
    let small = TableDims {
        theta: 32,
        phi: 32,
        h: 16,
    };
    for (name, params) in [("marschner", &marschner), ("chiang", &chiang)] {
        c.bench_function(&format!("bake_tables/{name}/default_64x64x32"), |b| {
            b.iter(|| bake_tables(black_box(params), d))
        });
        c.bench_function(&format!("bake_tables/{name}/small_32x32x16"), |b| {
            b.iter(|| bake_tables(black_box(params), small))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bake
}
criterion_main!(benches);
