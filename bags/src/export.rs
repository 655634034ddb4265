//! `rodr-bag export --csv DIR`: one CSV file per topic.
//!
//! Columns (the first is always `t` in seconds, the last always `log_time_ns`):
//! - `sensor_msgs/msg/JointState`: `t,name_1..n,position_1..n,velocity_1..n,effort_1..n`, with
//!   `t` the header stamp;
//! - `std_msgs/msg/Float64MultiArray`: `t,v1..vn` on topics named `*voltage*`, else
//!   `t,data_1..n`; `t` is the stamp of the latest joint state or clock logged before the message
//!   (the sample the command answers; the array has no stamp), or its log time if there is none;
//! - `rosgraph_msgs/msg/Clock`: `t,sec,nanosec`, `t` the clock value;
//! - anything else: `t,bytes` (log time, serialized length).
//!
//! Times are printed exactly, from integer nanoseconds. Rows shorter than the widest message of
//! their topic leave the missing cells empty.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use msgs::RosMessage;

use crate::error::{BagError, Result};
use crate::reader::{AnyMessage, Bag, BagMessage};

/// Exact decimal seconds of a nanosecond count.
pub fn ns_to_s_string(ns: i128) -> String {
    let sign = if ns < 0 { "-" } else { "" };
    let a = ns.unsigned_abs();
    format!("{sign}{}.{:09}", a / 1_000_000_000, a % 1_000_000_000)
}

