//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong writing, reading, exporting or plotting a bag.
///
/// The reader's damage reports ([`crate::reader::Bag::damage`]) are values of this type too, so
/// a strict open ([`crate::reader::Bag::open`]) returns exactly the problem a tolerant open
/// ([`crate::reader::Bag::open_recover`]) reports and reads past.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The operating system refused a read, write or open.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{}: not an MCAP file ({reason})", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// A directory that holds neither a rosbag2 `metadata.yaml` nor `.mcap` files.
    #[error("{}: not a bag: {reason}", path.display())]
    NotABag {
        /// The directory.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A rosbag2 `metadata.yaml` that cannot be used.
    #[error("{}: bad rosbag2 metadata: {reason}", path.display())]
    BadRosbag2Metadata {
        /// The metadata file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file ends (or its record framing breaks) before the end of the MCAP data: the
    /// recorder was killed, the disk filled, or the copy was cut short.
    #[error(
        "{}: truncated or damaged at byte {offset} of {file_len} ({detail}); {readable_messages} \
         messages in complete chunks can still be read with recovery",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Where the readable data ends.
        offset: u64,
        /// The file's length.
        file_len: u64,
        /// What the MCAP parser reported there.
        detail: String,
        /// How many messages of the whole bag can still be read.
        readable_messages: u64,
    },
    /// All messages are readable but the summary section after them is missing or damaged.
    #[error("{}: summary section damaged at byte {offset} ({detail}); all {readable_messages} messages are readable", path.display())]
    SummaryDamaged {
        /// The file.
        path: PathBuf,
        /// Where the problem was found.
        offset: u64,
        /// What the MCAP parser reported.
        detail: String,
        /// Messages in the bag.
        readable_messages: u64,
    },
    /// A chunk whose decompressed records do not match the CRC stored in its header.
    #[error(
        "{}: chunk {chunk} at byte {offset}: CRC mismatch (stored {saved:08x}, computed {calculated:08x}); \
         its messages are skipped",
        path.display()
    )]
    BadChunkCrc {
        /// The file.
        path: PathBuf,
        /// Index of the chunk in the file (0 = first).
        chunk: usize,
        /// Byte offset of the chunk record.
        offset: u64,
        /// CRC in the chunk header.
        saved: u32,
        /// CRC of the data read.
        calculated: u32,
    },
    /// A chunk that cannot be decompressed or parsed.
    #[error("{}: chunk {chunk} at byte {offset} is corrupt ({detail}); its messages are skipped", path.display())]
    BadChunk {
        /// The file.
        path: PathBuf,
        /// Index of the chunk in the file (0 = first).
        chunk: usize,
        /// Byte offset of the chunk record.
        offset: u64,
        /// What the MCAP parser reported.
        detail: String,
    },
    /// The data section's CRC (in the DataEnd record) does not match: some record outside the
    /// chunks was altered.
    #[error("{}: data section CRC mismatch (stored {saved:08x}, computed {calculated:08x})", path.display())]
    BadDataCrc {
        /// The file.
        path: PathBuf,
        /// Stored CRC.
        saved: u32,
        /// Computed CRC.
        calculated: u32,
    },
    /// The summary's Statistics record counts other messages than the file holds.
    #[error("{}: the summary counts {summary} messages but the data section holds {read}", path.display())]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// Count in the Statistics record.
        summary: u64,
        /// Messages found.
        read: u64,
    },
    /// Messages that refer to a channel (or a channel to a schema) never defined in the file.
    #[error("{}: {count} messages refer to undefined channel {channel}", path.display())]
    UndefinedChannel {
        /// The file.
        path: PathBuf,
        /// The channel id used.
        channel: u16,
        /// How many messages are affected.
        count: u64,
    },
    /// A message type this crate cannot decode (its raw bytes and definition are still there).
    #[error("topic {topic}: type `{ros_type}` is not one rodr's msgs crate knows; the raw CDR bytes are readable but cannot be decoded")]
    UnknownType {
        /// The topic.
        topic: String,
        /// Its type (schema name).
        ros_type: String,
    },
    /// A typed decode asked for a type other than the channel's.
    #[error("topic {topic} carries `{actual}`, not `{expected}`")]
    TypeMismatch {
        /// The topic.
        topic: String,
        /// The type asked for.
        expected: String,
        /// The channel's type.
        actual: String,
    },
    /// A message that is not valid CDR for its type.
    #[error(
        "topic {topic}: cannot decode `{ros_type}` message at log time {log_time_ns} ns: {reason}"
    )]
    Decode {
        /// The topic.
        topic: String,
        /// Its type.
        ros_type: String,
        /// The message's log time.
        log_time_ns: u64,
        /// The CDR decoder's message.
        reason: String,
    },
    /// A channel whose message encoding is not `cdr`.
    #[error("topic {topic}: message encoding `{encoding}` is not cdr")]
    NotCdr {
        /// The topic.
        topic: String,
        /// The channel's encoding.
        encoding: String,
    },
    /// A topic not in the bag.
    #[error("no topic {0} in the bag")]
    NoSuchTopic(String),
    /// A ROS type name not of the form `pkg/msg/Type`.
    #[error("`{0}` is not a ROS 2 message type name (pkg/msg/Type)")]
    BadTypeName(String),
    /// A channel id not returned by [`crate::writer::BagWriter::add_channel`].
    #[error("channel {0} was not added to this writer")]
    UnknownChannel(u16),
    /// No definition given for a type msgs does not know.
    #[error("no message definition given for `{0}`, and msgs does not know it")]
    NoDefinition(String),
    /// Bytes too short to be CDR (the 4-byte encapsulation header is missing).
    #[error(
        "{len} bytes on topic {topic} cannot be CDR (the 4-byte encapsulation header is missing)"
    )]
    NotCdrBytes {
        /// The topic.
        topic: String,
        /// Length given.
        len: usize,
    },
    /// Serializing a message failed.
    #[error("cannot encode `{ros_type}`: {reason}")]
    Encode {
        /// The type.
        ros_type: String,
        /// Why.
        reason: String,
    },
    /// The MCAP writer failed.
    #[error("{}: MCAP write failed: {source}", path.display())]
    Write {
        /// The file written.
        path: PathBuf,
        /// The MCAP error.
        #[source]
        source: mcap::McapError,
    },
    /// The bag lacks what a figure or export needs.
    #[error("{0}")]
    MissingData(String),
    /// Drawing a figure failed.
    #[error("plot {}: {reason}", path.display())]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// No font to label figures with.
    #[error("no font for figure text: {0}")]
    NoFont(String),
    /// Recorded node parameters that cannot be used (missing, unparsable, refused).
    #[error("recorded parameters `{record}`: {reason}")]
    Params {
        /// The metadata record (e.g. `rodr_controller.parameters`).
        record: String,
        /// What is wrong.
        reason: String,
    },
    /// A bad command-line value.
    #[error("{0}")]
    Usage(String),
    /// The output file exists and overwriting was not asked for.
    #[error("{}: exists; choose another output or pass --overwrite to replace it", .0.display())]
    OutputExists(PathBuf),
}

impl BagError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> BagError {
        BagError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result with [`BagError`].
pub type Result<T, E = BagError> = std::result::Result<T, E>;
