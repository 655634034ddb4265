//! The node's parameter services in `rmw_cyclonedds_cpp`'s request/reply mapping, beside the
//! Fast DDS one ros2-client serves, so `ros2 param` works whichever RMW the user runs.
//!
//! Both RMWs use the same topics, `rq/<node>/<service>Request` and `rr/<node>/<service>Reply`,
//! and differ in where a request's identity travels:
//! - `rmw_fastrtps_cpp` (the RPC-over-DDS "Enhanced" mapping, what ros2-client 0.12.1's built-in
//!   parameter services speak): the request is the plain request struct, identified by its
//!   sample identity (writer GUID, sequence number); the reply carries that identity as
//!   RELATED_SAMPLE_IDENTITY inline QoS.
//! - `rmw_cyclonedds_cpp` (`serdata.hpp`, `cdds_request_header_t`): a 16-byte header inside the
//!   payload, before the request struct: `uint64 guid` (the client's own id) and `int64 seq`;
//!   the reply carries the same header before the response struct, and a client keeps only
//!   replies with its own guid.
//!
//! ros2-client serves the first mapping only (its node creates the servers with
//! `ServiceMapping::Enhanced`, "TODO: parameterize"). The bridge answers the second within our
//! own layer, without a second implementation of the parameter logic: a request whose writer is
//! Cyclone DDS (vendor id 01.10, the first two bytes of every Cyclone GUID prefix) loses its
//! header and is forwarded, unchanged otherwise, to the node's own Enhanced server; the reply
//! that names the forwarded request comes back with the client's header in front. Validation,
//! `/parameter_events` and the values are ros2-client's, exactly as for a Fast DDS client.
//! The built-in server also sees the Cyclone request and cannot decode it (its first four bytes,
//! the client id, read as a sequence length): it answers nothing a Cyclone client keeps.
//! A Cyclone request too short to carry the header, or in big-endian CDR (RustDDS writes little
//! endian only), is ignored with a rate-limited warning.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use ros2_client::Context;
use rustdds::mio1::{Events, Poll, Token};
use rustdds::{QosPolicies, TopicKind, GUID};

use crate::background::Background;
use crate::log::RateLimitedLog;
use crate::raw::{IdentifiedMessage, RawMessage, RawPublisher, RawSubscription};
use crate::LogLevel;
use crate::{RosError, RosLogger};

/// The parameter services of a ROS 2 node: (service name, rcl_interfaces type).
pub const SERVICES: [(&str, &str); 6] = [
    ("describe_parameters", "DescribeParameters"),
    ("get_parameter_types", "GetParameterTypes"),
    ("get_parameters", "GetParameters"),
    ("list_parameters", "ListParameters"),
    ("set_parameters", "SetParameters"),
    ("set_parameters_atomically", "SetParametersAtomically"),
];

/// Eclipse Cyclone DDS's RTPS vendor id, the first two bytes of its GUID prefixes.
pub const CYCLONE_VENDOR: [u8; 2] = [0x01, 0x10];
/// The request header of `rmw_cyclonedds_cpp`: guid (u64), seq (i64).
pub const HEADER_LEN: usize = 16;
/// A forwarded request whose reply has not come after this long is forgotten.
const PENDING_FOR: Duration = Duration::from_secs(30);

/// Whether a writer is Cyclone DDS's (see [`CYCLONE_VENDOR`]).
pub fn is_cyclone(writer: &GUID) -> bool {
    writer.to_bytes()[..2] == CYCLONE_VENDOR
}

/// What to do with one request seen on a request topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Request {
    /// Not Cyclone's: ros2-client's own server answers it.
    NotOurs,
    /// Cyclone's: forward `body` (the request struct) and put `header` before the reply.
    Forward {
        /// The client's 16 header bytes, little endian.
        header: [u8; HEADER_LEN],
        /// The request struct's CDR body.
        body: Vec<u8>,
    },
    /// Cyclone's, but not in a form this bridge can answer (the reason).
    Unknown(String),
}

