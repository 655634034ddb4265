//! The opening scan of one MCAP file: every record once, in file order (the MCAP crate's
//! sans-io [`LinearReader`]), each chunk's CRC checked before any of its records is used; the
//! channels, the readable units (good chunks, messages outside chunks) and the damage go into
//! the [`Bag`].

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;

use super::{
    Bag, BagFile, ChannelInfo, MetadataRecord, ProgressFn, Unit, UnitKind, MAX_CHUNK_BYTES,
};
use crate::error::{BagError, Result};

/// The per-file state of the opening scan.
struct FileScan {
    /// The file's index in the bag.
    file: usize,
    path: PathBuf,
    file_len: u64,
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    channels: HashMap<u16, usize>,
    undefined: BTreeMap<u16, u64>,
    /// The offset of the next record.
    pos: u64,
    chunk_no: usize,
    in_summary: bool,
    read_count: u64,
    summary_count: Option<u64>,
    /// Buffers kept from chunk to chunk.
    unit_msgs: Vec<(usize, u64)>,
    chunk_buf: Vec<u8>,
}

impl FileScan {
    fn new(file: usize, path: &Path, file_len: u64) -> Self {
        FileScan {
            file,
            path: path.to_owned(),
            file_len,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            undefined: BTreeMap::new(),
            pos: mcap::MAGIC.len() as u64,
            chunk_no: 0,
            in_summary: false,
            read_count: 0,
            summary_count: None,
            unit_msgs: Vec::new(),
            chunk_buf: Vec::new(),
        }
    }

    /// The file ends (or a record is unreadable) at `offset`.
    fn truncated(&self, offset: u64, detail: String) -> BagError {
        BagError::Truncated {
            path: self.path.clone(),
            offset,
            file_len: self.file_len,
            detail,
            readable_messages: 0,
        }
    }

    /// The damage that stopped the reader at the current position.
    fn damage(&self, e: McapError) -> BagError {
        match e {
            McapError::BadDataCrc { saved, calculated } => BagError::BadDataCrc {
                path: self.path.clone(),
                saved,
                calculated,
            },
            e if self.in_summary => BagError::SummaryDamaged {
                path: self.path.clone(),
                offset: self.pos,
                detail: e.to_string(),
                readable_messages: 0,
            },
            McapError::UnexpectedEof => {
                self.truncated(self.pos, "the file ends inside a record".to_owned())
            }
            McapError::RecordTooLarge { opcode, len } => self.truncated(
                self.pos,
                format!(
                    "{} record claims {len} bytes, more than the file holds",
                    record_name(opcode)
                ),
            ),
            e => self.truncated(self.pos, e.to_string()),
        }
    }
}

/// Reads the first bytes of a file: the magic decides "not MCAP" versus "truncated". Returns how
/// many bytes of the magic the file holds.
fn read_magic(rd: &mut impl Read, path: &Path) -> Result<usize> {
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
    Ok(got)
}

/// One read, retried when interrupted.
fn read_retrying(rd: &mut impl Read, buf: &mut [u8], path: &Path) -> Result<usize> {
    loop {
        match rd.read(buf) {
            Ok(r) => return Ok(r),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(BagError::io(path, e)),
        }
    }
}