/// A CSV cell, quoted if needed.
fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// File name for a topic: `/a/b` → `a_b.csv`.
pub fn csv_name(topic: &str) -> String {
    let base = topic.trim_start_matches('/').replace('/', "_");
    if base.is_empty() {
        "root.csv".to_owned()
    } else {
        format!("{base}.csv")
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Widths {
    name: usize,
    position: usize,
    velocity: usize,
    effort: usize,
    data: usize,
}

#[derive(Clone, Copy)]
enum Kind {
    JointState,
    Array { voltages: bool },
    Clock,
    Other,
}

fn kind_of(ros_type: &str, topic: &str) -> Kind {
    let t = ros_type.replace("/msg/", "/");
    if t == msgs::JointState::ROS_TYPE.replace("/msg/", "/") {
        Kind::JointState
    } else if t == msgs::Float64MultiArray::ROS_TYPE.replace("/msg/", "/") {
        Kind::Array {
            voltages: topic.contains("voltage"),
        }
    } else if t == msgs::Clock::ROS_TYPE.replace("/msg/", "/") {
        Kind::Clock
    } else {
        Kind::Other
    }
}

fn push_values(row: &mut Vec<String>, values: &[f64], width: usize) {
    for i in 0..width {
        row.push(values.get(i).map(|v| v.to_string()).unwrap_or_default());
    }
}

/// Writes one CSV per topic into `dir` (created if missing); returns the files written.
/// `progress` is called with (messages done, messages total).
pub fn export_csv(
    bag: &Bag,
    dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
    let channels = bag.channels();
    let kinds: Vec<Kind> = channels
        .iter()
        .map(|c| kind_of(&c.ros_type, &c.topic))
        .collect();
    let total = bag.message_count();
    let widths = array_widths(bag, &kinds)?;
    let paths = file_names(bag, dir);
    let mut writers: Vec<BufWriter<File>> = Vec::with_capacity(channels.len());
    for (i, p) in paths.iter().enumerate() {
        let f = File::create(p).map_err(|e| BagError::io(p, e))?;
        let mut w = BufWriter::new(f);
        writeln!(w, "{}", header(kinds[i], widths[i]).join(",")).map_err(|e| BagError::io(p, e))?;
        writers.push(w);
    }
    // Pass 2: the rows.
    let mut last_stamp: Option<i64> = None;
    let mut done = 0u64;
    for m in bag.messages() {
        let m = m?;
        let i = m.channel;
        let row = row(&m, kinds[i], widths[i], &mut last_stamp)?;
        writeln!(writers[i], "{}", row.join(",")).map_err(|e| BagError::io(&paths[i], e))?;
        done += 1;
        if done.is_multiple_of(4096) {
            progress(done, total);
        }
    }
    for (w, p) in writers.iter_mut().zip(&paths) {
        w.flush().map_err(|e| BagError::io(p, e))?;
    }
    progress(done, total);
    Ok(paths)
}

/// Pass 1: the widest array of each channel (joint states, float arrays).
fn array_widths(bag: &Bag, kinds: &[Kind]) -> Result<Vec<Widths>> {
    let channels = bag.channels();
    let mut widths = vec![Widths::default(); channels.len()];
    let array_topics: Vec<&str> = channels
        .iter()
        .zip(kinds)
        .filter(|(_, k)| matches!(k, Kind::JointState | Kind::Array { .. }))
        .map(|(c, _)| c.topic.as_str())
        .collect();
    if array_topics.is_empty() {
        return Ok(widths);
    }
    for m in bag.messages_on(&array_topics)? {
        let m = m?;
        let w = &mut widths[m.channel];
        match m.decode_any()? {
            AnyMessage::JointState(js) => {
                w.name = w.name.max(js.name.len());
                w.position = w.position.max(js.position.len());
                w.velocity = w.velocity.max(js.velocity.len());
                w.effort = w.effort.max(js.effort.len());
            }
            AnyMessage::Float64MultiArray(a) => w.data = w.data.max(a.data.len()),
            _ => {}
        }
    }
    Ok(widths)
}

/// One file per channel, named after its topic, unique.
fn file_names(bag: &Bag, dir: &Path) -> Vec<PathBuf> {
    let mut names: HashMap<String, usize> = HashMap::new();
    let mut paths = Vec::with_capacity(bag.channels().len());
    for (i, c) in bag.channels().iter().enumerate() {
        let mut n = csv_name(&c.topic);
        let seen = names.entry(n.clone()).or_insert(0);
        *seen += 1;
        if *seen > 1 {
            n = format!("{}_{i}.csv", n.trim_end_matches(".csv"));
        }
        paths.push(dir.join(n));
    }
    paths
}

/// A channel's CSV header.
fn header(kind: Kind, wd: Widths) -> Vec<String> {
    let mut h = vec!["t".to_owned()];
    match kind {
        Kind::JointState => {
            for (label, n) in [
                ("name", wd.name),
                ("position", wd.position),
                ("velocity", wd.velocity),
                ("effort", wd.effort),
            ] {
                h.extend((1..=n).map(|k| format!("{label}_{k}")));
            }
        }
        Kind::Array { voltages } => {
            h.extend((1..=wd.data).map(|k| {
                if voltages {
                    format!("v{k}")
                } else {
                    format!("data_{k}")
                }
            }));
        }
        Kind::Clock => h.extend(["sec".to_owned(), "nanosec".to_owned()]),
        Kind::Other => h.push("bytes".to_owned()),
    }
    h.push("log_time_ns".to_owned());
    h
}

/// One message's CSV row. `last_stamp` is the last joint state's or clock's stamp, the time of
/// the arrays that follow (a command carries no stamp).
fn row(
    m: &BagMessage,
    kind: Kind,
    wd: Widths,
    last_stamp: &mut Option<i64>,
) -> Result<Vec<String>> {
    let mut row: Vec<String> = Vec::new();
    match kind {
        Kind::JointState => {
            let js: msgs::JointState = m.decode()?;
            let stamp = js.header.stamp.as_nanos();
            *last_stamp = Some(stamp);
            row.push(ns_to_s_string(stamp.into()));
            for k in 0..wd.name {
                row.push(js.name.get(k).map(|s| cell(s)).unwrap_or_default());
            }
            push_values(&mut row, &js.position, wd.position);
            push_values(&mut row, &js.velocity, wd.velocity);
            push_values(&mut row, &js.effort, wd.effort);
        }
        Kind::Array { .. } => {
            let a: msgs::Float64MultiArray = m.decode()?;
            let t = last_stamp.map_or(i128::from(m.log_time_ns), i128::from);
            row.push(ns_to_s_string(t));
            push_values(&mut row, &a.data, wd.data);
        }
        Kind::Clock => {
            let c: msgs::Clock = m.decode()?;
            let stamp = c.clock.as_nanos();
            *last_stamp = Some(stamp);
            row.push(ns_to_s_string(stamp.into()));
            row.push(c.clock.sec.to_string());
            row.push(c.clock.nanosec.to_string());
        }
        Kind::Other => {
            row.push(ns_to_s_string(m.log_time_ns.into()));
            row.push(m.data.len().to_string());
        }
    }
    row.push(m.log_time_ns.to_string());
    Ok(row)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn helpers() {
        assert_eq!(ns_to_s_string(1_500_000_000), "1.500000000");
        assert_eq!(ns_to_s_string(-1), "-0.000000001");
        assert_eq!(
            csv_name("/rodr_controller/reference"),
            "rodr_controller_reference.csv"
        );
        assert_eq!(csv_name("/"), "root.csv");
        assert_eq!(cell("a,b"), "\"a,b\"");
        assert_eq!(cell("x"), "x");
    }
}
