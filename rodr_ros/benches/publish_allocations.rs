//! Heap allocations a control thread makes per sample to publish its two messages
//! (`/motor_voltages`, `/rodr_controller/reference`), counted on the publishing thread with
//! `allocation-counter`: building the message, and ros2-client's `publish` (serialization and
//! RustDDS's hand-over to its event loop). Owned messages (`Float64MultiArray`, `JointState`)
//! against the allocation-free ones the controller sends (`MotorVoltages2`, `JointState2`).
//! Starts a DDS participant: run inside the loopback namespace,
//! `launch_scripts/netns.sh cargo bench -p rodr_ros --bench publish_allocations`.

use std::sync::Arc;

use msgs::{Float64MultiArray, Header, JointState, JointState2, MotorVoltages2, Time};
use rodr_ros::{context_with, qos, ros_args, DdsConfig, DiscoveryRange, NodeSpec, RosNode};

const SAMPLES: u64 = 10_000;
const RUNS: usize = 3;

fn owned(k: u64, names: &[String]) -> (Float64MultiArray, JointState) {
    let x = k as f64 * 1e-3;
    let v = Float64MultiArray::motor_voltages(&[x, -x]);
    let r = JointState {
        header: Header {
            stamp: Time::from_nanos(k as i64 * 1_000_000),
            frame_id: String::new(),
        },
        name: names.to_vec(),
        position: vec![x.cos(), x.sin()],
        velocity: vec![-x.sin(), x.cos()],
        effort: vec![],
    };
    (v, r)
}

fn allocation_free(k: u64, names: &Arc<[String]>) -> (MotorVoltages2, JointState2) {
    let x = k as f64 * 1e-3;
    let r = JointState2 {
        stamp: Time::from_nanos(k as i64 * 1_000_000),
        names: Arc::clone(names),
        position: [x.cos(), x.sin()],
        velocity: [-x.sin(), x.cos()],
    };
    (MotorVoltages2([x, -x]), r)
}

/// (allocations building, allocations publishing) per sample.
fn per_sample(mut build: impl FnMut(u64) -> u64, mut publish: impl FnMut(u64)) -> (f64, f64) {
    let built: u64 = (0..SAMPLES).map(&mut build).sum();
    let publishing = allocation_counter::measure(|| {
        for k in 0..SAMPLES {
            publish(k);
        }
    });
    let n = SAMPLES as f64;
    (built as f64 / n, publishing.count_total as f64 / n)
}

fn main() -> Result<(), String> {
    let ctx = context_with(&DdsConfig {
        domain_id: 97,
        range: DiscoveryRange::Localhost,
        warnings: vec![],
    })
    .map_err(|e| e.to_string())?;
    let args = ros_args::parse(&[], "alloc_bench").map_err(|e| e.to_string())?;
    let mut node =
        RosNode::new(&ctx, NodeSpec::new("alloc_bench"), &args).map_err(|e| e.to_string())?;
    let pv = node
        .publisher::<Float64MultiArray>("/alloc_bench/voltages", &qos::motor_voltages_qos())
        .map_err(|e| e.to_string())?;
    let pr = node
        .publisher::<JointState>("/alloc_bench/reference", &qos::reference_qos())
        .map_err(|e| e.to_string())?;
    let qv = node
        .publisher::<MotorVoltages2>("/alloc_bench/voltages2", &qos::motor_voltages_qos())
        .map_err(|e| e.to_string())?;
    let qr = node
        .publisher::<JointState2>("/alloc_bench/reference2", &qos::reference_qos())
        .map_err(|e| e.to_string())?;
    let names = vec!["joint1".to_string(), "joint2".to_string()];
    let shared: Arc<[String]> = names.clone().into();
    println!("allocations per sample on the publishing thread ({SAMPLES} samples, no reader):");
    for run in 1..=RUNS {
        let (b_owned, p_owned) = per_sample(
            |k| allocation_counter::measure(|| drop(owned(k, &names))).count_total,
            |k| {
                let (v, r) = owned(k, &names);
                let _ = pv.publish(v);
                let _ = pr.publish(r);
            },
        );
        let (b_free, p_free) = per_sample(
            |k| allocation_counter::measure(|| drop(allocation_free(k, &shared))).count_total,
            |k| {
                let (v, r) = allocation_free(k, &shared);
                let _ = qv.publish(v);
                let _ = qr.publish(r);
            },
        );
        println!(
            "run {run}: owned messages: build {b_owned:.1}, build + publish {p_owned:.1}; \
             allocation-free: build {b_free:.1}, build + publish {p_free:.1}"
        );
    }
    node.shutdown();
    Ok(())
}
