"""rcl_interfaces parameter service types in rmw_cyclonedds_cpp's request/reply form.

rmw_cyclonedds_cpp (serdata.hpp, ``cdds_request_header_t``) writes a 16-byte header inside every
request and reply payload, before the service struct: ``uint64 guid`` (the client's own id; a
client keeps only replies with its id) and ``int64 seq`` (the request's number, echoed in the
reply). The DDS type names are the ROS ones (ros_types.py), so these structs match the same
topics; import this module instead of those classes, never both in one process.
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

from ros_types import ListParametersResult, Parameter, ParameterValue, SetParametersResult


@dataclass
class ListParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    rmw_client_guid: t.uint64 = 0
    rmw_sequence_number: t.int64 = 0
    prefixes: t.sequence[str] = field(default_factory=list)
    depth: t.uint64 = 0


@dataclass
class ListParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    rmw_client_guid: t.uint64 = 0
    rmw_sequence_number: t.int64 = 0
    result: ListParametersResult = field(default_factory=ListParametersResult)


@dataclass
class GetParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    rmw_client_guid: t.uint64 = 0
    rmw_sequence_number: t.int64 = 0
    names: t.sequence[str] = field(default_factory=list)


@dataclass
class GetParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    rmw_client_guid: t.uint64 = 0
    rmw_sequence_number: t.int64 = 0
    values: t.sequence[ParameterValue] = field(default_factory=list)


@dataclass
class SetParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    rmw_client_guid: t.uint64 = 0
    rmw_sequence_number: t.int64 = 0
    parameters: t.sequence[Parameter] = field(default_factory=list)


@dataclass
class SetParameters_Response(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    rmw_client_guid: t.uint64 = 0
    rmw_sequence_number: t.int64 = 0
    results: t.sequence[SetParametersResult] = field(default_factory=list)


@dataclass
class Truncated_ListParameters_Request(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    """A request too short for the header (4 bytes): a mapping no server knows."""
    junk: t.uint32 = 0
