//! RustDDS's own round trip between two processes, the way the lockstep pair hops and nothing
//! more: the floor under the pair's round trip (README, "Known limitations").
//!
//! Ping publishes a 100-byte sample (the size of a `JointState`) on one topic and waits for the
//! pong's answer on another; pong takes each sample and publishes it back at once. Reliable,
//! volatile, keep-last-10 (the lockstep QoS), loopback only; both wait on mio readiness of their
//! reader and take, as the nodes do (`rodr_ros::readiness`): no executor, no law, no
//! ros2-client. Each case runs in its own processes (the bench starts itself again). Printed:
//! round trips per second and the round trip's p50 / p99 / max, and each one-way hop (publish to
//! take, from the sample's DDS source timestamp: one clock), over the same samples.
//!
//! With `--second`, pong also publishes each answer on a second topic right after it, which
//! ping reads too (the controller's `/rodr_controller/reference` after each command, which the
//! plant reads): what a second message per hop costs.
//!
//! `launch_scripts/netns.sh cargo bench --offline -p rodr_ros --bench dds_ping_pong [-- SECONDS]
//! [--second]` (default 10 s).

use std::net::IpAddr;
use std::process::Command;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use rustdds::mio1::{Events, Interest, Poll, Token};
use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, TopicKind};
use serde::{Deserialize, Serialize};

const DOMAIN: u16 = 91;

#[derive(Debug, Serialize, Deserialize)]
struct Sample {
    k: u64,
    data: [f64; 12],
}

type Reader = DataReader<Sample, rustdds::serialization::CDRDeserializerAdapter<Sample>>;
type Writer = DataWriter<Sample, rustdds::serialization::CDRSerializerAdapter<Sample>>;

fn qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::ZERO,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
        .build()
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// A participant with a writer on `out` and a reader on `inp`.
fn endpoints(out: &str, inp: &str) -> Result<(rustdds::DomainParticipant, Writer, Reader), String> {
    let dp = DomainParticipantBuilder::new(DOMAIN)
        .with_only_networks([IpAddr::from([127, 0, 0, 1])])
        .build()
        .map_err(|e| e.to_string())?;
    let q = qos();
    let topic = |name: &str| {
        dp.create_topic(name.into(), "Sample".into(), &q, TopicKind::NoKey)
            .map_err(|e| e.to_string())
    };
    let (t_out, t_in) = (topic(out)?, topic(inp)?);
    let writer = dp
        .create_publisher(&q)
        .map_err(|e| e.to_string())?
        .create_datawriter_no_key_cdr::<Sample>(&t_out, None)
        .map_err(|e| e.to_string())?;
    let reader = dp
        .create_subscriber(&q)
        .map_err(|e| e.to_string())?
        .create_datareader_no_key_cdr::<Sample>(&t_in, None)
        .map_err(|e| e.to_string())?;
    Ok((dp, writer, reader))
}

/// Waits on the reader's readiness (at most `timeout`) and takes one sample with its source
/// timestamp, as the nodes do.
fn take(
    poll: &mut Poll,
    events: &mut Events,
    r: &mut Reader,
    timeout: Duration,
) -> Option<(Sample, u64)> {
    let end = Instant::now() + timeout;
    loop {
        if let Ok(Some(s)) = r.take_next_sample() {
            let sent = s
                .sample_info()
                .source_timestamp()
                .map_or(0, |t| ticks_to_ns(t.to_ticks()));
            return Some((s.into_value(), sent));
        }
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return None;
        }
        let _ = poll.poll(events, Some(left.min(Duration::from_millis(20))));
    }
}

/// RTPS time (seconds << 32 | fraction) to Unix ns.
fn ticks_to_ns(ticks: u64) -> u64 {
    let (s, frac) = (ticks >> 32, ticks & 0xffff_ffff);
    s * 1_000_000_000 + ((frac * 1_000_000_000) >> 32)
}

fn pong(seconds: u64, second: bool) -> Result<(), String> {
    let (dp, writer, mut reader) = endpoints("pong", "ping")?;
    let extra = second.then(|| extra_writer(&dp)).transpose()?;
    let mut poll = Poll::new().map_err(|e| e.to_string())?;
    poll.registry()
        .register(&mut reader, Token(0), Interest::READABLE)
        .map_err(|e| e.to_string())?;
    let mut events = Events::with_capacity(4);
    let end = Instant::now() + Duration::from_secs(seconds + 20);
    let mut hops = Vec::new();
    while Instant::now() < end {
        if let Some((s, sent)) = take(&mut poll, &mut events, &mut reader, Duration::from_secs(3)) {
            hops.push(now_ns().saturating_sub(sent) / 1000);
            let k = s.k;
            writer
                .write(s, Some(rustdds::Timestamp::now()))
                .map_err(|e| format!("pong write: {e:?}"))?;
            if let Some(w) = &extra {
                let second = Sample { k, data: [0.0; 12] };
                w.write(second, Some(rustdds::Timestamp::now()))
                    .map_err(|e| format!("pong write: {e:?}"))?;
            }
        } else if !hops.is_empty() {
            break;
        }
    }
    println!(
        "{}",
        serde_json::to_string(&hops).map_err(|e| e.to_string())?
    );
    Ok(())
}

