//! The message structs. Field order is the ROS field order, so a serde CDR serializer
//! (cdr-encoding, used by RustDDS / ros2-client) writes exactly the bytes ROS 2 writes.

use serde::{Deserialize, Serialize};

use crate::{MsgError, Time};

/// `std_msgs/msg/Header`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Header {
    /// Time of the data (DESIGN.md: the sample's time on `/joint_states`).
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Header {
        Header {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

/// `sensor_msgs/msg/JointState`. DESIGN.md `/joint_states`: position rad, velocity rad/s,
/// effort N·m (may be empty); consumers map joints by `name`, not by array position.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Joint positions (rad or m).
    pub position: Vec<f64>,
    /// Joint velocities (rad/s or m/s).
    pub velocity: Vec<f64>,
    /// Joint efforts (N·m or N).
    pub effort: Vec<f64>,
}

impl JointState {
    /// Index of joint `name` in the `name` array.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.name.iter().position(|n| n == name)
    }

    /// `Err(NonFinite)` for the first NaN or infinity in position, velocity or effort.
    pub fn check_finite(&self) -> Result<(), MsgError> {
        for (field, values) in [
            ("position", &self.position),
            ("velocity", &self.velocity),
            ("effort", &self.effort),
        ] {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(MsgError::NonFinite {
                    field,
                    index,
                    value,
                });
            }
        }
        Ok(())
    }

    /// `Err(LengthMismatch)` unless position and velocity have one entry per name and effort
    /// has one per name or none (the message's own rule, relaxed as the controller needs).
    pub fn check_lengths(&self) -> Result<(), MsgError> {
        let expected = self.name.len();
        for (field, len, may_be_empty) in [
            ("position", self.position.len(), false),
            ("velocity", self.velocity.len(), false),
            ("effort", self.effort.len(), true),
        ] {
            if len != expected && !(may_be_empty && len == 0) {
                return Err(MsgError::LengthMismatch {
                    field,
                    len,
                    expected,
                });
            }
        }
        Ok(())
    }
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct MultiArrayDimension {
    /// Label of the dimension.
    pub label: String,
    /// Size of the dimension (in elements).
    pub size: u32,
    /// Stride of the dimension.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Float64MultiArray {
    /// Data layout.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

impl Float64MultiArray {
    /// DESIGN.md `/motor_voltages`: `data` = the voltages in joint-name order, `layout.dim` =
    /// `[{label "motor", size n, stride n}]`, `data_offset` 0.
    pub fn motor_voltages(data: &[f64]) -> Float64MultiArray {
        let n = u32::try_from(data.len()).unwrap_or(u32::MAX);
        Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: "motor".to_owned(),
                    size: n,
                    stride: n,
                }],
                data_offset: 0,
            },
            data: data.to_vec(),
        }
    }
}

/// `rosgraph_msgs/msg/Clock` (DESIGN.md `/clock`, lockstep mode).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Clock {
    /// The current (simulation) time.
    pub clock: Time,
}

/// `rcl_interfaces/msg/ParameterValue`: the ROS wire struct, where `type` (a
/// `rcl_interfaces/msg/ParameterType` value, the `PARAMETER_*` constants) selects the field
/// that holds the value.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct ParameterValueMsg {
    /// Which `*_value` field is set (one of the `PARAMETER_*` constants).
    pub r#type: u8,
    /// Set for `PARAMETER_BOOL`.
    pub bool_value: bool,
    /// Set for `PARAMETER_INTEGER`.
    pub integer_value: i64,
    /// Set for `PARAMETER_DOUBLE`.
    pub double_value: f64,
    /// Set for `PARAMETER_STRING`.
    pub string_value: String,
    /// Set for `PARAMETER_BYTE_ARRAY`.
    pub byte_array_value: Vec<u8>,
    /// Set for `PARAMETER_BOOL_ARRAY`.
    pub bool_array_value: Vec<bool>,
    /// Set for `PARAMETER_INTEGER_ARRAY`.
    pub integer_array_value: Vec<i64>,
    /// Set for `PARAMETER_DOUBLE_ARRAY`.
    pub double_array_value: Vec<f64>,
    /// Set for `PARAMETER_STRING_ARRAY`.
    pub string_array_value: Vec<String>,
}

