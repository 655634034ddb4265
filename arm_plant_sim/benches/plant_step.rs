//! Criterion benchmark: one plant period σ = 1 ms with 10 RK4 substeps.
//! Run: `cargo bench -p arm_plant_sim --bench plant_step`

use arm_plant_sim::{ArmPlant, PlantParams};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;

fn plant_step(c: &mut Criterion) {
    let mut plant = ArmPlant::new(PlantParams::default()).expect("default parameters");
    let mut k = 0u64;
    c.bench_function("plant_advance_sigma_10_substeps", |b| {
        b.iter(|| {
            k += 1;
            let v = Vector2::new(10.0 * (k as f64 * 1e-3).sin(), 5.0);
            black_box(plant.advance(black_box(&v)))
        })
    });
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