/// Calls `f` for every record inside a chunk. `chunk_record` is the whole chunk record
/// (opcode, length, body). The chunk's CRC is checked before the first record is passed on.
pub(super) fn for_each_chunk_record(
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

pub(super) fn parse_message(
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

impl Bag {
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
        let (mut start, mut end) = (u64::MAX, 0);
        let mut channels = Vec::new();
        for &(c, t) in msgs {
            start = start.min(t);
            end = end.max(t);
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
            end,
            channels,
        });
    }

    /// Scans one file; returns its length. Damage goes to `self.damage`.
    pub(super) fn scan_file(
        &mut self,
        path: &Path,
        done_before: u64,
        total: u64,
        progress: ProgressFn<'_>,
    ) -> Result<u64> {
        let file = File::open(path).map_err(|e| BagError::io(path, e))?;
        let file_len = file.metadata().map_err(|e| BagError::io(path, e))?.len();
        let mut rd = BufReader::with_capacity(256 * 1024, file);
        let got = read_magic(&mut rd, path)?;
        let mut scan = FileScan::new(self.files.len(), path, file_len);
        self.files.push(BagFile {
            path: path.to_owned(),
            len: file_len,
            profile: None,
            library: None,
            good_chunks: 0,
            complete: false,
        });
        self.file_channels.push(HashMap::new());
        if got < mcap::MAGIC.len() {
            self.damage.push(scan.truncated(
                got as u64,
                "the file ends inside the magic bytes".to_owned(),
            ));
            return Ok(file_len);
        }
        // The data section CRC covers the magic: let the reader read it again.
        rd.seek(SeekFrom::Start(0))
            .map_err(|e| BagError::io(path, e))?;
        self.scan_records(&mut rd, &mut scan, &mut |pos| {
            progress(done_before + pos, total)
        })?;
        progress(done_before + file_len, total);
        self.finish_file(scan);
        Ok(file_len)
    }

    /// Reads the file's records to its end or its first damage; `progress(pos)` every 4 MiB.
    fn scan_records(
        &mut self,
        rd: &mut impl Read,
        scan: &mut FileScan,
        progress: &mut dyn FnMut(u64),
    ) -> Result<()> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_record_length_limit(usize::try_from(scan.file_len).unwrap_or(usize::MAX)),
        );
        let mut last_report = 0u64;
        while let Some(ev) = reader.next_event() {
            let (opcode, data) = match ev {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let read = read_retrying(rd, reader.insert(n), &scan.path)?;
                    reader.notify_read(read);
                    continue;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
                Err(e) => {
                    self.damage.push(scan.damage(e));
                    break;
                }
            };
            let offset = scan.pos;
            let rec_len = 9 + data.len() as u64;
            scan.pos += rec_len;
            if scan.pos - last_report > (4 << 20) {
                last_report = scan.pos;
                progress(scan.pos);
            }
            self.take_top_record(scan, opcode, data, offset, rec_len);
        }
        Ok(())
    }

    /// One record at the file's top level, at `offset`, `rec_len` bytes long.
    fn take_top_record(
        &mut self,
        scan: &mut FileScan,
        opcode: u8,
        data: &[u8],
        offset: u64,
        rec_len: u64,
    ) {
        match opcode {
            op::HEADER => {
                if let Ok(Record::Header(h)) = mcap::parse_record(opcode, data) {
                    let f = &mut self.files[scan.file];
                    f.profile = Some(h.profile);
                    f.library = Some(h.library);
                }
            }
            op::DATA_END => scan.in_summary = true,
            op::STATISTICS if scan.in_summary => {
                if let Ok(Record::Statistics(st)) = mcap::parse_record(opcode, data) {
                    scan.summary_count = Some(st.message_count);
                }
            }
            _ if scan.in_summary => {}
            op::CHUNK => self.take_chunk(scan, data, offset, rec_len),
            op::SCHEMA | op::CHANNEL | op::MESSAGE => match self.take_record(scan, opcode, data) {
                Ok(Some(m)) => {
                    scan.read_count += 1;
                    self.commit_unit(scan.file, offset, rec_len, UnitKind::Message, &[m])
                }
                Ok(None) => {}
                Err(e) => self.damage.push(
                    scan.truncated(offset, format!("bad {} record: {e}", record_name(opcode))),
                ),
            },
            op::METADATA => match mcap::parse_record(opcode, data) {
                Ok(Record::Metadata(m)) => self.metadata.push(MetadataRecord {
                    name: m.name,
                    entries: m.metadata,
                }),
                _ => self
                    .damage
                    .push(scan.truncated(offset, "bad metadata record".to_owned())),
            },
            _ => {}
        }
    }

    /// One chunk: its records if its CRC holds and they parse, else its damage.
    fn take_chunk(&mut self, scan: &mut FileScan, data: &[u8], offset: u64, rec_len: u64) {
        let chunk = scan.chunk_no;
        scan.chunk_no += 1;
        let mut chunk_buf = std::mem::take(&mut scan.chunk_buf);
        chunk_buf.clear();
        chunk_buf.push(op::CHUNK);
        chunk_buf.extend_from_slice(&(data.len() as u64).to_le_bytes());
        chunk_buf.extend_from_slice(data);
        let mut msgs = std::mem::take(&mut scan.unit_msgs);
        msgs.clear();
        let result = for_each_chunk_record(&chunk_buf, |opc, body| {
            if let Some(m) = self.take_record(scan, opc, body)? {
                msgs.push(m);
            }
            Ok(())
        });
        let path = scan.path.clone();
        match result {
            Ok(()) => {
                self.files[scan.file].good_chunks += 1;
                scan.read_count += msgs.len() as u64;
                self.commit_unit(scan.file, offset, rec_len, UnitKind::Chunk, &msgs);
            }
            Err(McapError::BadChunkCrc { saved, calculated }) => {
                self.damage.push(BagError::BadChunkCrc {
                    path,
                    chunk,
                    offset,
                    saved,
                    calculated,
                })
            }
            Err(e) => self.damage.push(BagError::BadChunk {
                path,
                chunk,
                offset,
                detail: e.to_string(),
            }),
        }
        scan.chunk_buf = chunk_buf;
        scan.unit_msgs = msgs;
    }

    /// After the last record: whether the file is complete, the summary's message count
    /// against what was read, messages on channels never defined.
    fn finish_file(&mut self, mut scan: FileScan) {
        let path = scan.path.clone();
        let complete = !self
            .damage
            .iter()
            .any(|d| error_path(d).is_some_and(|p| p == path));
        self.files[scan.file].complete = complete;
        let undefined: u64 = scan.undefined.values().sum();
        if let Some(summary) = scan.summary_count {
            if complete && summary != scan.read_count + undefined {
                self.damage.push(BagError::CountMismatch {
                    path: path.clone(),
                    summary,
                    read: scan.read_count + undefined,
                });
            }
        }
        for (channel, count) in std::mem::take(&mut scan.undefined) {
            self.damage.push(BagError::UndefinedChannel {
                path: path.clone(),
                channel,
                count,
            });
        }
        self.file_channels[scan.file] = scan.channels;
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
