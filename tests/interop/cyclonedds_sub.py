#!/usr/bin/env python3
"""An independent DDS subscriber (Eclipse CycloneDDS, not ROS and not RustDDS) standing in for
the controllers a robot runs: it reads the command topics `dynamac deploy` publishes under the
ROS 2 naming (`rt/...`, `pkg::msg::dds_::Type_`) and prints, as one JSON line, per topic the
number of samples and the last one decoded.

Usage: cyclonedds_sub.py --domain D --seconds S --arm left [--namespace /left]
"""
import argparse
import json
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.domain import DomainParticipant
from cyclonedds.core import Qos, Policy
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint32
import cyclonedds.idl.annotations as annotate
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

# The loopback configuration and the message types shared with the recorder's publisher.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../recorder/interop"))
from cyclonedds_pub import LOOPBACK_CONFIG, Header, Pose, PoseStamped  # noqa: E402


@dataclass
@annotate.final
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
@annotate.final
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
@annotate.final
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header
    twist: Twist


@dataclass
@annotate.final
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64


@dataclass
@annotate.final
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: uint32
    stride: uint32


@dataclass
@annotate.final
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@dataclass
@annotate.final
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float64]


def describe(m):
    if isinstance(m, PoseStamped):
        p, q = m.pose.position, m.pose.orientation
        return {"frame_id": m.header.frame_id, "p": [p.x, p.y, p.z], "q": [q.w, q.x, q.y, q.z]}
    if isinstance(m, TwistStamped):
        v, w = m.twist.linear, m.twist.angular
        return {"frame_id": m.header.frame_id, "v": [v.x, v.y, v.z], "w": [w.x, w.y, w.z]}
    if isinstance(m, Float64):
        return {"data": m.data}
    if isinstance(m, Float64MultiArray):
        return {"dims": [[d.label, d.size, d.stride] for d in m.layout.dim],
                "data": list(m.data)}
    return {}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--namespace", default="/left")
    a = ap.parse_args()
    os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK_CONFIG)
    dp = DomainParticipant(a.domain)
    # Best-effort keep-last: what a controller subscribes with, and what matches the node's
    # best-effort writers.
    qos = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100),
              Policy.Durability.Volatile,
              Policy.DataRepresentation(use_cdrv0_representation=True))
    ns = a.namespace
    topics = {
        ns + "/cartesian_impedance_controller/equilibrium_pose": PoseStamped,
        ns + "/servo_node/delta_twist_cmds": TwistStamped,
        ns + "/dynamac/gripper_command": Float64,
        ns + "/dynamac/target_covariance": Float64MultiArray,
    }
    readers = {t: DataReader(dp, Topic(dp, "rt" + t, ty), qos=qos) for t, ty in topics.items()}
    out = {t: {"count": 0, "last": None} for t in topics}
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        for t, r in readers.items():
            for m in r.take(N=100):
                out[t]["count"] += 1
                out[t]["last"] = describe(m)
        time.sleep(0.005)
    print(json.dumps(out))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
