//! Writing a bare `.mcap` that `ros2 bag`, Foxglove and rosbags read (docs/notes/mcap-rosbag2.md,
//! "What the file must hold").
//!
//! Crash safety: messages go into chunks of at most [`WriterOptions::chunk_size`] uncompressed
//! bytes (256 KiB by default) spanning at most [`WriterOptions::max_chunk_span_ns`] of log time
//! (1 s by default). A finished chunk is complete on disk (the MCAP writer seeks back to write its
//! header, which flushes the buffer), so a recorder killed without [`BagWriter::finish`] loses
//! only the chunk it was filling; [`crate::reader::Bag::open_recover`] reads the rest.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use msgs::RosMessage;

use crate::error::{BagError, Result};

/// Channel handle returned by [`BagWriter::add_channel`].
pub type ChannelId = u16;

/// Chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    /// zstd (the MCAP and rosbag2 default).
    Zstd,
    /// lz4 (faster, larger).
    Lz4,
    /// No compression.
    None,
}

/// Writer settings.
#[derive(Clone, Debug)]
pub struct WriterOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// A chunk is closed once it holds this many uncompressed bytes.
    pub chunk_size: u64,
    /// A chunk is closed before a message whose log time is this much later than the chunk's
    /// first message, so a slow topic still reaches the disk regularly.
    pub max_chunk_span_ns: u64,
    /// Library string of the MCAP header.
    pub library: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Compression::Zstd,
            chunk_size: 256 * 1024,
            max_chunk_span_ns: 1_000_000_000,
            library: library_string(),
        }
    }
}

/// The MCAP header's library string: names rodr and the MCAP crate underneath.
pub fn library_string() -> String {
    format!(
        "rodr-bags/{} ({})",
        env!("CARGO_PKG_VERSION"),
        mcap::LIBRARY_IDENTIFIER
    )
}

/// Checks a ROS 2 type name `pkg/msg/Type`; returns (pkg, Type).
pub fn split_ros_type(ros_type: &str) -> Result<(&str, &str)> {
    let mut parts = ros_type.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(pkg), Some("msg"), Some(name), None) if !pkg.is_empty() && !name.is_empty() => {
            Ok((pkg, name))
        }
        _ => Err(BagError::BadTypeName(ros_type.to_owned())),
    }
}

#[derive(Debug)]
struct ChannelEntry {
    topic: String,
    sequence: u32,
}

/// Bytes a message adds to a chunk's uncompressed records: opcode + length + channel id +
/// sequence + log time + publish time + data.
fn message_record_len(data_len: usize) -> u64 {
    1 + 8 + 2 + 4 + 8 + 8 + data_len as u64
}

/// What [`BagWriter::finish`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteSummary {
    /// Messages written.
    pub messages: u64,
    /// Chunks written.
    pub chunks: u32,
    /// Earliest and latest log time, if any message was written.
    pub time_range_ns: Option<(u64, u64)>,
}

/// Writes a ROS 2 MCAP bag (profile `ros2`; schemas `pkg/msg/Type` in `ros2msg`; channels in
/// `cdr` with `offered_qos_profiles` and, where known, `topic_type_hash`).
///
/// Call [`BagWriter::finish`] to write the summary and see any error. A writer dropped without
/// it still finishes the file (errors ignored); a killed process leaves every completed chunk
/// readable. A long-running recorder should call [`BagWriter::flush`] every second or so when
/// topics go quiet, since chunks are otherwise closed only by the next message.
pub struct BagWriter<W: Write + Seek = BufWriter<File>> {
    inner: Option<mcap::Writer<W>>,
    path: PathBuf,
    options: WriterOptions,
    channels: BTreeMap<ChannelId, ChannelEntry>,
    schemas: BTreeMap<String, u16>,
    chunk_bytes: u64,
    chunk_first_log_time: Option<u64>,
    messages: u64,
}

impl<W: Write + Seek> std::fmt::Debug for BagWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("path", &self.path)
            .field("options", &self.options)
            .field("channels", &self.channels)
            .field("messages", &self.messages)
            .finish_non_exhaustive()
    }
}

