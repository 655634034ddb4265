//! `ros2msg` definition texts (see `docs/notes/mcap-rosbag2.md`).
//!
//! Each type's own text is its Jazzy `.msg` file with comments dropped (fields and constants
//! kept). A full definition is the root text followed by every dependency, each after a line of
//! 80 `=` and `MSG: pkg/Type`, in the order rosbag2's MCAP writer uses: depth-first pre-order,
//! each type's direct dependencies taken in alphabetical order, each type once.
//! A test rebuilds every full text from the own texts with that algorithm.

/// The separator line plus `MSG: <name>` line before a dependency block.
macro_rules! dep {
    ($name:literal) => {
        concat!(
            "================================================================================\n",
            "MSG: ",
            $name,
            "\n"
        )
    };
}

macro_rules! time_txt {
    () => {
        "int32 sec\nuint32 nanosec\n"
    };
}
macro_rules! header_txt {
    () => {
        "builtin_interfaces/Time stamp\nstring frame_id\n"
    };
}
macro_rules! joint_state_txt {
    () => {
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    };
}
macro_rules! dim_txt {
    () => {
        "string label\nuint32 size\nuint32 stride\n"
    };
}
macro_rules! layout_txt {
    () => {
        "MultiArrayDimension[] dim\nuint32 data_offset\n"
    };
}
macro_rules! f64_array_txt {
    () => {
        "MultiArrayLayout layout\nfloat64[] data\n"
    };
}
macro_rules! clock_txt {
    () => {
        "builtin_interfaces/Time clock\n"
    };
}
macro_rules! param_value_txt {
    () => {
        concat!(
            "uint8 type\n",
            "bool bool_value\n",
            "int64 integer_value\n",
            "float64 double_value\n",
            "string string_value\n",
            "byte[] byte_array_value\n",
            "bool[] bool_array_value\n",
            "int64[] integer_array_value\n",
            "float64[] double_array_value\n",
            "string[] string_array_value\n"
        )
    };
}
macro_rules! param_txt {
    () => {
        "string name\nParameterValue value\n"
    };
}
macro_rules! param_event_txt {
    () => {
        concat!(
            "builtin_interfaces/Time stamp\n",
            "string node\n",
            "Parameter[] new_parameters\n",
            "Parameter[] changed_parameters\n",
            "Parameter[] deleted_parameters\n"
        )
    };
}
macro_rules! log_txt {
    () => {
        concat!(
            "uint8 DEBUG=10\nuint8 INFO=20\nuint8 WARN=30\nuint8 ERROR=40\nuint8 FATAL=50\n\n",
            "builtin_interfaces/Time stamp\n",
            "uint8 level\n",
            "string name\n",
            "string msg\n",
            "string file\n",
            "string function\n",
            "uint32 line\n"
        )
    };
}
macro_rules! point_txt {
    () => {
        "float64 x\nfloat64 y\nfloat64 z\n"
    };
}
macro_rules! point_stamped_txt {
    () => {
        "std_msgs/Header header\nPoint point\n"
    };
}

