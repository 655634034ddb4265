//! The message vocabulary of rodr (DESIGN.md, "Parts and how data flows").
//!
//! - serde structs for the standard ROS 2 messages used, field order = ROS field order;
//! - [`RosMessage`]: each type's ROS name, `ros2msg` definition text and RIHS01 type hash;
//! - [`to_cdr`] / [`from_cdr`]: the serialized form ROS 2 puts on the wire and in bags
//!   (4-byte encapsulation header, then plain CDR with alignment counted from after it);
//! - [`definition_for`] / [`type_hash_for`]: lookups by type name, for recorders and readers.

use std::fmt::Debug;

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

pub mod defs;
mod outgoing;
mod time;
mod types;

pub use outgoing::{JointState2, MotorVoltages2, Publishable};
pub use time::Time;
pub use types::{
    Clock, Float64MultiArray, Header, JointState, Log, MultiArrayDimension, MultiArrayLayout,
    Parameter, ParameterEvent, ParameterValueMsg, Point, PointStamped,
};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum MsgError {
    /// Fewer bytes than the 4-byte encapsulation header.
    #[error("serialized message of {len} bytes is shorter than the 4-byte encapsulation header")]
    TooShort {
        /// Length of the input.
        len: usize,
    },
    /// Encapsulation kind other than plain CDR (`00 01` little endian, `00 00` big endian).
    #[error("unsupported CDR encapsulation {0:02x?} (only plain CDR_LE 00 01 and CDR_BE 00 00)")]
    UnsupportedEncapsulation([u8; 2]),
    /// The body does not decode as the type (truncated, bad length, bad bool, bad UTF-8, ...).
    #[error("cannot decode {ros_type} from CDR: {source}")]
    Decode {
        /// The ROS type being decoded.
        ros_type: &'static str,
        /// The decoder's reason.
        #[source]
        source: cdr_encoding::Error,
    },
    /// More bytes after the message than the at most 3 bytes of padding allowed.
    #[error("{extra} unexpected bytes after a {ros_type} message")]
    TrailingBytes {
        /// The ROS type decoded.
        ros_type: &'static str,
        /// Bytes left over.
        extra: usize,
    },
    /// The serializer failed.
    #[error("cannot encode {ros_type} as CDR: {source}")]
    Encode {
        /// The ROS type being encoded.
        ros_type: &'static str,
        /// The serializer's reason.
        #[source]
        source: cdr_encoding::Error,
    },
    /// A NaN or infinite value.
    #[error("{field}[{index}] is not finite ({value})")]
    NonFinite {
        /// The array holding it.
        field: &'static str,
        /// Its index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// An array whose length does not match the names.
    #[error("{field} has {len} entries, expected {expected}")]
    LengthMismatch {
        /// The array.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The length expected.
        expected: usize,
    },
}

/// A ROS 2 message type: serde-(de)serializable plus its ROS metadata.
pub trait RosMessage:
    Serialize + DeserializeOwned + Clone + PartialEq + Debug + Send + 'static
{
    /// Full ROS type name, e.g. `sensor_msgs/msg/JointState`.
    const ROS_TYPE: &'static str;
    /// Package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// Type name in the package, e.g. `JointState`.
    const NAME: &'static str;
    /// Full `ros2msg` definition (root text, then each dependency; see [`defs`]).
    const DEFINITION: &'static str;
    /// RIHS01 type hash (`RIHS01_<64 hex>`), where known.
    const TYPE_HASH: Option<&'static str>;
}

/// One row of the type table: (package, name, definition, hash).
type Entry = (&'static str, &'static str, &'static str, &'static str);

macro_rules! ros_messages {
    ($( $ty:ty => $pkg:literal, $name:literal, $def:ident; )*) => {
        $(
            impl RosMessage for $ty {
                const ROS_TYPE: &'static str = concat!($pkg, "/msg/", $name);
                const PACKAGE: &'static str = $pkg;
                const NAME: &'static str = $name;
                const DEFINITION: &'static str = defs::$def;
                const TYPE_HASH: Option<&'static str> = Some(defs::hash::$def);
            }
        )*
        /// Full ROS type names of every type this crate knows.
        pub const ALL_TYPES: &[&str] = &[$( concat!($pkg, "/msg/", $name) ),*];
        const TABLE: &[Entry] = &[$( ($pkg, $name, defs::$def, defs::hash::$def) ),*];
    };
}

ros_messages! {
    Time => "builtin_interfaces", "Time", TIME;
    Header => "std_msgs", "Header", HEADER;
    JointState => "sensor_msgs", "JointState", JOINT_STATE;
    MultiArrayDimension => "std_msgs", "MultiArrayDimension", MULTI_ARRAY_DIMENSION;
    MultiArrayLayout => "std_msgs", "MultiArrayLayout", MULTI_ARRAY_LAYOUT;
    Float64MultiArray => "std_msgs", "Float64MultiArray", FLOAT64_MULTI_ARRAY;
    Clock => "rosgraph_msgs", "Clock", CLOCK;
    ParameterValueMsg => "rcl_interfaces", "ParameterValue", PARAMETER_VALUE;
    Parameter => "rcl_interfaces", "Parameter", PARAMETER;
    ParameterEvent => "rcl_interfaces", "ParameterEvent", PARAMETER_EVENT;
    Log => "rcl_interfaces", "Log", LOG;
    Point => "geometry_msgs", "Point", POINT;
    PointStamped => "geometry_msgs", "PointStamped", POINT_STAMPED;
}

/// Splits `pkg/msg/Type` or `pkg/Type` into (package, name).
fn split_type(ros_type: &str) -> Option<(&str, &str)> {
    let (pkg, rest) = ros_type.split_once('/')?;
    let name = rest.strip_prefix("msg/").unwrap_or(rest);
    (!name.contains('/')).then_some((pkg, name))
}

fn entry(ros_type: &str) -> Option<&'static Entry> {
    let (pkg, name) = split_type(ros_type)?;
    TABLE.iter().find(|e| e.0 == pkg && e.1 == name)
}

