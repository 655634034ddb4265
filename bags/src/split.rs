//! A recording's output: one bare `.mcap`, or a rosbag2 bag directory split by size or by
//! duration (`rodr-bag record --max-bag-size / --max-bag-duration`, as `ros2 bag record -b / -d`).
//!
//! Why split: the MCAP writer keeps every chunk's index in memory until the file's summary is
//! written, ~2.5 MB per GB of bag; a file finished at each split frees them, so the recorder's
//! memory no longer grows with the run's length.
//!
//! The directory `DIR` holds `DIR_0.mcap`, `DIR_1.mcap`, ... (rosbag2's names) and a rosbag2
//! `metadata.yaml` (version 9, Jazzy) that lists them; [`crate::reader::Bag`], `ros2 bag` and
//! rosbags read the directory as one bag. Each file is a complete MCAP with every channel;
//! Metadata records go to the file being written when they are added (the `recording` record
//! to the first, `recording_end` to the last). `metadata.yaml` is written when each file is
//! started, listing it, and again at the end with the final counts, so a killed recorder leaves
//! a directory whose last file `Bag::open_recover` reads.
//!
//! A split by duration happens before the first message that would make the current file span
//! [`SplitPolicy::max_duration_ns`] of log time; a split by size before the first message after
//! a [`SplitWriter::flush`] (the recorder flushes about every second) found the file holding
//! [`SplitPolicy::max_bytes`] on disk.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{BagError, Result};
use crate::writer::{BagWriter, ChannelId, WriteSummary, WriterOptions};

/// Smallest `--max-bag-size` accepted (a file must hold at least a few chunks).
pub const MIN_SPLIT_BYTES: u64 = 64 * 1024;
/// Smallest `--max-bag-duration` accepted (files of less than a second are a mistake).
pub const MIN_SPLIT_DURATION_NS: u64 = 1_000_000_000;

/// When to start the next file of a split bag (either limit, whichever comes first).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SplitPolicy {
    /// Split once the current file holds this many bytes on disk.
    pub max_bytes: Option<u64>,
    /// Split once the current file's messages span this much log time.
    pub max_duration_ns: Option<u64>,
}

impl SplitPolicy {
    /// A policy from the command line's values, checked: `None` if neither is given.
    pub fn new(max_bytes: Option<u64>, max_duration_s: Option<f64>) -> Result<Option<Self>> {
        if let Some(b) = max_bytes.filter(|&b| b < MIN_SPLIT_BYTES) {
            return Err(BagError::Usage(format!(
                "--max-bag-size {b}: at least {MIN_SPLIT_BYTES} bytes"
            )));
        }
        let max_duration_ns = match max_duration_s {
            None => None,
            Some(s) if s.is_finite() && s * 1e9 >= MIN_SPLIT_DURATION_NS as f64 && s < 1e9 => {
                Some((s * 1e9).round() as u64)
            }
            Some(s) => {
                return Err(BagError::Usage(format!(
                    "--max-bag-duration {s}: a number of seconds, at least {}",
                    MIN_SPLIT_DURATION_NS / 1_000_000_000
                )))
            }
        };
        Ok(
            (max_bytes.is_some() || max_duration_ns.is_some()).then_some(SplitPolicy {
                max_bytes,
                max_duration_ns,
            }),
        )
    }
}

/// What a channel is, kept to add it again to each new file.
#[derive(Clone, Debug)]
struct ChannelSpec {
    topic: String,
    ros_type: String,
    definition: String,
    offered_qos_yaml: String,
    count: u64,
}

/// One file of a split bag, as `metadata.yaml` lists it.
#[derive(Clone, Debug, Default)]
struct FileInfo {
    name: String,
    first_log_ns: Option<u64>,
    last_log_ns: Option<u64>,
    messages: u64,
}

impl FileInfo {
    fn see(&mut self, log_ns: u64) {
        self.first_log_ns = Some(self.first_log_ns.map_or(log_ns, |f| f.min(log_ns)));
        self.last_log_ns = Some(self.last_log_ns.map_or(log_ns, |l| l.max(log_ns)));
        self.messages += 1;
    }

    fn span_ns(&self) -> u64 {
        match (self.first_log_ns, self.last_log_ns) {
            (Some(f), Some(l)) => l.saturating_sub(f),
            _ => 0,
        }
    }
}

