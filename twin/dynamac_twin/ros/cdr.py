"""Hand-written plain-CDR (XCDR1, little endian) encoders for the high-rate messages.

Why: cyclonedds-python's generic serializer costs ~35 us for a PoseStamped and ~55 us for a
JointState, which alone would cap a two-arm twin near 1.5 kHz of messages per wall second;
`struct.pack` does the same bytes in a few microseconds. The bytes are checked against the
generic serializer of the `msgs` types in tests/test_ros_wire.py, so the two cannot drift.
Offsets align relative to the start of the data, after the 4-byte encapsulation header, as
CDR (and every ROS 2 middleware) does.
"""

from __future__ import annotations

from struct import Struct

from cyclonedds._clayer import ddspy_write

CDR_LE = b"\x00\x01\x00\x00"
_U32 = Struct("<I")
_TIME = Struct("<iI")
_POSE = Struct("<7d")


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
            self.b += Struct(f"<{n}d").pack(*xs)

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


def joint_state(t_ns: int, frame_id: str, names, position, velocity, effort) -> bytes:
    c = Cdr()
    c.header(t_ns, frame_id)
    c.strings(names)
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
