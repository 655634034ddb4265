//! Raw serialized messages: subscribe and publish CDR bytes without decoding (for the
//! recorder and player: "write the CDR bytes as received").
//!
//! ros2-client's `Subscription<M>` always runs a serde CDR decoder, and its node-level
//! constructors with a custom adapter are crate-private. RustDDS, however, takes any
//! [`no_key::DeserializerAdapter`]: its decoder receives the payload after the 4-byte
//! encapsulation header plus the representation id. [`RawAdapter`] keeps those bytes as they
//! are, so a [`RawSubscription`] is a RustDDS reader created on the context's
//! `DomainParticipant`. What is lost: the two encapsulation option bytes (RustDDS drops them;
//! RTPS 2.3 says receivers ignore them; we write `00 00`), and the reader is not listed in the
//! node's `ros_discovery_info` (so `ros2 node info` does not show it; DDS matching and `ros2
//! topic info` are unaffected).

use std::cell::Cell;
use std::time::Duration;

use futures::{Stream, StreamExt};
use ros2_client::{Context, MessageInfo, QosProfile};
use rustdds::{
    bytes::Bytes,
    no_key::{self, DataWriter, DeserializerAdapter, SerializerAdapter, SimpleDataReader},
    DataReaderStatus, DataWriterStatus, QosPolicies, RTPSEntity, RepresentationIdentifier,
    StatusEvented, Timestamp, Topic,
};

use crate::RosError;

/// One serialized message: representation id (`00 01` CDR little endian, `00 00` big endian)
/// and the CDR body after the 4-byte encapsulation header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// The first two bytes of the encapsulation header.
    pub representation: [u8; 2],
    /// The bytes after the header.
    pub body: Vec<u8>,
}

impl RawMessage {
    /// CDR little endian, as ROS 2 writes.
    pub const CDR_LE: [u8; 2] = [0x00, 0x01];
    /// CDR big endian.
    pub const CDR_BE: [u8; 2] = [0x00, 0x00];

    /// The message as ROS 2 serializes it (rosbag2's `cdr` encoding): header then body.
    pub fn to_cdr_bytes(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(4 + self.body.len());
        v.extend_from_slice(&self.representation);
        v.extend_from_slice(&[0, 0]);
        v.extend_from_slice(&self.body);
        v
    }

    /// Splits a serialized message (header then body); the option bytes are ignored.
    pub fn from_cdr_bytes(bytes: &[u8]) -> Result<RawMessage, RosError> {
        match bytes {
            [a, b, _, _, body @ ..] if [*a, *b] == Self::CDR_LE || [*a, *b] == Self::CDR_BE => {
                Ok(RawMessage {
                    representation: [*a, *b],
                    body: body.to_vec(),
                })
            }
            [a, b, _, _, ..] => Err(RosError::RawEncoding(format!(
                "unsupported encapsulation {:02x} {:02x} (only CDR 00 01 / 00 00)",
                a, b
            ))),
            _ => Err(RosError::RawEncoding(format!(
                "{} bytes is shorter than the 4-byte encapsulation header",
                bytes.len()
            ))),
        }
    }
}

/// RustDDS adapter that keeps the bytes: decoding copies them, encoding writes them back.
#[derive(Debug, Clone, Copy)]
pub struct RawAdapter;

/// The decoder of [`RawAdapter`].
#[derive(Debug, Clone, Copy)]
pub struct RawDecoder;

impl DeserializerAdapter<RawMessage> for RawAdapter {
    type Error = RosError;
    type Decoded = RawMessage;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: RawMessage) -> RawMessage {
        decoded
    }
}

impl no_key::DefaultDecoder<RawMessage> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl<'de> no_key::Decode<'de, RawMessage> for RawDecoder {
    type Error = RosError;

    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawMessage, RosError> {
        Ok(RawMessage {
            representation: encoding.to_bytes(),
            body: input_bytes.to_vec(),
        })
    }
}

impl SerializerAdapter<RawMessage> for RawAdapter {
    type Error = RosError;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    /// Only little-endian messages can be sent: the writer's encoding is fixed per type.
    fn to_bytes(value: &RawMessage) -> Result<Bytes, RosError> {
        if value.representation != RawMessage::CDR_LE {
            return Err(RosError::RawEncoding(
                "only CDR little endian (00 01) messages can be republished".to_string(),
            ));
        }
        Ok(Bytes::copy_from_slice(&value.body))
    }
}

/// A subscription that yields messages undecoded, with their [`MessageInfo`] (receive time,
/// source time, sequence number, publisher GID).
pub struct RawSubscription {
    reader: SimpleDataReader<RawMessage, RawAdapter>,
    _subscriber: rustdds::Subscriber,
    matched: Cell<i32>,
}

impl std::fmt::Debug for RawSubscription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawSubscription")
            .field("guid", &self.reader.guid())
            .finish()
    }
}

