//! What `rodr-bag info` prints: files, duration, topics with types, counts and rates, the
//! recorded metadata, and any damage.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use crate::reader::Bag;

/// One topic's line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopicInfo {
    /// Topic name.
    pub topic: String,
    /// ROS type.
    pub ros_type: String,
    /// Messages readable.
    pub count: u64,
    /// Mean rate (Hz).
    pub rate_hz: Option<f64>,
    /// First log time (ns).
    pub first_log_time_ns: Option<u64>,
    /// Last log time (ns).
    pub last_log_time_ns: Option<u64>,
    /// Whether rodr can decode the type.
    pub decodable: bool,
    /// Offered QoS YAML, if recorded.
    pub offered_qos_profiles: Option<String>,
}

/// The whole summary, also printed as JSON by `rodr-bag info --json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BagInfo {
    /// The bag's path.
    pub path: String,
    /// Its files with their sizes (bytes).
    pub files: Vec<(String, u64)>,
    /// MCAP header profile of the first file.
    pub profile: Option<String>,
    /// MCAP header library of the first file.
    pub library: Option<String>,
    /// rosbag2 metadata version (directories).
    pub rosbag2_version: Option<u64>,
    /// Readable messages.
    pub messages: u64,
    /// First log time (ns).
    pub start_ns: Option<u64>,
    /// Last log time (ns).
    pub end_ns: Option<u64>,
    /// Last minus first log time (s).
    pub duration_s: f64,
    /// Topics.
    pub topics: Vec<TopicInfo>,
    /// Metadata records: name → entries.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Damage found (empty if intact).
    pub damage: Vec<String>,
}

impl BagInfo {
    /// Collects the summary of an opened bag.
    pub fn of(bag: &Bag) -> BagInfo {
        let first = bag.files().first();
        BagInfo {
            path: bag.path().display().to_string(),
            files: bag
                .files()
                .iter()
                .map(|f| (f.path.display().to_string(), f.len))
                .collect(),
            profile: first.and_then(|f| f.profile.clone()),
            library: first.and_then(|f| f.library.clone()),
            rosbag2_version: bag.rosbag2_version(),
            messages: bag.message_count(),
            start_ns: bag.start_time_ns(),
            end_ns: bag.end_time_ns(),
            duration_s: bag.duration_s(),
            topics: bag
                .channels()
                .iter()
                .map(|c| TopicInfo {
                    topic: c.topic.clone(),
                    ros_type: c.ros_type.clone(),
                    count: c.message_count,
                    rate_hz: c.rate_hz(),
                    first_log_time_ns: c.first_log_time_ns,
                    last_log_time_ns: c.last_log_time_ns,
                    decodable: c.is_known_type(),
                    offered_qos_profiles: c.offered_qos_profiles().map(str::to_owned),
                })
                .collect(),
            metadata: bag
                .metadata()
                .iter()
                .map(|m| (m.name.clone(), m.entries.clone()))
                .collect(),
            damage: bag.damage().iter().map(ToString::to_string).collect(),
        }
    }

    /// The human-readable form.
    pub fn to_text(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(o, "Bag:       {}", self.path);
        for (f, len) in &self.files {
            let _ = writeln!(o, "File:      {f} ({})", human_bytes(*len));
        }
        if let Some(p) = &self.profile {
            let _ = writeln!(
                o,
                "Profile:   {p}{}",
                self.library
                    .as_deref()
                    .map(|l| format!(" (written by {l})"))
                    .unwrap_or_default()
            );
        }
        if let Some(v) = self.rosbag2_version {
            let _ = writeln!(o, "rosbag2:   metadata version {v}");
        }
        let _ = writeln!(o, "Duration:  {:.3} s", self.duration_s);
        if let (Some(s), Some(e)) = (self.start_ns, self.end_ns) {
            let _ = writeln!(o, "Start:     {}", format_time(s));
            let _ = writeln!(o, "End:       {}", format_time(e));
        }
        let _ = writeln!(o, "Messages:  {}", self.messages);
        let tw = self
            .topics
            .iter()
            .map(|t| t.topic.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let yw = self
            .topics
            .iter()
            .map(|t| t.ros_type.len())
            .max()
            .unwrap_or(4)
            .max(4);
        let _ = writeln!(o, "Topics:    {}", self.topics.len());
        let _ = writeln!(
            o,
            "  {:tw$}  {:yw$}  {:>9}  {:>10}",
            "topic", "type", "count", "rate"
        );
        for t in &self.topics {
            let rate = t
                .rate_hz
                .map(|r| format!("{r:.2} Hz"))
                .unwrap_or_else(|| "-".to_owned());
            let _ = writeln!(
                o,
                "  {:tw$}  {:yw$}  {:>9}  {:>10}{}",
                t.topic,
                if t.ros_type.is_empty() {
                    "(no schema)"
                } else {
                    &t.ros_type
                },
                t.count,
                rate,
                if t.decodable { "" } else { "  (raw only)" }
            );
        }
        if !self.metadata.is_empty() {
            let _ = writeln!(o, "Metadata:");
            for (name, entries) in &self.metadata {
                let _ = writeln!(o, "  {name}:");
                for (k, v) in entries {
                    let v = if v.contains('\n') {
                        format!("({} lines)", v.lines().count())
                    } else {
                        v.clone()
                    };
                    let _ = writeln!(o, "    {k}: {v}");
                }
            }
        }
        if !self.damage.is_empty() {
            let _ = writeln!(o, "Damage:");
            for d in &self.damage {
                let _ = writeln!(o, "  {d}");
            }
        }
        o
    }
}

fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// A log time as UTC date and time when it looks like a wall-clock time, else as seconds
/// (simulation time).
pub fn format_time(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let frac = ns % 1_000_000_000;
    // Before 1980: simulation time.
    if secs < 315_532_800 {
        return format!("{}.{frac:09} s", secs);
    }
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{:03} UTC ({}.{frac:09} s)",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60,
        frac / 1_000_000,
        secs
    )
}

/// Days since 1970-01-01 to (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(19_723), (2024, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert!(format_time(1_704_067_200_500_000_000).starts_with("2024-01-01 00:00:00.500 UTC"));
        assert_eq!(format_time(1_500_000_000), "1.500000000 s");
        assert_eq!(human_bytes(10), "10 B");
        assert_eq!(human_bytes(2048), "2.0 KiB");
    }
}