/// The second topic's writer (pong) or reader (ping), on `dp`.
fn extra_writer(dp: &rustdds::DomainParticipant) -> Result<Writer, String> {
    let q = qos();
    let t = dp
        .create_topic("pong_second".into(), "Sample".into(), &q, TopicKind::NoKey)
        .map_err(|e| e.to_string())?;
    dp.create_publisher(&q)
        .map_err(|e| e.to_string())?
        .create_datawriter_no_key_cdr::<Sample>(&t, None)
        .map_err(|e| e.to_string())
}

fn extra_reader(dp: &rustdds::DomainParticipant) -> Result<Reader, String> {
    let q = qos();
    let t = dp
        .create_topic("pong_second".into(), "Sample".into(), &q, TopicKind::NoKey)
        .map_err(|e| e.to_string())?;
    dp.create_subscriber(&q)
        .map_err(|e| e.to_string())?
        .create_datareader_no_key_cdr::<Sample>(&t, None)
        .map_err(|e| e.to_string())
}

fn quantiles(mut v: Vec<u64>) -> String {
    v.sort_unstable();
    let q = |p: f64| {
        v.get(((v.len() as f64 - 1.0) * p) as usize)
            .copied()
            .unwrap_or(0)
    };
    format!("p50 {} / p99 {} / max {} µs", q(0.5), q(0.99), q(1.0))
}

fn ping(seconds: u64, second: bool) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut args = vec!["--pong".to_owned(), seconds.to_string()];
    if second {
        args.push("--second".into());
    }
    let child = Command::new(exe)
        .args(&args)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let (dp, writer, mut reader) = endpoints("ping", "pong")?;
    let mut poll = Poll::new().map_err(|e| e.to_string())?;
    poll.registry()
        .register(&mut reader, Token(0), Interest::READABLE)
        .map_err(|e| e.to_string())?;
    let mut extra = second.then(|| extra_reader(&dp)).transpose()?;
    if let Some(r) = extra.as_mut() {
        poll.registry()
            .register(r, Token(1), Interest::READABLE)
            .map_err(|e| e.to_string())?;
    }
    let mut events = Events::with_capacity(4);
    // Until the pair matched: a ping answered.
    let mut k = 0u64;
    loop {
        writer
            .write(
                Sample { k, data: [0.0; 12] },
                Some(rustdds::Timestamp::now()),
            )
            .map_err(|e| format!("{e:?}"))?;
        if take(
            &mut poll,
            &mut events,
            &mut reader,
            Duration::from_millis(200),
        )
        .is_some()
        {
            break;
        }
        k += 1;
        if k > 300 {
            return Err("the pong did not answer within 60 s".into());
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    while reader.take_next_sample().ok().flatten().is_some() {}
    let (mut round, mut back) = (Vec::new(), Vec::new());
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(seconds) {
        let sent = Instant::now();
        writer
            .write(
                Sample {
                    k,
                    data: [k as f64; 12],
                },
                Some(rustdds::Timestamp::now()),
            )
            .map_err(|e| format!("{e:?}"))?;
        let Some((_, pong_sent)) =
            take(&mut poll, &mut events, &mut reader, Duration::from_secs(5))
        else {
            return Err(format!("no answer to ping {k} within 5 s"));
        };
        round.push(sent.elapsed().as_micros() as u64);
        if let Some(r) = extra.as_mut() {
            while r.take_next_sample().ok().flatten().is_some() {}
        }
        back.push(now_ns().saturating_sub(pong_sent) / 1000);
        k += 1;
    }
    let wall = start.elapsed().as_secs_f64();
    drop(writer);
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let there: Vec<u64> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok())
        .unwrap_or_default();
    println!(
        "RustDDS ping-pong{}, {} round trips in {wall:.1} s: {:.0} round trips/s; round trip {}; ping → pong {}; pong → ping {}",
        if second { " with a second topic" } else { "" },
        round.len(),
        round.len() as f64 / wall,
        quantiles(round),
        quantiles(there),
        quantiles(back)
    );
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let number = |i: usize| args.get(i).and_then(|s| s.parse().ok());
    let second = args.iter().any(|a| a == "--second");
    let r = if args.get(1).map(String::as_str) == Some("--pong") {
        pong(number(2).unwrap_or(10), second)
    } else {
        // `cargo bench` passes `--bench`; a number after `--` is the duration.
        let seconds = args
            .iter()
            .skip(1)
            .find_map(|a| a.parse().ok())
            .unwrap_or(10);
        ping(seconds, second)
    };
    if let Err(e) = r {
        eprintln!("dds_ping_pong: {e}");
        std::process::exit(1);
    }
}