impl RawSubscription {
    /// A raw reader of `topic` (from `Node::create_topic`, or `DomainParticipant::create_topic`
    /// for a DDS name found by discovery) with `qos`.
    pub fn new(ctx: &Context, topic: &Topic, qos: &QosProfile) -> Result<Self, RosError> {
        let dds_qos = QosPolicies::from(qos);
        let subscriber = ctx
            .domain_participant()
            .create_subscriber(&dds_qos)
            .map_err(|e| RosError::Dds(format!("cannot create a subscriber: {e}")))?;
        let reader = subscriber
            .create_simple_datareader_no_key::<RawMessage, RawAdapter>(topic, Some(dds_qos))
            .map_err(|e| RosError::Dds(format!("cannot create a raw reader: {e}")))?;
        Ok(RawSubscription {
            reader,
            _subscriber: subscriber,
            matched: Cell::new(0),
        })
    }

    /// Writers matched now (from the reader's subscription-matched status events). In a secured
    /// domain a writer matches only once both participants' handshake and token exchange are
    /// done, which can be seconds after the writer was discovered.
    pub fn matched_writers(&self) -> usize {
        while let Some(status) = self.reader.try_recv_status() {
            if let DataReaderStatus::SubscriptionMatched { current, .. } = status {
                self.matched.set(current.count());
            }
        }
        usize::try_from(self.matched.get()).unwrap_or(0)
    }

    /// The writers matched now, if that changed since `last` (which is updated): what a tool
    /// logs with [`matched_line`].
    pub fn matched_changed(&self, last: &mut usize) -> Option<usize> {
        let now = self.matched_writers();
        (now != *last).then(|| {
            *last = now;
            now
        })
    }

    /// The next received message, if one is waiting (never blocks).
    pub fn take(&self) -> Result<Option<(RawMessage, MessageInfo)>, RosError> {
        self.reader.drain_read_notifications();
        let dcc = self
            .reader
            .try_take_one()
            .map_err(|e| RosError::Read(e.to_string()))?;
        Ok(dcc.map(|d| {
            let info = MessageInfo::from(&d);
            (d.into_value(), info)
        }))
    }

    /// The next received message with its DDS identity: the writer's GUID and sequence number,
    /// and the related sample identity a reply carries (RPC over DDS), if any.
    pub fn take_identified(&self) -> Result<Option<IdentifiedMessage>, RosError> {
        self.reader.drain_read_notifications();
        let dcc = self
            .reader
            .try_take_one()
            .map_err(|e| RosError::Read(e.to_string()))?;
        Ok(dcc.map(|d| IdentifiedMessage {
            writer_guid: d.writer_guid(),
            related: d.related_sample_identity(),
            message: d.into_value(),
        }))
    }

    /// The received messages as an async stream.
    pub fn async_stream(
        &self,
    ) -> impl Stream<Item = Result<(RawMessage, MessageInfo), RosError>> + '_ {
        self.reader.as_async_stream().map(|r| {
            r.map_err(|e| RosError::Read(e.to_string())).map(|d| {
                let info = MessageInfo::from(&d);
                (d.into_value(), info)
            })
        })
    }

    /// The reader's DDS GUID.
    pub fn guid(&self) -> rustdds::GUID {
        self.reader.guid()
    }

    /// Registers the reader's readiness with a mio poll, under `token`.
    pub fn register(
        &mut self,
        registry: &rustdds::mio1::Registry,
        token: rustdds::mio1::Token,
    ) -> std::io::Result<()> {
        registry.register(&mut self.reader, token, rustdds::mio1::Interest::READABLE)
    }
}

/// A message taken with [`RawSubscription::take_identified`].
#[derive(Debug, Clone)]
pub struct IdentifiedMessage {
    /// The writer that sent it.
    pub writer_guid: rustdds::GUID,
    /// The request a reply answers (RELATED_SAMPLE_IDENTITY), if the writer gave one.
    pub related: Option<rustdds::rpc::SampleIdentity>,
    /// The serialized message.
    pub message: RawMessage,
}

/// A publisher of already-serialized (little-endian CDR) messages, e.g. for bag playback. It also
/// tells how many readers it matched and waits for their acknowledgements (a player needs both:
/// wait for the readers before the first message, and for the acks after the last).
pub struct RawPublisher {
    writer: DataWriter<RawMessage, RawAdapter>,
    _publisher: rustdds::Publisher,
    matched: Cell<i32>,
}

impl std::fmt::Debug for RawPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawPublisher")
            .field("guid", &self.writer.guid())
            .finish()
    }
}

