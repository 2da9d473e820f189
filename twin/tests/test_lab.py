"""The lab on the network: a late joiner learns the calibration and the task (transient-local,
as tf2's static broadcaster), and the published TCP is in each arm's base frame."""

import json
import time

import numpy as np
import pytest
from cyclonedds.sub import DataReader

from dynamac_twin.geom import quat_mul, quat_to_mat
from dynamac_twin.lab import Lab, LabOptions
from dynamac_twin.ros import dds
from dynamac_twin.ros import msgs as m
from dynamac_twin.ros.node import TASK_TOPIC, TF_STATIC_TOPIC
from dynamac_twin.tasks import task
from dynamac_twin.tracker import TrackerSpec


def take_one(r, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = [s for s in r.take(N=10) if getattr(s, "sample_info", None) is None
               or s.sample_info.valid_data]
        if got:
            return got[-1]
        time.sleep(0.02)
    raise AssertionError("nothing arrived")


def test_a_late_joiner_gets_the_bases_and_the_task():
    domain = dds.test_domain()
    lab = Lab(task("handover"), LabOptions(domain=domain, loopback=True))
    try:
        dp = dds.participant(domain, True)
        e = dds.Entities(dp)
        late = dds.reliable(1, transient_local=True)
        tf = DataReader(dp, e.topic(dds.dds_topic_name(TF_STATIC_TOPIC), m.TFMessage), qos=late)
        ann = DataReader(dp, e.topic(dds.dds_topic_name(TASK_TOPIC), m.String), qos=late)
        msg = take_one(tf)
        frames = {t.child_frame_id: t for t in msg.transforms}
        assert set(frames) == {"left_fr3_link0", "right_fr3_link0"}
        for arm, base in lab.world.spec.bases.items():
            t = frames[f"{arm}_fr3_link0"]
            assert t.header.frame_id == "world"
            got = [t.transform.translation.x, t.transform.translation.y,
                   t.transform.translation.z]
            assert np.allclose(got, base.pos)
            r = t.transform.rotation
            assert np.allclose([r.w, r.x, r.y, r.z], base.quat())
        a = json.loads(take_one(ann).data)
        assert a == {"source": "dynamac_twin", "task": "handover", "arms": ["left", "right"],
                     "objects": ["cube"], "symmetries": {"cube": 4}, "jaw_symmetry": 2}
    finally:
        lab.close()


def test_published_tcp_is_in_the_base_frame():
    lab = Lab(task("handover"), LabOptions(), network=False)
    w = lab.world
    w.reset()
    w.step(10)
    snap = lab.snapshot()
    for arm, base in w.spec.bases.items():
        p_world, q_world = w.tcp(arm)
        a = snap.arms[arm]
        # base * tcp_in_base == tcp in the world, and they differ (the bases are turned).
        assert np.allclose(quat_to_mat(base.quat()) @ a.ee_pos_base + base.pos, p_world)
        assert np.allclose(np.abs(quat_mul(base.quat(), a.ee_quat_base) @ q_world), 1.0)
        assert np.linalg.norm(a.ee_pos_base - p_world) > 0.1


def test_a_taught_demonstration_does_not_depend_on_the_wait_before_it():
    """`teach` first idles the lab until a recorder listens, for as long as wall time makes
    it. What demonstration k sends, instant by instant from its start, must not depend on that
    wait: two bench runs of one seed recorded different demonstrations (tracker errors drawn
    during the wait, publish instants on the lab's clock) and trained different models."""
    from dynamac_twin.cli import begin_lesson, rehearse
    from dynamac_twin.teacher import teach

    t = task("handover")
    attempt = rehearse(t, 3, 1)
    assert attempt is not None

    def recorded(idle_steps: int) -> list:
        lab = Lab(t, LabOptions(seed=3), network=False)
        w = lab.world
        for _ in range(idle_steps):  # waiting for a recorder: stepping and publishing
            w.step(1)
            lab.due_snapshot()
        teacher = begin_lesson(lab, t, 3, 1, attempt)
        t0 = lab.now_ns()
        out = []

        def on_tick() -> None:
            s = lab.due_snapshot()
            if s is not None:
                out.append((s.t_ns - t0, {n: (p.round(12), q.round(12))
                                          for n, (p, q) in s.objects.items()},
                            {n: a.ee_pos_base.round(12) for n, a in s.arms.items()}))

        teach(w, teacher, limit=2.0, on_tick=on_tick)  # the first 2 s of it
        lab.close()
        return out

    a, b = recorded(0), recorded(1237)
    assert len(a) == len(b) > 100
    for (ta, oa, ea), (tb, ob, eb) in zip(a, b, strict=True):
        assert abs(ta - tb) <= 2  # ns: the scenes start at other instants of the lab's clock
        assert oa.keys() == ob.keys()
        assert all(np.array_equal(oa[n][0], ob[n][0]) and np.array_equal(oa[n][1], ob[n][1])
                   for n in oa)
        assert all(np.array_equal(ea[n], eb[n]) for n in ea)
    assert any(not o for _, o, _ in a)  # the tracker's gaps are in it too


@pytest.mark.parametrize("stride", [1, 2])  # 2: teach publishes every other 2 ms step
def test_every_period_of_a_scene_is_sent_whatever_instant_the_scene_began(stride):
    """The lab decides what is due on the scene's clock, and the node's rates ticked on the
    lab's clock across scenes. A scene that began 6 or 8 ms into a 10 ms period then sent
    every other 100 Hz sample for seconds at a time (200 of 301 periods here, publishing
    every 4 ms): two recorded demonstrations had 27 % fewer poses and object poses than the
    same demonstrations in another run."""
    t = task("handover")
    # A perfect tracker: its gaps would leave periods without object poses on purpose.
    lab = Lab(t, LabOptions(domain=dds.test_domain(), loopback=True,
                            tracker=TrackerSpec.perfect()))
    try:
        w = lab.world
        inst = t.sample(np.random.default_rng(0))
        for idle in (0, 4, 618, 1236, 1501):  # scene starts at other phases of the period
            for _ in range(idle):
                w.step(1)
                lab.publish()
            lab.new_scene(inst)
            before = dict(lab.node.published)
            for _ in range(int(round(3.0 / w.dt)) // stride + 1):
                lab.publish()
                w.step(stride)
            sent = {k: v - before.get(k, 0) for k, v in lab.node.published.items()}
            periods = 301  # scene instants 0, 10 ms, ..., 3.0 s
            assert sent["pose"] == 2 * 2 * periods, (idle, sent)  # two arms, pose and joints
            assert sent["objects"] == len(t.tracked) * periods, (idle, sent)
            assert sent["joint_states"] == 2 * 91, (idle, sent)  # 30 Hz: 0, 33.3 ms, ..., 3 s
    finally:
        lab.close()


def test_a_scene_sees_the_same_objects_however_long_the_lab_ran_before_it():
    """The tracker compared times on the lab's clock, where `t - latency` rounds one way 88 s
    into a run and the other at 0 s: 108 of a 3 s scene's 301 reports came from a sample one
    period older or newer than the same scene's alone (µm here, the cube at rest)."""
    t = task("handover")
    inst = t.sample(np.random.default_rng(3))

    def seen(before_s: float) -> list:
        lab = Lab(t, LabOptions(seed=3), network=False)
        w = lab.world
        if before_s:
            lab.new_scene(inst)
            while w.time < before_s:
                w.step(5)
                lab.due_snapshot()
        lab.new_scene(inst, tracker_rng=np.random.default_rng([3, 7, 7]))
        out = []
        while w.time < 3.0:
            s = lab.due_snapshot()
            if s is not None:
                out.append({n: (p.copy(), q.copy()) for n, (p, q) in s.objects.items()})
            w.step(5)
        lab.close()
        return out

    a, b = seen(0.0), seen(88.2)
    assert len(a) == len(b) > 250
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert x.keys() == y.keys(), k
        assert all(np.array_equal(x[n][0], y[n][0]) and np.array_equal(x[n][1], y[n][1])
                   for n in x), k
