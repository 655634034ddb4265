//! Recording a lockstep run at full speed: the recorder's throughput, lost messages, CPU, and
//! how much it slows the node pair. DDS: runs inside the loopback-only network namespace only.
//! ```text
//! cargo build --release -p rodr_controller -p arm_plant_sim
//! .ci/netns.sh cargo bench --offline -p bags --bench record_lockstep
//! ```
//! `RODR_BENCH_DURATION` (simulated seconds, default 20) and `RODR_BENCH_RUNS` (default 2).
//! Prints one JSON line per run, with and without the recorder.
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;

use std::time::Duration;

use support::*;

fn env_f64(k: &str, d: f64) -> f64 {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

/// One lockstep run; with the recorder if `record`. Returns a JSON summary.
fn run(record: bool, duration: f64, domain: u32) -> serde_json::Value {
    let dir = scratch(&format!("bench-{domain}"));
    let bag = dir.join("run.mcap");
    let mut rec = record.then(|| start_recorder(&bag, &[], domain, &dir));
    let mut ctl = Proc::spawn(
        "controller",
        &bin("rodr_controller"),
        &["--ros-args", "-p", "use_sim_time:=true"],
        domain,
        &dir,
    );
    let readers = if record { "2" } else { "1" };
    let cpu0 = rec.as_ref().and_then(Proc::cpu_s).unwrap_or(0.0);
    let ctl0 = ctl.cpu_s().unwrap_or(0.0);
    let duration_arg = format!("duration_s:={duration}");
    let readers_arg = format!("wait_for_readers:={readers}");
    let mut plant = Proc::spawn(
        "plant",
        &bin("arm_plant_sim"),
        &[
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            &duration_arg,
            "-p",
            &readers_arg,
        ],
        domain,
        &dir,
    );
    assert!(
        plant.wait(Duration::from_secs(3600)).success(),
        "{}",
        plant.stderr()
    );
    let cpu1 = rec.as_ref().and_then(Proc::cpu_s).unwrap_or(0.0);
    let ctl1 = ctl.cpu_s().unwrap_or(0.0);
    let p = plant.last_json();
    let samples = p["samples"].as_u64().unwrap();
    let wall = p["wall_time_s"].as_f64().unwrap();
    ctl.interrupt(Duration::from_secs(30));
    let mut out = serde_json::json!({
        "recorder": record,
        "samples": samples,
        "plant_wall_s": wall,
        "samples_per_s": samples as f64 / wall,
        "round_trip": p["round_trip"],
        "controller_cpu_s": ctl1 - ctl0,
    });
    if let Some(r) = rec.as_mut() {
        std::thread::sleep(Duration::from_millis(300));
        r.interrupt(Duration::from_secs(60));
        let s = r.last_json();
        let messages = s["messages"].as_u64().unwrap();
        let per_sample = [
            "/joint_states",
            "/motor_voltages",
            "/rodr_controller/reference",
            "/clock",
        ];
        let missing: u64 = per_sample
            .iter()
            .map(|t| samples.saturating_sub(s["topics"][t].as_u64().unwrap_or(0)))
            .sum();
        let size = std::fs::metadata(&bag).map(|m| m.len()).unwrap_or(0);
        out["recorded_messages"] = messages.into();
        out["recorded_msgs_per_s"] = (messages as f64 / wall).into();
        out["missing_vs_samples"] = missing.into();
        out["lost_seq_gaps"] = s["lost"].clone();
        out["topics"] = s["topics"].clone();
        out["before_first"] = s["before_first"].clone();
        out["recorder_cpu_s"] = (cpu1 - cpu0).into();
        out["recorder_cpu_pct_of_core"] = (100.0 * (cpu1 - cpu0) / wall).into();
        out["recorder_cpu_us_per_msg"] = (1e6 * (cpu1 - cpu0) / messages.max(1) as f64).into();
        out["bag_bytes"] = size.into();
        out["bag_bytes_per_msg"] = (size as f64 / messages.max(1) as f64).into();
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    if !in_loopback_netns() {
        eprintln!(
            "SKIP record_lockstep: run inside the loopback-only network namespace (.ci/netns.sh)"
        );
        return;
    }
    let duration = env_f64("RODR_BENCH_DURATION", 20.0);
    let runs = env_f64("RODR_BENCH_RUNS", 2.0) as u32;
    for i in 0..runs {
        println!("{}", run(false, duration, 94 + 2 * i));
        println!("{}", run(true, duration, 95 + 2 * i));
    }
}
