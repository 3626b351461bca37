//! Procedural groom generation speed: the target is 100K strands × 32 points in under 1 s (release).

use criterion::{Criterion, criterion_group, criterion_main};
use hair_lookdev::strands::groom::GroomRecipe;

fn grooms(c: &mut Criterion) {
    let mut group = c.benchmark_group("grooms");
    group.sample_size(10);
    let recipe = GroomRecipe {
        strands: 100_000,
        points_per_strand: 32,
        ..GroomRecipe::default()
    };
    group.bench_function("generate_100k_x32_wavy_clumped", |b| {
        b.iter(|| recipe.generate().unwrap())
    });
    let plain = GroomRecipe {
        clumping: Default::default(),
        ..recipe.clone()
    };
    group.bench_function("generate_100k_x32_wavy_unclumped", |b| {
        b.iter(|| plain.generate().unwrap())
    });
    group.finish();
}

criterion_group!(benches, grooms);
criterion_main!(benches);
