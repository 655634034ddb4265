#!/usr/bin/env python3
"""Like `ros2 param list|get|set`: calls a node's rcl_interfaces parameter services over Cyclone DDS.

Speaks the service form ros2-client serves (the RPC-over-DDS "Enhanced" mapping, as Fast DDS
uses): the request payload is the plain request struct, no 16-byte request header, on
rq/<node>/<service>Request; the reply is the plain response struct on rr/<node>/<service>Reply.
The server (ros2-client 0.12.1, service/wrappers.rs) takes the request id from the request's
RELATED_SAMPLE_IDENTITY inline QoS, or, when that is absent as here (Cyclone's API cannot set
it), from the request sample's own writer GUID and sequence number; it sends the reply to every
reader of the reply topic with that id in RELATED_SAMPLE_IDENTITY inline QoS, which Cyclone's
API does not expose. So replies cannot be matched by id here: this client takes the first reply
of the right shape that arrives after its request (one client at a time per node). If no reply
comes within --resend seconds (a request or reply sent before the other side had matched us),
the request is sent again, until --timeout.

With --mapping cyclone it speaks rmw_cyclonedds_cpp's form instead (ros_types_cyclone.py): a
16-byte header (client id, sequence number) before the request struct, echoed before the reply,
and a reply is kept only when its header is this client's. --mapping truncated sends a `list`
request too short for that header (a mapping no server knows): no reply is expected.

Output (one JSON line on stdout):
  list -> {"names": [...]}
  get  -> {"values": {"name": value, ...}}   (null for a parameter that is not set / not declared)
  set  -> {"successful": bool, "reason": "..."}
Exit codes: 0 the call completed (even if the node refused the value), 1 no service matched or
no reply within --timeout (message on stderr), 2 usage error. See README.md.
"""

import argparse
import json
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import ddsutil  # noqa: E402
import ros_types as rt  # noqa: E402
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

TYPE_NAMES = {
    "bool": rt.PARAMETER_BOOL,
    "integer": rt.PARAMETER_INTEGER,
    "double": rt.PARAMETER_DOUBLE,
    "string": rt.PARAMETER_STRING,
    "byte_array": rt.PARAMETER_BYTE_ARRAY,
    "bool_array": rt.PARAMETER_BOOL_ARRAY,
    "integer_array": rt.PARAMETER_INTEGER_ARRAY,
    "double_array": rt.PARAMETER_DOUBLE_ARRAY,
    "string_array": rt.PARAMETER_STRING_ARRAY,
}


def parse_args(argv):
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--node", default=argparse.SUPPRESS, help="node name, e.g. /rodr_controller")
    common.add_argument("--timeout", type=float, default=argparse.SUPPRESS,
                        help="seconds for discovery + reply (default 10)")
    common.add_argument("--resend", type=float, default=argparse.SUPPRESS,
                        help="resend the request after this many seconds without reply (default 1)")
    common.add_argument("--mapping", choices=["fastrtps", "cyclone", "truncated"], default=argparse.SUPPRESS,
                        help="request/reply mapping: fastrtps (default; plain structs), cyclone "
                             "(rmw_cyclonedds_cpp's 16-byte header), truncated (a broken request)")
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                                parents=[common])
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", parents=[common], help="list the node's parameter names")
    g = sub.add_parser("get", parents=[common], help="get parameter values")
    g.add_argument("names", nargs="+", metavar="NAME")
    s = sub.add_parser("set", parents=[common], help="set one parameter")
    s.add_argument("name", metavar="NAME")
    s.add_argument("value", metavar="VALUE", help="JSON (e.g. 0.5, [1.0, 2.0], \"harmonic\", true); "
                                                  "text that is not JSON is taken as a string")
    s.add_argument("--type", choices=sorted(TYPE_NAMES), default=None, help="force the ROS parameter type")
    a = p.parse_args(argv)
    a.node = getattr(a, "node", None)
    a.timeout = getattr(a, "timeout", 10.0)
    a.resend = getattr(a, "resend", 1.0)
    a.mapping = getattr(a, "mapping", "fastrtps")
    if a.mapping == "truncated" and a.cmd != "list":
        p.error("--mapping truncated: only with list")
    if not a.node:
        p.error("--node is required")
    if not a.timeout > 0 or not a.resend > 0:
        p.error("--timeout and --resend must be > 0")
    return a