/// Where the bag goes.
#[derive(Debug)]
enum Target {
    File,
    Directory {
        dir: PathBuf,
        stem: String,
        policy: SplitPolicy,
    },
}

/// Writes a recording as one file or as a split bag directory; channels keep their ids across
/// files.
#[derive(Debug)]
pub struct SplitWriter {
    target: Target,
    options: WriterOptions,
    current: BagWriter,
    current_path: PathBuf,
    /// The current file's id of each channel, by the id this writer handed out (its index).
    ids: Vec<ChannelId>,
    channels: Vec<ChannelSpec>,
    files: Vec<FileInfo>,
    summary: WriteSummary,
    /// A file started since the last [`SplitWriter::flush`].
    started: Option<PathBuf>,
    /// The current file reached the size at the last flush.
    size_reached: bool,
}

impl SplitWriter {
    /// One bare `.mcap` at `path` (an existing file is refused unless `overwrite`).
    pub fn single_file(path: &Path, options: WriterOptions, overwrite: bool) -> Result<Self> {
        let current = if overwrite {
            BagWriter::create_with(path, options.clone())?
        } else {
            BagWriter::create_new_with(path, options.clone())?
        };
        Ok(Self::with(Target::File, options, current, path.to_owned()))
    }

    /// A split bag in the directory `dir`, which is created; one that exists is refused unless
    /// it is empty (a recording never replaces another).
    pub fn split(dir: &Path, options: WriterOptions, policy: SplitPolicy) -> Result<Self> {
        let stem = bag_stem(dir)?;
        create_empty_dir(dir)?;
        let name = format!("{stem}_0.mcap");
        let path = dir.join(&name);
        let current = BagWriter::create_new_with(&path, options.clone())?;
        let target = Target::Directory {
            dir: dir.to_owned(),
            stem,
            policy,
        };
        let mut w = Self::with(target, options, current, path);
        w.files[0].name = name;
        w.write_metadata_yaml()?;
        Ok(w)
    }

    fn with(target: Target, options: WriterOptions, current: BagWriter, path: PathBuf) -> Self {
        SplitWriter {
            target,
            options,
            current,
            current_path: path,
            ids: Vec::new(),
            channels: Vec::new(),
            files: vec![FileInfo::default()],
            summary: WriteSummary {
                messages: 0,
                chunks: 0,
                time_range_ns: None,
            },
            started: None,
            size_reached: false,
        }
    }

    /// Files started so far (1 for a single file).
    pub fn file_count(&self) -> usize {
        self.files.len()
    }

    /// Adds a topic to the bag (see [`BagWriter::add_channel`]); the id holds in every file.
    pub fn add_channel(
        &mut self,
        topic: &str,
        ros_type: &str,
        definition: &str,
        offered_qos_yaml: &str,
    ) -> Result<ChannelId> {
        if let Some(i) = self
            .channels
            .iter()
            .position(|c| c.topic == topic && c.ros_type == ros_type)
        {
            return channel_id(i);
        }
        let id = self
            .current
            .add_channel(topic, ros_type, definition, offered_qos_yaml)?;
        let ours = channel_id(self.channels.len())?;
        self.ids.push(id);
        self.channels.push(ChannelSpec {
            topic: topic.to_owned(),
            ros_type: ros_type.to_owned(),
            definition: definition.to_owned(),
            offered_qos_yaml: offered_qos_yaml.to_owned(),
            count: 0,
        });
        Ok(ours)
    }

    /// Writes one message's CDR bytes on `channel` (an id from [`SplitWriter::add_channel`]).
    pub fn write_raw(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        let i = usize::from(channel);
        if i >= self.ids.len() {
            return Err(BagError::UnknownChannel(channel));
        }
        if self.size_reached || self.duration_reached(log_time_ns) {
            let next = self.start_next_file()?;
            self.started.get_or_insert(next);
        }
        let id = self.ids[i];
        self.current
            .write_raw(id, log_time_ns, publish_time_ns, cdr)?;
        self.channels[i].count += 1;
        if let Some(f) = self.files.last_mut() {
            f.see(log_time_ns);
        }
        Ok(())
    }

