//! Criterion benchmark: one plant period σ = 1 ms under a held command, with the default RK4
//! step (L/R / 3: 5 steps) and with the former fixed σ/10 step (6.25 steps per L/R: 10 steps).
//! Run: `cargo bench -p arm_plant_sim --bench plant_step`

use arm_plant_sim::{ArmPlant, PlantParams};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;

fn plant_step(c: &mut Criterion) {
    for (name, steps_per_time_constant) in [
        ("plant_advance_sigma_default_step", 3.0),
        ("plant_advance_sigma_10_steps", 6.25),
    ] {
        let mut params = PlantParams::default();
        params.integrator.steps_per_time_constant = steps_per_time_constant;
        let mut plant = ArmPlant::new(params).expect("default parameters");
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                let v = Vector2::new(10.0 * (k as f64 * 1e-3).sin(), 5.0);
                black_box(plant.advance(black_box(&v)))
            })
        });
    }
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