impl ParameterValueMsg {
    /// `rcl_interfaces/msg/ParameterType` constants.
    pub const PARAMETER_NOT_SET: u8 = 0;
    #[allow(missing_docs)]
    pub const PARAMETER_BOOL: u8 = 1;
    #[allow(missing_docs)]
    pub const PARAMETER_INTEGER: u8 = 2;
    #[allow(missing_docs)]
    pub const PARAMETER_DOUBLE: u8 = 3;
    #[allow(missing_docs)]
    pub const PARAMETER_STRING: u8 = 4;
    #[allow(missing_docs)]
    pub const PARAMETER_BYTE_ARRAY: u8 = 5;
    #[allow(missing_docs)]
    pub const PARAMETER_BOOL_ARRAY: u8 = 6;
    #[allow(missing_docs)]
    pub const PARAMETER_INTEGER_ARRAY: u8 = 7;
    #[allow(missing_docs)]
    pub const PARAMETER_DOUBLE_ARRAY: u8 = 8;
    #[allow(missing_docs)]
    pub const PARAMETER_STRING_ARRAY: u8 = 9;

    /// A bool value.
    pub fn bool(v: bool) -> Self {
        Self {
            r#type: Self::PARAMETER_BOOL,
            bool_value: v,
            ..Self::default()
        }
    }
    /// An integer value.
    pub fn integer(v: i64) -> Self {
        Self {
            r#type: Self::PARAMETER_INTEGER,
            integer_value: v,
            ..Self::default()
        }
    }
    /// A double value.
    pub fn double(v: f64) -> Self {
        Self {
            r#type: Self::PARAMETER_DOUBLE,
            double_value: v,
            ..Self::default()
        }
    }
    /// A string value.
    pub fn string(v: impl Into<String>) -> Self {
        Self {
            r#type: Self::PARAMETER_STRING,
            string_value: v.into(),
            ..Self::default()
        }
    }
    /// A byte array value.
    pub fn byte_array(v: Vec<u8>) -> Self {
        Self {
            r#type: Self::PARAMETER_BYTE_ARRAY,
            byte_array_value: v,
            ..Self::default()
        }
    }
    /// A bool array value.
    pub fn bool_array(v: Vec<bool>) -> Self {
        Self {
            r#type: Self::PARAMETER_BOOL_ARRAY,
            bool_array_value: v,
            ..Self::default()
        }
    }
    /// An integer array value.
    pub fn integer_array(v: Vec<i64>) -> Self {
        Self {
            r#type: Self::PARAMETER_INTEGER_ARRAY,
            integer_array_value: v,
            ..Self::default()
        }
    }
    /// A double array value.
    pub fn double_array(v: Vec<f64>) -> Self {
        Self {
            r#type: Self::PARAMETER_DOUBLE_ARRAY,
            double_array_value: v,
            ..Self::default()
        }
    }
    /// A string array value.
    pub fn string_array(v: Vec<String>) -> Self {
        Self {
            r#type: Self::PARAMETER_STRING_ARRAY,
            string_array_value: v,
            ..Self::default()
        }
    }
}

/// `rcl_interfaces/msg/Parameter`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Parameter {
    /// Full parameter name.
    pub name: String,
    /// Its value.
    pub value: ParameterValueMsg,
}

/// `rcl_interfaces/msg/ParameterEvent` (topic `/parameter_events`).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct ParameterEvent {
    /// When the event occurred.
    pub stamp: Time,
    /// Fully qualified node name.
    pub node: String,
    /// Parameters newly set.
    pub new_parameters: Vec<Parameter>,
    /// Parameters changed.
    pub changed_parameters: Vec<Parameter>,
    /// Parameters deleted.
    pub deleted_parameters: Vec<Parameter>,
}

/// `rcl_interfaces/msg/Log` (topic `/rosout`).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Log {
    /// When the message was generated.
    pub stamp: Time,
    /// Severity, one of the level constants.
    pub level: u8,
    /// Logger name.
    pub name: String,
    /// The message.
    pub msg: String,
    /// Source file.
    pub file: String,
    /// Source function.
    pub function: String,
    /// Source line.
    pub line: u32,
}

impl Log {
    /// Severity levels of `rcl_interfaces/msg/Log`.
    pub const DEBUG: u8 = 10;
    #[allow(missing_docs)]
    pub const INFO: u8 = 20;
    #[allow(missing_docs)]
    pub const WARN: u8 = 30;
    #[allow(missing_docs)]
    pub const ERROR: u8 = 40;
    #[allow(missing_docs)]
    pub const FATAL: u8 = 50;
}

/// `geometry_msgs/msg/Point`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    #[allow(missing_docs)]
    pub x: f64,
    #[allow(missing_docs)]
    pub y: f64,
    #[allow(missing_docs)]
    pub z: f64,
}

/// `geometry_msgs/msg/PointStamped` (e.g. an end point P of eq. (58)).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct PointStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The point.
    pub point: Point,
}
