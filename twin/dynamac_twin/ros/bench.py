"""What the ROS side costs the twin per snapshot, measured on this machine:

    PYTHONPATH=twin python -m dynamac_twin.ros.bench [--domain D] [--snapshots N]

- `publish` with every topic due (2 arms, 3 objects, /clock: 12 messages), with nobody
  subscribed and with a recorder-like subscriber of every topic in another process (RTPS over
  127.0.0.1);
- one sim second at the default rates with pose at 100, 250 and 1000 Hz, physics at 1 kHz
  (one `publish` per step), with that subscriber: the ROS side's share of the real-time
  factor;
- one 640x480 camera frame;
- `GripperActionServer.spin_once` with nothing to do;
- `wait_commands`: wall time from deploy's write of the second arm's target to the wake-up.
Prints one JSON line. Loopback only.
"""

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from . import dds
from . import msgs as m
from .actions import GripperActionServer, GripperProgress
from .node import ArmSnapshot, Rates, Snapshot, TwinNode

ARMS = ["left", "right"]
OBJECTS = ["cube", "tray", "lid"]

_SUBSCRIBER = """
import sys, time
from cyclonedds._clayer import ddspy_take
from cyclonedds.core import InstanceState, SampleState, ViewState
from dynamac_twin.ros import dds, msgs as m
dp = dds.participant(int(sys.argv[1]), True)
e = dds.Entities(dp)
topics = [("/clock", m.Clock)] + [(f"/objects/{{o}}/pose", m.PoseStamped) for o in {objects!r}]
for a in {arms!r}:
    topics += [(f"/{{a}}/franka_robot_state_broadcaster/current_pose", m.PoseStamped),
               (f"/{{a}}/franka_robot_state_broadcaster/measured_joint_states", m.JointState),
               (f"/{{a}}/franka_gripper/joint_states", m.JointState),
               (f"/{{a}}/joint_states", m.JointState)]
rs = [e.reader(t, ty, dds.best_effort(1000)) for t, ty in topics]
ANY = SampleState.Any | ViewState.Any | InstanceState.Any
print("ready", flush=True)
n, end = 0, time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    for r in rs:
        n += len(ddspy_take(r._ref, ANY, 1000))  # raw: a Rust reader's cost, not Python's
    time.sleep(0.005)
print(n, flush=True)
"""


class _Idle:
    def start_move(self, *a):
        pass

    def start_grasp(self, *a):
        pass

    def poll(self, arm):
        return GripperProgress(True, 0.08, True)


def _arm(k):
    return ArmSnapshot(q=np.full(7, 0.1 + k), dq=np.zeros(7), tau=np.zeros(7),
                       ee_pos_base=np.array([0.4, 0.0, 0.3]),
                       ee_quat_base=np.array([0.0, 1.0, 0.0, 0.0]), finger_width=0.08)


def _publish_us(node, n, t0=0):
    objs = {o: (np.zeros(3), np.array([1.0, 0, 0, 0])) for o in OBJECTS}
    arms = {a: _arm(i) for i, a in enumerate(ARMS)}
    start = time.perf_counter()
    for i in range(n):
        node.publish(Snapshot(t_ns=t0 + i * 1_000_000, arms=arms, objects=objs))
    return (time.perf_counter() - start) / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, default=100 + os.getpid() % 100)
    ap.add_argument("--snapshots", type=int, default=3000)
    a = ap.parse_args(argv)
    all_due = Rates(pose_hz=0, gripper_hz=0, joint_states_hz=0, clock_hz=0, objects_hz=0,
                    camera_hz=0, ground_truth_hz=0)
    node = TwinNode(a.domain, True, ARMS, OBJECTS, all_due, camera=True)
    out = {"messages_per_snapshot": 4 * len(ARMS) + len(OBJECTS) + 1}
    _publish_us(node, 200)
    out["publish_us_no_subscriber"] = round(_publish_us(node, a.snapshots), 1)

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    env.pop("CYCLONEDDS_URI", None)
    sub = subprocess.Popen(
        [sys.executable, "-c", _SUBSCRIBER.format(arms=ARMS, objects=OBJECTS), str(a.domain),
         "30"], stdout=subprocess.PIPE, text=True, env=env)
    assert sub.stdout.readline().strip() == "ready"
    w = node._arm["left"].pose
    deadline = time.monotonic() + 10
    while not w.get_matched_subscriptions() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.5)
    _publish_us(node, 200, 10**9)
    out["publish_us_one_remote_subscriber"] = round(_publish_us(node, a.snapshots, 2 * 10**9), 1)
    # One sim second at the default rates, physics at 1 kHz (a publish call per step): what
    # the ROS side costs the real-time factor.
    for hz in (100.0, 250.0, 1000.0):
        paced = TwinNode(a.domain, True, ARMS, OBJECTS, Rates(pose_hz=hz), camera=False)
        time.sleep(0.5)  # let the subscriber match the new writers
        us = _publish_us(paced, 1000, 5 * 10**9)
        out[f"ms_per_sim_second_pose_{int(hz)}hz"] = round(us * 1000 / 1e3, 1)
        paced.close()
    sub.kill()
    sub.wait()

    img = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    start = time.perf_counter()
    for i in range(50):
        node._tick_camera.last = None
        node.publish(Snapshot(t_ns=10**10 + i, arms={}, image=img))
    out["camera_640x480_ms"] = round((time.perf_counter() - start) / 50 * 1e3, 2)

    srv = GripperActionServer(node.entities, ARMS, _Idle())
    start = time.perf_counter()
    for _ in range(2000):
        srv.spin_once()
    out["spin_once_idle_us"] = round((time.perf_counter() - start) / 2000 * 1e6, 1)

    dp = dds.participant(a.domain, True)
    e = dds.Entities(dp)
    ws = {arm: e.writer(f"/{arm}/cartesian_impedance_controller/equilibrium_pose",
                        m.PoseStamped, dds.best_effort(10)) for arm in ARMS}
    lat = []
    for k in range(50):
        node.take_commands()
        ws["left"].write(m.pose_stamped([0, 0, 0], [1, 0, 0, 0], k, "x"))
        sent = []

        def late(k=k, sent=sent):
            time.sleep(0.002)
            sent.append(time.perf_counter())
            ws["right"].write(m.pose_stamped([0, 0, 0], [1, 0, 0, 0], k, "x"))

        th = threading.Thread(target=late)
        th.start()
        ok = node.wait_commands(1.0)
        woke = time.perf_counter()
        th.join()
        if ok:
            lat.append((woke - sent[0]) * 1e6)
    out["wait_commands_wake_us_median"] = round(float(np.median(lat)), 1) if lat else None
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
