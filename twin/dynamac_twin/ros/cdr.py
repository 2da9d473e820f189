"""Hand-written plain-CDR (XCDR1, little endian) encoders for the high-rate messages, and
decoders for the commands the twin takes every control period.

Why: cyclonedds-python's generic serializer costs ~35 us for a PoseStamped and ~55 us for a
JointState, which alone would cap a two-arm twin near 1.5 kHz of messages per wall second;
`struct.pack` does the same bytes in a few microseconds, and `struct.unpack_from` reads them
back in as few (its deserializer takes ~50 us a PoseStamped). The bytes are checked against the
generic serializer of the `msgs` types in tests/test_ros_wire.py, so the two cannot drift.
Offsets align relative to the start of the data, after the 4-byte encapsulation header, as
CDR (and every ROS 2 middleware) does.
"""

from __future__ import annotations

from struct import Struct

import numpy as np
from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import DDSException, InstanceState, SampleState, ViewState

from . import msgs

CDR_LE = b"\x00\x01\x00\x00"
_U32 = Struct("<I")
_TIME = Struct("<iI")
_POSE = Struct("<7d")
_F64 = Struct("<d")
_ANY = SampleState.Any | ViewState.Any | InstanceState.Any


class Cdr:
    __slots__ = ("b",)

    def __init__(self):
        self.b = bytearray(CDR_LE)

    def align(self, n: int) -> None:
        pad = -(len(self.b) - 4) % n
        if pad:
            self.b += b"\0" * pad

    def time(self, sec: int, nanosec: int) -> None:
        self.align(4)
        self.b += _TIME.pack(sec, nanosec)

    def string(self, s: str) -> None:
        data = s.encode()
        self.align(4)
        self.b += _U32.pack(len(data) + 1)
        self.b += data
        self.b += b"\0"

    def strings(self, xs) -> None:
        self.align(4)
        self.b += _U32.pack(len(xs))
        for s in xs:
            self.string(s)

    def f64s(self, xs) -> None:
        n = len(xs)
        self.align(4)
        self.b += _U32.pack(n)
        if n:
            self.align(8)
            self.b += _f64s(n).pack(*xs)

    def header(self, t_ns: int, frame_id: str) -> None:
        self.time(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        self.string(frame_id)

    def bytes(self) -> bytes:
        # Cyclone wants whole 4-byte words; cyclonedds-python pads the same way.
        self.align(4)
        return bytes(self.b)


def pose_stamped(t_ns: int, frame_id: str, pos, quat_wxyz) -> bytes:
    c = Cdr()
    c.header(t_ns, frame_id)
    c.align(8)
    c.b += _POSE.pack(float(pos[0]), float(pos[1]), float(pos[2]), float(quat_wxyz[1]),
                      float(quat_wxyz[2]), float(quat_wxyz[3]), float(quat_wxyz[0]))
    return c.bytes()


_F64S: dict[int, Struct] = {}


def _f64s(n: int) -> Struct:
    st = _F64S.get(n)
    if st is None:
        st = _F64S[n] = Struct(f"<{n}d")
    return st


# The bytes of a JointState up to its arrays, per (frame_id, names): the same every message
# of a topic, and encoding seven names each time was most of the message's cost.
_JOINT_PREFIX: dict[tuple[str, tuple[str, ...]], bytes] = {}


def joint_state(t_ns: int, frame_id: str, names, position, velocity, effort) -> bytes:
    key = (frame_id, tuple(names))
    prefix = _JOINT_PREFIX.get(key)
    if prefix is None:
        c = Cdr()
        c.header(0, frame_id)
        c.strings(names)
        if len(_JOINT_PREFIX) > 64:
            _JOINT_PREFIX.clear()
        prefix = _JOINT_PREFIX[key] = bytes(c.b)
    c = Cdr.__new__(Cdr)
    c.b = bytearray(prefix)
    c.b[4:12] = _TIME.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
    c.f64s(position)
    c.f64s(velocity)
    c.f64s(effort)
    return c.bytes()


def image(t_ns: int, frame_id: str, height: int, width: int, encoding: str, step: int,
          data: bytes) -> bytes:
    c = Cdr()
    c.header(t_ns, frame_id)
    c.align(4)
    c.b += _U32.pack(height) + _U32.pack(width)
    c.string(encoding)
    c.b += b"\0"  # is_bigendian
    c.align(4)
    c.b += _U32.pack(step) + _U32.pack(len(data))
    c.b += data
    return c.bytes()


def clock(t_ns: int) -> bytes:
    return CDR_LE + _TIME.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def write_raw(writer, payload: bytes) -> None:
    """Write an already serialized sample (with its encapsulation header) on a DataWriter of
    the matching type: cyclonedds-python's own write path minus its serializer."""
    ret = ddspy_write(writer._ref, payload)
    if ret < 0:
        raise RuntimeError(f"dds_write failed ({ret}) on {writer!r}")


def take_raw(reader, n: int) -> list[bytes]:
    """Take up to `n` samples and return the valid ones still serialized (with their
    encapsulation header): cyclonedds-python's take minus its deserializer. A writer that
    goes away leaves an invalid sample (the instance state, no data); it is dropped."""
    ret = ddspy_take(reader._ref, _ANY, n)
    if isinstance(ret, int):
        raise DDSException(ret, f"Occurred while taking data in {reader!r}")
    return [data for data, info in ret if info.valid_data]


def read_pose_stamped(b: bytes) -> tuple[np.ndarray, np.ndarray, int]:
    """(position, quaternion w x y z, stamp ns) of a serialized geometry_msgs/PoseStamped.
    Plain little-endian CDR is read here; any other encoding goes through the generic
    deserializer."""
    if b[:4] != CDR_LE:
        s = msgs.PoseStamped.deserialize(b)
        return (*msgs.pose_arrays(s.pose), msgs.stamp_ns(s.header.stamp))
    sec, nsec = _TIME.unpack_from(b, 4)
    (n,) = _U32.unpack_from(b, 12)
    off = 12 + n  # end of frame_id, relative to the data's start
    off += -off % 8
    x, y, z, qx, qy, qz, qw = _POSE.unpack_from(b, 4 + off)
    return np.array([x, y, z]), np.array([qw, qx, qy, qz]), sec * 1_000_000_000 + nsec


def read_float64(b: bytes) -> float:
    """The value of a serialized std_msgs/Float64 (see `read_pose_stamped` on encodings)."""
    if b[:4] != CDR_LE:
        return float(msgs.Float64.deserialize(b).data)
    return _F64.unpack_from(b, 4)[0]
