#!/usr/bin/env python3
"""Write a rosbag2 bag (MCAP storage) with `rosbags`, as a third-party recording to import.

Usage: write_rosbags.py OUT_DIR

Creates OUT_DIR/bag/ (metadata.yaml + bag.mcap, rosbag2 format 9) holding
  /left/franka_robot_state_broadcaster/current_pose   PoseStamped, 200 Hz
  /right/franka_robot_state_broadcaster/current_pose  PoseStamped, 200 Hz
  /left|right/franka_gripper/joint_states             JointState (fr3_finger_joint1/2), 50 Hz
  /tf                                                 TFMessage (cup, bowl and a distractor), 100 Hz
  /chatter                                            std_msgs/String (must be ignored)
and OUT_DIR/expected.json with the values written, stamps relative to the first stamp, so the
Rust test can compare its import exactly. Log times jitter after the stamps and the right arm's
messages are written with a constant 3 ms latency, to check that stamps (not log times) are used.
"""
import json
import math
import sys
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

T0 = 1_700_000_123_000_000_000


def quat(k, phase):
    # Unit quaternion about a tilted axis, [x, y, z, w].
    ang = 0.7 * k + phase
    ax = [math.sin(phase), math.cos(phase), 0.5]
    n = math.sqrt(sum(a * a for a in ax))
    s = math.sin(ang / 2)
    return [ax[0] / n * s, ax[1] / n * s, ax[2] / n * s, math.cos(ang / 2)]


def main():
    out = Path(sys.argv[1])
    ts = get_typestore(Stores.ROS2_HUMBLE)
    PoseStamped = ts.types["geometry_msgs/msg/PoseStamped"]
    Pose = ts.types["geometry_msgs/msg/Pose"]
    Point = ts.types["geometry_msgs/msg/Point"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    JointState = ts.types["sensor_msgs/msg/JointState"]
    TFMessage = ts.types["tf2_msgs/msg/TFMessage"]
    TransformStamped = ts.types["geometry_msgs/msg/TransformStamped"]
    Transform = ts.types["geometry_msgs/msg/Transform"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    String = ts.types["std_msgs/msg/String"]
    import numpy as np

    def hdr(ns, frame):
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame)

    expected = {"arms": {}, "frames": {}}
    msgs = []  # (log_time, conn_key, msg)
    for arm, phase, lat in [("left", 0.0, 0), ("right", 1.0, 3_000_000)]:
        ee = []
        for i in range(400):
            ns = T0 + i * 5_000_000
            k = i * 0.005
            p = [0.4 + 0.1 * math.sin(k), -0.3 + phase * 0.6, 0.2 + 0.05 * k]
            q = quat(k, phase)
            m = PoseStamped(header=hdr(ns, "world"), pose=Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                                                               orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))
            msgs.append((ns + lat + (i % 7) * 100_000, f"{arm}_ee", m))
            ee.append({"t": (ns - T0) / 1e9, "p": p, "q": q})
        grip = []
        for i in range(100):
            ns = T0 + i * 20_000_000
            w = 0.04 + 0.03 * math.sin(i * 0.1 + phase)
            m = JointState(header=hdr(ns, ""), name=["fr3_finger_joint1", "fr3_finger_joint2"],
                           position=np.array([w / 2, w / 2]), velocity=np.array([0.0, 0.0]), effort=np.array([]))
            msgs.append((ns + lat + 50_000, f"{arm}_grip", m))
            grip.append({"t": (ns - T0) / 1e9, "v": w})
        expected["arms"][arm] = {"ee": ee, "gripper": grip}
    for name in ["cup", "bowl"]:
        expected["frames"][name] = []
    for i in range(200):
        ns = T0 + i * 10_000_000
        transforms = []
        for name, phase in [("cup", 2.0), ("bowl", 3.0), ("camera", 4.0)]:
            p = [0.5 + 0.01 * i * (phase - 1), 0.1 * phase, 0.0]
            q = quat(i * 0.01, phase)
            transforms.append(TransformStamped(
                header=hdr(ns, "world"), child_frame_id=name,
                transform=Transform(translation=Vector3(x=p[0], y=p[1], z=p[2]),
                                    rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))))
            if name in expected["frames"]:
                expected["frames"][name].append({"t": (ns - T0) / 1e9, "p": p, "q": q})
        msgs.append((ns + 200_000, "tf", TFMessage(transforms=transforms)))
    for i in range(20):
        msgs.append((T0 + i * 100_000_000, "chatter", String(data=f"hello {i}")))
    msgs.sort(key=lambda m: m[0])

    bag = out / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {
            "left_ee": w.add_connection("/left/franka_robot_state_broadcaster/current_pose", PoseStamped.__msgtype__, typestore=ts),
            "right_ee": w.add_connection("/right/franka_robot_state_broadcaster/current_pose", PoseStamped.__msgtype__, typestore=ts),
            "left_grip": w.add_connection("/left/franka_gripper/joint_states", JointState.__msgtype__, typestore=ts),
            "right_grip": w.add_connection("/right/franka_gripper/joint_states", JointState.__msgtype__, typestore=ts),
            "tf": w.add_connection("/tf", TFMessage.__msgtype__, typestore=ts),
            "chatter": w.add_connection("/chatter", String.__msgtype__, typestore=ts),
        }
        for log, key, m in msgs:
            w.write(conns[key], log, ts.serialize_cdr(m, m.__msgtype__))
    (out / "expected.json").write_text(json.dumps(expected))
    print(f"wrote {bag} with {len(msgs)} messages")


if __name__ == "__main__":
    main()