# ----------------------------------------------------------------------------- values


class BadValue(ValueError):
    pass


def _is_int(x):
    return isinstance(x, int) and not isinstance(x, bool)


def _is_num(x):
    return _is_int(x) or isinstance(x, float)


def _to_float(x, what):
    if isinstance(x, str) and x in ("NaN", "nan", "Infinity", "inf", "-Infinity", "-inf"):
        return float(x.replace("Infinity", "inf"))
    if not _is_num(x):
        raise BadValue(f"{what}: {json.dumps(x)} is not a number")
    return float(x)


def _to_int(x, what):
    if _is_int(x):
        return x
    if isinstance(x, float) and math.isfinite(x) and x == int(x):
        return int(x)
    raise BadValue(f"{what}: {json.dumps(x)} is not an integer")


def parse_value(text: str, type_name):
    """A ParameterValue from the command line VALUE (JSON, else a plain string) and --type."""
    try:
        parsed = json.loads(text)
    except ValueError:
        parsed = text
    if type_name is None:
        if isinstance(parsed, bool):
            type_name = "bool"
        elif _is_int(parsed):
            type_name = "integer"
        elif isinstance(parsed, float):
            type_name = "double"
        elif isinstance(parsed, str):
            type_name = "string"
        elif isinstance(parsed, list):
            if not parsed:
                raise BadValue("an empty list needs --type (e.g. --type double_array)")
            if all(isinstance(x, bool) for x in parsed):
                type_name = "bool_array"
            elif all(_is_int(x) for x in parsed):
                type_name = "integer_array"
            elif all(_is_num(x) for x in parsed):
                type_name = "double_array"
            elif all(isinstance(x, str) for x in parsed):
                type_name = "string_array"
            else:
                raise BadValue(f"{text}: a list of mixed types; give --type")
        else:
            raise BadValue(f"{text}: not a parameter value (null and objects are not)")
    v = rt.ParameterValue(type=TYPE_NAMES[type_name])
    if type_name == "bool":
        if not isinstance(parsed, bool):
            raise BadValue(f"{text}: not true/false")
        v.bool_value = parsed
    elif type_name == "integer":
        v.integer_value = _to_int(parsed, text)
    elif type_name == "double":
        v.double_value = _to_float(parsed, text)
    elif type_name == "string":
        v.string_value = parsed if isinstance(parsed, str) else text
    else:
        if not isinstance(parsed, list):
            raise BadValue(f"{text}: --type {type_name} needs a JSON list")
        if type_name == "double_array":
            v.double_array_value = [_to_float(x, text) for x in parsed]
        elif type_name == "integer_array":
            v.integer_array_value = [_to_int(x, text) for x in parsed]
        elif type_name == "bool_array":
            if not all(isinstance(x, bool) for x in parsed):
                raise BadValue(f"{text}: not a list of true/false")
            v.bool_array_value = parsed
        elif type_name == "string_array":
            if not all(isinstance(x, str) for x in parsed):
                raise BadValue(f"{text}: not a list of strings")
            v.string_array_value = parsed
        elif type_name == "byte_array":
            ints = [_to_int(x, text) for x in parsed]
            if not all(0 <= x <= 255 for x in ints):
                raise BadValue(f"{text}: bytes are 0..255")
            v.byte_array_value = ints
    return v


def value_to_json(v: rt.ParameterValue):
    """A ParameterValue as plain JSON data (null for NOT_SET)."""
    t = v.type
    out = {
        rt.PARAMETER_NOT_SET: None,
        rt.PARAMETER_BOOL: v.bool_value,
        rt.PARAMETER_INTEGER: v.integer_value,
        rt.PARAMETER_DOUBLE: v.double_value,
        rt.PARAMETER_STRING: v.string_value,
        rt.PARAMETER_BYTE_ARRAY: list(v.byte_array_value),
        rt.PARAMETER_BOOL_ARRAY: list(v.bool_array_value),
        rt.PARAMETER_INTEGER_ARRAY: list(v.integer_array_value),
        rt.PARAMETER_DOUBLE_ARRAY: list(v.double_array_value),
        rt.PARAMETER_STRING_ARRAY: list(v.string_array_value),
    }.get(t, {"unknown_type": t})
    return ddsutil.to_jsonable(out)


