"""SweepBlocks: the right arm slides a dustpan up to a pile of blocks and holds it; the left
arm takes a brush and sweeps the blocks into the pan.

The pan's place is set by the blocks, and the sweep's end by the pan: the paper's asymmetric
coordination. The pile is tracked as one object, `blocks`, at the blocks' centroid (a
perception system's estimate of where the pile is), with no orientation of its own.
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

#: Pan: plate half-sizes (x toward its open lip, y across, z), wall height, handle fin.
PLATE = (0.07, 0.08, 0.0015)
WALL_H = 0.015
FIN = (0.03, 0.01, 0.015)
PAN_MASS = 0.3
#: Brush: bar half-sizes (x along the sweep, y across) and its handle fin on top.
BAR = (0.015, 0.06, 0.012)
BRUSH_FIN = (0.02, 0.01, 0.02)
BRUSH_MASS = 0.15
BLOCK = 0.01
BLOCK_MASS = 0.02
N_BLOCKS = 3
#: The pile's centre, the pan's and the brush's starting regions.
PILE = ((0.46, 0.54), (-0.04, 0.04))
PAN_START = ((0.40, 0.50), (-0.32, -0.24))
BRUSH_START = ((0.38, 0.48), (0.20, 0.30))
YAW = math.radians(10)
#: Where the pan is held: its centre this far from the pile, lip toward it.
PAN_OFFSET = 0.13
#: The lip's ramp: its length in front of the plate and its thickness.
RAMP_L = 0.02
RAMP_T = 0.001
#: How high the sweeping bar rides: 3 mm over the pan's plate, the hand's sag under the
#: brush's drag and its tracking error (1-2 mm) included, and low on the 2 cm blocks.
LIP = 2 * PLATE[2] + 0.003


def _box(size, pos, rgba, mass, extra=""):
    return (f'<geom type="box" size="{size[0]} {size[1]} {size[2]}" '
            f'pos="{pos[0]} {pos[1]} {pos[2]}" rgba="{rgba}" mass="{mass}" {extra}/>')


def _lip() -> str:
    """The pan's bevelled lip: a thin ramp from the plate's top edge down to the table in
    front of it, as a dustpan has, so blocks pushed at it slide onto the plate (against a
    square 3 mm edge they jammed and the sweep twisted the brush in the hand)."""
    px, py, pz = PLATE
    t = RAMP_T / 2
    rise = 2 * pz - RAMP_T  # the ramp's top from plate top down to RAMP_T above the table
    theta = math.atan2(rise, RAMP_L)
    half = 0.5 * math.hypot(RAMP_L, rise)
    # Centre: the top surface's midpoint, then half the thickness down along the normal.
    cx = px + RAMP_L / 2 - t * math.sin(theta)
    cz = 2 * pz - rise / 2 - t * math.cos(theta)
    return (f'<geom type="box" size="{half} {py} {t}" pos="{cx} 0 {cz}" '
            f'euler="0 {theta} 0" rgba="0.55 0.6 0.65 1" mass="0.005" '
            f'friction="0.3 0.005 0.0001"/>')


class SweepBlocks(Task):
    name = "sweep_blocks"
    tracked = ("pan", "brush", "blocks")
    symmetries: dict[str, int] = {}
    time_limit = 40.0

    def bodies(self) -> list[Body]:
        px, py, pz = PLATE
        metal = "0.55 0.6 0.65 1"
        slick = 'friction="0.3 0.005 0.0001"'
        pan = "".join([
            _box(PLATE, (0, 0, pz), metal, PAN_MASS * 0.5, slick),
            _box((0.003, py, WALL_H), (-px, 0, WALL_H), metal, PAN_MASS * 0.15),
            _box((px, 0.003, WALL_H), (0, py, WALL_H), metal, PAN_MASS * 0.1),
            _box((px, 0.003, WALL_H), (0, -py, WALL_H), metal, PAN_MASS * 0.1),
            _box(FIN, (-px - FIN[0], 0, 2 * WALL_H - FIN[2] + 0.01), "0.2 0.2 0.2 1",
                 PAN_MASS * 0.15),
            _lip(),
        ])
        brush = (
            _box(BAR, (0, 0, BAR[2]), "0.5 0.3 0.15 1", BRUSH_MASS * 0.7,
                 'friction="0.5 0.005 0.0001"')
            + _box(BRUSH_FIN, (0, 0, 2 * BAR[2] + BRUSH_FIN[2]), "0.2 0.2 0.2 1",
                   BRUSH_MASS * 0.3)
        )
        blocks = [
            Body(f"block{k}", f'<geom type="box" size="{BLOCK} {BLOCK} {BLOCK}" '
                              f'mass="{BLOCK_MASS}" rgba="0.9 0.5 0.1 1" '
                              f'friction="0.4 0.005 0.0001"/>',
                 pos=(0.5, 0.03 * k, BLOCK))
            for k in range(N_BLOCKS)
        ]
        return [Body("pan", pan, pos=(0.45, -0.28, 0.0)),
                Body("brush", brush, pos=(0.43, 0.25, 0.0))] + blocks

    def sample(self, rng: np.random.Generator) -> Instance:
        c = np.array([rng.uniform(*PILE[0]), rng.uniform(*PILE[1]), BLOCK])
        objs = {}
        for k in range(N_BLOCKS):
            d = np.array([rng.uniform(-0.008, 0.008), (k - 1) * 0.028 + rng.uniform(-0.004, 0.004),
                          0.0])
            objs[f"block{k}"] = (c + d, yaw_quat(rng.uniform(-0.5, 0.5)))
        # The pan's lip points along +y (toward the pile), give or take.
        objs["pan"] = (np.array([rng.uniform(*PAN_START[0]), rng.uniform(*PAN_START[1]), 0.0]),
                       yaw_quat(math.pi / 2 + rng.uniform(-YAW, YAW)))
        objs["brush"] = (np.array([rng.uniform(*BRUSH_START[0]), rng.uniform(*BRUSH_START[1]),
                                   0.0]), yaw_quat(math.pi / 2 + rng.uniform(-YAW, YAW)))
        return Instance(objs)

    def pile(self, w: World) -> np.ndarray:
        return np.mean([w.object_pose(f"block{k}")[0] for k in range(N_BLOCKS)], axis=0)

    def observe(self, w: World) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The tracked poses: pan and brush, and the pile at the blocks' centroid."""
        return {"pan": w.object_pose("pan"), "brush": w.object_pose("brush"),
                "blocks": (self.pile(w), np.array([1.0, 0.0, 0.0, 0.0]))}

    def lesson(
        self, world: World, inst: Instance, rng: np.random.Generator
    ) -> dict[str, list[Leg]]:
        down = np.array([0.0, 0.0, -1.0])

        def fin_grasp(obj: str, fin_pos: np.ndarray, arm: str, above: float):
            def f(w: World) -> tuple[np.ndarray, np.ndarray]:
                pos, quat = w.object_pose(obj)
                r = quat_to_mat(quat)
                opts = [from_axes(s * r[:, 0], down) for s in (1.0, -1.0)]
                cur = w.tcp(arm)[1]
                q = least_turn(opts, cur)
                return transform(pos, quat, fin_pos) + np.array([0.0, 0.0, above]), q
            return f

        pan_fin = np.array([-PLATE[0] - FIN[0], 0.0, 2 * WALL_H + 0.01 + 0.004])
        brush_fin = np.array([0.0, 0.0, 2 * BAR[2] + BRUSH_FIN[2] + 0.004])

        def pan_to_pile(w: World) -> tuple[np.ndarray, np.ndarray]:
            # Slide the pan so its centre is PAN_OFFSET short of the pile, along its own x.
            pos, quat = w.object_pose("pan")
            r = quat_to_mat(quat)
            c = self.pile(w)
            goal = np.array([c[0], c[1], 0.0]) - r[:, 0] * PAN_OFFSET
            p, q = w.tcp("right")
            return p + (goal - np.array([pos[0], pos[1], 0.0])), q

        def sweep(along: float, height: float):
            # The brush bar across the pan's x, `along` metres from the pile along it.
            def f(w: World) -> tuple[np.ndarray, np.ndarray]:
                pos, quat = w.object_pose("pan")
                r = quat_to_mat(quat)
                c = self.pile(w)
                opts = [from_axes(s * r[:, 0], down) for s in (1.0, -1.0)]
                cur = w.tcp("left")[1]
                q = least_turn(opts, cur)
                p = np.array([c[0], c[1], 0.0]) + r[:, 0] * along
                return p + np.array([0.0, 0.0, brush_fin[2] + 0.001 + height]), q
            return f


        right = [
            Leg("reach", fin_grasp("pan", pan_fin, "right", 0.08), 1.6, bow=0.03),
            Leg("descend", fin_grasp("pan", pan_fin, "right", 0.0), 0.9,
                grip=Grip("grasp", 2 * FIN[1], force=40.0), bow=0.002),
            Leg("slide", pan_to_pile, 1.8, bow=0.004, rest=0.2, level=True),
            Leg("hold", from_here("right", (0.0, 0.0, 0.0)), 0.3, wait_for=("left", "sweep"),
                bow=0.0),
        ]
        left = [
            Leg("reach", fin_grasp("brush", brush_fin, "left", 0.08), 1.6, bow=0.03),
            Leg("descend", fin_grasp("brush", brush_fin, "left", 0.0), 0.9,
                grip=Grip("grasp", 2 * BRUSH_FIN[1], force=40.0), bow=0.002),
            Leg("lift", from_here("left", (0.0, 0.0, 0.08)), 0.8, bow=0.005),
            # Down to the plate's height well behind the pile, with a pause there, as a person
            # does before the bar meets the blocks: a policy averages the demonstrations in
            # time, and a corner right behind the pile came out as a slope that reached the
            # blocks 2 cm up and passed over them.
            Leg("behind", sweep(0.10, 0.06), 1.6, wait_for=("right", "slide"), bow=0.02),
            # The bar skims the pan's plate, level: a bar at table height, bowing a few mm up
            # and down as the person's path did, ran into the plate's lip, and the push
            # turned the brush by 15-23 degrees in the hand in 3 of 5 lessons.
            Leg("lower", sweep(0.10, LIP), 0.8, bow=0.002, level=True, rest=0.4),
            Leg("sweep", sweep(-PAN_OFFSET + 0.03, LIP), 2.4, bow=0.004, level=True),
            Leg("raise", from_here("left", (0.0, 0.0, 0.08)), 0.8, bow=0.005),
        ]
        return {"left": left, "right": right}

    def conditions(self) -> tuple[str, ...]:
        return ("static", "dynamic", "teleport", "coordination_left", "coordination_right")

    def perturbation(self, condition: str, rng: np.random.Generator) -> Perturbation:
        """The pile's middle block is disturbed while the pan comes; an arm's path once the
        pan is held at the pile (right) or the sweep starts (left)."""
        super().perturbation(condition, rng)
        start = rng.uniform(1.0, 2.0)
        shift = horizontal(rng, 0.03, 0.06)
        arm_shift = spherical(rng, 0.03, 0.05)
        arm_shift[2] = 0.0
        if condition == "dynamic":
            return Push("block1", start, 1.0, shift, stiffness=40.0, damping=3.0)
        if condition == "teleport":
            return Teleport("block1", start, shift)
        if condition == "coordination_right":
            def slid(w: World) -> bool:
                pan = w.object_pose("pan")[0]
                return float(np.linalg.norm((pan - self.pile(w))[:2])) < PAN_OFFSET + 0.02
            return Displace("right", slid, arm_shift)
        if condition == "coordination_left":
            def sweeping(w: World) -> bool:
                b = w.object_pose("brush")[0]
                return b[2] < 0.01 and float(np.linalg.norm((b - self.pile(w))[:2])) < 0.08
            return Displace("left", sweeping, arm_shift)
        return Perturbation()

    def judge(self, world: World) -> Verdict:
        pos, quat = world.object_pose("pan")
        r = quat_to_mat(quat)
        out = []
        where = []
        for k in range(N_BLOCKS):
            b = r.T @ (world.object_pose(f"block{k}")[0] - pos)
            if not (abs(b[0]) < PLATE[0] and abs(b[1]) < PLATE[1] and b[2] > 2 * PLATE[2]):
                out.append(k)
                where.append(f"block{k} at ({1000 * b[0]:.0f}, {1000 * b[1]:.0f}, "
                             f"{1000 * b[2]:.0f}) mm")
        if out:
            return Verdict(False, f"{len(out)} of {N_BLOCKS} blocks not in the pan",
                           "in the pan's frame (plate |x| < 70, |y| < 80): " + ", ".join(where))
        return Verdict(True)

    def failed_early(self, world: World) -> str | None:
        for k in range(N_BLOCKS):
            if world.object_pose(f"block{k}")[0][2] < -0.05:
                return "a block fell off the table"
        return None