impl BagWriter<BufWriter<File>> {
    /// Creates (or truncates) `path` with default options.
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        Self::create_with(path, WriterOptions::default())
    }

    /// Creates (or truncates) `path`.
    pub fn create_with(path: impl AsRef<Path>, options: WriterOptions) -> Result<Self> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|e| BagError::io(path, e))?;
        Self::new(BufWriter::with_capacity(64 * 1024, file), path, options)
    }

    /// Creates `path`, refusing one that exists ([`BagError::OutputExists`]): a recording never
    /// replaces another.
    pub fn create_new_with(path: impl AsRef<Path>, options: WriterOptions) -> Result<Self> {
        let path = path.as_ref();
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::AlreadyExists => BagError::OutputExists(path.to_path_buf()),
                _ => BagError::io(path, e),
            })?;
        Self::new(BufWriter::with_capacity(64 * 1024, file), path, options)
    }
}

impl<W: Write + Seek> BagWriter<W> {
    /// A writer on any seekable stream; `name` labels errors.
    pub fn new(stream: W, name: impl Into<PathBuf>, options: WriterOptions) -> Result<Self> {
        let path = name.into();
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let inner = mcap::WriteOptions::new()
            .profile("ros2")
            .library(options.library.clone())
            .compression(compression)
            // Chunks are closed here (size and time span), not by the MCAP writer.
            .chunk_size(None)
            // One thread: the recorder shares the machine with the control loop.
            .compression_threads(0)
            .create(stream)
            .map_err(|source| BagError::Write {
                path: path.clone(),
                source,
            })?;
        Ok(BagWriter {
            inner: Some(inner),
            path,
            options,
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            chunk_bytes: 0,
            chunk_first_log_time: None,
            messages: 0,
        })
    }

    fn mcap(&mut self) -> Result<&mut mcap::Writer<W>> {
        match self.inner.as_mut() {
            Some(w) => Ok(w),
            None => Err(BagError::Write {
                path: self.path.clone(),
                source: mcap::McapError::AttemptedWriteAfterFailure,
            }),
        }
    }

