//! Messages a control loop sends every sample, built without a heap allocation: each serializes
//! to exactly the CDR bytes of its owned ROS type (tested in `tests/cdr.rs`), and is published on
//! that type's topic ([`Publishable::TOPIC_TYPE`]). The owned types need a `Vec` or `String` per
//! field; these hold fixed arrays and a shared name list.

use std::sync::Arc;

use serde::ser::{SerializeSeq, SerializeStruct};
use serde::{Serialize, Serializer};

use crate::{Float64MultiArray, JointState, RosMessage, Time};

/// What a publisher needs of a message type: its serde form and its ROS type name.
pub trait Publishable: Serialize + Send + 'static {
    /// Full ROS type name of the topic, e.g. `sensor_msgs/msg/JointState` (the
    /// [`RosMessage::ROS_TYPE`] of the type whose bytes it writes).
    const TOPIC_TYPE: &'static str;
}

impl<M: RosMessage> Publishable for M {
    const TOPIC_TYPE: &'static str = <M as RosMessage>::ROS_TYPE;
}

/// `std_msgs/msg/Float64MultiArray` of two motor voltages, V: the bytes of
/// [`Float64MultiArray::motor_voltages`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorVoltages2(pub [f64; 2]);

impl Publishable for MotorVoltages2 {
    const TOPIC_TYPE: &'static str = <Float64MultiArray as RosMessage>::ROS_TYPE;
}

#[derive(Serialize)]
struct DimensionRef {
    label: &'static str,
    size: u32,
    stride: u32,
}

#[derive(Serialize)]
struct LayoutRef {
    dim: &'static [DimensionRef],
    data_offset: u32,
}

static MOTOR_LAYOUT: LayoutRef = LayoutRef {
    dim: &[DimensionRef {
        label: "motor",
        size: 2,
        stride: 2,
    }],
    data_offset: 0,
};

impl Serialize for MotorVoltages2 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Float64MultiArray", 2)?;
        st.serialize_field("layout", &MOTOR_LAYOUT)?;
        st.serialize_field("data", &self.0[..])?;
        st.end()
    }
}

/// `sensor_msgs/msg/JointState` of two joints with position and velocity, no effort and an
/// empty frame: the bytes of the same [`JointState`]. The names are shared, not copied.
#[derive(Clone, Debug, PartialEq)]
pub struct JointState2 {
    /// The stamp.
    pub stamp: Time,
    /// Joint names (two).
    pub names: Arc<[String]>,
    /// Positions.
    pub position: [f64; 2],
    /// Velocities.
    pub velocity: [f64; 2],
}

impl Publishable for JointState2 {
    const TOPIC_TYPE: &'static str = <JointState as RosMessage>::ROS_TYPE;
}

#[derive(Serialize)]
struct HeaderRef {
    stamp: Time,
    frame_id: &'static str,
}

struct Names<'a>(&'a [String]);

impl Serialize for Names<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for n in self.0 {
            seq.serialize_element(n.as_str())?;
        }
        seq.end()
    }
}

impl Serialize for JointState2 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let no_effort: &[f64] = &[];
        let mut st = s.serialize_struct("JointState", 5)?;
        st.serialize_field(
            "header",
            &HeaderRef {
                stamp: self.stamp,
                frame_id: "",
            },
        )?;
        st.serialize_field("name", &Names(&self.names))?;
        st.serialize_field("position", &self.position[..])?;
        st.serialize_field("velocity", &self.velocity[..])?;
        st.serialize_field("effort", no_effort)?;
        st.end()
    }
}

impl JointState2 {
    /// The owned message with the same bytes.
    pub fn to_joint_state(&self) -> JointState {
        JointState {
            header: crate::Header {
                stamp: self.stamp,
                frame_id: String::new(),
            },
            name: self.names.to_vec(),
            position: self.position.to_vec(),
            velocity: self.velocity.to_vec(),
            effort: vec![],
        }
    }
}
