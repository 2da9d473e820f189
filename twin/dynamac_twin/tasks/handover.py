"""HandOver: the left arm picks a cube off the table and carries it to a place in free
space that varies between instances while the right arm comes to meet it there; the right
takes it from the side, the left lets go and moves away, and the right carries the cube off.
Both hands arrive at the meeting place together, so each one's goal is where the other is.

The left hand grasps the cube's upper half from above, squeezing two opposite faces; the
right hand approaches horizontally along the left's finger axis and squeezes the lower half
of the two faces the left leaves free, so the hands never fight over a face.
"""

from __future__ import annotations

import math

import numpy as np

from ..conditions import (
    Displace,
    Perturbation,
    Push,
    Teleport,
    horizontal,
    spherical,
)
from ..geom import from_axes, least_turn, quat_to_mat, yaw_quat
from ..scene import Body
from ..teacher import Grip, Leg, from_here
from ..world import World
from .base import Instance, Task, Verdict

HALF = 0.03
MASS = 0.15
#: The nominal handover place; each instance moves it by up to 8 cm on every axis.
HANDOVER = np.array([0.5, 0.0, 0.35])
SPREAD = 0.08
#: Cube positions on the table (x, y ranges) and yaw range.
REGION = ((0.38, 0.55), (0.15, 0.32))
YAW = math.pi / 4
#: The cube counts as taken when it is this far above the table top.
LIFT_Z = 0.15


class HandOver(Task):
    name = "handover"
    tracked = ("cube",)
    symmetries = {"cube": 4}

    def bodies(self) -> list[Body]:
        geom = (
            f'<geom type="box" size="{HALF} {HALF} {HALF}" mass="{MASS}" '
            f'rgba="0.85 0.25 0.2 1" friction="0.8 0.01 0.0001"/>'
        )
        return [Body("cube", geom, pos=(0.45, 0.25, HALF))]

    def sample(self, rng: np.random.Generator) -> Instance:
        x = rng.uniform(*REGION[0])
        y = rng.uniform(*REGION[1])
        yaw = rng.uniform(-YAW, YAW)
        h = HANDOVER + rng.uniform(-SPREAD, SPREAD, 3)
        return Instance({"cube": (np.array([x, y, HALF]), yaw_quat(yaw))}, {"handover": h})

    def lesson(
        self, world: World, inst: Instance, rng: np.random.Generator
    ) -> dict[str, list[Leg]]:
        h = inst.params["handover"]

        def cube_axes(w: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            pos, quat = w.object_pose("cube")
            r = quat_to_mat(quat)
            return pos, r[:, 0], r[:, 1]

        def top_grasp(w: World, lift: float) -> tuple[np.ndarray, np.ndarray]:
            # Squeeze the pair of faces the hand needs the least turn for.
            pos, cx, cy = cube_axes(w)
            down = np.array([0.0, 0.0, -1.0])
            options = [from_axes(sign * ax, down) for ax in (cx, cy) for sign in (1.0, -1.0)]
            q = least_turn(options, w.tcp("left")[1])
            return pos + np.array([0.0, 0.0, 0.012 + lift]), q

        def side_grasp(w: World, back: float, at_place: bool = False):
            # Approach along the left hand's finger axis, from the right arm's side, and
            # squeeze the two faces the left hand leaves free; toward where the cube will be
            # (the handover place) while the left still carries it.
            pos = h.copy() if at_place else cube_axes(w)[0]
            fingers = quat_to_mat(w.tcp("left")[1])[:, 1]
            fingers[2] = 0.0
            approach = fingers if fingers[1] > 0 else -fingers
            options = [from_axes(np.array([0.0, 0.0, s]), approach) for s in (1.0, -1.0)]
            q = least_turn(options, w.tcp("right")[1])
            return pos - approach * (0.012 + back) - np.array([0.0, 0.0, 0.013]), q

        def carried(w: World) -> tuple[np.ndarray, np.ndarray]:
            return h + np.array([0.0, 0.0, 0.012]), w.tcp("left")[1]

        cube_w = 2 * HALF
        left = [
            Leg("reach", lambda w: top_grasp(w, 0.10), 1.6, bow=0.03),
            Leg("descend", lambda w: top_grasp(w, 0.0), 1.0, grip=Grip("grasp", cube_w),
                bow=0.002),
            Leg("lift", from_here("left", (0.0, 0.0, 0.10)), 0.9, bow=0.005),
            Leg("carry", carried, 1.8, bow=0.03, rest=0.2),
            Leg("release", from_here("left", (0.0, 0.0, 0.0)), 0.3, grip=Grip("open"),
                wait_for=("right", "take"), bow=0.0),
            Leg("retreat", from_here("left", (0.0, 0.10, 0.08)), 1.0, bow=0.01),
        ]
        right = [
            # Both hands set off for the meeting place together, as two people's do.
            Leg("pre_take", lambda w: side_grasp(w, 0.10, at_place=True), 2.0,
                wait_for=("left", "lift"), bow=0.03),
            Leg("take", lambda w: side_grasp(w, 0.0), 1.0, grip=Grip("grasp", cube_w),
                wait_for=("left", "carry"), bow=0.002),
            Leg("carry_away", from_here("right", (0.0, -0.12, 0.10)), 1.2,
                wait_for=("left", "release"), bow=0.02),
        ]
        return {"left": left, "right": right}

    def conditions(self) -> tuple[str, ...]:
        return ("static", "dynamic", "teleport", "coordination_left", "coordination_right")

    def perturbation(self, condition: str, rng: np.random.Generator) -> Perturbation:
        """The cube is disturbed while the left arm reaches for it (1-2 s into the scene);
        the left arm's path while it carries the cube; the right arm's once it sets off."""
        super().perturbation(condition, rng)
        start = rng.uniform(1.0, 2.0)
        shift = horizontal(rng, 0.05, 0.10)
        arm_shift = spherical(rng, 0.05, 0.08)
        arm_shift[2] = max(arm_shift[2], -0.03)
        if condition == "dynamic":
            return Push("cube", start, 1.0, shift)
        if condition == "teleport":
            return Teleport("cube", start, shift)
        if condition == "coordination_left":
            def carrying(w: World) -> bool:
                return w.holding("left", "cube") and w.object_pose("cube")[0][2] > 0.10
            return Displace("left", carrying, arm_shift)
        if condition == "coordination_right":
            home: list[np.ndarray] = []

            def set_off(w: World) -> bool:
                p = w.tcp("right")[0]
                if not home:
                    home.append(p)
                return float(np.linalg.norm(p - home[0])) > 0.05
            return Displace("right", set_off, arm_shift)
        return Perturbation()

    def judge(self, world: World) -> Verdict:
        pos, _ = world.object_pose("cube")
        if world.holding("left", "cube"):
            return Verdict(False, "the giving hand still holds the cube")
        if not world.holding("right", "cube"):
            return Verdict(False, "the cube is not in the receiving hand")
        if pos[2] < LIFT_Z:
            return Verdict(False, f"cube at {pos[2]:.2f} m, not {LIFT_Z} m above the table")
        if world.grippers["left"].width(world.data) < 0.05:
            return Verdict(False, "the giving hand did not open")
        return Verdict(True)

    def failed_early(self, world: World) -> str | None:
        pos, _ = world.object_pose("cube")
        return "cube fell off the table" if pos[2] < -0.05 else None
