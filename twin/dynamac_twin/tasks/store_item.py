"""StoreItem: a cabinet with a drawer stands on the table; the left arm pulls the drawer open
by its handle and holds it, while the right arm picks an item off the table and puts it into
the drawer. The paper's asymmetric coordination: the right arm's place depends on where the
left arm holds the drawer.

The cabinet is free and heavy (friction keeps it put while the drawer is pulled, but an
outside push moves it); the drawer slides on a damped joint.
"""

from __future__ import annotations

import math

import numpy as np

from ..conditions import Displace, Perturbation, Push, Teleport, horizontal, spherical
from ..geom import from_axes, least_turn, quat_to_mat, transform, yaw_quat
from ..scene import Body
from ..teacher import Grip, Leg, from_here
from ..world import World
from .base import Instance, Task, Verdict

#: Cabinet outer half-sizes (x depth, y width, z height) and wall thickness, metres. Its
#: open front faces -x (toward the arms' bases).
CAB = (0.11, 0.13, 0.07)
WALL = 0.01
CAB_MASS = 8.0
#: Drawer inner half-sizes and how far it can come out.
DRAWER_IN = (0.09, 0.105, 0.035)
TRAVEL = 0.16
PULL = 0.13
ITEM = 0.02
#: The handle fin's half-sizes: out of the front (x), across (y), up (z).
FIN = (0.035, 0.01, 0.02)
ITEM_MASS = 0.1
CAB_REGION = ((0.52, 0.60), (0.08, 0.22))
CAB_YAW = math.radians(15)
ITEM_REGION = ((0.36, 0.50), (-0.30, -0.16))


def _box(size, pos, rgba, mass: float = 0.0, extra: str = "") -> str:
    m = f' mass="{mass}"' if mass > 0 else ' mass="0.001"'
    return (f'<geom type="box" size="{size[0]} {size[1]} {size[2]}" '
            f'pos="{pos[0]} {pos[1]} {pos[2]}" rgba="{rgba}"{m} {extra}/>')