    /// Writes a Metadata record into the current file.
    pub fn add_metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<()> {
        self.current.add_metadata(name, entries)
    }

    /// Flushes the current file (see [`BagWriter::flush`]) and notes whether it has reached
    /// [`SplitPolicy::max_bytes`]: the next message then starts the next file (no file is
    /// started for nothing). Returns the first file started since the last flush, for the log.
    pub fn flush(&mut self) -> Result<Option<PathBuf>> {
        self.current.flush()?;
        self.size_reached = self.file_size_reached()?;
        Ok(self.started.take())
    }

    /// A message at `log_time_ns` would make the current file span the policy's duration.
    fn duration_reached(&self, log_time_ns: u64) -> bool {
        let Target::Directory { policy, .. } = &self.target else {
            return false;
        };
        let first = self.files.last().and_then(|f| f.first_log_ns);
        match (policy.max_duration_ns, first) {
            (Some(d), Some(first)) => log_time_ns.saturating_sub(first) >= d,
            _ => false,
        }
    }

    fn file_size_reached(&self) -> Result<bool> {
        let Target::Directory { policy, .. } = &self.target else {
            return Ok(false);
        };
        let has_messages = self.files.last().is_some_and(|f| f.messages > 0);
        let Some(max) = policy.max_bytes.filter(|_| has_messages) else {
            return Ok(false);
        };
        let len = std::fs::metadata(&self.current_path)
            .map_err(|e| BagError::io(&self.current_path, e))?
            .len();
        Ok(len >= max)
    }

    fn start_next_file(&mut self) -> Result<PathBuf> {
        let Target::Directory { dir, stem, .. } = &self.target else {
            return Ok(self.current_path.clone());
        };
        let name = format!("{stem}_{}.mcap", self.files.len());
        let path = dir.join(&name);
        let mut next = BagWriter::create_new_with(&path, self.options.clone())?;
        let mut ids = Vec::with_capacity(self.channels.len());
        for c in &self.channels {
            ids.push(next.add_channel(
                &c.topic,
                &c.ros_type,
                &c.definition,
                &c.offered_qos_yaml,
            )?);
        }
        let done = std::mem::replace(&mut self.current, next);
        add_file_summary(&mut self.summary, done.finish()?);
        self.ids = ids;
        self.current_path = path.clone();
        self.size_reached = false;
        self.files.push(FileInfo {
            name,
            ..FileInfo::default()
        });
        self.write_metadata_yaml()?;
        Ok(path)
    }

    /// Finishes the current file (and, for a split bag, `metadata.yaml`); the whole bag's
    /// counts.
    pub fn finish(self) -> Result<WriteSummary> {
        let SplitWriter {
            target,
            current,
            channels,
            files,
            mut summary,
            ..
        } = self;
        add_file_summary(&mut summary, current.finish()?);
        write_metadata_yaml(&target, &channels, &files)?;
        Ok(summary)
    }

    fn write_metadata_yaml(&self) -> Result<()> {
        write_metadata_yaml(&self.target, &self.channels, &self.files)
    }
}

/// Adds a finished file's counts to the bag's.
fn add_file_summary(total: &mut WriteSummary, file: WriteSummary) {
    total.messages += file.messages;
    total.chunks += file.chunks;
    total.time_range_ns = match (total.time_range_ns, file.time_range_ns) {
        (Some((a0, a1)), Some((b0, b1))) => Some((a0.min(b0), a1.max(b1))),
        (a, b) => a.or(b),
    };
}

fn channel_id(i: usize) -> Result<ChannelId> {
    ChannelId::try_from(i)
        .map_err(|_| BagError::Usage(format!("more than {} topics", ChannelId::MAX)))
}

/// The bag's name (rosbag2 names the files after it): the directory's last component, which
/// must not look like a file.
fn bag_stem(dir: &Path) -> Result<String> {
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !n.is_empty())
        .ok_or_else(|| {
            BagError::Usage(format!(
                "{}: a split bag needs a directory name (-o DIR)",
                dir.display()
            ))
        })?;
    if name.ends_with(".mcap") {
        return Err(BagError::Usage(format!(
            "{}: --max-bag-size and --max-bag-duration write a bag directory: give -o a \
             directory name, not a .mcap file",
            dir.display()
        )));
    }
    Ok(name.to_owned())
}