/// Classifies a request (pure; see the module doc).
pub fn classify(writer: &GUID, m: &RawMessage) -> Request {
    if !is_cyclone(writer) {
        return Request::NotOurs;
    }
    if m.representation != RawMessage::CDR_LE {
        return Request::Unknown(format!(
            "representation {:02x}{:02x}: only little-endian CDR requests are answered",
            m.representation[0], m.representation[1]
        ));
    }
    if m.body.len() < HEADER_LEN {
        return Request::Unknown(format!(
            "{} bytes: too short for the {HEADER_LEN}-byte request header",
            m.body.len()
        ));
    }
    let mut header = [0u8; HEADER_LEN];
    header.copy_from_slice(&m.body[..HEADER_LEN]);
    Request::Forward {
        header,
        body: m.body[HEADER_LEN..].to_vec(),
    }
}

/// The Cyclone-mapped reply: `header`, then the response struct of `reply`.
pub fn reply_with_header(header: &[u8; HEADER_LEN], reply: &RawMessage) -> RawMessage {
    let mut body = Vec::with_capacity(HEADER_LEN + reply.body.len());
    body.extend_from_slice(header);
    body.extend_from_slice(&reply.body);
    RawMessage {
        representation: RawMessage::CDR_LE,
        body,
    }
}

/// One service's four endpoints and the requests in flight.
struct ServiceBridge {
    request_topic: String,
    requests: RawSubscription,
    forward: RawPublisher,
    replies: RawSubscription,
    cyclone_replies: RawPublisher,
    pending: HashMap<i64, ([u8; HEADER_LEN], Instant)>,
}

fn raw_topic(ctx: &Context, name: String, ty: String) -> Result<rustdds::Topic, RosError> {
    let qos = QosPolicies::from(&crate::qos::joint_states_qos());
    ctx.domain_participant()
        .create_topic(name.clone(), ty, &qos, TopicKind::NoKey)
        .map_err(|e| RosError::Dds(format!("cannot create topic {name}: {e}")))
}

impl ServiceBridge {
    fn new(ctx: &Context, node_fqn: &str, service: &str, ty: &str) -> Result<Self, RosError> {
        let qos = crate::qos::joint_states_qos();
        let rq = raw_topic(
            ctx,
            format!("rq{node_fqn}/{service}Request"),
            format!("rcl_interfaces::srv::dds_::{ty}_Request_"),
        )?;
        let rr = raw_topic(
            ctx,
            format!("rr{node_fqn}/{service}Reply"),
            format!("rcl_interfaces::srv::dds_::{ty}_Response_"),
        )?;
        Ok(ServiceBridge {
            request_topic: format!("rq{node_fqn}/{service}Request"),
            requests: RawSubscription::new(ctx, &rq, &qos)?,
            forward: RawPublisher::new(ctx, &rq, &qos)?,
            replies: RawSubscription::new(ctx, &rr, &qos)?,
            cyclone_replies: RawPublisher::new(ctx, &rr, &qos)?,
            pending: HashMap::new(),
        })
    }

    /// Takes what has arrived: forwards Cyclone requests, returns replies to their clients.
    fn poll(&mut self, warn: &mut dyn FnMut(&str, String)) -> Result<(), RosError> {
        while let Some(m) = self.requests.take_identified()? {
            self.request(m, warn)?;
        }
        while let Some(m) = self.replies.take_identified()? {
            self.reply(m)?;
        }
        let now = Instant::now();
        self.pending
            .retain(|_, (_, t)| now.saturating_duration_since(*t) < PENDING_FOR);
        Ok(())
    }

    fn request(
        &mut self,
        m: IdentifiedMessage,
        warn: &mut dyn FnMut(&str, String),
    ) -> Result<(), RosError> {
        match classify(&m.writer_guid, &m.message) {
            Request::NotOurs => Ok(()),
            Request::Unknown(why) => {
                warn(
                    &self.request_topic,
                    format!(
                        "a parameter request on {} from {:?} is in no mapping this node answers \
                         ({why}): ignored",
                        self.request_topic, m.writer_guid
                    ),
                );
                Ok(())
            }
            Request::Forward { header, body } => {
                let id = self.forward.publish_identified(RawMessage {
                    representation: RawMessage::CDR_LE,
                    body,
                })?;
                self.pending
                    .insert(i64::from(id.sequence_number), (header, Instant::now()));
                Ok(())
            }
        }
    }

    fn reply(&mut self, m: IdentifiedMessage) -> Result<(), RosError> {
        let Some(related) = m.related else {
            return Ok(());
        };
        if related.writer_guid != self.forward.guid() {
            return Ok(());
        }
        if let Some((header, _)) = self.pending.remove(&i64::from(related.sequence_number)) {
            self.cyclone_replies
                .publish(reply_with_header(&header, &m.message))?;
        }
        Ok(())
    }
}

