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

use std::cmp::{Ordering, Reverse};
use std::collections::{BTreeMap, BinaryHeap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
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

/// One message read from a bag: raw CDR bytes plus where and when.
#[derive(Clone, Debug, PartialEq)]
pub struct BagMessage {
    /// Index of the channel in [`Bag::channels`].
    pub channel: usize,
    /// Topic name.
    pub topic: Arc<str>,
    /// ROS type name.
    pub ros_type: Arc<str>,
    /// Receive time (ns).
    pub log_time_ns: u64,
    /// Send time (ns).
    pub publish_time_ns: u64,
    /// MCAP sequence number.
    pub sequence: u32,
    /// The channel's message encoding (`cdr` for rosbag2 bags).
    pub message_encoding: Arc<str>,
    /// The serialized message (CDR with its encapsulation header, for `cdr` channels).
    pub data: Vec<u8>,
}

/// `true` if two type names denote the same type (`pkg/msg/T` and the ROS 1 style `pkg/T`).
fn same_type(a: &str, b: &str) -> bool {
    fn norm(t: &str) -> (&str, &str) {
        match t.split_once('/') {
            Some((pkg, rest)) => (pkg, rest.strip_prefix("msg/").unwrap_or(rest)),
            None => ("", t),
        }
    }
    norm(a) == norm(b)
}

impl BagMessage {
    /// Decodes the message as `T`; the channel's type must be `T`'s.
    pub fn decode<T: RosMessage>(&self) -> Result<T> {
        if &*self.message_encoding != "cdr" {
            return Err(BagError::NotCdr {
                topic: self.topic.to_string(),
                encoding: self.message_encoding.to_string(),
            });
        }
        if !same_type(&self.ros_type, T::ROS_TYPE) {
            return Err(BagError::TypeMismatch {
                topic: self.topic.to_string(),
                expected: T::ROS_TYPE.to_owned(),
                actual: self.ros_type.to_string(),
            });
        }
        msgs::from_cdr::<T>(&self.data).map_err(|e| BagError::Decode {
            topic: self.topic.to_string(),
            ros_type: self.ros_type.to_string(),
            log_time_ns: self.log_time_ns,
            reason: e.to_string(),
        })
    }

    /// Decodes the message as whichever type its channel carries.
    pub fn decode_any(&self) -> Result<AnyMessage> {
        let t: &str = &self.ros_type;
        if same_type(t, msgs::JointState::ROS_TYPE) {
            self.decode().map(AnyMessage::JointState)
        } else if same_type(t, msgs::Float64MultiArray::ROS_TYPE) {
            self.decode().map(AnyMessage::Float64MultiArray)
        } else if same_type(t, msgs::Clock::ROS_TYPE) {
            self.decode().map(AnyMessage::Clock)
        } else if same_type(t, msgs::ParameterEvent::ROS_TYPE) {
            self.decode().map(AnyMessage::ParameterEvent)
        } else if same_type(t, msgs::Log::ROS_TYPE) {
            self.decode().map(AnyMessage::Log)
        } else if same_type(t, msgs::PointStamped::ROS_TYPE) {
            self.decode().map(AnyMessage::PointStamped)
        } else {
            Err(BagError::UnknownType {
                topic: self.topic.to_string(),
                ros_type: t.to_owned(),
            })
        }
    }
}

/// A decoded message of any type the reader knows.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyMessage {
    /// `sensor_msgs/msg/JointState`.
    JointState(msgs::JointState),
    /// `std_msgs/msg/Float64MultiArray`.
    Float64MultiArray(msgs::Float64MultiArray),
    /// `rosgraph_msgs/msg/Clock`.
    Clock(msgs::Clock),
    /// `rcl_interfaces/msg/ParameterEvent`.
    ParameterEvent(msgs::ParameterEvent),
    /// `rcl_interfaces/msg/Log`.
    Log(msgs::Log),
    /// `geometry_msgs/msg/PointStamped`.
    PointStamped(msgs::PointStamped),
}

