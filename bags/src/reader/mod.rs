//! Reading bags: a bare `.mcap`, or a rosbag2 directory (`metadata.yaml` + `.mcap` files).
//!
//! Opening a bag scans every file once, record by record (the MCAP crate's sans-io
//! [`mcap::sans_io::LinearReader`] for the framing, each chunk's CRC checked before any of its
//! records is used). The scan does not depend on the summary section, so it is also the recovery
//! pass for a file whose recorder was killed: every complete chunk is read, and the damage is
//! reported as a [`BagError`] naming the file, offset and chunk. [`Bag::open`] refuses a damaged
//! bag with that error; [`Bag::open_recover`] keeps what is readable and lists the damage in
//! [`Bag::damage`]. Messages are then read again on demand, in log-time order, merging chunks by
//! their time ranges so memory stays proportional to the overlap of chunks, not the bag.

//!
//! The parts: `scan` (the opening scan of each file), `rosbag2` (a rosbag2 directory's files),
//! [`message`] (one message and its decoding), [`messages`] (the log-time iterator).

mod message;
mod messages;
mod rosbag2;
mod scan;

pub use message::{AnyMessage, BagMessage};
pub use messages::Messages;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use msgs::RosMessage;

use crate::error::{BagError, Result};

/// Largest decompressed chunk accepted (a corrupt header cannot make the reader allocate more).
const MAX_CHUNK_BYTES: usize = 512 * 1024 * 1024;

/// One topic (channel) of a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelInfo {
    /// Topic name.
    pub topic: String,
    /// ROS type (schema name), e.g. `sensor_msgs/msg/JointState`; empty if the channel has no
    /// schema.
    pub ros_type: String,
    /// Schema encoding (`ros2msg` for rosbag2 bags).
    pub schema_encoding: String,
    /// Schema data: the message definition text.
    pub definition: String,
    /// Message encoding (`cdr` for rosbag2 bags).
    pub message_encoding: String,
    /// Channel metadata (`offered_qos_profiles`, `topic_type_hash`, ...).
    pub metadata: BTreeMap<String, String>,
    /// Messages readable on this topic.
    pub message_count: u64,
    /// Log time of the first readable message (ns).
    pub first_log_time_ns: Option<u64>,
    /// Log time of the last readable message (ns).
    pub last_log_time_ns: Option<u64>,
}

impl ChannelInfo {
    /// The rosbag2 `offered_qos_profiles` YAML, if recorded.
    pub fn offered_qos_profiles(&self) -> Option<&str> {
        self.metadata
            .get("offered_qos_profiles")
            .map(String::as_str)
    }

    /// The RIHS01 `topic_type_hash`, if recorded.
    pub fn type_hash(&self) -> Option<&str> {
        self.metadata.get("topic_type_hash").map(String::as_str)
    }

    /// Whether [`BagMessage::decode_any`] can decode this topic's messages.
    pub fn is_known_type(&self) -> bool {
        self.message_encoding == "cdr" && AnyMessage::knows(&self.ros_type)
    }

    /// Mean message rate (Hz) between the first and last message; `None` below two messages.
    pub fn rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.first_log_time_ns?, self.last_log_time_ns?);
        (self.message_count >= 2 && last > first)
            .then(|| (self.message_count - 1) as f64 / ((last - first) as f64 * 1e-9))
    }
}

/// A Metadata record (e.g. the run's parameters, seed and scenario).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name.
    pub name: String,
    /// Its key/value pairs.
    pub entries: BTreeMap<String, String>,
}

/// One MCAP file of a bag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagFile {
    /// Its path.
    pub path: PathBuf,
    /// Its length in bytes.
    pub len: u64,
    /// Header profile (`ros2` for rosbag2 bags).
    pub profile: Option<String>,
    /// Header library string.
    pub library: Option<String>,
    /// Chunks whose records were read.
    pub good_chunks: usize,
    /// Whether the file was read to its end magic without damage.
    pub complete: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum UnitKind {
    Chunk,
    Message,
}

/// A readable piece of a file: a good chunk, or a message outside chunks.
#[derive(Clone, Debug)]
struct Unit {
    file: usize,
    offset: u64,
    len: u64,
    kind: UnitKind,
    /// The earliest and latest log time of its messages, ns.
    start: u64,
    end: u64,
    channels: Vec<usize>,
}

/// An opened bag.
#[derive(Debug)]
pub struct Bag {
    path: PathBuf,
    files: Vec<BagFile>,
    channels: Vec<ChannelInfo>,
    topics: Vec<Arc<str>>,
    types: Vec<Arc<str>>,
    encodings: Vec<Arc<str>>,
    file_channels: Vec<HashMap<u16, usize>>,
    units: Vec<Unit>,
    metadata: Vec<MetadataRecord>,
    damage: Vec<BagError>,
    rosbag2_version: Option<u64>,
}

/// Progress of an opening scan: called with (bytes done, bytes total).
pub type ProgressFn<'a> = &'a mut dyn FnMut(u64, u64);

impl Bag {
    /// Opens a bag and refuses it if any part is damaged (truncated, bad CRC, ...); the error
    /// says how many messages a recovering open would still read.
    pub fn open(path: impl AsRef<Path>) -> Result<Bag> {
        let mut bag = Self::open_with(path, &mut |_, _| {})?;
        if bag.damage.is_empty() {
            Ok(bag)
        } else {
            Err(bag.damage.remove(0))
        }
    }

