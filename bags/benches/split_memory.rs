//! The recorder's writer memory against the bag's length: one file against a split bag.
//!
//! `cargo bench -p bags --bench split_memory -- [--messages N] [--split-bytes B] [--dir D]`
//!
//! Writes N JointState messages (116 bytes of CDR each, the positions changing with the sample so
//! zstd does not erase them) with 1 ms of log time between them through
//! [`bags::split::SplitWriter`], flushed every 8,000 messages as the recorder flushes once a
//! second at 2,000 lockstep samples/s × 4 topics. Prints, at each tenth of the way, the messages
//! written, the bag's bytes on disk and the process's VmRSS and VmHWM: the MCAP writer keeps one
//! chunk index per 256 KiB chunk until its file is finished, so a single file grows with N and a
//! split bag (`--split-bytes`) does not. Run it once per mode (each in a fresh process: RSS high
//! water marks do not come down).

use std::path::{Path, PathBuf};

use bags::qos::default_offered_qos_yaml;
use bags::split::{SplitPolicy, SplitWriter};
use bags::writer::WriterOptions;
use msgs::{Header, JointState, RosMessage, Time};

struct Args {
    messages: u64,
    split_bytes: Option<u64>,
    dir: Option<PathBuf>,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        messages: 20_000_000,
        split_bytes: None,
        dir: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--messages" => a.messages = value()?.parse().map_err(|e| format!("{e}"))?,
            "--split-bytes" => a.split_bytes = Some(value()?.parse().map_err(|e| format!("{e}"))?),
            "--dir" => a.dir = Some(PathBuf::from(value()?)),
            "--bench" => {}
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(a)
}

/// VmRSS and VmHWM of this process, MB.
fn rss_mb() -> (f64, f64) {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        s.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<f64>().ok())
            .map_or(0.0, |kb| kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

fn disk_bytes(path: &Path) -> u64 {
    if path.is_dir() {
        std::fs::read_dir(path)
            .map(|d| {
                d.flatten()
                    .filter_map(|e| e.metadata().ok())
                    .map(|m| m.len())
                    .sum()
            })
            .unwrap_or(0)
    } else {
        std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)
    }
}

fn sample(k: u64) -> Vec<u8> {
    let x = k as f64 * 1e-3;
    let js = JointState {
        header: Header::new(Time::from_nanos((k * 1_000_000) as i64), ""),
        name: vec!["joint1".into(), "joint2".into()],
        position: vec![x.sin(), x.cos()],
        velocity: vec![x.cos(), -x.sin()],
        effort: vec![0.5 * x.sin(), 0.5 * x.cos()],
    };
    msgs::to_cdr(&js).expect("encode")
}

fn main() -> Result<(), String> {
    let a = args()?;
    let tmp = tempfile::tempdir().map_err(|e| e.to_string())?;
    let dir = a.dir.clone().unwrap_or_else(|| tmp.path().to_owned());
    let policy = SplitPolicy::new(a.split_bytes, None).map_err(|e| e.to_string())?;
    let (path, mut w) = match policy {
        Some(p) => {
            let path = dir.join("split");
            let w = SplitWriter::split(&path, WriterOptions::default(), p);
            (path.clone(), w.map_err(|e| e.to_string())?)
        }
        None => {
            let path = dir.join("single.mcap");
            let w = SplitWriter::single_file(&path, WriterOptions::default(), true);
            (path.clone(), w.map_err(|e| e.to_string())?)
        }
    };
    let ch = w
        .add_channel(
            "/joint_states",
            JointState::ROS_TYPE,
            JointState::DEFINITION,
            &default_offered_qos_yaml(10),
        )
        .map_err(|e| e.to_string())?;
    let mode = match a.split_bytes {
        Some(b) => format!("split every {b} bytes"),
        None => "one file".to_owned(),
    };
    println!("split_memory: {} messages, {mode}", a.messages);
    let (rss0, _) = rss_mb();
    println!(
        "{:>12} {:>10} {:>6} {:>8} {:>8}",
        "messages", "disk MB", "files", "RSS MB", "HWM MB"
    );
    let step = (a.messages / 10).max(1);
    for k in 0..a.messages {
        let t = 1_000_000_000_000 + k * 1_000_000;
        w.write_raw(ch, t, t, &sample(k))
            .map_err(|e| e.to_string())?;
        if k % 8000 == 7999 {
            w.flush().map_err(|e| e.to_string())?;
        }
        if k % step == step - 1 {
            let (rss, hwm) = rss_mb();
            let disk = disk_bytes(&path) as f64 / 1e6;
            println!(
                "{:>12} {disk:>10.0} {:>6} {rss:>8.1} {hwm:>8.1}",
                k + 1,
                w.file_count()
            );
        }
    }
    let files = w.file_count();
    w.finish().map_err(|e| e.to_string())?;
    let (rss, hwm) = rss_mb();
    println!(
        "finished: {files} file(s), {:.0} MB; RSS {rss0:.1} MB at the start, {rss:.1} MB at the \
         end, high water {hwm:.1} MB",
        disk_bytes(&path) as f64 / 1e6
    );
    Ok(())
}