class StoreItem(Task):
    name = "store_item"
    tracked = ("cabinet", "item")
    symmetries = {"item": 4}

    def bodies(self) -> list[Body]:
        cx, cy, cz = CAB
        wood = "0.6 0.45 0.3 1"
        cabinet = "".join([
            _box((cx, cy, WALL / 2), (0, 0, -cz + WALL / 2), wood, CAB_MASS / 2),
            _box((cx, cy, WALL / 2), (0, 0, cz - WALL / 2), wood, CAB_MASS / 8),
            _box((cx, WALL / 2, cz), (0, cy - WALL / 2, 0), wood, CAB_MASS / 8),
            _box((cx, WALL / 2, cz), (0, -cy + WALL / 2, 0), wood, CAB_MASS / 8),
            _box((WALL / 2, cy, cz), (cx - WALL / 2, 0, 0), wood, CAB_MASS / 8),
        ])
        dx, dy, dz = DRAWER_IN
        t = WALL / 2
        light = "0.8 0.7 0.55 1"
        floor_z = -cz + WALL + t
        drawer = "".join([
            _box((dx, dy, t), (0, 0, floor_z), light, 0.3),
            _box((dx, t, dz), (0, dy + t, floor_z + dz), light, 0.1),
            _box((dx, t, dz), (0, -dy - t, floor_z + dz), light, 0.1),
            _box((t, dy, dz), (dx + t, 0, floor_z + dz), light, 0.1),
            _box((t, dy + 2 * t, dz + 0.008), (-dx - t, 0, floor_z + dz), light, 0.15),
            # The handle: a fin standing out of the front, grasped from above with the jaws
            # across it, so the hand stays clear of the cabinet.
            _box((FIN[0], FIN[1], FIN[2]), (-dx - 2 * t - FIN[0], 0, floor_z + dz),
                 "0.2 0.2 0.2 1", 0.05),
        ])
        drawer_body = (
            f'<body name="drawer" pos="{WALL / 2} 0 0">'
            f'<joint name="drawer" type="slide" axis="-1 0 0" range="0 {TRAVEL}" '
            f'damping="15" frictionloss="1.0"/>{drawer}</body>'
        )
        item = (f'<geom type="box" size="{ITEM} {ITEM} {ITEM}" mass="{ITEM_MASS}" '
                f'rgba="0.9 0.8 0.1 1" friction="0.8 0.01 0.0001"/>')
        return [
            Body("cabinet", cabinet + drawer_body, pos=(0.56, 0.15, CAB[2])),
            Body("item", item, pos=(0.42, -0.22, ITEM)),
        ]

    def sample(self, rng: np.random.Generator) -> Instance:
        cab = np.array([rng.uniform(*CAB_REGION[0]), rng.uniform(*CAB_REGION[1]), CAB[2]])
        item = np.array([rng.uniform(*ITEM_REGION[0]), rng.uniform(*ITEM_REGION[1]), ITEM])
        return Instance({
            "cabinet": (cab, yaw_quat(rng.uniform(-CAB_YAW, CAB_YAW))),
            "item": (item, yaw_quat(rng.uniform(-math.pi / 4, math.pi / 4))),
        })

    def place(self, world: World, inst: Instance) -> None:
        super().place(world, inst)
        j = world.model.joint("drawer")
        world.data.qpos[world.model.jnt_qposadr[j.id]] = 0.0

    def _handle(self, w: World) -> tuple[np.ndarray, np.ndarray]:
        """The handle bar's centre in the world and the drawer's frame."""
        b = w.model.body("drawer").id
        pos, quat = w.data.xpos[b].copy(), w.data.xquat[b].copy()
        dx, _, dz = DRAWER_IN
        floor_z = -CAB[2] + WALL + WALL / 2
        return transform(pos, quat, np.array([-dx - WALL - FIN[0] - 0.01, 0.0,
                                              floor_z + dz + 0.006])), quat

    def held(self, world: World, arm: str) -> str | None:
        """The drawer's handle counts as the cabinet (the tracked object it belongs to)."""
        if world.holding(arm, "drawer"):
            return "cabinet"
        return super().held(world, arm)

    def drawer_opening(self, w: World) -> float:
        j = w.model.joint("drawer")
        return float(w.data.qpos[w.model.jnt_qposadr[j.id]])

    def lesson(
        self, world: World, inst: Instance, rng: np.random.Generator
    ) -> dict[str, list[Leg]]:
        down = np.array([0.0, 0.0, -1.0])

        def handle(above: float, pulled: float = 0.0):
            def f(w: World) -> tuple[np.ndarray, np.ndarray]:
                p, quat = self._handle(w)
                r = quat_to_mat(quat)
                # From above, the jaws across the fin (fingers along the drawer's y).
                opts = [from_axes(s * r[:, 0], down) for s in (1.0, -1.0)]
                cur = w.tcp("left")[1]
                q = least_turn(opts, cur)
                return p - r[:, 0] * pulled + np.array([0.0, 0.0, above]), q
            return f

        def item(above: float):
            def f(w: World) -> tuple[np.ndarray, np.ndarray]:
                pos, quat = w.object_pose("item")
                r = quat_to_mat(quat)
                opts = [from_axes(s * ax, down) for ax in (r[:, 0], r[:, 1]) for s in (1, -1)]
                cur = w.tcp("right")[1]
                q = least_turn(opts, cur)
                return pos + np.array([0.0, 0.0, 0.004 + above]), q
            return f

        def into_drawer(above: float):
            def f(w: World) -> tuple[np.ndarray, np.ndarray]:
                b = w.model.body("drawer").id
                pos, quat = w.data.xpos[b], w.data.xquat[b]
                floor_top = -CAB[2] + 2 * WALL
                # The open part's middle: what was pulled out, less the front wall.
                x = -DRAWER_IN[0] + 0.055
                p = transform(pos, quat, np.array([x, 0.0, floor_top + ITEM + 0.006]))
                return p + np.array([0.0, 0.0, above]), w.tcp("right")[1]
            return f


        left = [
            Leg("reach", handle(0.08), 1.6, bow=0.03),
            Leg("descend", handle(0.0), 0.9, grip=Grip("grasp", 0.02, force=40.0), bow=0.002),
            Leg("pull", handle(0.0, PULL), 1.6, bow=0.002, rest=0.2),
            Leg("hold", from_here("left", (0.0, 0.0, 0.0)), 0.3, wait_for=("right", "release"),
                grip=Grip("open"), bow=0.0),
            Leg("retreat", from_here("left", (-0.02, 0.0, 0.10)), 1.0, bow=0.01),
        ]
        right = [
            Leg("reach", item(0.10), 1.6, bow=0.03),
            Leg("descend", item(0.0), 0.9, grip=Grip("grasp", 2 * ITEM, force=30.0),
                bow=0.002),
            Leg("lift", from_here("right", (0.0, 0.0, 0.15)), 0.9, bow=0.005),
            Leg("carry", into_drawer(0.12), 1.8, wait_for=("left", "pull"), bow=0.03),
            Leg("lower", into_drawer(0.0), 1.0, bow=0.002),
            Leg("release", from_here("right", (0.0, 0.0, 0.0)), 0.3, grip=Grip("open"), bow=0.0),
            Leg("retreat", from_here("right", (0.0, 0.0, 0.14)), 1.0, bow=0.01),
        ]
        return {"left": left, "right": right}

    def conditions(self) -> tuple[str, ...]:
        return ("static", "dynamic", "teleport", "coordination_left", "coordination_right")

    def perturbation(self, condition: str, rng: np.random.Generator) -> Perturbation:
        """The cabinet is disturbed while the left arm reaches for its handle; the left arm's
        path once it holds the drawer open, the right arm's once it carries the item."""
        super().perturbation(condition, rng)
        start = rng.uniform(0.8, 1.5)
        shift = horizontal(rng, 0.05, 0.10)
        arm_shift = spherical(rng, 0.03, 0.05)
        arm_shift[2] = max(arm_shift[2], 0.0)
        if condition == "dynamic":
            return Push("cabinet", start, 1.0, shift, stiffness=3000.0, damping=150.0)
        if condition == "teleport":
            return Teleport("cabinet", start, shift)
        if condition == "coordination_left":
            return Displace("left", lambda w: self.drawer_opening(w) > 0.6 * PULL, arm_shift)
        if condition == "coordination_right":
            def carrying(w: World) -> bool:
                return w.holding("right", "item") and w.object_pose("item")[0][2] > 0.10
            return Displace("right", carrying, arm_shift)
        return Perturbation()

    def judge(self, world: World) -> Verdict:
        b = world.model.body("drawer").id
        pos, quat = world.data.xpos[b], world.data.xquat[b]
        item, _ = world.object_pose("item")
        local = quat_to_mat(quat).T @ (item - pos)
        floor_top = -CAB[2] + 2 * WALL
        inside = (abs(local[0]) < DRAWER_IN[0] and abs(local[1]) < DRAWER_IN[1]
                  and floor_top - 0.005 < local[2] - ITEM < floor_top + 0.02)
        if not inside:
            return Verdict(False, "the item is not in the drawer")
        if world.holding("right", "item"):
            return Verdict(False, "the item is still in the hand")
        return Verdict(True)

    def failed_early(self, world: World) -> str | None:
        item, _ = world.object_pose("item")
        return "item fell off the table" if item[2] < -0.05 else None
