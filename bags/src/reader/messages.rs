//! The messages of a bag in log-time order ([`Messages`]): units are read again on demand and
//! merged by their time ranges, so memory stays proportional to the overlap of chunks.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};

use mcap::records::op;
use mcap::McapError;

use super::scan::{for_each_chunk_record, parse_message};
use super::{Bag, BagMessage, UnitKind};
use crate::error::{BagError, Result};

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
    /// Messages logged before this are skipped, ns.
    from_ns: u64,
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
    pub(super) fn new(bag: &'a Bag, wanted: Option<Vec<bool>>) -> Self {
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
            from_ns: 0,
        }
    }

    /// Skips the messages logged before `from_ns` and never reads a unit that ends before it.
    pub(super) fn starting_at(mut self, from_ns: u64) -> Self {
        let units = &self.bag.units;
        self.order.retain(|&u| units[u].end >= from_ns);
        self.from_ns = from_ns;
        self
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
        let from_ns = self.from_ns;
        let bag = self.bag;
        let heap = &mut self.heap;
        let seq = &mut self.seq;
        let mut push = |body: &[u8]| -> std::result::Result<(), McapError> {
            let (header, data) = parse_message(body)?;
            let Some(&c) = channels.get(&header.channel_id) else {
                return Ok(());
            };
            if wanted.is_some_and(|w| !w[c]) || header.log_time < from_ns {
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
