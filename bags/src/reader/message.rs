//! One message read from a bag ([`BagMessage`]) and its decoding into `msgs` types.

use std::sync::Arc;

use msgs::RosMessage;

use crate::error::{BagError, Result};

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