/// Full `ros2msg` definition of a known type (`pkg/msg/Type` or `pkg/Type`).
pub fn definition_for(ros_type: &str) -> Option<&'static str> {
    entry(ros_type).map(|e| e.2)
}

/// RIHS01 hash of a known type (`pkg/msg/Type` or `pkg/Type`).
pub fn type_hash_for(ros_type: &str) -> Option<&'static str> {
    entry(ros_type).map(|e| e.3)
}

/// A known type's own `.msg` text, without its dependencies (`pkg/msg/Type` or `pkg/Type`).
pub fn own_text_for(ros_type: &str) -> Option<&'static str> {
    let (pkg, name) = split_type(ros_type)?;
    defs::OWN_TEXTS
        .iter()
        .find(|(t, _)| split_type(t) == Some((pkg, name)))
        .map(|(_, text)| *text)
}

/// Encapsulation header of plain little-endian CDR (CDR_LE), as ROS 2 writes it.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Serializes `m` as ROS 2 does on the wire and in bags: [`CDR_LE_HEADER`], then the
/// little-endian CDR body with alignment counted from the end of the header.
pub fn to_cdr<T: Publishable>(m: &T) -> Result<Vec<u8>, MsgError> {
    let mut buf = Vec::with_capacity(64);
    buf.extend_from_slice(&CDR_LE_HEADER);
    // The serializer counts alignment from its own first byte, i.e. after the header.
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut buf, m).map_err(|source| {
        MsgError::Encode {
            ros_type: T::TOPIC_TYPE,
            source,
        }
    })?;
    Ok(buf)
}

/// Deserializes a message serialized as [`to_cdr`] does, in little-endian (`00 01`) or
/// big-endian (`00 00`) plain CDR; the two option bytes are ignored.
///
/// Never panics on bad input. Truncated input, a length larger than the bytes left, an invalid
/// bool or UTF-8 string, or more than 3 trailing bytes (the padding some writers add) is an
/// error. A bogus sequence length costs no allocation: elements are read (and fail) one at a
/// time, so memory stays proportional to the input.
pub fn from_cdr<T: RosMessage>(bytes: &[u8]) -> Result<T, MsgError> {
    if bytes.len() < 4 {
        return Err(MsgError::TooShort { len: bytes.len() });
    }
    let (head, body) = bytes.split_at(4);
    let decoded = match [head[0], head[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        other => return Err(MsgError::UnsupportedEncapsulation(other)),
    };
    let (msg, used) = decoded.map_err(|source| MsgError::Decode {
        ros_type: T::ROS_TYPE,
        source,
    })?;
    let extra = body.len().saturating_sub(used);
    if extra > 3 {
        return Err(MsgError::TrailingBytes {
            ros_type: T::ROS_TYPE,
            extra,
        });
    }
    Ok(msg)
}
