"""Tasks judge from the physics; conditions do what their definitions say; the tracker errs
as specified."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dynamac_twin.conditions import Displace, Push, Teleport
from dynamac_twin.control import Mode
from dynamac_twin.geom import angle_between, quat_to_mat
from dynamac_twin.scene import SceneSpec
from dynamac_twin.tasks import task
from dynamac_twin.teacher import Teacher, teach
from dynamac_twin.tracker import Tracker, TrackerSpec
from dynamac_twin.world import World


def placed(name: str, seed: int = 0):
    t = task(name)
    w = World(SceneSpec(bodies=t.bodies(), camera=False))
    rng = np.random.default_rng(seed)
    inst = t.sample(rng)
    w.reset()
    t.place(w, inst)
    mujoco.mj_forward(w.model, w.data)
    return t, w, inst, rng


def test_unknown_task_names_the_known_ones():
    with pytest.raises(ValueError, match="handover"):
        task("store_bottle")


def test_handover_taught_succeeds_and_its_midpoints_do_not():
    t, w, inst, rng = placed("handover", seed=0)
    assert not t.judge(w).success  # the cube is on the table
    for a in w.arms.values():
        a.mode = Mode.GRAVITY
    teacher = Teacher(w, t.lesson(w, inst, rng), rng)
    verdicts = []

    def watch():
        if w.holding("left", "cube") and w.holding("right", "cube"):
            verdicts.append(t.judge(w))

    assert teach(w, teacher, on_tick=watch)
    # While both hands hold it, it is not handed over yet.
    assert verdicts and not any(v.success for v in verdicts)
    assert all("giving hand" in v.reason for v in verdicts)
    assert t.judge(w).success, t.judge(w)
    # Drop it: not a success any more.
    pos, quat = w.object_pose("cube")
    w.grippers["right"].move(w.model, 0.08, 0.1)
    w.step(1000)
    v = t.judge(w)
    assert not v.success and "receiving hand" in v.reason


def test_handover_instances_vary_as_the_paper_randomises_them():
    t = task("handover")
    rng = np.random.default_rng(3)
    insts = [t.sample(rng) for _ in range(20)]
    cubes = np.array([i.objects["cube"][0] for i in insts])
    places = np.array([i.params["handover"] for i in insts])
    assert cubes[:, :2].std(axis=0).min() > 0.03
    assert places.std(axis=0).min() > 0.03


def test_a_push_moves_the_cube_through_the_physics():
    _, w, _, _ = placed("handover")
    p0 = w.object_pose("cube")[0]
    push = Push("cube", 0.2, 1.0, np.array([0.08, 0.0, 0.0]))
    while w.time < 2.0:
        push.step(w)
        w.step(w.substeps)
    moved = w.object_pose("cube")[0] - p0
    assert abs(moved[0] - 0.08) < 0.015 and abs(moved[1]) < 0.015, moved
    assert push.fired_at is not None and abs(push.fired_at - 0.2) < 0.01


@pytest.mark.parametrize("name", ["store_item", "handover", "sweep_blocks", "lift_jointly"])
def test_a_push_takes_the_object_to_the_displaced_place(name):
    """`dynamic` drags the object by its displacement. A spring alone stopped where its pull
    fell below static friction: the 8 kg cabinet ended 2.8 cm short of every push, the tray
    1.6 cm. The arms stand at rest, so only friction holds the object."""
    t, w, _, _ = placed(name)
    for ep in range(6):
        rng = np.random.default_rng([0, 1_000_000 + ep])
        inst = t.sample(rng)
        push = t.perturbation("dynamic", rng)
        w.reset()
        t.place(w, inst)
        mujoco.mj_forward(w.model, w.data)
        p0 = w.object_pose(push.body)[0].copy()
        while w.time < push.start + push.duration + push.settle + 0.5:
            push.step(w)
            w.step(w.substeps)
        moved = w.object_pose(push.body)[0] - p0
        assert np.linalg.norm(moved[:2] - push.displacement[:2]) < 0.006, (ep, moved)
        assert push.moved is not None and "it moved" in push.describe()


def test_a_teleport_displaces_at_once():
    _, w, _, _ = placed("handover")
    p0 = w.object_pose("cube")[0]
    tp = Teleport("cube", 0.1, np.array([0.0, -0.07, 0.0]))
    while w.time < 0.12:
        tp.step(w)
        w.step(1)
    w.step(0)
    mujoco.mj_forward(w.model, w.data)
    assert np.allclose(w.object_pose("cube")[0] - p0, [0.0, -0.07, 0.0], atol=2e-3)


def test_a_displaced_path_stays_displaced():
    _, w, _, _ = placed("handover")
    arm = w.arms["left"]
    p0, q0 = w.tcp("left")
    d = Displace("left", lambda w: w.time > 0.5, np.array([0.0, 0.0, 0.06]))
    while w.time < 3.0:
        off = d.step(w).get("left", np.zeros(3))
        arm.set_equilibrium(p0 + off, q0, w.time)
        w.step(5)
    assert abs(w.tcp("left")[0][2] - p0[2] - 0.06) < 0.005


def test_tracker_errs_as_specified():
    spec = TrackerSpec(noise_m=0.001, noise_deg=0.5, latency_s=0.01, gap_s=0.05,
                       gaps_per_s=0.2)
    tr = Tracker(spec, np.random.default_rng(1))
    q = np.array([1.0, 0.0, 0.0, 0.0])
    errs, angles, gaps, lags = [], [], 0, []
    dt = 0.01
    for k in range(20000):
        t = k * dt
        seen = tr.observe(t, {"cube": (np.array([t, 0.0, 0.0]), q)}, dt)
        if not seen:
            gaps += 1
            continue
        p, qq = seen["cube"]
        lags.append(t - p[0])
        errs.append(p[1:])
        angles.append(angle_between(q, qq))
    errs = np.array(errs)
    assert abs(errs.std() - 0.001) < 0.0001
    # The angle of a 3-D rotation of 0.5 deg per axis: Maxwell, rms 0.5 deg * sqrt(3).
    rms = math.degrees(math.sqrt(np.mean(np.square(angles))))
    assert abs(rms - 0.5 * math.sqrt(3)) < 0.05
    assert abs(np.median(lags) - 0.01) < 0.002
    # About one 50 ms gap per 5 s: 5 missing samples in 500.
    assert 0.005 < gaps / 20000 < 0.02


def test_the_trackers_report_depends_on_sim_time_only():
    """The lab re-publishes an instant while it waits for deploy's answer, as often as wall
    time makes it: asked again at the same instant, the tracker gives the same report and
    draws nothing, so the next instants' errors do not depend on how long the wait was. A
    scene given its own stream errs the same whatever came before it."""
    spec = TrackerSpec(noise_m=0.001, noise_deg=0.5, latency_s=0.01, gap_s=0.05,
                       gaps_per_s=5.0)
    q = np.array([1.0, 0.0, 0.0, 0.0])

    def run(repeats: int, before: int = 0) -> list:
        tr = Tracker(spec, np.random.default_rng(1))
        for k in range(before):  # another scene served first
            tr.observe(k * 0.01, {"cube": (np.zeros(3), q)}, 0.01)
        tr.reset(np.random.default_rng([3, 7, 1]))
        out = []
        for k in range(300):
            t = 100.0 + k * 0.01
            truth = {"cube": (np.array([t, 0.0, 0.0]), q)}
            seen = [tr.observe(t, truth, 0.01 if r == 0 else 0.0) for r in range(1 + repeats)]
            assert all(s.keys() == seen[0].keys() for s in seen)
            assert all(np.array_equal(s["cube"][0], seen[0]["cube"][0]) for s in seen if s)
            out.append({n: (p.copy(), qq.copy()) for n, (p, qq) in seen[0].items()})
        return out

    def same(a: list, b: list) -> bool:
        return all(x.keys() == y.keys() and all(np.array_equal(x[n][0], y[n][0])
                                                and np.array_equal(x[n][1], y[n][1])
                                                for n in x) for x, y in zip(a, b, strict=True))

    once = run(0)
    assert any(not s for s in once) and any(s for s in once)  # gaps and reports both
    assert same(once, run(3))
    assert same(once, run(0, before=57))


def taught(name: str, seed: int = 0):
    t, w, inst, rng = placed(name, seed)
    for a in w.arms.values():
        a.mode = Mode.GRAVITY
    teacher = Teacher(w, t.lesson(w, inst, rng), rng)
    assert teach(w, teacher)
    return t, w


@pytest.mark.parametrize("name", ["store_item", "sweep_blocks", "lift_jointly"])
def test_untouched_scenes_are_no_success(name):
    t, w, _, _ = placed(name)
    w.step(250)
    v = t.judge(w)
    assert not v.success and v.reason


def test_lift_jointly_fails_once_a_hand_lets_go():
    t, w = taught("lift_jointly")
    assert t.judge(w).success, t.judge(w)
    w.grippers["left"].move(w.model, 0.08, 0.1)
    w.step(500)
    v = t.judge(w)
    assert not v.success and ("tilted" in v.reason or "lost" in v.reason or "up" in v.reason)


def test_store_item_fails_with_the_item_outside_the_drawer():
    t, w = taught("store_item")
    assert t.judge(w).success, t.judge(w)
    pos, quat = w.object_pose("item")
    w.set_object("item", np.array([0.3, -0.3, 0.02]), quat)
    w.step(100)
    assert t.judge(w).reason == "the item is not in the drawer"


def test_sweep_blocks_counts_the_blocks_left_out():
    t, w = taught("sweep_blocks")
    assert t.judge(w).success, t.judge(w)
    _, quat = w.object_pose("block0")
    w.set_object("block0", np.array([0.3, 0.3, 0.01]), quat)
    w.step(100)
    assert t.judge(w).reason == "1 of 3 blocks not in the pan"


@pytest.mark.parametrize("name", ["handover", "store_item", "sweep_blocks", "lift_jointly"])
def test_every_condition_draws_and_acts(name):
    t = task(name)
    for c in t.conditions():
        p = t.perturbation(c, np.random.default_rng(0))
        assert p.describe()
    with pytest.raises(ValueError, match="no condition"):
        t.perturbation("smooth", np.random.default_rng(0))


@pytest.mark.parametrize(("name", "held"), [
    ("handover", {"left": "cube", "right": "cube"}),
    ("store_item", {"left": "cabinet", "right": "item"}),
    ("sweep_blocks", {"left": "brush", "right": "pan"}),
    ("lift_jointly", {"left": "tray", "right": "tray"}),
])
def test_the_ground_truth_names_what_each_hand_grasped(name, held):
    from dynamac_twin.cli import TruthLog
    from dynamac_twin.lab import Lab, LabOptions

    t = task(name)
    lab = Lab(t, LabOptions(), network=False)
    rng = np.random.default_rng(0)
    inst = t.sample(rng)
    lab.new_scene(inst)
    for a in lab.world.arms.values():
        a.mode = Mode.GRAVITY
    teacher = Teacher(lab.world, t.lesson(lab.world, inst, rng), rng)
    log = TruthLog(lab, t, teacher)
    assert teach(lab.world, teacher, on_tick=log.update)
    truth = log.truth()
    assert {g["arm"]: g["object"] for g in truth["grasps"]} == held
    kinds = {c["kind"] for c in truth["skill_changes"]}
    assert {"closed", "rest"} <= kinds
    assert all(g["end"] > g["start"] > lab.t_offset for g in truth["grasps"])


@pytest.mark.parametrize("seed", range(5))
def test_the_brush_does_not_turn_in_the_hand_while_sweeping(seed):
    """The taught sweep holds the brush rigidly (within 5 mm and 2.9 degrees, the trainer's
    co-motion tolerances are 1 cm and 0.05 rad): a bar run into the pan's lip turned it by
    15-23 degrees in 3 of 5 lessons, which hid the brush's link from the trainer."""
    t, w, inst, rng = placed("sweep_blocks", seed=seed)
    for a in w.arms.values():
        a.mode = Mode.GRAVITY
    teacher = Teacher(w, t.lesson(w, inst, rng), rng)
    rel = []

    def watch():
        if w.holding("left", "brush"):
            p, q = w.tcp("left")
            r = quat_to_mat(q)
            b = w.data.body("brush")
            rel.append((r.T @ (b.xpos - p), r.T @ b.xmat.reshape(3, 3)))

    assert teach(w, teacher, on_tick=watch)
    assert t.judge(w).success, t.judge(w)
    assert len(rel) > 100
    p0, r0 = rel[len(rel) // 2]
    moved = max(float(np.linalg.norm(p - p0)) for p, _ in rel)
    turned = max(math.degrees(math.acos(np.clip((np.trace(r0.T @ r) - 1) / 2, -1, 1)))
                 for _, r in rel)
    assert moved < 0.005 and turned < 2.9, (moved, turned)