/// The bridge of one node (see the module doc); it stops when dropped.
#[derive(Debug)]
pub struct ParamBridge {
    _thread: Background,
}

/// The longest wait for a request or reply before the stop flag is looked at again.
const WAIT_AT_MOST: Duration = Duration::from_millis(100);

impl ParamBridge {
    /// Starts the bridge for the node `node_fqn` (e.g. `/rodr_controller`).
    pub fn start(ctx: &Context, node_fqn: &str, logger: RosLogger) -> Result<Self, RosError> {
        let mut services = SERVICES
            .iter()
            .map(|(s, ty)| ServiceBridge::new(ctx, node_fqn, s, ty))
            .collect::<Result<Vec<_>, _>>()?;
        // Woken by the readers themselves: no polling while nobody asks.
        let mut poll = Poll::new().map_err(|e| RosError::Dds(format!("mio poll: {e}")))?;
        for (i, s) in services.iter_mut().enumerate() {
            s.requests
                .register(poll.registry(), Token(2 * i))
                .and_then(|()| s.replies.register(poll.registry(), Token(2 * i + 1)))
                .map_err(|e| RosError::Dds(format!("cannot wait on {}: {e}", s.request_topic)))?;
        }
        let thread = Background::spawn("param-bridge", move |stop| {
            let mut limiter = RateLimitedLog::new(Duration::from_secs(10));
            let mut warn = |key: &str, msg: String| limiter.log(&logger, LogLevel::Warn, key, &msg);
            let mut events = Events::with_capacity(16);
            while !stop.load(Ordering::Relaxed) {
                if let Err(e) = poll.poll(&mut events, Some(WAIT_AT_MOST)) {
                    if e.kind() != std::io::ErrorKind::Interrupted {
                        warn(
                            "bridge-error",
                            format!("parameter bridge: waiting failed: {e}"),
                        );
                        std::thread::sleep(WAIT_AT_MOST);
                    }
                }
                for s in &mut services {
                    if let Err(e) = s.poll(&mut warn) {
                        warn("bridge-error", format!("parameter bridge: {e}"));
                    }
                }
            }
        })?;
        Ok(ParamBridge { _thread: thread })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    fn guid(vendor: [u8; 2]) -> GUID {
        let mut b = [7u8; 16];
        b[..2].copy_from_slice(&vendor);
        GUID::from_bytes(b)
    }

    fn le(body: Vec<u8>) -> RawMessage {
        RawMessage {
            representation: RawMessage::CDR_LE,
            body,
        }
    }

    #[test]
    fn only_cyclone_requests_are_taken_and_lose_their_header() {
        let mut body: Vec<u8> = (1..=16).collect();
        body.extend_from_slice(&[0, 0, 0, 0, 9, 9]);
        let fast_dds = guid([0x01, 0x0f]);
        assert_eq!(classify(&fast_dds, &le(body.clone())), Request::NotOurs);
        let cyclone = guid(CYCLONE_VENDOR);
        let Request::Forward { header, body: rest } = classify(&cyclone, &le(body.clone())) else {
            panic!("not forwarded");
        };
        assert_eq!(header.to_vec(), (1..=16).collect::<Vec<u8>>());
        assert_eq!(rest, vec![0, 0, 0, 0, 9, 9]);
        let reply = reply_with_header(&header, &le(vec![5, 6]));
        assert_eq!(&reply.body[..16], &body[..16]);
        assert_eq!(&reply.body[16..], &[5, 6]);
    }

    #[test]
    fn a_cyclone_request_in_no_known_form_is_refused_with_the_reason() {
        let cyclone = guid(CYCLONE_VENDOR);
        let Request::Unknown(why) = classify(&cyclone, &le(vec![1, 2, 3])) else {
            panic!("accepted a 3-byte request");
        };
        assert!(why.contains("3 bytes"), "{why}");
        let be = RawMessage {
            representation: RawMessage::CDR_BE,
            body: vec![0; 24],
        };
        let Request::Unknown(why) = classify(&cyclone, &be) else {
            panic!("accepted big endian");
        };
        assert!(why.contains("little-endian"), "{why}");
    }
}
