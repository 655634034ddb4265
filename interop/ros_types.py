"""ROS 2 message and service types as Cyclone DDS (Python) IDL dataclasses.

Names follow the ROS 2 DDS mapping (as every ROS 2 RMW and ros2-client use):
message ``pkg/msg/Name`` is DDS type ``pkg::msg::dds_::Name_``; service ``pkg/srv/Name`` has
request/response types ``pkg::srv::dds_::Name_Request_`` / ``pkg::srv::dds_::Name_Response_``.
Topic ``/joint_states`` is DDS topic ``rt/joint_states``; service ``/node/set_parameters`` uses
``rq/node/set_parametersRequest`` and ``rr/node/set_parametersReply``.

All structs are final (no XTypes headers), so Cyclone writes them as plain XCDR1, which is what
ROS 2 and RustDDS use (RustDDS refuses XCDR2 writers).

Field names and order are those of the ROS .msg/.srv definitions (DESIGN.md "Parts"; rcl_interfaces).
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

# ----------------------------------------------------------------------- builtin_interfaces


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


# ----------------------------------------------------------------------- std_msgs


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: t.uint32 = 0
    stride: t.uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: t.sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: t.uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: t.sequence[t.float64] = field(default_factory=list)


# ----------------------------------------------------------------------- sensor_msgs


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: t.sequence[str] = field(default_factory=list)
    position: t.sequence[t.float64] = field(default_factory=list)
    velocity: t.sequence[t.float64] = field(default_factory=list)
    effort: t.sequence[t.float64] = field(default_factory=list)


# ----------------------------------------------------------------------- rosgraph_msgs


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


# ----------------------------------------------------------------------- rcl_interfaces/msg


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time = field(default_factory=Time)
    level: t.uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: t.uint32 = 0


# rcl_interfaces/msg/ParameterType constants
PARAMETER_NOT_SET = 0
PARAMETER_BOOL = 1
PARAMETER_INTEGER = 2
PARAMETER_DOUBLE = 3
PARAMETER_STRING = 4
PARAMETER_BYTE_ARRAY = 5
PARAMETER_BOOL_ARRAY = 6
PARAMETER_INTEGER_ARRAY = 7
PARAMETER_DOUBLE_ARRAY = 8
PARAMETER_STRING_ARRAY = 9


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: t.uint8 = PARAMETER_NOT_SET
    bool_value: bool = False
    integer_value: t.int64 = 0
    double_value: t.float64 = 0.0
    string_value: str = ""
    byte_array_value: t.sequence[t.uint8] = field(default_factory=list)
    bool_array_value: t.sequence[bool] = field(default_factory=list)
    integer_array_value: t.sequence[t.int64] = field(default_factory=list)
    double_array_value: t.sequence[t.float64] = field(default_factory=list)
    string_array_value: t.sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    stamp: Time = field(default_factory=Time)
    node: str = ""
    new_parameters: t.sequence[Parameter] = field(default_factory=list)
    changed_parameters: t.sequence[Parameter] = field(default_factory=list)
    deleted_parameters: t.sequence[Parameter] = field(default_factory=list)


@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: t.float64 = 0.0
    to_value: t.float64 = 0.0
    step: t.float64 = 0.0


@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: t.int64 = 0
    to_value: t.int64 = 0
    step: t.uint64 = 0


@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str = ""
    type: t.uint8 = PARAMETER_NOT_SET
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    # ROS: FloatingPointRange[<=1], IntegerRange[<=1]
    floating_point_range: t.sequence[FloatingPointRange, 1] = field(default_factory=list)
    integer_range: t.sequence[IntegerRange, 1] = field(default_factory=list)


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: t.sequence[str] = field(default_factory=list)
    prefixes: t.sequence[str] = field(default_factory=list)


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


# ----------------------------------------------------------------------- rcl_interfaces/srv


@dataclass
class ListParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    prefixes: t.sequence[str] = field(default_factory=list)
    depth: t.uint64 = 0  # 0 = DEPTH_RECURSIVE


@dataclass
class ListParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    result: ListParametersResult = field(default_factory=ListParametersResult)


@dataclass
class GetParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    names: t.sequence[str] = field(default_factory=list)


@dataclass
class GetParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    values: t.sequence[ParameterValue] = field(default_factory=list)


@dataclass
class SetParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    parameters: t.sequence[Parameter] = field(default_factory=list)


@dataclass
class SetParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    results: t.sequence[SetParametersResult] = field(default_factory=list)


# ----------------------------------------------------------------------- lookup tables

#: ROS message type name -> dataclass (both "pkg/msg/Name" and "pkg/Name" are accepted by
#: :func:`message_type`).
MESSAGE_TYPES = {
    "builtin_interfaces/msg/Time": Time,
    "std_msgs/msg/Header": Header,
    "std_msgs/msg/MultiArrayDimension": MultiArrayDimension,
    "std_msgs/msg/MultiArrayLayout": MultiArrayLayout,
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "sensor_msgs/msg/JointState": JointState,
    "rosgraph_msgs/msg/Clock": Clock,
    "rcl_interfaces/msg/Log": Log,
    "rcl_interfaces/msg/ParameterValue": ParameterValue,
    "rcl_interfaces/msg/Parameter": Parameter,
    "rcl_interfaces/msg/ParameterEvent": ParameterEvent,
    "rcl_interfaces/msg/ParameterDescriptor": ParameterDescriptor,
    "rcl_interfaces/msg/ListParametersResult": ListParametersResult,
    "rcl_interfaces/msg/SetParametersResult": SetParametersResult,
}

#: ROS service name -> (request dataclass, response dataclass)
SERVICE_TYPES = {
    "rcl_interfaces/srv/ListParameters": (ListParameters_Request, ListParameters_Response),
    "rcl_interfaces/srv/GetParameters": (GetParameters_Request, GetParameters_Response),
    "rcl_interfaces/srv/SetParameters": (SetParameters_Request, SetParameters_Response),
}


def message_type(ros_name: str):
    """The dataclass of a ROS message type name ("std_msgs/msg/Float64MultiArray" or
    "std_msgs/Float64MultiArray"). Raises KeyError for an unknown name."""
    parts = ros_name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    key = "/".join(parts)
    if key not in MESSAGE_TYPES:
        raise KeyError(
            f"unknown message type '{ros_name}' (known: {', '.join(sorted(MESSAGE_TYPES))})"
        )
    return MESSAGE_TYPES[key]


def _normalize(name: str) -> str:
    """A ROS name without leading/trailing slashes; refuses '~' and empty names."""
    n = name.strip()
    if not n or n == "/" or "~" in n or "//" in n:
        raise ValueError(f"invalid ROS name '{name}'")
    return n.strip("/")


def topic_dds_name(ros_topic: str) -> str:
    """``/joint_states`` -> ``rt/joint_states`` (a relative name is taken from the root)."""
    return "rt/" + _normalize(ros_topic)


def service_dds_names(node: str, service: str) -> tuple[str, str]:
    """(request topic, reply topic) of service ``<node>/<service>``:
    ``("/rodr_controller", "set_parameters")`` ->
    ``("rq/rodr_controller/set_parametersRequest", "rr/rodr_controller/set_parametersReply")``."""
    base = _normalize(node) + "/" + _normalize(service)
    return f"rq/{base}Request", f"rr/{base}Reply"
