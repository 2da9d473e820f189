"""The twin node's QoS contract and rates: current_pose is best-effort (a reliable reader gets
nothing, a best-effort reader gets every message), and every topic keeps its rate in sim
time."""

import json
import time

import numpy as np
import pytest
from cyclonedds.sub import DataReader

from dynamac_twin.ros import dds
from dynamac_twin.ros import msgs as m
from dynamac_twin.ros.node import ArmSnapshot, Rates, Snapshot, TwinNode, ground_truth

fresh_domain = dds.test_domain


def arm_state(k: int = 0, reflex=None) -> ArmSnapshot:
    return ArmSnapshot(q=np.linspace(-1, 1, 7) + 1e-3 * k, dq=np.full(7, 0.1), tau=np.arange(7.0),
                       ee_pos_base=np.array([0.4, 0.1 * k, 0.3]),
                       ee_quat_base=np.array([0.0, 1.0, 0.0, 0.0]), finger_width=0.06,
                       reflex=reflex)


def reader(dp, topic, ty, qos):
    return DataReader(dp, dds.Entities(dp).topic(dds.dds_topic_name(topic), ty), qos=qos)


def wait_matched(readers, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if all(r.get_matched_publications() for r in readers):
            return
        time.sleep(0.01)
    raise AssertionError("readers never matched the twin's writers")


def drain(r, n=10_000):
    out = []
    while True:
        got = r.take(N=1000)
        if not got:
            return out
        out += got
        if len(out) >= n:
            return out


def test_current_pose_is_best_effort_only():
    domain = fresh_domain()
    node = TwinNode(domain, True, ["left", "right"], [], Rates(pose_hz=0), camera=False)
    dp = dds.participant(domain, True)
    topic = "/left/franka_robot_state_broadcaster/current_pose"
    rel = reader(dp, topic, m.PoseStamped, dds.reliable(1000))
    be = reader(dp, topic, m.PoseStamped, dds.best_effort(1000))
    wait_matched([be])
    n = 300
    for k in range(n):
        node.publish(Snapshot(t_ns=k * 1_000_000, arms={"left": arm_state(k),
                                                         "right": arm_state(k)}))
    time.sleep(0.2)
    got = drain(be)
    assert [m.stamp_ns(s.header.stamp) for s in got] == [k * 1_000_000 for k in range(n)]
    assert got[5].header.frame_id == "left_fr3_link0"
    p, q = m.pose_arrays(got[5].pose)
    assert np.allclose(p, [0.4, 0.5, 0.3]) and np.allclose(q, [0, 1, 0, 0])
    assert rel.get_matched_publications() == [] and drain(rel) == []
    node.close()


def test_rates_are_kept_in_sim_time_and_stamps_are_sim_time():
    domain = fresh_domain()
    rates = Rates(pose_hz=250, gripper_hz=15, joint_states_hz=30, clock_hz=100,
                  objects_hz=100, ground_truth_hz=1)
    node = TwinNode(domain, True, ["left", "right"], ["cube"], rates)
    dp = dds.participant(domain, True)
    be = dds.best_effort(10_000)
    rs = {
        "pose": reader(dp, "/right/franka_robot_state_broadcaster/current_pose", m.PoseStamped, be),
        "measured": reader(dp, "/right/franka_robot_state_broadcaster/measured_joint_states",
                           m.JointState, be),
        "gripper": reader(dp, "/right/franka_gripper/joint_states", m.JointState, be),
        "joints": reader(dp, "/right/joint_states", m.JointState, be),
        "clock": reader(dp, "/clock", m.Clock, be),
        "cube": reader(dp, "/objects/cube/pose", m.PoseStamped, dds.reliable(10_000)),
        "truth": reader(dp, "/dynamac/ground_truth", m.String, dds.reliable(100)),
    }
    wait_matched(rs.values())
    node.set_ground_truth(ground_truth([{"arm": "left", "object": "cube", "start": 1.5,
                                         "end": 2.5}], []), publish_now=False)
    # 3 s of sim time in 0.7 ms physics steps (a step that divides no period), starting at
    # 10 s of sim time.
    t0, step = 10_000_000_000, 700_000
    t = t0
    cube = (np.array([0.5, 0.0, 0.02]), np.array([1.0, 0.0, 0.0, 0.0]))
    while t < t0 + 3_000_000_000:
        node.publish(Snapshot(t_ns=t, arms={"left": arm_state(), "right": arm_state()},
                              objects={"cube": cube}))
        t += step
    time.sleep(0.3)
    got = {k: drain(r) for k, r in rs.items()}
    counts = {k: len(v) for k, v in got.items()}
    want = {"pose": 750, "measured": 750, "gripper": 45, "joints": 90, "clock": 300,
            "cube": 300, "truth": 3}
    for k, n in want.items():
        assert abs(counts[k] - n) <= 1, (k, counts)
    # Stamps are sim time, on the snapshots' own times.
    stamps = [m.stamp_ns(s.header.stamp) for s in got["pose"]]
    assert stamps[0] == t0 and all((s - t0) % step == 0 for s in stamps)
    assert m.stamp_ns(got["clock"][-1].clock) > t0 + 2_900_000_000
    g = got["gripper"][0]
    assert g.name == ["fr3_finger_joint1", "fr3_finger_joint2"]
    assert g.position == pytest.approx([0.03, 0.03])
    j = got["joints"][0]
    assert len(j.name) == 9 and j.position[-2:] == pytest.approx([0.03, 0.03])
    ms = got["measured"][0]
    assert ms.name == [f"fr3_joint{i}" for i in range(1, 8)] and ms.effort == list(range(7))
    assert got["cube"][0].header.frame_id == "world"
    assert json.loads(got["truth"][-1].data)["grasps"][0]["object"] == "cube"
    node.close()


def test_markers_reflexes_and_camera():
    domain = fresh_domain()
    node = TwinNode(domain, True, ["left"], [], Rates(camera_hz=15), camera=True)
    dp = dds.participant(domain, True)
    rs = {
        "episode": reader(dp, "/dynamac/episode", m.String, dds.reliable(10)),
        "scene": reader(dp, "/dynamac/scene", m.String, dds.reliable(10)),
        "reflex": reader(dp, "/left/twin/reflex", m.String, dds.reliable(10)),
        "camera": reader(dp, "/camera/color/image_raw", m.Image, dds.best_effort(10)),
    }
    wait_matched(rs.values())
    assert node.matched_subscriptions("/dynamac/episode") == 1
    assert node.matched_subscriptions("/left/twin/reflex") == 1
    assert node.matched_subscriptions("/left/joint_states") == 0
    with pytest.raises(KeyError):
        node.matched_subscriptions("/nothing")
    img = np.zeros((4, 6, 3), np.uint8)
    img[1, 2] = (10, 20, 30)
    node.episode("start", 0, 5)
    for k, reflex in enumerate([None, "joint_torque_limit", "joint_torque_limit", None]):
        node.publish(Snapshot(t_ns=k * 30_000_000, arms={"left": arm_state(reflex=reflex)},
                              image=img))
    node.episode("end", 0, 400_000_000)
    node.scene(1, 500_000_000)
    time.sleep(0.2)
    ev = [json.loads(s.data) for s in drain(rs["episode"])]
    assert ev == [{"event": "start", "episode": 0, "stamp_ns": 5},
                  {"event": "end", "episode": 0, "stamp_ns": 400_000_000}]
    assert [json.loads(s.data) for s in drain(rs["scene"])] == [
        {"episode": 1, "stamp_ns": 500_000_000}]
    refl = [json.loads(s.data) for s in drain(rs["reflex"])]
    assert [(r["active"], r["reflex"]) for r in refl] == [(True, "joint_torque_limit"),
                                                          (False, None)]
    frames = drain(rs["camera"])
    assert len(frames) == 2  # 15 Hz of sim time: the frames at 0 and 90 ms, not 30 and 60
    f = frames[0]
    assert (f.height, f.width, f.encoding, f.step) == (4, 6, "rgb8", 18)
    assert bytes(f.data) == img.tobytes()
    with pytest.raises(ValueError):
        node.episode("pause", 0, 0)
    node.close()