impl AnyMessage {
    /// Whether [`BagMessage::decode_any`] decodes `ros_type`.
    pub fn knows(ros_type: &str) -> bool {
        [
            msgs::JointState::ROS_TYPE,
            msgs::Float64MultiArray::ROS_TYPE,
            msgs::Clock::ROS_TYPE,
            msgs::ParameterEvent::ROS_TYPE,
            msgs::Log::ROS_TYPE,
            msgs::PointStamped::ROS_TYPE,
        ]
        .iter()
        .any(|t| same_type(t, ros_type))
    }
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
    start: u64,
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

/// The per-file state of the opening scan.
#[derive(Default)]
struct FileScan {
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    channels: HashMap<u16, usize>,
    undefined: BTreeMap<u16, u64>,
}

/// Calls `f` for every record inside a chunk. `chunk_record` is the whole chunk record
/// (opcode, length, body). The chunk's CRC is checked before the first record is passed on.
fn for_each_chunk_record(
    chunk_record: &[u8],
    mut f: impl FnMut(u8, &[u8]) -> std::result::Result<(), McapError>,
) -> std::result::Result<(), McapError> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(MAX_CHUNK_BYTES),
    );
    let mut buf = chunk_record;
    loop {
        match reader.next_event() {
            None => return Ok(()),
            Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                let n = need.min(buf.len());
                reader.insert(n).copy_from_slice(&buf[..n]);
                reader.notify_read(n);
                buf = &buf[n..];
            }
            // A chunk holds schemas, channels and messages, never another chunk.
            Some(Ok(LinearReadEvent::Record { opcode, .. })) if opcode == op::CHUNK => {
                return Err(McapError::UnexpectedEoc)
            }
            Some(Ok(LinearReadEvent::Record { opcode, data })) => f(opcode, data)?,
            Some(Err(e)) => return Err(e),
        }
    }
}

fn parse_message(
    body: &[u8],
) -> std::result::Result<(mcap::records::MessageHeader, &[u8]), McapError> {
    match mcap::parse_record(op::MESSAGE, body)? {
        Record::Message { header, data } => {
            let len = data.len();
            Ok((header, &body[body.len() - len..]))
        }
        _ => Err(McapError::BadIndex),
    }
}