/// Creates `dir`, or accepts it if it exists and is empty.
fn create_empty_dir(dir: &Path) -> Result<()> {
    match std::fs::create_dir(dir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let mut entries = std::fs::read_dir(dir).map_err(|e| BagError::io(dir, e))?;
            if entries.next().is_some() {
                Err(BagError::OutputExists(dir.to_owned()))
            } else {
                Ok(())
            }
        }
        Err(e) => Err(BagError::io(dir, e)),
    }
}

#[derive(Serialize)]
struct Nanoseconds {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct TopicMetadata<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    ros_type: &'a str,
    serialization_format: &'static str,
    offered_qos_profiles: &'a str,
    type_description_hash: &'a str,
}

#[derive(Serialize)]
struct TopicCount<'a> {
    topic_metadata: TopicMetadata<'a>,
    message_count: u64,
}

#[derive(Serialize)]
struct FileEntry<'a> {
    path: &'a str,
    starting_time: SinceEpoch,
    duration: Nanoseconds,
    message_count: u64,
}

#[derive(Serialize)]
struct BagInfo<'a> {
    version: u32,
    storage_identifier: &'static str,
    duration: Nanoseconds,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicCount<'a>>,
    compression_format: &'static str,
    compression_mode: &'static str,
    relative_file_paths: Vec<&'a str>,
    files: Vec<FileEntry<'a>>,
    custom_data: BTreeMap<String, String>,
    ros_distro: &'static str,
}

#[derive(Serialize)]
struct MetadataYaml<'a> {
    rosbag2_bagfile_information: BagInfo<'a>,
}

