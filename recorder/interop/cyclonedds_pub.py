#!/usr/bin/env python3
"""An independent DDS publisher (Eclipse CycloneDDS, not ROS and not RustDDS) standing in for
franka_ros2: PoseStamped and JointState on the ROS 2 topic naming (`rt/...`) with the ROS 2
DDS type names (`geometry_msgs::msg::dds_::PoseStamped_`), so our recorder can be checked
against a DDS stack it does not share code with.

Usage: cyclonedds_pub.py --domain D --go GO_FILE [--rate 1000] [--seconds 10]

Phases:
  1. warm-up: one message per topic every 20 ms (wall-clock stamps) until GO_FILE exists, so
     the recorder can discover us and see every topic alive before its episode starts;
  2. run: `rate` Hz for `seconds`, message i of every topic stamped `base + i * period`
     exactly (integer ns), so the recorder's file can be checked for every single index.
At the end one JSON line is printed: {"base_ns", "period_ns", "count", "topics", "late"}
("late": run steps that started more than one period behind schedule).

Transport: loopback only, no multicast; discovery by unicast SPDP to 127.0.0.1 (CycloneDDS
probes the participant-index ports 0..MaxAutoParticipantIndex, where RustDDS listens).
The environment's CYCLONEDDS_URI wins if set.
"""
import argparse
import json
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.domain import DomainParticipant
from cyclonedds.core import Qos, Policy
from cyclonedds.util import duration
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint32
import cyclonedds.idl.annotations as annotate
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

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


# The ROS 2 messages as rosidl_typesupport lays them out for DDS: final structs, fields in
# .msg order, type names `pkg::msg::dds_::Type_`.
@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
@annotate.final
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
@annotate.final
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
@annotate.final
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@dataclass
@annotate.final
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


def stamp(ns):
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--go", required=True, help="start the timed run once this file exists")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--warmup-timeout", type=float, default=60.0)
    ap.add_argument("--ee-topic", default="/franka_robot_state_broadcaster/current_pose")
    ap.add_argument("--gripper-topic", default="/franka_gripper/joint_states")
    ap.add_argument("--joints-topic", default="/joint_states")
    a = ap.parse_args()
    os.environ.setdefault("CYCLONEDDS_URI", LOOPBACK_CONFIG)

    dp = DomainParticipant(a.domain)
    # Reliable keep-last (franka_ros2 publishes best-effort; a best-effort reader matches a
    # reliable writer too, and reliable makes any loss the reader's, not the wire's). XCDR1
    # (plain CDR): what ROS 2 writes and what RustDDS reads.
    qos = Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
        Policy.History.KeepLast(1000),
        Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )

    def writer(topic, ty):
        # ROS 2 maps topic /a/b to DDS topic rt/a/b.
        return DataWriter(dp, Topic(dp, "rt" + topic, ty), qos=qos)

    ee = writer(a.ee_topic, PoseStamped)
    grip = writer(a.gripper_topic, JointState)
    joints = writer(a.joints_topic, JointState)
    fingers = ["fr3_finger_joint1", "fr3_finger_joint2"]
    arm = [f"fr3_joint{i}" for i in range(1, 8)]

    def publish(ns, i):
        k = i * 1e-3
        ee.write(PoseStamped(
            header=Header(stamp=stamp(ns), frame_id="world"),
            pose=Pose(position=Point(x=0.4 + 1e-6 * i, y=-0.2, z=0.3 + 0.01 * k),
                      orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))))
        w = 0.04 + 0.03 * ((i % 2000) / 2000.0)
        grip.write(JointState(header=Header(stamp=stamp(ns), frame_id=""), name=fingers,
                              position=[w / 2, w / 2], velocity=[], effort=[]))
        joints.write(JointState(header=Header(stamp=stamp(ns), frame_id=""), name=arm,
                                position=[0.0] * 7, velocity=[], effort=[]))

    t0 = time.monotonic()
    while not os.path.exists(a.go):
        if time.monotonic() - t0 > a.warmup_timeout:
            print(json.dumps({"error": "go file never appeared"}))
            return 2
        publish(time.time_ns(), 0)
        time.sleep(0.02)

    period_ns = int(round(1e9 / a.rate))
    count = int(round(a.seconds * a.rate))
    base = time.time_ns() + 50_000_000
    start = time.monotonic() + 0.05
    late = 0
    for i in range(count):
        due = start + i * period_ns * 1e-9
        now = time.monotonic()
        if due > now:
            # Sleep most of the way, spin the rest: sleep alone overshoots by ~60 us.
            if due - now > 0.0005:
                time.sleep(due - now - 0.0004)
            while time.monotonic() < due:
                pass
        elif now - due > period_ns * 1e-9:
            late += 1
        publish(base + i * period_ns, i)
    # Let reliable retransmits finish before the participant goes away.
    time.sleep(1.0)
    print(json.dumps({"base_ns": base, "period_ns": period_ns, "count": count,
                      "topics": [a.ee_topic, a.gripper_topic, a.joints_topic], "late": late,
                      "elapsed_s": time.monotonic() - start}))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