    /// Opens a bag, reading whatever is readable; see [`Bag::damage`] for what was not.
    /// Fails only if no file of the bag is an MCAP file or the OS refuses to read it.
    pub fn open_recover(path: impl AsRef<Path>) -> Result<Bag> {
        Self::open_with(path, &mut |_, _| {})
    }

    /// [`Bag::open_recover`] with a progress callback.
    pub fn open_with(path: impl AsRef<Path>, progress: ProgressFn<'_>) -> Result<Bag> {
        let path = path.as_ref().to_owned();
        let meta = std::fs::metadata(&path).map_err(|e| BagError::io(&path, e))?;
        let (dir, is_dir) = if meta.is_dir() {
            (path.clone(), true)
        } else if path.file_name().is_some_and(|n| n == "metadata.yaml") {
            (path.parent().map(Path::to_owned).unwrap_or_default(), true)
        } else {
            (path.clone(), false)
        };
        let (files, rosbag2_version) = if is_dir {
            rosbag2::rosbag2_files(&dir)?
        } else {
            (vec![path.clone()], None)
        };
        let mut bag = Bag {
            path: if is_dir { dir } else { path },
            files: Vec::new(),
            channels: Vec::new(),
            topics: Vec::new(),
            types: Vec::new(),
            encodings: Vec::new(),
            file_channels: Vec::new(),
            units: Vec::new(),
            metadata: Vec::new(),
            damage: Vec::new(),
            rosbag2_version,
        };
        let total: u64 = files
            .iter()
            .map(|f| std::fs::metadata(f).map(|m| m.len()).unwrap_or(0))
            .sum();
        let mut done = 0;
        for f in &files {
            let len = bag.scan_file(f, done, total, progress)?;
            done += len;
        }
        // Readable counts are known only now.
        let readable = bag.message_count();
        for d in &mut bag.damage {
            match d {
                BagError::Truncated {
                    readable_messages, ..
                }
                | BagError::SummaryDamaged {
                    readable_messages, ..
                } => *readable_messages = readable,
                _ => {}
            }
        }
        Ok(bag)
    }

    /// The bag's path (file or directory).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The MCAP files read.
    pub fn files(&self) -> &[BagFile] {
        &self.files
    }

    /// The rosbag2 metadata version (directories only).
    pub fn rosbag2_version(&self) -> Option<u64> {
        self.rosbag2_version
    }

    /// All topics, in the order first seen.
    pub fn channels(&self) -> &[ChannelInfo] {
        &self.channels
    }

    /// The channel of a topic (the first, if the topic has several types).
    pub fn channel(&self, topic: &str) -> Option<(usize, &ChannelInfo)> {
        self.channels
            .iter()
            .enumerate()
            .find(|(_, c)| c.topic == topic)
    }

    /// All Metadata records, in file order.
    pub fn metadata(&self) -> &[MetadataRecord] {
        &self.metadata
    }

    /// The first Metadata record with this name.
    pub fn metadata_named(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|m| m.name == name)
            .map(|m| &m.entries)
    }

    /// Problems found while opening (empty for an intact bag).
    pub fn damage(&self) -> &[BagError] {
        &self.damage
    }

    /// `true` if every file was read to its end without damage.
    pub fn is_complete(&self) -> bool {
        self.damage.is_empty()
    }

    /// Readable messages.
    pub fn message_count(&self) -> u64 {
        self.channels.iter().map(|c| c.message_count).sum()
    }

    /// Earliest log time (ns).
    pub fn start_time_ns(&self) -> Option<u64> {
        self.channels
            .iter()
            .filter_map(|c| c.first_log_time_ns)
            .min()
    }

    /// Latest log time (ns).
    pub fn end_time_ns(&self) -> Option<u64> {
        self.channels
            .iter()
            .filter_map(|c| c.last_log_time_ns)
            .max()
    }

    /// Latest minus earliest log time (s); 0 for an empty bag.
    pub fn duration_s(&self) -> f64 {
        match (self.start_time_ns(), self.end_time_ns()) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// Every readable message, in log-time order (ties: file order).
    pub fn messages(&self) -> Messages<'_> {
        Messages::new(self, None)
    }

    /// The messages logged at or after `from_ns`, in log-time order: the units that end before
    /// it are not read at all (a seek costs one unit's read, whatever the bag's length).
    pub fn messages_from(&self, from_ns: u64) -> Messages<'_> {
        Messages::new(self, None).starting_at(from_ns)
    }

    /// The messages of these topics, in log-time order. Unknown topics are an error.
    pub fn messages_on(&self, topics: &[&str]) -> Result<Messages<'_>> {
        let mut wanted = vec![false; self.channels.len()];
        for t in topics {
            let mut found = false;
            for (i, c) in self.channels.iter().enumerate() {
                if c.topic == *t {
                    wanted[i] = true;
                    found = true;
                }
            }
            if !found {
                return Err(BagError::NoSuchTopic((*t).to_owned()));
            }
        }
        Ok(Messages::new(self, Some(wanted)))
    }

    /// Every message of one topic decoded as `T`, with its log time.
    pub fn read_topic<T: RosMessage>(&self, topic: &str) -> Result<Vec<(u64, T)>> {
        let mut out = Vec::new();
        for m in self.messages_on(&[topic])? {
            let m = m?;
            out.push((m.log_time_ns, m.decode::<T>()?));
        }
        Ok(out)
    }
}
