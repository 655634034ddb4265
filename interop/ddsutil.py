"""Shared DDS plumbing of the interop scripts (Eclipse Cyclone DDS, Python binding).

- The participant joins domain ``ROS_DOMAIN_ID`` (default 0) and, unless ``CYCLONEDDS_URI`` is
  already set, is confined to the loopback interface (no packet leaves the machine; run the
  scripts inside a loopback-only network namespace all the same, see README.md).
- QoS of DESIGN.md's topic table: reliable, volatile, keep last 10; data representation XCDR1.
- Discovery waits poll the matched statuses (no blind sleeps).
- Messages become JSON with ROS field names; non-finite floats become the strings
  "NaN", "Infinity", "-Infinity" (strict JSON).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time

# Cyclone reads its configuration when the first participant is created, so this must be set
# before that (importing the module is fine).
LOOPBACK_CONFIG = (
    "<CycloneDDS><Domain><General><Interfaces>"
    '<NetworkInterface name="lo"/>'
    "</Interfaces></General></Domain></CycloneDDS>"
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


class UsageError(Exception):
    """A bad command line or environment; the scripts exit 2 with this message."""


def domain_id() -> int:
    """``ROS_DOMAIN_ID`` (default 0), as ROS 2 reads it (an empty value means 0)."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if raw == "":
        return 0
    try:
        value = int(raw)
    except ValueError:
        raise UsageError(f"ROS_DOMAIN_ID={raw!r} is not an integer") from None
    if not 0 <= value <= 232:
        raise UsageError(f"ROS_DOMAIN_ID={value} is outside 0..232")
    return value


def participant() -> DomainParticipant:
    """A participant on ``ROS_DOMAIN_ID``, on loopback unless ``CYCLONEDDS_URI`` says otherwise."""
    if not os.environ.get("CYCLONEDDS_URI"):
        os.environ["CYCLONEDDS_URI"] = LOOPBACK_CONFIG
    return DomainParticipant(domain_id())


def qos(reliability: str = "reliable", durability: str = "volatile", depth: int = 10) -> Qos:
    """Endpoint QoS; the default is DESIGN.md's: reliable, volatile, keep last 10, XCDR1."""
    if reliability == "reliable":
        rel = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
    elif reliability == "best_effort":
        rel = Policy.Reliability.BestEffort
    else:
        raise UsageError(f"reliability must be reliable or best_effort, not {reliability!r}")
    if durability == "volatile":
        dur = Policy.Durability.Volatile
    elif durability == "transient_local":
        dur = Policy.Durability.TransientLocal
    else:
        raise UsageError(f"durability must be volatile or transient_local, not {durability!r}")
    if depth < 1:
        raise UsageError(f"history depth must be >= 1, not {depth}")
    return Qos(
        rel,
        dur,
        Policy.History.KeepLast(depth),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def wait_until(predicate, timeout_s: float | None, poll_s: float = 0.005) -> bool:
    """Polls ``predicate`` until it is true (True) or ``timeout_s`` passes (False).
    ``timeout_s`` None waits forever."""
    end = None if timeout_s is None else time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if end is not None and time.monotonic() >= end:
            return False
        time.sleep(poll_s)


def writer_matched(writer) -> int:
    """How many readers the writer is matched with now."""
    return writer.get_publication_matched_status().current_count


def reader_matched(reader) -> int:
    """How many writers the reader is matched with now."""
    return reader.get_subscription_matched_status().current_count


def _float_json(x: float):
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    return x


def to_jsonable(obj):
    """A message (IDL dataclass) as plain JSON data with ROS field names."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, float):
        return _float_json(obj)
    return obj


def from_jsonable(cls, data):
    """The message ``cls`` (IDL dataclass) from JSON data with ROS field names; missing fields
    keep their defaults. "NaN"/"Infinity"/"-Infinity" are accepted for floats."""
    import typing

    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__}: expected a JSON object, got {data!r}")
    hints = typing.get_type_hints(cls, include_extras=True)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ValueError(f"{cls.__name__} has no field(s) {sorted(unknown)} (fields: {sorted(names)})")
    return cls(**{k: _convert(hints[k], v, f"{cls.__name__}.{k}") for k, v in data.items()})


def _convert(hint, value, where):
    from cyclonedds.idl import types as t

    if dataclasses.is_dataclass(hint):
        return from_jsonable(hint, value)
    meta = getattr(hint, "__metadata__", None)
    base = getattr(hint, "__origin__", hint)
    if meta and isinstance(meta[0], t.sequence):
        if not isinstance(value, list):
            raise ValueError(f"{where}: expected a list, got {value!r}")
        return [_convert(meta[0].subtype, v, where) for v in value]
    if meta and meta[0] in ("float32", "float64"):
        base = float
    if base is float:
        if isinstance(value, str) and value in ("NaN", "Infinity", "-Infinity"):
            return float(value.replace("Infinity", "inf"))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if base is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where}: expected an integer, got {value!r}")
        return value
    if base is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true/false, got {value!r}")
        return value
    if base is str:
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def die(message: str, code: int = 1) -> None:
    """Prints ``message`` to stderr and exits with ``code``."""
    print(message, file=sys.stderr, flush=True)
    sys.exit(code)
