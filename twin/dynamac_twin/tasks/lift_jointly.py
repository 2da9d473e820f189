"""LiftJointly: a tray with a handle at each end lies on the table; each arm grasps its
handle from above, both lift the tray together and hold it up and level.

The tray is a shared focal point (the paper's symmetric coordination): both arms can follow
it, and neither needs the other.
"""

from __future__ import annotations

import math

import numpy as np

from ..conditions import Displace, Perturbation, Push, Teleport, horizontal, spherical
from ..geom import from_axes, quat_to_mat, transform, yaw_quat
from ..scene import Body
from ..teacher import Grip, Leg, from_here
from ..world import World
from .base import Instance, Task, Verdict

#: Tray plate half-sizes (x, y, z) and the handles' (x, y, z), metres; handle centres at
#: +-HANDLE_Y along the tray's y axis.
PLATE = (0.07, 0.24, 0.01)
HANDLE = (0.02, 0.015, 0.03)
HANDLE_Y = 0.20
MASS_PLATE = 0.5
MASS_HANDLE = 0.05
REGION = ((0.42, 0.52), (-0.05, 0.05))
YAW = math.radians(15)
LIFT = 0.15
#: Success: this high above where it lay and at most this tilted, for `success_hold` s.
UP = 0.10
TILT = math.radians(10)


class LiftJointly(Task):
    name = "lift_jointly"
    tracked = ("tray",)
    symmetries: dict[str, int] = {}

    def bodies(self) -> list[Body]:
        hz = PLATE[2] + HANDLE[2]
        geoms = (
            f'<geom type="box" size="{PLATE[0]} {PLATE[1]} {PLATE[2]}" mass="{MASS_PLATE}" '
            f'rgba="0.25 0.45 0.8 1" friction="0.8 0.01 0.0001"/>'
            + "".join(
                f'<geom type="box" size="{HANDLE[0]} {HANDLE[1]} {HANDLE[2]}" '
                f'pos="0 {s * HANDLE_Y} {hz}" mass="{MASS_HANDLE}" rgba="0.2 0.3 0.6 1" '
                f'friction="0.8 0.01 0.0001"/>'
                for s in (1.0, -1.0)
            )
        )
        return [Body("tray", geoms, pos=(0.47, 0.0, PLATE[2]))]

    def sample(self, rng: np.random.Generator) -> Instance:
        x, y = rng.uniform(*REGION[0]), rng.uniform(*REGION[1])
        yaw = rng.uniform(-YAW, YAW)
        return Instance({"tray": (np.array([x, y, PLATE[2]]), yaw_quat(yaw))})

    def lesson(
        self, world: World, inst: Instance, rng: np.random.Generator
    ) -> dict[str, list[Leg]]:
        z_handle = PLATE[2] + HANDLE[2]

        def grasp(arm: str, above: float):
            side = 1.0 if arm == "left" else -1.0

            def f(w: World) -> tuple[np.ndarray, np.ndarray]:
                pos, quat = w.object_pose("tray")
                r = quat_to_mat(quat)
                # Fingers across the handle's thin side (the tray's y), pointing down.
                p = transform(pos, quat, np.array([0.0, side * HANDLE_Y, z_handle + 0.008]))
                q = from_axes(r[:, 0], np.array([0.0, 0.0, -1.0]))
                return p + np.array([0.0, 0.0, above]), q
            return f


        legs = {}
        for arm in ("left", "right"):
            other = "right" if arm == "left" else "left"
            legs[arm] = [
                Leg("reach", grasp(arm, 0.10), 1.8, bow=0.03),
                Leg("descend", grasp(arm, 0.0), 1.0, grip=Grip("grasp", 2 * HANDLE[1],
                                                                force=40.0), bow=0.002),
                # Lift together: each waits for the other's grasp, as two people count
                # "three, two, one".
                Leg("lift", from_here(arm, (0.0, 0.0, LIFT)), 1.6, wait_for=(other, "descend"),
                    bow=0.003),
                Leg("hold", from_here(arm, (0.0, 0.0, 0.0)), 1.0, bow=0.0),
            ]
        return legs

    def conditions(self) -> tuple[str, ...]:
        return ("static", "dynamic", "teleport", "coordination_left", "coordination_right")

    def perturbation(self, condition: str, rng: np.random.Generator) -> Perturbation:
        """The tray is disturbed while the arms reach for it; an arm's path once both lift."""
        super().perturbation(condition, rng)
        start = rng.uniform(0.8, 1.5)
        shift = horizontal(rng, 0.05, 0.10)
        arm_shift = spherical(rng, 0.03, 0.05)
        if condition == "dynamic":
            return Push("tray", start, 1.0, shift)
        if condition == "teleport":
            return Teleport("tray", start, shift)
        if condition in ("coordination_left", "coordination_right"):
            arm = condition.removeprefix("coordination_")

            def lifting(w: World) -> bool:
                return w.object_pose("tray")[0][2] > PLATE[2] + 0.04

            return Displace(arm, lifting, arm_shift)
        return Perturbation()

    def judge(self, world: World) -> Verdict:
        pos, quat = world.object_pose("tray")
        r = quat_to_mat(quat)
        tilt = math.acos(max(-1.0, min(1.0, r[2, 2])))
        if pos[2] - PLATE[2] < UP:
            # Whole centimetres, and 0 for a tray resting on (or pressed into) the table,
            # since the reasons are counted across episodes: "-0 cm" and "0 cm" are one.
            up = max(0, round(100 * (pos[2] - PLATE[2])))
            return Verdict(False, f"tray {up} cm up, not {100 * UP:.0f}")
        if tilt > TILT:
            return Verdict(False, f"tray tilted {math.degrees(tilt):.0f} deg")
        for arm in ("left", "right"):
            if not world.holding(arm, "tray"):
                return Verdict(False, f"the {arm} hand lost the tray")
        return Verdict(True)

    def failed_early(self, world: World) -> str | None:
        pos, _ = world.object_pose("tray")
        return "tray fell off the table" if pos[2] < -0.05 else None