# ----------------------------------------------------------------------------- the call


def call(dp, node: str, service: str, req_cls, resp_cls, request, accept, timeout: float,
         resend: float, stop):
    """Sends ``request`` to <node>/<service> and returns the first reply for which
    ``accept(reply)`` is true, or exits 1 on timeout."""
    rq, rr = rt.service_dds_names(node, service)
    qos = ddsutil.qos("reliable", "volatile", 10)
    writer = DataWriter(dp, Topic(dp, rq, req_cls), qos=qos)
    reader = DataReader(dp, Topic(dp, rr, resp_cls), qos=qos)
    end = time.monotonic() + timeout
    found = ddsutil.wait_until(
        lambda: stop["flag"] or (ddsutil.writer_matched(writer) > 0 and ddsutil.reader_matched(reader) > 0),
        timeout,
    )
    if not found or stop["flag"]:
        ddsutil.die(
            f"param_client: no service {node.rstrip('/')}/{service} within {timeout} s "
            f"({rq}: {ddsutil.writer_matched(writer)} readers matched, "
            f"{rr}: {ddsutil.reader_matched(reader)} writers matched)"
        )
    ws = WaitSet(dp)
    ws.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
    reader.take(N=1000)  # nothing before our request belongs to us
    sends = 0
    while not stop["flag"]:
        now = time.monotonic()
        if now >= end:
            break
        writer.write(request)
        sends += 1
        resend_at = min(end, now + resend)
        while not stop["flag"] and (now := time.monotonic()) < resend_at:
            ws.wait(int((resend_at - now) * 1e9))
            for s in reader.take(N=100):
                if s.sample_info.valid_data and accept(s):
                    return s
    ddsutil.die(f"param_client: no reply from {node.rstrip('/')}/{service} within {timeout} s "
                f"({sends} request(s) sent on {rq})")


def service_types(mapping: str):
    """The service types of `mapping`, the header fields a request carries, and the test a
    reply's header must pass."""
    if mapping == "fastrtps":
        return rt, {}, lambda r: True
    import random

    import ros_types_cyclone as rc
    if mapping == "truncated":
        return rc, {}, lambda r: True
    guid, seq = random.getrandbits(64), 1
    header = {"rmw_client_guid": guid, "rmw_sequence_number": seq}
    return rc, header, lambda r: r.rmw_client_guid == guid and r.rmw_sequence_number == seq


def main(argv=None) -> int:
    a = parse_args(argv)
    try:
        rt.service_dds_names(a.node, "x")
        value = parse_value(a.value, a.type) if a.cmd == "set" else None
    except ValueError as e:
        ddsutil.die(f"param_client: {e}", 2)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    try:
        dp = ddsutil.participant()
    except ddsutil.UsageError as e:
        ddsutil.die(f"param_client: {e}", 2)

    types, header, accept_header = service_types(a.mapping)
    if a.cmd == "list":
        req_cls = types.Truncated_ListParameters_Request if a.mapping == "truncated" else types.ListParameters_Request
        request = req_cls(**header) if a.mapping == "truncated" else req_cls(prefixes=[], depth=0, **header)
        reply = call(dp, a.node, "list_parameters", req_cls, types.ListParameters_Response,
                     request, accept_header, a.timeout, a.resend, stop)
        out = {"names": list(reply.result.names)}
    elif a.cmd == "get":
        reply = call(dp, a.node, "get_parameters", types.GetParameters_Request, types.GetParameters_Response,
                     types.GetParameters_Request(names=list(a.names), **header),
                     lambda r: accept_header(r) and len(r.values) == len(a.names), a.timeout, a.resend, stop)
        out = {"values": {n: value_to_json(v) for n, v in zip(a.names, reply.values)}}
    else:
        req = types.SetParameters_Request(parameters=[rt.Parameter(name=a.name, value=value)], **header)
        reply = call(dp, a.node, "set_parameters", types.SetParameters_Request, types.SetParameters_Response,
                     req, lambda r: accept_header(r) and len(r.results) == 1, a.timeout, a.resend, stop)
        r = reply.results[0]
        out = {"successful": bool(r.successful), "reason": r.reason}
    print(json.dumps(out, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