impl RawPublisher {
    /// A raw writer of `topic` with `qos` (see [`crate::qos`] for the blocking behaviour).
    pub fn new(ctx: &Context, topic: &Topic, qos: &QosProfile) -> Result<Self, RosError> {
        let dds_qos = QosPolicies::from(qos);
        let publisher = ctx
            .domain_participant()
            .create_publisher(&dds_qos)
            .map_err(|e| RosError::Dds(format!("cannot create a publisher: {e}")))?;
        let writer = publisher
            .create_datawriter_no_key::<RawMessage, RawAdapter>(topic, Some(dds_qos))
            .map_err(|e| RosError::Dds(format!("cannot create a raw writer: {e}")))?;
        Ok(RawPublisher {
            writer,
            _publisher: publisher,
            matched: Cell::new(0),
        })
    }

    /// Sends `msg` (must be CDR little endian), stamped now; [`RosError::WouldBlock`] when a
    /// reliable send window is full.
    pub fn publish(&self, msg: RawMessage) -> Result<(), RosError> {
        self.writer
            .write(msg, Some(Timestamp::now()))
            .map_err(|e| match e {
                rustdds::dds::WriteError::WouldBlock { .. } => RosError::WouldBlock,
                e => RosError::Write(e.to_string()),
            })
    }

    /// [`publish`](Self::publish), returning the sample's identity (this writer's GUID and the
    /// sequence number it got), which a reply names as its related identity.
    pub fn publish_identified(
        &self,
        msg: RawMessage,
    ) -> Result<rustdds::rpc::SampleIdentity, RosError> {
        let opts = rustdds::WriteOptionsBuilder::new()
            .source_timestamp(Timestamp::now())
            .build();
        self.writer
            .write_with_options(msg, opts)
            .map_err(|e| match e {
                rustdds::dds::WriteError::WouldBlock { .. } => RosError::WouldBlock,
                e => RosError::Write(e.to_string()),
            })
    }

    /// Readers matched now (from the writer's publication-matched status events).
    pub fn matched_readers(&self) -> usize {
        while let Some(status) = self.writer.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                self.matched.set(current.count());
            }
        }
        usize::try_from(self.matched.get()).unwrap_or(0)
    }

    /// Waits up to `max` until every matched reliable reader acknowledged everything sent;
    /// `true` if they did.
    pub fn wait_for_acknowledgments(&self, max: Duration) -> bool {
        self.writer.wait_for_acknowledgments(max).unwrap_or(false)
    }

    /// The writer's DDS GUID.
    pub fn guid(&self) -> rustdds::GUID {
        self.writer.guid()
    }
}

/// The system clock now, Unix ns: the clock of message stamps and of DDS source timestamps.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// A DDS timestamp (a sample's source or receive time) as Unix ns; `None` when there is none or
/// it is not after the epoch.
pub fn timestamp_ns(t: Option<ros2_client::ROSTime>) -> Option<u64> {
    t.map(|t| u64::try_from(t.to_nanos()).unwrap_or(0))
        .filter(|&t| t > 0)
}

/// The line a tool logs when a reader's matches change: `TOPIC: N publisher(s) matched` (what
/// the tests wait for before a run starts).
pub fn matched_line(topic: &str, n: usize) -> String {
    let plural = if n == 1 { "" } else { "s" };
    format!("{topic}: {n} publisher{plural} matched")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_bytes_round_trip() {
        let bytes = [0x00, 0x01, 0x00, 0x00, 1, 2, 3, 4, 5];
        let m = RawMessage::from_cdr_bytes(&bytes).unwrap();
        assert_eq!(m.representation, RawMessage::CDR_LE);
        assert_eq!(m.body, vec![1, 2, 3, 4, 5]);
        assert_eq!(m.to_cdr_bytes(), bytes.to_vec());
        // Option bytes are dropped.
        let m = RawMessage::from_cdr_bytes(&[0, 0, 0, 3, 9]).unwrap();
        assert_eq!(m.to_cdr_bytes(), vec![0, 0, 0, 0, 9]);
        assert!(RawMessage::from_cdr_bytes(&[0, 1, 0]).is_err());
        assert!(RawMessage::from_cdr_bytes(&[0, 0x11, 0, 0]).is_err());
    }

    #[test]
    fn adapter_keeps_bytes() {
        use no_key::{Decode, DefaultDecoder};
        let m = <RawAdapter as DefaultDecoder<RawMessage>>::DECODER
            .decode_bytes(&[7, 8, 9], RepresentationIdentifier::CDR_BE)
            .unwrap();
        assert_eq!(m.representation, RawMessage::CDR_BE);
        assert_eq!(m.body, vec![7, 8, 9]);
        assert!(<RawAdapter as SerializerAdapter<RawMessage>>::to_bytes(&m).is_err());
        let le = RawMessage {
            representation: RawMessage::CDR_LE,
            body: vec![1, 2],
        };
        let b = <RawAdapter as SerializerAdapter<RawMessage>>::to_bytes(&le).unwrap();
        assert_eq!(&b[..], &[1, 2]);
    }
}