/// rosbag2's `metadata.yaml` (version 9) for the files so far; nothing for a single file.
fn write_metadata_yaml(
    target: &Target,
    channels: &[ChannelSpec],
    files: &[FileInfo],
) -> Result<()> {
    let Target::Directory { dir, .. } = target else {
        return Ok(());
    };
    let first = files
        .iter()
        .filter_map(|f| f.first_log_ns)
        .min()
        .unwrap_or(0);
    let last = files
        .iter()
        .filter_map(|f| f.last_log_ns)
        .max()
        .unwrap_or(first);
    let info = BagInfo {
        version: 9,
        storage_identifier: "mcap",
        duration: Nanoseconds {
            nanoseconds: last.saturating_sub(first),
        },
        starting_time: SinceEpoch {
            nanoseconds_since_epoch: first,
        },
        message_count: files.iter().map(|f| f.messages).sum(),
        topics_with_message_count: channels
            .iter()
            .map(|c| TopicCount {
                topic_metadata: TopicMetadata {
                    name: &c.topic,
                    ros_type: &c.ros_type,
                    serialization_format: "cdr",
                    offered_qos_profiles: &c.offered_qos_yaml,
                    type_description_hash: msgs::type_hash_for(&c.ros_type).unwrap_or(""),
                },
                message_count: c.count,
            })
            .collect(),
        // MCAP's own chunk compression is not rosbag2's file or message compression.
        compression_format: "",
        compression_mode: "",
        relative_file_paths: files.iter().map(|f| f.name.as_str()).collect(),
        files: files
            .iter()
            .map(|f| FileEntry {
                path: &f.name,
                starting_time: SinceEpoch {
                    nanoseconds_since_epoch: f.first_log_ns.unwrap_or(0),
                },
                duration: Nanoseconds {
                    nanoseconds: f.span_ns(),
                },
                message_count: f.messages,
            })
            .collect(),
        custom_data: BTreeMap::new(),
        ros_distro: "jazzy",
    };
    let yaml = serde_yaml::to_string(&MetadataYaml {
        rosbag2_bagfile_information: info,
    })
    .map_err(|e| BagError::Usage(format!("metadata.yaml: {e}")))?;
    // Written beside, then renamed: a reader never sees half a file.
    let path = dir.join("metadata.yaml");
    let tmp = dir.join(".metadata.yaml.tmp");
    std::fs::write(&tmp, yaml).map_err(|e| BagError::io(&tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| BagError::io(&path, e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::reader::Bag;
    use crate::writer::{metadata_map, Compression};
    use msgs::{Float64MultiArray, JointState, RosMessage};

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rodr-split-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn options() -> WriterOptions {
        WriterOptions {
            compression: Compression::None,
            ..WriterOptions::default()
        }
    }

    /// `seconds` of a 1 kHz run: a state and a command per ms, flushed every 1,000 states (as
    /// the recorder flushes every second), with a `recording` record first and `recording_end`
    /// last.
    fn write_run(w: &mut SplitWriter, seconds: u64) {
        w.add_metadata("recording", metadata_map([("scenario", "paper-sim1")]))
            .unwrap();
        let qos = crate::qos::default_offered_qos_yaml(10);
        let js = w
            .add_channel("/joint_states", JointState::ROS_TYPE, "", &qos)
            .unwrap();
        let mv = w
            .add_channel("/motor_voltages", Float64MultiArray::ROS_TYPE, "", &qos)
            .unwrap();
        for k in 0..seconds * 1000 {
            let t = 1_000_000_000_000 + k * 1_000_000;
            let state = JointState {
                position: vec![k as f64 * 1e-3, -(k as f64)],
                ..JointState::default()
            };
            let command = Float64MultiArray {
                data: vec![k as f64, 0.5],
                ..Float64MultiArray::default()
            };
            w.write_raw(js, t, t, &msgs::to_cdr(&state).unwrap())
                .unwrap();
            w.write_raw(
                mv,
                t + 300_000,
                t + 200_000,
                &msgs::to_cdr(&command).unwrap(),
            )
            .unwrap();
            if k % 1000 == 999 {
                w.flush().unwrap();
            }
        }
        w.add_metadata("recording_end", metadata_map([("lost", "0")]))
            .unwrap();
    }

    type Row = (String, u64, u64, Vec<u8>);

    fn rows(bag: &Bag) -> Vec<Row> {
        bag.messages()
            .map(|m| {
                let m = m.unwrap();
                (
                    m.topic.to_string(),
                    m.log_time_ns,
                    m.publish_time_ns,
                    m.data,
                )
            })
            .collect()
    }

    fn metadata_names(bag: &Bag) -> Vec<String> {
        bag.metadata().iter().map(|m| m.name.clone()).collect()
    }

    #[test]
    fn a_bag_split_by_size_reads_as_the_single_file_it_replaces() {
        let dir = scratch("size");
        let single_path = dir.join("single.mcap");
        let mut single = SplitWriter::single_file(&single_path, options(), false).unwrap();
        write_run(&mut single, 20);
        let s1 = single.finish().unwrap();
        assert!(
            !dir.join("metadata.yaml").exists(),
            "a single file has no metadata.yaml"
        );

        let split_dir = dir.join("run");
        let policy = SplitPolicy::new(Some(MIN_SPLIT_BYTES * 4), None)
            .unwrap()
            .unwrap();
        let mut split = SplitWriter::split(&split_dir, options(), policy).unwrap();
        write_run(&mut split, 20);
        let files = split.file_count();
        let s2 = split.finish().unwrap();
        assert!(files >= 4, "{files} files");
        assert_eq!(
            (s1.messages, s1.time_range_ns),
            (s2.messages, s2.time_range_ns)
        );

        let a = Bag::open(&single_path).unwrap();
        let b = Bag::open(&split_dir).unwrap();
        assert_eq!(b.files().len(), files);
        assert_eq!(
            rows(&a),
            rows(&b),
            "the split bag's messages are the single file's"
        );
        assert_eq!(metadata_names(&a), metadata_names(&b));
        assert_eq!(a.channels(), b.channels());
        // Each file is a complete MCAP with both channels, within the size (plus one second of
        // messages, the flush period) and in time order after the one before.
        let mut end = 0;
        for i in 0..files {
            let p = split_dir.join(format!("run_{i}.mcap"));
            let f = Bag::open(&p).unwrap();
            assert_eq!(f.channels().len(), 2, "{}", p.display());
            let len = std::fs::metadata(&p).unwrap().len();
            assert!(
                len < MIN_SPLIT_BYTES * 4 + 200_000,
                "{}: {len} bytes",
                p.display()
            );
            assert!(f.start_time_ns().unwrap() > end);
            end = f.end_time_ns().unwrap();
        }
    }

    #[test]
    fn a_bag_split_by_duration_has_files_within_it_and_a_rosbag2_metadata_yaml() {
        let dir = scratch("duration");
        let split_dir = dir.join("long");
        let policy = SplitPolicy::new(None, Some(2.0)).unwrap().unwrap();
        let mut split = SplitWriter::split(&split_dir, options(), policy).unwrap();
        write_run(&mut split, 10);
        split.finish().unwrap();
        let bag = Bag::open(&split_dir).unwrap();
        assert_eq!(bag.files().len(), 5);
        for f in bag.files() {
            let f = Bag::open(&f.path).unwrap();
            let span = f.end_time_ns().unwrap() - f.start_time_ns().unwrap();
            assert!(span < 2_000_000_000, "{span} ns");
        }
        let yaml: serde_yaml::Value = serde_yaml::from_str(
            &std::fs::read_to_string(split_dir.join("metadata.yaml")).unwrap(),
        )
        .unwrap();
        let info = &yaml["rosbag2_bagfile_information"];
        assert_eq!(info["version"], 9);
        assert_eq!(info["storage_identifier"], "mcap");
        assert_eq!(info["message_count"], 20_000);
        assert_eq!(info["relative_file_paths"][4], "long_4.mcap");
        assert_eq!(info["files"][1]["message_count"], 4000);
        assert_eq!(
            info["files"][1]["starting_time"]["nanoseconds_since_epoch"],
            1_002_000_000_000u64
        );
        let topics = info["topics_with_message_count"].as_sequence().unwrap();
        assert_eq!(topics.len(), 2);
        assert_eq!(topics[0]["topic_metadata"]["type"], JointState::ROS_TYPE);
        assert_eq!(topics[0]["message_count"], 10_000);
        assert_eq!(
            info["duration"]["nanoseconds"],
            9_999_000_000u64 + 300_000,
            "first state to last command"
        );
    }

    #[test]
    fn the_directory_lists_each_file_as_it_is_started() {
        let dir = scratch("started");
        let split_dir = dir.join("crash");
        let policy = SplitPolicy::new(None, Some(1.0)).unwrap().unwrap();
        let mut w = SplitWriter::split(&split_dir, options(), policy).unwrap();
        let listed = |d: &Path| -> usize {
            let y: serde_yaml::Value =
                serde_yaml::from_str(&std::fs::read_to_string(d.join("metadata.yaml")).unwrap())
                    .unwrap();
            y["rosbag2_bagfile_information"]["relative_file_paths"]
                .as_sequence()
                .unwrap()
                .len()
        };
        assert_eq!(listed(&split_dir), 1, "listed before any message");
        write_run(&mut w, 3);
        assert_eq!(w.file_count(), 3);
        assert_eq!(listed(&split_dir), 3, "the file being written is listed");
        assert_eq!(
            w.flush().unwrap(),
            None,
            "nothing started since the last flush"
        );
        drop(w);
    }

    #[test]
    fn bad_split_options_and_outputs_are_refused() {
        assert_eq!(SplitPolicy::new(None, None).unwrap(), None);
        for (b, d) in [
            (Some(MIN_SPLIT_BYTES - 1), None),
            (Some(0), None),
            (None, Some(0.5)),
            (None, Some(f64::NAN)),
            (None, Some(-3.0)),
            (None, Some(f64::INFINITY)),
        ] {
            let e = SplitPolicy::new(b, d).unwrap_err().to_string();
            assert!(e.contains("--max-bag"), "{e}");
        }
        let dir = scratch("refused");
        let policy = SplitPolicy::new(Some(MIN_SPLIT_BYTES), None)
            .unwrap()
            .unwrap();
        let e = SplitWriter::split(&dir.join("x.mcap"), options(), policy).unwrap_err();
        assert!(e.to_string().contains("directory name"), "{e}");
        std::fs::write(dir.join("keep.txt"), "mine").unwrap();
        let e = SplitWriter::split(&dir, options(), policy).unwrap_err();
        assert!(matches!(e, BagError::OutputExists(_)), "{e}");
        assert_eq!(
            std::fs::read_to_string(dir.join("keep.txt")).unwrap(),
            "mine"
        );
        let empty = dir.join("empty");
        std::fs::create_dir(&empty).unwrap();
        assert!(SplitWriter::split(&empty, options(), policy).is_ok());
    }
}