    fn wrap(&self, source: mcap::McapError) -> BagError {
        BagError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// Adds a topic. `definition` is the full `ros2msg` text; empty means "msgs' definition of
    /// `ros_type`". `offered_qos_yaml` is the rosbag2 `offered_qos_profiles` string (see
    /// [`crate::qos`]). Adding the same topic and type twice returns the same id.
    pub fn add_channel(
        &mut self,
        topic: &str,
        ros_type: &str,
        definition: &str,
        offered_qos_yaml: &str,
    ) -> Result<ChannelId> {
        split_ros_type(ros_type)?;
        let definition = if definition.is_empty() {
            msgs::definition_for(ros_type)
                .ok_or_else(|| BagError::NoDefinition(ros_type.to_owned()))?
        } else {
            definition
        };
        let schema_id = match self.schemas.get(ros_type) {
            Some(&id) => id,
            None => {
                let w = self.mcap()?;
                let id = w
                    .add_schema(ros_type, "ros2msg", definition.as_bytes())
                    .map_err(|e| self.wrap(e))?;
                self.schemas.insert(ros_type.to_owned(), id);
                self.chunk_bytes += 9 + 2 + 4 + 4 + 4 + (ros_type.len() + definition.len()) as u64;
                id
            }
        };
        let mut metadata = BTreeMap::new();
        metadata.insert(
            "offered_qos_profiles".to_owned(),
            offered_qos_yaml.to_owned(),
        );
        if let Some(hash) = msgs::type_hash_for(ros_type) {
            metadata.insert("topic_type_hash".to_owned(), hash.to_owned());
        }
        let w = self.mcap()?;
        let id = w
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(|e| self.wrap(e))?;
        if !self.channels.contains_key(&id) {
            self.chunk_bytes += 64 + (topic.len() + offered_qos_yaml.len()) as u64;
            self.channels.insert(
                id,
                ChannelEntry {
                    topic: topic.to_owned(),
                    sequence: 0,
                },
            );
        }
        Ok(id)
    }

    /// [`Self::add_channel`] for a type msgs knows.
    pub fn add_channel_for<T: RosMessage>(
        &mut self,
        topic: &str,
        offered_qos_yaml: &str,
    ) -> Result<ChannelId> {
        self.add_channel(topic, T::ROS_TYPE, T::DEFINITION, offered_qos_yaml)
    }

    /// Writes already-serialized CDR bytes (with their 4-byte encapsulation header) as received,
    /// without re-encoding. Times are nanoseconds since the epoch (or since the start of a
    /// simulation); `log_time` is the receive time, `publish_time` the send time.
    pub fn write_raw(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        let Some(entry) = self.channels.get_mut(&channel) else {
            return Err(BagError::UnknownChannel(channel));
        };
        if cdr.len() < 4 {
            return Err(BagError::NotCdrBytes {
                topic: entry.topic.clone(),
                len: cdr.len(),
            });
        }
        let sequence = entry.sequence;
        entry.sequence = entry.sequence.wrapping_add(1);

        let record_len = message_record_len(cdr.len());
        let too_big =
            self.chunk_bytes > 0 && self.chunk_bytes + record_len > self.options.chunk_size;
        let too_long = self.chunk_first_log_time.is_some_and(|first| {
            log_time_ns.saturating_sub(first) > self.options.max_chunk_span_ns
        });
        if too_big || too_long {
            self.flush()?;
        }
        let header = MessageHeader {
            channel_id: channel,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let w = self.mcap()?;
        w.write_to_known_channel(&header, cdr)
            .map_err(|e| self.wrap(e))?;
        self.chunk_bytes += record_len;
        self.chunk_first_log_time.get_or_insert(log_time_ns);
        self.messages += 1;
        Ok(())
    }

    /// Serializes `msg` (msgs' CDR) and writes it.
    pub fn write<T: RosMessage>(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<()> {
        let cdr = msgs::to_cdr(msg).map_err(|e| BagError::Encode {
            ros_type: T::ROS_TYPE.to_owned(),
            reason: e.to_string(),
        })?;
        self.write_raw(channel, log_time_ns, publish_time_ns, &cdr)
    }

    /// Writes a Metadata record (e.g. the run's parameters, seed, scenario). Readers that do not
    /// know the name ignore it. Closes the current chunk.
    pub fn add_metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<()> {
        let record = mcap::records::Metadata {
            name: name.to_owned(),
            metadata: entries,
        };
        let w = self.mcap()?;
        w.write_metadata(&record).map_err(|e| self.wrap(e))?;
        self.chunk_bytes = 0;
        self.chunk_first_log_time = None;
        Ok(())
    }

    /// Closes the current chunk and flushes it to the stream, so everything written so far
    /// survives a kill.
    pub fn flush(&mut self) -> Result<()> {
        let w = self.mcap()?;
        w.flush().map_err(|e| self.wrap(e))?;
        self.chunk_bytes = 0;
        self.chunk_first_log_time = None;
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    /// Writes the last chunk, the summary (schemas, channels, statistics, chunk and metadata
    /// indexes) and the footer, and flushes the stream.
    pub fn finish(mut self) -> Result<WriteSummary> {
        let mut w = match self.inner.take() {
            Some(w) => w,
            None => return Err(self.wrap(mcap::McapError::AttemptedWriteAfterFailure)),
        };
        let summary = w.finish().map_err(|e| self.wrap(e))?;
        let mut stream = w.into_inner();
        stream
            .flush()
            .map_err(|e| BagError::io(self.path.clone(), e))?;
        let stats = summary.stats.unwrap_or_default();
        Ok(WriteSummary {
            messages: stats.message_count,
            chunks: stats.chunk_count,
            time_range_ns: (stats.message_count > 0)
                .then_some((stats.message_start_time, stats.message_end_time)),
        })
    }
}

/// A Metadata record map from `(key, value)` pairs.
pub fn metadata_map<K: Into<String>, V: Into<String>>(
    pairs: impl IntoIterator<Item = (K, V)>,
) -> BTreeMap<String, String> {
    pairs
        .into_iter()
        .map(|(k, v)| (k.into(), v.into()))
        .collect()
}