/// A rosbag2 directory's list of files (`metadata.yaml`), with its version.
fn rosbag2_files(dir: &Path) -> Result<(Vec<PathBuf>, Option<u64>)> {
    let meta = dir.join("metadata.yaml");
    if meta.is_file() {
        let text = std::fs::read_to_string(&meta).map_err(|e| BagError::io(&meta, e))?;
        let bad = |reason: String| BagError::BadRosbag2Metadata {
            path: meta.clone(),
            reason,
        };
        let v: serde_yaml::Value =
            serde_yaml::from_str(&text).map_err(|e| bad(format!("not YAML: {e}")))?;
        let info = v
            .get("rosbag2_bagfile_information")
            .ok_or_else(|| bad("no rosbag2_bagfile_information".to_owned()))?;
        let version = info.get("version").and_then(serde_yaml::Value::as_u64);
        if let Some(storage) = info
            .get("storage_identifier")
            .and_then(serde_yaml::Value::as_str)
        {
            if storage != "mcap" {
                return Err(bad(format!(
                    "storage `{storage}`: only MCAP storage is supported"
                )));
            }
        }
        if let Some(mode) = info
            .get("compression_mode")
            .and_then(serde_yaml::Value::as_str)
        {
            if mode.eq_ignore_ascii_case("file") {
                return Err(bad(
                    "file-compressed bags are not supported (decompress the files first)"
                        .to_owned(),
                ));
            }
        }
        let files: Vec<PathBuf> = info
            .get("relative_file_paths")
            .and_then(serde_yaml::Value::as_sequence)
            .ok_or_else(|| bad("no relative_file_paths".to_owned()))?
            .iter()
            .filter_map(serde_yaml::Value::as_str)
            .map(|p| dir.join(p))
            .collect();
        if files.is_empty() {
            return Err(bad("relative_file_paths is empty".to_owned()));
        }
        return Ok((files, version));
    }
    // No metadata.yaml: take the directory's .mcap files in name order.
    let mut files = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| BagError::io(dir, e))?;
    for e in entries {
        let e = e.map_err(|e| BagError::io(dir, e))?;
        let p = e.path();
        if p.extension().is_some_and(|x| x == "mcap") && p.is_file() {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(BagError::NotABag {
            path: dir.to_owned(),
            reason: "no metadata.yaml and no .mcap files".to_owned(),
        });
    }
    Ok((files, None))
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
            rosbag2_files(&dir)?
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

    fn channel_index(
        &mut self,
        topic: &str,
        ros_type: &str,
        schema: (&str, &[u8]),
        chan: &mcap::records::Channel,
    ) -> usize {
        if let Some(i) = self.channels.iter().position(|c| {
            c.topic == topic
                && c.ros_type == ros_type
                && c.message_encoding == chan.message_encoding
        }) {
            return i;
        }
        self.channels.push(ChannelInfo {
            topic: topic.to_owned(),
            ros_type: ros_type.to_owned(),
            schema_encoding: schema.0.to_owned(),
            definition: String::from_utf8_lossy(schema.1).into_owned(),
            message_encoding: chan.message_encoding.clone(),
            metadata: chan.metadata.clone(),
            message_count: 0,
            first_log_time_ns: None,
            last_log_time_ns: None,
        });
        self.topics.push(Arc::from(topic));
        self.types.push(Arc::from(ros_type));
        self.encodings
            .push(Arc::from(chan.message_encoding.as_str()));
        self.channels.len() - 1
    }

    /// Handles one schema, channel or message record (top level or inside a chunk). Message
    /// records are returned as (global channel, log time) instead of being counted.
    fn take_record(
        &mut self,
        scan: &mut FileScan,
        opcode: u8,
        body: &[u8],
    ) -> std::result::Result<Option<(usize, u64)>, McapError> {
        match opcode {
            op::SCHEMA => {
                if let Record::Schema { header, data } = mcap::parse_record(opcode, body)? {
                    scan.schemas
                        .insert(header.id, (header.name, header.encoding, data.into_owned()));
                }
            }
            op::CHANNEL => {
                if let Record::Channel(chan) = mcap::parse_record(opcode, body)? {
                    let (name, enc, data) = match scan.schemas.get(&chan.schema_id) {
                        Some((n, e, d)) => (n.clone(), e.clone(), d.clone()),
                        None => (String::new(), String::new(), Vec::new()),
                    };
                    let idx = self.channel_index(&chan.topic, &name, (&enc, &data), &chan);
                    scan.channels.insert(chan.id, idx);
                }
            }
            op::MESSAGE => {
                let (header, _) = parse_message(body)?;
                match scan.channels.get(&header.channel_id) {
                    Some(&c) => return Ok(Some((c, header.log_time))),
                    None => *scan.undefined.entry(header.channel_id).or_insert(0) += 1,
                }
            }
            _ => {}
        }
        Ok(None)
    }

    /// Adds a unit's messages to the channel statistics and records the unit.
    fn commit_unit(
        &mut self,
        file: usize,
        offset: u64,
        len: u64,
        kind: UnitKind,
        msgs: &[(usize, u64)],
    ) {
        if msgs.is_empty() {
            return;
        }
        let mut start = u64::MAX;
        let mut channels = Vec::new();
        for &(c, t) in msgs {
            start = start.min(t);
            let ch = &mut self.channels[c];
            ch.message_count += 1;
            ch.first_log_time_ns = Some(ch.first_log_time_ns.map_or(t, |f| f.min(t)));
            ch.last_log_time_ns = Some(ch.last_log_time_ns.map_or(t, |l| l.max(t)));
            if !channels.contains(&c) {
                channels.push(c);
            }
        }
        channels.sort_unstable();
        self.units.push(Unit {
            file,
            offset,
            len,
            kind,
            start,
            channels,
        });
    }

    /// Scans one file; returns its length. Damage goes to `self.damage`.
    fn scan_file(
        &mut self,
        path: &Path,
        done_before: u64,
        total: u64,
        progress: ProgressFn<'_>,
    ) -> Result<u64> {
        let file_idx = self.files.len();
        let file = File::open(path).map_err(|e| BagError::io(path, e))?;
        let file_len = file.metadata().map_err(|e| BagError::io(path, e))?.len();
        let mut rd = BufReader::with_capacity(256 * 1024, file);

        // The magic decides "not MCAP" versus "truncated".
        let mut magic = [0u8; 8];
        let mut got = 0;
        while got < magic.len() {
            match rd.read(&mut magic[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(BagError::io(path, e)),
            }
        }
        let head = &magic[..got];
        if got == 0 {
            return Err(BagError::NotMcap {
                path: path.to_owned(),
                reason: "the file is empty".to_owned(),
            });
        }
        if head != &mcap::MAGIC[..got] {
            let reason = if head.starts_with(b"SQLite f") {
                "it is a SQLite file: only rosbag2's MCAP storage is supported".to_owned()
            } else {
                format!("it starts with {head:02x?}, not the MCAP magic 89 4d 43 41 50 30 0d 0a")
            };
            return Err(BagError::NotMcap {
                path: path.to_owned(),
                reason,
            });
        }
        self.files.push(BagFile {
            path: path.to_owned(),
            len: file_len,
            profile: None,
            library: None,
            good_chunks: 0,
            complete: false,
        });
        self.file_channels.push(HashMap::new());
        if got < magic.len() {
            self.damage.push(BagError::Truncated {
                path: path.to_owned(),
                offset: got as u64,
                file_len,
                detail: "the file ends inside the magic bytes".to_owned(),
                readable_messages: 0,
            });
            return Ok(file_len);
        }

        // The data section CRC covers the magic: let the reader read it again.
        rd.seek(SeekFrom::Start(0))
            .map_err(|e| BagError::io(path, e))?;
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_record_length_limit(usize::try_from(file_len).unwrap_or(usize::MAX)),
        );
        let mut scan = FileScan::default();
        let mut pos: u64 = 8;
        let mut chunk_no = 0usize;
        let mut in_summary = false;
        let mut unit_msgs: Vec<(usize, u64)> = Vec::new();
        let mut chunk_buf: Vec<u8> = Vec::new();
        let mut last_report = 0u64;
        let mut read_count = 0u64;
        let mut summary_count: Option<u64> = None;
        loop {
            let ev = match reader.next_event() {
                None => break,
                Some(ev) => ev,
            };
            let (opcode, data) = match ev {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let buf = reader.insert(n);
                    let read = loop {
                        match rd.read(buf) {
                            Ok(r) => break r,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                            Err(e) => return Err(BagError::io(path, e)),
                        }
                    };
                    reader.notify_read(read);
                    continue;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
                Err(e) => {
                    let d = match e {
                        McapError::BadDataCrc { saved, calculated } => BagError::BadDataCrc {
                            path: path.to_owned(),
                            saved,
                            calculated,
                        },
                        e if in_summary => BagError::SummaryDamaged {
                            path: path.to_owned(),
                            offset: pos,
                            detail: e.to_string(),
                            readable_messages: 0,
                        },
                        e => BagError::Truncated {
                            path: path.to_owned(),
                            offset: pos,
                            file_len,
                            detail: match e {
                                McapError::UnexpectedEof => {
                                    "the file ends inside a record".to_owned()
                                }
                                McapError::RecordTooLarge { opcode, len } => format!(
                                    "{} record claims {len} bytes, more than the file holds",
                                    record_name(opcode)
                                ),
                                e => e.to_string(),
                            },
                            readable_messages: 0,
                        },
                    };
                    self.damage.push(d);
                    break;
                }
            };
            let offset = pos;
            let rec_len = 9 + data.len() as u64;
            pos += rec_len;
            if pos - last_report > (4 << 20) {
                last_report = pos;
                progress(done_before + pos, total);
            }
            match opcode {
                op::HEADER => {
                    if let Ok(Record::Header(h)) = mcap::parse_record(opcode, data) {
                        let f = &mut self.files[file_idx];
                        f.profile = Some(h.profile);
                        f.library = Some(h.library);
                    }
                }
                op::DATA_END => in_summary = true,
                op::STATISTICS if in_summary => {
                    if let Ok(Record::Statistics(st)) = mcap::parse_record(opcode, data) {
                        summary_count = Some(st.message_count);
                    }
                }
                _ if in_summary => {}
                op::CHUNK => {
                    let chunk = chunk_no;
                    chunk_no += 1;
                    chunk_buf.clear();
                    chunk_buf.push(op::CHUNK);
                    chunk_buf.extend_from_slice(&(data.len() as u64).to_le_bytes());
                    chunk_buf.extend_from_slice(data);
                    unit_msgs.clear();
                    let result = for_each_chunk_record(&chunk_buf, |opc, body| {
                        if let Some(m) = self.take_record(&mut scan, opc, body)? {
                            unit_msgs.push(m);
                        }
                        Ok(())
                    });
                    match result {
                        Ok(()) => {
                            self.files[file_idx].good_chunks += 1;
                            read_count += unit_msgs.len() as u64;
                            let msgs = std::mem::take(&mut unit_msgs);
                            self.commit_unit(file_idx, offset, rec_len, UnitKind::Chunk, &msgs);
                            unit_msgs = msgs;
                        }
                        Err(McapError::BadChunkCrc { saved, calculated }) => {
                            self.damage.push(BagError::BadChunkCrc {
                                path: path.to_owned(),
                                chunk,
                                offset,
                                saved,
                                calculated,
                            })
                        }
                        Err(e) => self.damage.push(BagError::BadChunk {
                            path: path.to_owned(),
                            chunk,
                            offset,
                            detail: e.to_string(),
                        }),
                    }
                }
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    match self.take_record(&mut scan, opcode, data) {
                        Ok(Some(m)) => {
                            read_count += 1;
                            self.commit_unit(file_idx, offset, rec_len, UnitKind::Message, &[m])
                        }
                        Ok(None) => {}
                        Err(e) => self.damage.push(BagError::Truncated {
                            path: path.to_owned(),
                            offset,
                            file_len,
                            detail: format!("bad {} record: {e}", record_name(opcode)),
                            readable_messages: 0,
                        }),
                    }
                }
                op::METADATA => match mcap::parse_record(opcode, data) {
                    Ok(Record::Metadata(m)) => self.metadata.push(MetadataRecord {
                        name: m.name,
                        entries: m.metadata,
                    }),
                    _ => self.damage.push(BagError::Truncated {
                        path: path.to_owned(),
                        offset,
                        file_len,
                        detail: "bad metadata record".to_owned(),
                        readable_messages: 0,
                    }),
                },
                _ => {}
            }
        }
        progress(done_before + file_len, total);
        let complete = !self
            .damage
            .iter()
            .any(|d| error_path(d).is_some_and(|p| p == path));
        self.files[file_idx].complete = complete;
        let undefined: u64 = scan.undefined.values().sum();
        if let Some(summary) = summary_count {
            if complete && summary != read_count + undefined {
                self.damage.push(BagError::CountMismatch {
                    path: path.to_owned(),
                    summary,
                    read: read_count + undefined,
                });
            }
        }
        for (channel, count) in std::mem::take(&mut scan.undefined) {
            self.damage.push(BagError::UndefinedChannel {
                path: path.to_owned(),
                channel,
                count,
            });
        }
        self.file_channels[file_idx] = scan.channels;
        Ok(file_len)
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

/// Name of an MCAP record type, for messages.
fn record_name(opcode: u8) -> String {
    match opcode {
        op::HEADER => "header".into(),
        op::FOOTER => "footer".into(),
        op::SCHEMA => "schema".into(),
        op::CHANNEL => "channel".into(),
        op::MESSAGE => "message".into(),
        op::CHUNK => "chunk".into(),
        op::MESSAGE_INDEX => "message index".into(),
        op::CHUNK_INDEX => "chunk index".into(),
        op::ATTACHMENT => "attachment".into(),
        op::METADATA => "metadata".into(),
        op::STATISTICS => "statistics".into(),
        op => format!("0x{op:02x}"),
    }
}

fn error_path(e: &BagError) -> Option<&Path> {
    match e {
        BagError::Truncated { path, .. }
        | BagError::SummaryDamaged { path, .. }
        | BagError::BadChunkCrc { path, .. }
        | BagError::BadChunk { path, .. }
        | BagError::BadDataCrc { path, .. }
        | BagError::UndefinedChannel { path, .. }
        | BagError::CountMismatch { path, .. } => Some(path),
        _ => None,
    }
}

struct Pending {
    key: (u64, u64),
    msg: BagMessage,
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key.cmp(&other.key)
    }
}

