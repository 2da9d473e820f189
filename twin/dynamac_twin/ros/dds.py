"""Cyclone DDS participants, QoS and ROS 2 topic naming for the twin.

ROS 2 (rmw_cyclonedds and ros2-client alike) names the DDS topic of ROS topic `/a/b`
`rt/a/b`, a service's request/reply topics `rq/<srv>Request` / `rr/<srv>Reply`, and writes
plain CDR (XCDR1); RustDDS reads nothing else, so every writer here asks for CDR v0.
"""

from __future__ import annotations

import os

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from .msgs import TYPE_HASHES

# Loopback only, no multicast: SPDP goes by unicast to 127.0.0.1, where Cyclone probes the
# ports of participant indices 0..MaxAutoParticipantIndex — the ports RustDDS listens on.
LOOPBACK_CONFIG = """<CycloneDDS><Domain id="any">
  <General>
    <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
    <AllowMulticast>false</AllowMulticast>
  </General>
  <Discovery>
    <ParticipantIndex>auto</ParticipantIndex>
    <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers>
  </Discovery>
</Domain></CycloneDDS>"""

# One Domain entity per domain id and process: Cyclone refuses a second dds_create_domain for
# an id, and participants of one process share it anyway.
_domains: dict[int, Domain] = {}


def participant(domain: int, loopback: bool = True) -> DomainParticipant:
    """A participant on `domain`. With `loopback` the loopback configuration above is used
    unless CYCLONEDDS_URI is set (the environment wins, as in our other DDS scripts);
    without it, Cyclone's defaults (or CYCLONEDDS_URI)."""
    if loopback and not os.environ.get("CYCLONEDDS_URI") and domain not in _domains:
        _domains[domain] = Domain(domain, LOOPBACK_CONFIG)
    return DomainParticipant(domain)


def _qos(reliable: bool, depth: int, transient_local: bool = False, userdata: bytes | None = None):
    policies = [
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        if reliable
        else Policy.Reliability.BestEffort,
        Policy.History.KeepLast(depth),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    ]
    if userdata:
        policies.append(Policy.Userdata(data=userdata))
    return Qos(*policies)


def best_effort(depth: int = 1, userdata: bytes | None = None) -> Qos:
    """Best-effort keep-last volatile: franka_ros2's state topics (`rclcpp::QoS(1)
    .best_effort()`), rclcpp's ClockQoS, and every reader of ours that must match writers of
    either reliability."""
    return _qos(False, depth, userdata=userdata)


def reliable(depth: int = 10, transient_local: bool = False, userdata: bytes | None = None) -> Qos:
    """Reliable keep-last, volatile unless asked (ROS 2's default profile is depth 10)."""
    return _qos(True, depth, transient_local, userdata)


def dds_topic_name(ros_topic: str, prefix: str = "rt") -> str:
    """ROS topic `/a/b` -> DDS topic `rt/a/b` (a relative name is taken from the root)."""
    return prefix + "/" + ros_topic.lstrip("/")


class Entities:
    """Topics, writers and readers of one participant; a DDS topic is created once per name
    (Cyclone allows one Topic per name and type in a participant)."""

    def __init__(self, dp: DomainParticipant):
        self.dp = dp
        self._topics: dict[str, Topic] = {}

    def topic(self, dds_name: str, ty) -> Topic:
        t = self._topics.get(dds_name)
        if t is None:
            t = self._topics[dds_name] = Topic(self.dp, dds_name, ty)
        return t

    def writer(self, ros_topic: str, ty, qos: Qos, prefix: str = "rt") -> DataWriter:
        return DataWriter(self.dp, self.topic(dds_topic_name(ros_topic, prefix), ty),
                          qos=with_type_hash(qos, ty))

    def reader(self, ros_topic: str, ty, qos: Qos, prefix: str = "rt") -> DataReader:
        return DataReader(self.dp, self.topic(dds_topic_name(ros_topic, prefix), ty),
                          qos=with_type_hash(qos, ty))


def with_type_hash(qos: Qos, ty) -> Qos:
    """`qos` with `typehash=RIHS01_…;` appended to its USER_DATA, as rmw_cyclonedds's
    create_readwrite_qos does (after any `serviceid=`/`clientid=`), so ROS 2 tools see the
    types' hashes. Types without a known hash are left as they are."""
    h = TYPE_HASHES.get(getattr(ty, "__idl_typename__", ""))
    if h is None:
        return qos
    extra = b""
    rest = []
    for p in qos:
        if isinstance(p, Policy.Userdata):
            extra = bytes(p.data)
        else:
            rest.append(p)
    return Qos(*rest, Policy.Userdata(data=extra + f"typehash={h};".encode()))


_next_test_domain = 0


def test_domain() -> int:
    """A domain id for one test: 100..199, from the pid and a per-process counter, so tests
    of one process never share a domain and parallel runs rarely do (ids stay below 233,
    Cyclone's limit for the default port mapping)."""
    global _next_test_domain
    _next_test_domain += 1
    return 100 + (os.getpid() * 7 + _next_test_domain) % 100
