"""The twin's physics: the model is the FR3 of the DH table, the hand holds what a Franka
Hand holds, the controller tracks, reflexes stop the arm, the gripper judges as
franka_gripper does."""

from __future__ import annotations

import numpy as np
import pytest

from dynamac_twin import fr3
from dynamac_twin.control import Mode
from dynamac_twin.geom import from_axes, quat_to_mat, slerp
from dynamac_twin.scene import Body, SceneSpec
from dynamac_twin.world import World


def cube(mass: float, half: float = 0.025, pos=(0.45, 0.3, 0.025)) -> Body:
    return Body("cube", f'<geom type="box" size="{half} {half} {half}" mass="{mass}" '
                        f'friction="0.8 0.01 0.0001"/>', pos=pos)


def world_with(mass: float, half: float = 0.025) -> World:
    w = World(SceneSpec(bodies=[cube(mass, half, (0.45, 0.3, half))], camera=False))
    w.reset()
    return w


def move(w: World, arm: str, goal: np.ndarray, quat: np.ndarray, seconds: float) -> None:
    """Streams a minimum-jerk equilibrium path at 100 Hz, as deploy would."""
    a = w.arms[arm]
    start, q0 = w.tcp(arm)
    n = int(seconds * 100)
    for i in range(1, n + 1):
        s = i / n
        s = s ** 3 * (10 - 15 * s + 6 * s * s)
        a.set_equilibrium(start + s * (goal - start), slerp(q0, quat, s), w.time)
        w.step(5)


def top_down(w: World, arm: str) -> np.ndarray:
    """Pointing down, fingers along the world x axis (the cube's faces)."""
    return from_axes(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0]))


def test_model_is_the_dh_table():
    w = World(SceneSpec(camera=False))
    rng = np.random.default_rng(0)
    for arm, base in w.spec.bases.items():
        a = w.arms[arm]
        for _ in range(5):
            q = rng.uniform(fr3.Q_MIN, fr3.Q_MAX)
            w.data.qpos[a.qadr] = q
            w.step(0)
            import mujoco
            mujoco.mj_kinematics(w.model, w.data)
            p, quat = a.tcp_in_base(w.data)
            t = fr3.forward_kinematics(q)
            assert np.allclose(p, t[:3, 3], atol=1e-9)
            assert np.allclose(quat_to_mat(quat), t[:3, :3], atol=1e-9)
        # The base stands where the spec puts it: the published pose is NOT the world pose.
        assert np.allclose(a.base(w.data)[0], base.pos)


def grasp_and_lift(mass: float, force: float) -> tuple[float, float, bool]:
    """Grasps a 5 cm cube of `mass` from above with `force` and lifts it 20 cm; returns the
    cube's rise, the gripper's reported width and whether the hand holds it 2 s later."""
    w = world_with(mass)
    q = top_down(w, "left")
    c0 = w.object_pose("cube")[0]
    move(w, "left", c0 + [0, 0, 0.12], q, 2.0)
    move(w, "left", c0 + [0, 0, 0.002], q, 1.5)
    w.step(250)
    g = w.grippers["left"]
    g.grasp(w.model, 0.05, 0.1, force, 0.005, 0.005)
    while not g.progress.done:
        w.step(1)
    move(w, "left", c0 + [0, 0, 0.202], q, 1.5)
    w.step(1000)
    rise = w.object_pose("cube")[0][2] - c0[2]
    return rise, g.progress.width, w.holding("left", "cube")


def test_hand_holds_half_a_kilo_through_a_20cm_lift():
    rise, width, held = grasp_and_lift(0.5, 40.0)
    assert held
    assert rise > 0.19, rise
    assert abs(width - 0.05) < 0.005, width


def test_a_grip_too_weak_for_friction_drops_it():
    # Two rubber pads (mu 1.5) squeezing 1 N carry at most 3 N: the 4.9 N cube slips out.
    rise, _, held = grasp_and_lift(0.5, 1.0)
    assert rise < 0.05 and not held


def test_grasp_judges_the_width_as_franka_gripper():
    w = world_with(0.2, half=0.03)
    q = top_down(w, "left")
    c0 = w.object_pose("cube")[0]
    move(w, "left", c0 + [0, 0, 0.1], q, 1.5)
    move(w, "left", c0, q, 1.0)
    w.step(200)
    g = w.grippers["left"]
    g.grasp(w.model, 0.02, 0.1, 30.0, 0.005, 0.005)  # far from the cube's 6 cm
    while not g.progress.done:
        w.step(1)
    assert not g.progress.success and "not grasped" in g.progress.error
    g.move(w.model, 0.08, 0.1)
    while not g.progress.done:
        w.step(1)
    assert g.progress.success and g.width(w.data) > 0.078
    g.grasp(w.model, 0.06, 0.1, 30.0, 0.01, 0.01)
    while not g.progress.done:
        w.step(1)
    assert g.progress.success, g.progress


def test_tracking_error_of_the_impedance_controller():
    w = world_with(0.1)
    a = w.arms["right"]
    p0, q0 = w.tcp("right")
    goal = p0 + np.array([0.1, 0.0, -0.1])
    move(w, "right", goal, q0, 1.0)
    w.step(500)  # 1 s after the move
    err = np.linalg.norm(w.tcp("right")[0] - goal)
    assert a.mode is Mode.IMPEDANCE
    assert err < 0.005, err


def test_a_jump_of_the_equilibrium_trips_a_reflex_and_recovery_clears_it():
    w = world_with(0.1)
    a = w.arms["left"]
    p, q = w.tcp("left")
    a.set_equilibrium(p + np.array([0.0, 0.0, -0.6]), q, w.time)
    for _ in range(500):
        w.step(1)
        if a.reflex is not None:
            break
    assert a.mode is Mode.REFLEX and a.reflex is not None
    assert a.reflex.reason in ("joint_torque_limit", "joint_velocity_violation")
    held = a.q(w.data).copy()
    a.set_equilibrium(p, q, w.time)  # commands are ignored while stopped
    w.step(500)
    assert np.abs(a.q(w.data) - held).max() < 0.05
    assert a.recover(w.data) and a.mode is Mode.IMPEDANCE and a.reflex is None


@pytest.mark.parametrize("arm", ["left", "right"])
def test_gravity_mode_is_free_to_guide(arm):
    # Zero stiffness: the arm floats (gravity compensated) and a push moves it.
    w = world_with(0.1)
    a = w.arms[arm]
    a.mode = Mode.GRAVITY
    p0 = w.tcp(arm)[0]
    w.step(500)
    assert np.linalg.norm(w.tcp(arm)[0] - p0) < 0.01
    import mujoco
    w.data.qfrc_applied[:] = 0
    mujoco.mj_applyFT(w.model, w.data, np.array([0.0, 0.0, 20.0]), np.zeros(3), p0,
                      w.model.site_bodyid[a.site], w.data.qfrc_applied)
    w.step(250)
    assert w.tcp(arm)[0][2] - p0[2] > 0.02
