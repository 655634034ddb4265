//! How much heap a reliable RustDDS writer holds at a given sample rate: the minimal reproducer
//! of the lockstep nodes' memory.
//!
//! Each case runs in its own process (the bench starts itself again), with two DDS participants
//! on loopback: a reliable, volatile, keep-last-10 writer of a 100-byte sample (the size of a
//! `JointState`) publishing at a paced rate, and a reader on the other participant taking every
//! sample at once. RustDDS 0.15.1 evicts a reliable writer's *acknowledged* samples only on its
//! cache-cleaning timer (`src/rtps/writer.rs`: `cache_cleaning_period = 6 s`, "TODO:
//! Configuration value"), so the writer holds up to about 6 s × rate samples whatever the history
//! depth; `ResourceLimits::max_samples` bounds only what that timer keeps and the send window,
//! not what accumulates between two cleanings. Printed per case: VmRSS after discovery, its peak
//! while publishing, the difference per sample of 6 s, and the samples the reader got.
//!
//! `launch_scripts/netns.sh cargo bench --offline -p rodr_ros --bench writer_retention [-- SECONDS]`
//! (default 20 s per case; cases: 250, 1,000, 4,000 samples/s, and 4,000 with `max_samples = 64`).

use std::{
    net::IpAddr,
    process::Command,
    sync::{
        atomic::{AtomicBool, AtomicU64, Ordering},
        Arc,
    },
    thread,
    time::{Duration, Instant},
};

use rustdds::{
    policy::{Durability, History, Reliability, ResourceLimits},
    DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, TopicKind,
};
use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize)]
struct Sample {
    k: u64,
    data: [f64; 12],
}

fn vm_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn qos(max_samples: Option<i32>) -> QosPolicies {
    let b = QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::ZERO,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    match max_samples {
        Some(m) => b
            .resource_limits(ResourceLimits {
                max_samples: m,
                max_instances: 1,
                max_samples_per_instance: m,
            })
            .build(),
        None => b.build(),
    }
}

struct Outcome {
    before_kb: u64,
    peak_kb: u64,
    received: u64,
    refused: u64,
}

fn case(domain: u16, rate: u64, seconds: u64, max_samples: Option<i32>) -> Result<Outcome, String> {
    let lo = [IpAddr::from([127, 0, 0, 1])];
    let dp_w = DomainParticipantBuilder::new(domain)
        .with_only_networks(lo)
        .build()
        .map_err(|e| e.to_string())?;
    let dp_r = DomainParticipantBuilder::new(domain)
        .with_only_networks(lo)
        .build()
        .map_err(|e| e.to_string())?;
    let q = qos(max_samples);
    let topic_w = dp_w
        .create_topic("retention".into(), "Sample".into(), &q, TopicKind::NoKey)
        .map_err(|e| e.to_string())?;
    let topic_r = dp_r
        .create_topic("retention".into(), "Sample".into(), &q, TopicKind::NoKey)
        .map_err(|e| e.to_string())?;
    let writer = dp_w
        .create_publisher(&q)
        .map_err(|e| e.to_string())?
        .create_datawriter_no_key_cdr::<Sample>(&topic_w, None)
        .map_err(|e| e.to_string())?;
    let mut reader = dp_r
        .create_subscriber(&q)
        .map_err(|e| e.to_string())?
        .create_datareader_no_key_cdr::<Sample>(&topic_r, None)
        .map_err(|e| e.to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(AtomicU64::new(0));
    let taker = {
        let (stop, received) = (Arc::clone(&stop), Arc::clone(&received));
        thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                match reader.take_next_sample() {
                    Ok(Some(_)) => {
                        received.fetch_add(1, Ordering::Relaxed);
                    }
                    _ => thread::sleep(Duration::from_micros(100)),
                }
            }
        })
    };
    // Let discovery match the pair, then take the baseline.
    thread::sleep(Duration::from_secs(2));
    let before_kb = vm_rss_kb();
    let mut peak_kb = before_kb;
    let mut refused = 0;
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / rate as f64);
    let mut next_probe = start;
    for k in 0..rate * seconds {
        let due = start + period * k as u32;
        let now = Instant::now();
        if due > now {
            thread::sleep(due - now);
        }
        if writer
            .write(
                Sample {
                    k,
                    data: [k as f64; 12],
                },
                None,
            )
            .is_err()
        {
            refused += 1;
        }
        if Instant::now() >= next_probe {
            peak_kb = peak_kb.max(vm_rss_kb());
            next_probe += Duration::from_millis(100);
        }
    }
    stop.store(true, Ordering::Relaxed);
    taker.join().map_err(|_| "reader thread panicked")?;
    Ok(Outcome {
        before_kb,
        peak_kb,
        received: received.load(Ordering::Relaxed),
        refused,
    })
}

/// One case in this process: `--case RATE MAX_SAMPLES(0 = default) SECONDS`.
fn run_case(args: &[String]) -> Result<(), String> {
    let num = |i: usize| -> Result<u64, String> {
        args.get(i)
            .and_then(|a| a.parse().ok())
            .ok_or_else(|| format!("--case RATE MAX_SAMPLES SECONDS, got {args:?}"))
    };
    let (rate, max_samples, seconds) = (num(0)?, num(1)?, num(2)?);
    let max_samples = (max_samples > 0).then_some(max_samples as i32);
    let o = case(91, rate, seconds, max_samples)?;
    let held_kb = o.peak_kb.saturating_sub(o.before_kb);
    println!(
        "{rate:>5} samples/s, max_samples {:>7}: VmRSS {:.1} MB after discovery, peak {:.1} MB \
         (+{:.1} MB = {:.0} B per sample of 6 s), received {} of {}, refused {}",
        max_samples.map_or("default".to_string(), |m| m.to_string()),
        o.before_kb as f64 / 1024.0,
        o.peak_kb as f64 / 1024.0,
        held_kb as f64 / 1024.0,
        held_kb as f64 * 1024.0 / (6.0 * rate as f64),
        o.received,
        rate * seconds,
        o.refused,
    );
    Ok(())
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        return run_case(&args[i + 1..]);
    }
    let seconds: u64 = args.iter().find_map(|a| a.parse().ok()).unwrap_or(20);
    println!(
        "reliable keep-last-10 writer, 100-byte samples, {seconds} s per case, one process each:"
    );
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    for (rate, max_samples) in [(250, 0), (1000, 0), (4000, 0), (4000, 64)] {
        let status = Command::new(&me)
            .args([
                "--case",
                &rate.to_string(),
                &max_samples.to_string(),
                &seconds.to_string(),
            ])
            .status()
            .map_err(|e| e.to_string())?;
        if !status.success() {
            return Err(format!("case {rate} samples/s failed: {status}"));
        }
    }
    Ok(())
}