/// Full definition of `builtin_interfaces/msg/Time`.
pub const TIME: &str = time_txt!();
/// Full definition of `std_msgs/msg/Header`.
pub const HEADER: &str = concat!(header_txt!(), dep!("builtin_interfaces/Time"), time_txt!());
/// Full definition of `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = concat!(
    joint_state_txt!(),
    dep!("std_msgs/Header"),
    header_txt!(),
    dep!("builtin_interfaces/Time"),
    time_txt!()
);
/// Full definition of `std_msgs/msg/MultiArrayDimension`.
pub const MULTI_ARRAY_DIMENSION: &str = dim_txt!();
/// Full definition of `std_msgs/msg/MultiArrayLayout`.
pub const MULTI_ARRAY_LAYOUT: &str = concat!(
    layout_txt!(),
    dep!("std_msgs/MultiArrayDimension"),
    dim_txt!()
);
/// Full definition of `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: &str = concat!(
    f64_array_txt!(),
    dep!("std_msgs/MultiArrayLayout"),
    layout_txt!(),
    dep!("std_msgs/MultiArrayDimension"),
    dim_txt!()
);
/// Full definition of `rosgraph_msgs/msg/Clock`.
pub const CLOCK: &str = concat!(clock_txt!(), dep!("builtin_interfaces/Time"), time_txt!());
/// Full definition of `rcl_interfaces/msg/ParameterValue`.
pub const PARAMETER_VALUE: &str = param_value_txt!();
/// Full definition of `rcl_interfaces/msg/Parameter`.
pub const PARAMETER: &str = concat!(
    param_txt!(),
    dep!("rcl_interfaces/ParameterValue"),
    param_value_txt!()
);
/// Full definition of `rcl_interfaces/msg/ParameterEvent`.
pub const PARAMETER_EVENT: &str = concat!(
    param_event_txt!(),
    dep!("builtin_interfaces/Time"),
    time_txt!(),
    dep!("rcl_interfaces/Parameter"),
    param_txt!(),
    dep!("rcl_interfaces/ParameterValue"),
    param_value_txt!()
);
/// Full definition of `rcl_interfaces/msg/Log`.
pub const LOG: &str = concat!(log_txt!(), dep!("builtin_interfaces/Time"), time_txt!());
/// Full definition of `geometry_msgs/msg/Point`.
pub const POINT: &str = point_txt!();
/// Full definition of `geometry_msgs/msg/PointStamped`.
pub const POINT_STAMPED: &str = concat!(
    point_stamped_txt!(),
    dep!("geometry_msgs/Point"),
    point_txt!(),
    dep!("std_msgs/Header"),
    header_txt!(),
    dep!("builtin_interfaces/Time"),
    time_txt!()
);

/// Each known type's own `.msg` text (no dependencies), keyed by its full ROS type name.
pub(crate) const OWN_TEXTS: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", time_txt!()),
    ("std_msgs/msg/Header", header_txt!()),
    ("sensor_msgs/msg/JointState", joint_state_txt!()),
    ("std_msgs/msg/MultiArrayDimension", dim_txt!()),
    ("std_msgs/msg/MultiArrayLayout", layout_txt!()),
    ("std_msgs/msg/Float64MultiArray", f64_array_txt!()),
    ("rosgraph_msgs/msg/Clock", clock_txt!()),
    ("rcl_interfaces/msg/ParameterValue", param_value_txt!()),
    ("rcl_interfaces/msg/Parameter", param_txt!()),
    ("rcl_interfaces/msg/ParameterEvent", param_event_txt!()),
    ("rcl_interfaces/msg/Log", log_txt!()),
    ("geometry_msgs/msg/Point", point_txt!()),
    ("geometry_msgs/msg/PointStamped", point_stamped_txt!()),
];

/// RIHS01 type hashes (REP 2011, Jazzy). Recomputed here from the type descriptions with the
/// rosidl algorithm, which reproduces the JointState, Float64MultiArray and Clock hashes of the
/// notes; each also matches the value published by independent ROS 2 tooling.
pub(crate) mod hash {
    pub const TIME: &str =
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197";
    pub const HEADER: &str =
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01";
    pub const JOINT_STATE: &str =
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e";
    pub const MULTI_ARRAY_DIMENSION: &str =
        "RIHS01_5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe";
    pub const MULTI_ARRAY_LAYOUT: &str =
        "RIHS01_4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6";
    pub const FLOAT64_MULTI_ARRAY: &str =
        "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f";
    pub const CLOCK: &str =
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564";
    pub const PARAMETER_VALUE: &str =
        "RIHS01_115fc089a387e23c7ecd3525c9189c379109119d6ab82e8dfbde0fdf6a7f9b68";
    pub const PARAMETER: &str =
        "RIHS01_ddfe6442cffc462317adb5c92536a7b6dd55858c5c3e1e328165a6b73c2831af";
    pub const PARAMETER_EVENT: &str =
        "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204";
    pub const LOG: &str = "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac";
    pub const POINT: &str =
        "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881";
    pub const POINT_STAMPED: &str =
        "RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897";
}