/// Iterator over a bag's messages in log-time order (see [`Bag::messages`]).
pub struct Messages<'a> {
    bag: &'a Bag,
    order: Vec<usize>,
    next: usize,
    heap: BinaryHeap<Reverse<Pending>>,
    files: Vec<Option<File>>,
    wanted: Option<Vec<bool>>,
    seq: u64,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Messages<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Messages")
            .field("bag", &self.bag.path)
            .field("units_left", &(self.order.len() - self.next))
            .field("pending", &self.heap.len())
            .finish()
    }
}

impl<'a> Messages<'a> {
    fn new(bag: &'a Bag, wanted: Option<Vec<bool>>) -> Self {
        let mut order: Vec<usize> = (0..bag.units.len())
            .filter(|&u| match &wanted {
                None => true,
                Some(w) => bag.units[u].channels.iter().any(|&c| w[c]),
            })
            .collect();
        // Stable: ties keep file order.
        order.sort_by_key(|&u| bag.units[u].start);
        Messages {
            bag,
            order,
            next: 0,
            heap: BinaryHeap::new(),
            files: (0..bag.files.len()).map(|_| None).collect(),
            wanted,
            seq: 0,
            buf: Vec::new(),
        }
    }

    fn load(&mut self, unit: usize) -> Result<()> {
        let u = &self.bag.units[unit];
        let path = &self.bag.files[u.file].path;
        if self.files[u.file].is_none() {
            self.files[u.file] = Some(File::open(path).map_err(|e| BagError::io(path, e))?);
        }
        let Some(f) = self.files[u.file].as_mut() else {
            return Ok(());
        };
        let len =
            usize::try_from(u.len).map_err(|_| BagError::MissingData("chunk too large".into()))?;
        self.buf.resize(len, 0);
        f.seek(SeekFrom::Start(u.offset))
            .and_then(|_| f.read_exact(&mut self.buf))
            .map_err(|e| BagError::io(path, e))?;
        let channels = &self.bag.file_channels[u.file];
        let wanted = self.wanted.as_deref();
        let bag = self.bag;
        let heap = &mut self.heap;
        let seq = &mut self.seq;
        let mut push = |body: &[u8]| -> std::result::Result<(), McapError> {
            let (header, data) = parse_message(body)?;
            let Some(&c) = channels.get(&header.channel_id) else {
                return Ok(());
            };
            if wanted.is_some_and(|w| !w[c]) {
                return Ok(());
            }
            *seq += 1;
            heap.push(Reverse(Pending {
                key: (header.log_time, *seq),
                msg: BagMessage {
                    channel: c,
                    topic: bag.topics[c].clone(),
                    ros_type: bag.types[c].clone(),
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    sequence: header.sequence,
                    message_encoding: bag.encodings[c].clone(),
                    data: data.to_vec(),
                },
            }));
            Ok(())
        };
        let result = match u.kind {
            UnitKind::Chunk => for_each_chunk_record(&self.buf, |opc, body| {
                if opc == op::MESSAGE {
                    push(body)
                } else {
                    Ok(())
                }
            }),
            UnitKind::Message => push(self.buf.get(9..).unwrap_or_default()),
        };
        result.map_err(|e| BagError::BadChunk {
            path: path.clone(),
            chunk: unit,
            offset: u.offset,
            detail: format!("changed since the bag was opened: {e}"),
        })
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<BagMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(Reverse(top)) = self.heap.peek() {
                let ready = match self.order.get(self.next) {
                    None => true,
                    Some(&u) => top.key.0 < self.bag.units[u].start,
                };
                if ready {
                    return self.heap.pop().map(|Reverse(p)| Ok(p.msg));
                }
            }
            let &unit = self.order.get(self.next)?;
            self.next += 1;
            if let Err(e) = self.load(unit) {
                return Some(Err(e));
            }
        }
    }
}
