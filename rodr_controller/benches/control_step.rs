//! Criterion benchmarks: one controller step, and one step of each law (rodr, rtomndr, pd)
//! through the controller interface (the 40 s offline run: `cargo bench -p closed_loop`).
//! Run: `cargo bench -p rodr_controller --bench control_step`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rodr_controller::{ControllerKind, ControllerParams, RodrController, Sample};

fn controller_step(c: &mut Criterion) {
    let mut ctl = RodrController::new(ControllerParams::default()).expect("default parameters");
    let mut k = 0u64;
    // The gain recursion runs for about 12 s of samples before it converges: bench both phases.
    c.bench_function("controller_step_riccati_running", |b| {
        b.iter(|| {
            let t = k as f64 * 1e-3;
            k += 1;
            black_box(ctl.step(black_box(&Sample {
                t_s: t,
                q_rad: [t.cos(), 1.0].into(),
                qdot_radps: [0.1, 0.0].into(),
            })))
        })
    });
    let mut ctl = RodrController::new(ControllerParams::default()).expect("default parameters");
    let mut k = 0u64;
    while !ctl.riccati().is_converged() {
        let _ = ctl.step(&Sample {
            t_s: k as f64 * 1e-3,
            q_rad: [1.0, 1.0].into(),
            qdot_radps: [0.0, 0.0].into(),
        });
        k += 1;
    }
    c.bench_function("controller_step_gain_converged", |b| {
        b.iter(|| {
            let t = k as f64 * 1e-3;
            k += 1;
            black_box(ctl.step(black_box(&Sample {
                t_s: t,
                q_rad: [t.cos(), 1.0].into(),
                qdot_radps: [0.1, 0.0].into(),
            })))
        })
    });
}

/// One step of each law behind the controller interface (what the node calls), on the same
/// samples: the cost behind the paper's "less computational".
fn each_law_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("law_step");
    // Each law as the paper gives it, and told the armature rule's lag for Table 2's motors
    // (RODR then on the delay-augmented 6-state gain, RTOMNDR on its three-step deadbeat).
    let lag_s = rodr_controller::armature_lag::equivalent_dead_time_s(0.000625, 0.001, 0.0);
    let mut variants = Vec::new();
    for kind in ControllerKind::ALL {
        variants.push((kind.name().to_string(), kind, 0.0));
    }
    for kind in [ControllerKind::Rodr, ControllerKind::Rtomndr] {
        variants.push((format!("{}_lag", kind.name()), kind, lag_s));
    }
    for (name, kind, lag) in variants {
        let mut params = ControllerParams {
            controller: kind,
            ..ControllerParams::default()
        };
        params.know_lag(lag);
        let mut law = rodr_controller::build(params).expect("default parameters");
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                let t = k as f64 * 1e-3;
                k += 1;
                black_box(law.step(black_box(&Sample {
                    t_s: t,
                    q_rad: [t.cos(), 1.0 + 0.1 * t.sin()].into(),
                    qdot_radps: [0.1, 0.0].into(),
                })))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, controller_step, each_law_step);
criterion_main!(benches);
