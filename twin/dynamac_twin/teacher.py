"""A scripted person teaching kinesthetically.

The arms are in gravity compensation (zero stiffness), and the teacher moves each hand the
way a person does: a spring-damper wrench on the hand toward a reference that travels a
minimum-jerk path through the task's legs, with a person's variation in speed (each leg's
duration), path (a sideways bow) and where the hand ends (millimetres). A second, weak pull
on the joints toward the ready posture is the person's other hand on the elbow. The teacher
works the gripper as a person presses its buttons: franka_gripper's grasp and move.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from . import fr3
from .geom import quat_conj, quat_mul, rotvec, slerp
from .world import World

Pose = tuple[np.ndarray, np.ndarray]


@dataclass
class Grip:
    """A gripper action at the end of a leg: `grasp` an object of `width`, or `open`."""

    kind: str
    width: float = fr3.MAX_WIDTH
    force: float = 40.0
    epsilon: float = 0.01
    speed: float = 0.1


@dataclass
class Leg:
    """One stretch of a guided motion."""

    name: str
    #: Where the hand goes, from the world as the person sees it when the leg starts.
    target: Callable[[World], Pose]
    duration: float
    grip: Grip | None = None
    #: (arm, leg name) that must be finished before this leg starts.
    wait_for: tuple[str, str] | None = None
    #: Largest sideways bow of the path, metres.
    bow: float = 0.01
    #: Rest after the leg, seconds.
    rest: float = 0.0
    #: The hand keeps its height (a brush on a surface): the bow and the person's scatter
    #: stay horizontal, since a vertical bow of a few millimetres drives a tool into what it
    #: slides over.
    level: bool = False


@dataclass
class Gains:
    """How firmly the person's hand guides: stiff enough to carry the arm's friction."""

    translational: float = 1500.0
    translational_damping: float = 80.0
    rotational: float = 40.0
    rotational_damping: float = 2.0
    #: A person keeps pushing until the hand is where they look: the integral of the error,
    #: per second, capped so it never pushes harder than `integral_cap` N (Nm).
    integral: float = 8.0
    integral_cap: float = 15.0
    elbow: float = 2.0
    #: The person's hold on the arm damps its joints, Nm s/rad: a swing that would trip the
    #: FR3's velocity reflex is felt and held back.
    joint_damping: float = 3.0


def from_here(arm: str, dp) -> Callable[[World], Pose]:
    """A leg target `dp` (world, metres) from where `arm`'s hand is when the leg starts, the
    hand turned as it is."""
    def target(w: World) -> Pose:
        p, q = w.tcp(arm)
        return p + np.asarray(dp, dtype=float), q
    return target


def min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class _ArmLesson:
    def __init__(self, legs: list[Leg], rng: np.random.Generator, hold: float):
        self.legs = legs
        self.rng = rng
        self.index = -1
        self.t0 = 0.0
        self.start: Pose | None = None
        self.goal: Pose | None = None
        self.bow = np.zeros(3)
        self.duration = hold
        self.phase = "hold"  # hold -> move -> grip -> rest -> (next) ... -> done
        self.finished: set[str] = set()
        self.rest_until = 0.0


class Teacher:
    """Guides every arm of `world` through `lesson` from the world's current state."""

    def __init__(
        self,
        world: World,
        lesson: dict[str, list[Leg]],
        rng: np.random.Generator,
        hold: float = 1.0,
        gains: Gains | None = None,
    ):
        self.world = world
        self.gains = gains or Gains()
        self.hold = hold
        self.arms = {a: _ArmLesson(legs, rng, hold) for a, legs in lesson.items()}
        self.t_start = world.time
        self.ref: dict[str, Pose] = {a: world.tcp(a) for a in lesson}
        self._vel = np.zeros(6)
        self._int = {a: np.zeros(6) for a in lesson}
        #: What happened, for the ground truth: (scene time, arm, "closed" | "opened" |
        #: "rest").
        self.events: list[tuple[float, str, str]] = []
        for a in lesson:
            self.arms[a].t0 = world.time
            self.arms[a].start = self.ref[a]

    @property
    def done(self) -> bool:
        return all(s.phase == "done" for s in self.arms.values())

    def finished(self, arm: str, leg: str) -> bool:
        return leg in self.arms[arm].finished

    def tick(self) -> None:
        """Advances each arm's lesson and applies the person's wrench for the next steps."""
        w = self.world
        w.data.qfrc_applied[:] = 0.0
        for arm, s in self.arms.items():
            self._advance(arm, s)
            self._guide(arm, s)

    def _advance(self, arm: str, s: _ArmLesson) -> None:
        t = self.world.time
        if s.phase == "hold" and t - s.t0 >= s.duration:
            self._next(arm, s)
        elif s.phase == "move" and t - s.t0 >= s.duration:
            leg = s.legs[s.index]
            self.ref[arm] = s.goal  # type: ignore[assignment]
            if leg.grip is not None:
                g = self.world.grippers[arm]
                if leg.grip.kind == "grasp":
                    eps = leg.grip.epsilon
                    g.grasp(self.world.model, leg.grip.width, leg.grip.speed, leg.grip.force,
                            eps, eps)
                else:
                    g.move(self.world.model, leg.grip.width, leg.grip.speed)
                s.phase = "grip"
            else:
                s.phase = "rest"
                s.rest_until = t + leg.rest
        elif s.phase == "grip" and self.world.grippers[arm].progress.done:
            kind = "closed" if s.legs[s.index].grip.kind == "grasp" else "opened"  # type: ignore[union-attr]
            self.events.append((t, arm, kind))
            s.phase = "rest"
            s.rest_until = t + s.legs[s.index].rest + 0.2
        elif s.phase == "rest" and t >= s.rest_until:
            s.finished.add(s.legs[s.index].name)
            self._next(arm, s)
        elif s.phase == "wait":
            self._next(arm, s, retry=True)

    def _next(self, arm: str, s: _ArmLesson, retry: bool = False) -> None:
        if not retry:
            s.index += 1
        if s.index >= len(s.legs):
            s.phase = "done"
            self.events.append((self.world.time, arm, "rest"))
            return
        leg = s.legs[s.index]
        if leg.wait_for is not None and not self.finished(*leg.wait_for):
            s.phase = "wait"
            return
        w = self.world
        s.t0 = w.time
        s.start = self.ref[arm]
        goal_p, goal_q = leg.target(w)
        # Draws in this order, so a level leg changes no other leg's lesson.
        scatter = s.rng.normal(0.0, 0.002, 3)
        if leg.level:
            scatter[2] = 0.0
        s.goal = (np.asarray(goal_p, float) + scatter, np.asarray(goal_q))
        s.duration = leg.duration * s.rng.uniform(0.85, 1.2)
        d = s.goal[0] - s.start[0]
        side = np.cross(d, s.rng.normal(size=3))
        if leg.level:
            side[2] = 0.0
        n = np.linalg.norm(side)
        s.bow = side / n * s.rng.uniform(0.0, leg.bow) if n > 1e-9 else np.zeros(3)
        s.phase = "move"

    def _guide(self, arm: str, s: _ArmLesson) -> None:
        w = self.world
        m, d = w.model, w.data
        if s.phase == "move" and s.start is not None and s.goal is not None:
            u = (w.time - s.t0) / s.duration
            k = min_jerk(u)
            p = s.start[0] + k * (s.goal[0] - s.start[0]) + s.bow * np.sin(np.pi * min(u, 1.0))
            self.ref[arm] = (p, slerp(s.start[1], s.goal[1], k))
        p_ref, q_ref = self.ref[arm]
        a = w.arms[arm]
        p, q = a.tcp(d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, a.site, self._vel, 0)
        g = self.gains
        e_rot = rotvec(quat_mul(q_ref, quat_conj(q)))
        acc = self._int[arm]
        dt = w.dt * w.substeps
        acc[:3] = np.clip(acc[:3] + dt * g.integral * g.translational * (p_ref - p),
                          -g.integral_cap, g.integral_cap)
        acc[3:] = np.clip(acc[3:] + dt * g.integral * g.rotational * e_rot,
                          -g.integral_cap / 5, g.integral_cap / 5)
        force = g.translational * (p_ref - p) - g.translational_damping * self._vel[3:] + acc[:3]
        torque = g.rotational * e_rot - g.rotational_damping * self._vel[:3] + acc[3:]
        body = m.site_bodyid[a.site]
        mujoco.mj_applyFT(m, d, force, torque, p, body, d.qfrc_applied)
        d.qfrc_applied[a.dadr] += g.elbow * (fr3.Q_READY - a.q(d)) - g.joint_damping * a.dq(d)


def teach(world: World, teacher: Teacher, hold_after: float = 1.0, limit: float = 60.0,
          on_tick: Callable[[], None] | None = None) -> bool:
    """Runs a lesson to its end and `hold_after` seconds of rest; False if it ran out of time."""
    k = world.substeps
    t_end = None
    while True:
        teacher.tick()
        world.step(k)
        if on_tick is not None:
            on_tick()
        if teacher.done and t_end is None:
            t_end = world.time + hold_after
        if t_end is not None and world.time >= t_end:
            world.data.qfrc_applied[:] = 0.0
            return True
        if world.time - teacher.t_start > limit:
            world.data.qfrc_applied[:] = 0.0
            return False
