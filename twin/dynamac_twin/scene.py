"""The lab as MJCF: a table, two FR3 arms with Franka Hands mounted on it, and a task's
objects.

Written here from `fr3`'s numbers: every link is a body placed by the DH table, with the
identified inertial, a primitive collision capsule, and the joint's identified damping,
armature and Coulomb friction. The hand's fingers carry rubber pads: MuJoCo takes the larger
friction of two touching geoms, so the pads set how well a grasp holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import fr3

#: Collision groups: arms touch the table and the objects but not each other (the twin does
#: not model arm-arm contact; the tasks keep the arms apart), objects touch everything.
ARM_CONTYPE, ARM_CONAFFINITY = 2, 1
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 3

#: The table top is the world's z = 0, as in DynaBench.
TABLE_HALF = (0.6, 0.8, 0.02)
TABLE_CENTRE = (0.45, 0.0, -0.02)

PAD_FRICTION = "1.5 0.02 0.0005"


@dataclass(frozen=True)
class Base:
    """Where an arm's base (fr3_link0) stands in the world: position and yaw about z."""

    pos: tuple[float, float, float]
    yaw: float

    def matrix(self) -> np.ndarray:
        """The base in the world as a 4x4 transform."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        t = np.eye(4)
        t[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        t[:3, 3] = self.pos
        return t

    def quat(self) -> np.ndarray:
        """Orientation (w, x, y, z)."""
        return np.array([math.cos(self.yaw / 2), 0.0, 0.0, math.sin(self.yaw / 2)])


#: A bimanual bench: both bases on the table's back edge, 0.84 m apart, each turned 20 deg
#: toward the middle, so neither base frame is the world's and calibration matters.
DEFAULT_BASES = {
    "left": Base((-0.05, 0.42, 0.0), -math.radians(20)),
    "right": Base((-0.05, -0.42, 0.0), math.radians(20)),
}


@dataclass(frozen=True)
class Body:
    """A free object of a task: its name, MJCF geoms (inside the body) and mass."""

    name: str
    geoms: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    free: bool = True
    extra: str = ""


@dataclass
class SceneSpec:
    """What goes into one model: arm bases and the task's bodies."""

    bases: dict[str, Base] = field(default_factory=lambda: dict(DEFAULT_BASES))
    bodies: list[Body] = field(default_factory=list)
    #: Extra top-level MJCF (equalities, tendons) a task needs.
    extra: str = ""
    timestep: float = 0.002
    camera: bool = True


def _f(v) -> str:
    return " ".join(f"{x:.9g}" for x in v)


def _quat_rx(alpha: float) -> tuple[float, float, float, float]:
    return (math.cos(alpha / 2), math.sin(alpha / 2), 0.0, 0.0)


def _link_offset(i: int) -> np.ndarray:
    """Link i+1's origin in link i's frame (i = 1..6; 7 gives the flange)."""
    if i >= 7:
        return np.array([0.0, 0.0, fr3.FLANGE_D])
    a, d, alpha = fr3.DH[i]
    return np.array([a, -d * math.sin(alpha), d * math.cos(alpha)])


def _arm(name: str, base: Base) -> str:
    """One FR3 with its hand, as nested bodies from the DH table."""
    radius = (0.06, 0.06, 0.055, 0.055, 0.05, 0.045, 0.04)
    out = [
        f'<body name="{name}/link0" pos="{_f(base.pos)}" quat="{_f(base.quat())}">',
        f'<geom type="cylinder" size="0.075 0.08" pos="0 0 0.08" rgba="0.92 0.92 0.92 1" '
        f'contype="{ARM_CONTYPE}" conaffinity="{ARM_CONAFFINITY}"/>',
    ]
    for i, ((a, d, alpha), inertia) in enumerate(zip(fr3.DH, fr3.LINK_INERTIA, strict=True)):
        mass, com, iquat, diag = inertia
        pos = (a, -d * math.sin(alpha), d * math.cos(alpha))
        out.append(
            f'<body name="{name}/link{i + 1}" pos="{_f(pos)}" quat="{_f(_quat_rx(alpha))}" '
            f'gravcomp="1">'
        )
        out.append(
            f'<inertial pos="{_f(com)}" quat="{_f(iquat)}" mass="{mass}" diaginertia="{_f(diag)}"/>'
        )
        out.append(
            f'<joint name="{name}/{fr3.JOINT_NAMES[i]}" axis="0 0 1" '
            f'range="{fr3.Q_MIN[i]} {fr3.Q_MAX[i]}" damping="{fr3.DAMPING[i]}" '
            f'armature="{fr3.ARMATURE[i]}" frictionloss="{fr3.FRICTION[i]}" '
            f'actuatorfrcrange="{-fr3.TAU_MAX[i]} {fr3.TAU_MAX[i]}"/>'
        )
        # Link 1's column reaches down to the base; the others span to their child.
        start = np.array([0.0, 0.0, -0.18]) if i == 0 else np.zeros(3)
        end = _link_offset(i + 1)
        if np.linalg.norm(end - start) > 0.02:
            out.append(
                f'<geom type="capsule" fromto="{_f(start)} {_f(end)}" size="{radius[i]}" '
                f'rgba="0.92 0.92 0.92 1" contype="{ARM_CONTYPE}" '
                f'conaffinity="{ARM_CONAFFINITY}" mass="0"/>'
            )
        else:
            out.append(
                f'<geom type="sphere" size="{radius[i]}" rgba="0.92 0.92 0.92 1" '
                f'contype="{ARM_CONTYPE}" conaffinity="{ARM_CONAFFINITY}" mass="0"/>'
            )
    out.append(_hand(name))
    out.append("</body>" * 8)
    return "\n".join(out)


def _hand(name: str) -> str:
    """The Franka Hand on the flange: housing, two fingers on slides, rubber pads, the TCP."""
    q = (math.cos(fr3.HAND_YAW / 2), 0.0, 0.0, math.sin(fr3.HAND_YAW / 2))
    col = f'contype="{ARM_CONTYPE}" conaffinity="{ARM_CONAFFINITY}"'
    fingers = []
    for k, sign in ((1, 1.0), (2, -1.0)):
        fingers.append(
            f'<body name="{name}/finger{k}" pos="0 0 0.0584" gravcomp="1">'
            f'<inertial pos="0 {0.01 * sign} 0.03" mass="{fr3.FINGER_MASS}" '
            f'diaginertia="2e-6 2e-6 1e-6"/>'
            f'<joint name="{name}/{fr3.FINGER_NAMES[k - 1]}" type="slide" axis="0 {sign} 0" '
            f'range="0 {fr3.FINGER_TRAVEL}" damping="20" armature="0.1"/>'
            f'<geom type="box" size="0.009 0.006 0.02" pos="0 {0.012 * sign} 0.02" '
            f'rgba="0.2 0.2 0.2 1" {col} mass="0"/>'
            f'<geom name="{name}/pad{k}" type="box" size="0.0085 0.004 0.011" '
            f'pos="0 {0.004 * sign} 0.045" rgba="0.1 0.1 0.1 1" friction="{PAD_FRICTION}" '
            f'condim="4" solref="0.004 1" solimp="0.95 0.99 0.001" priority="1" {col} '
            f'mass="0"/>'
            "</body>"
        )
    return (
        f'<body name="{name}/hand" pos="0 0 {fr3.FLANGE_D}" quat="{_f(q)}" gravcomp="1">'
        f'<inertial pos="0 0 0.03" mass="{fr3.HAND_MASS}" diaginertia="0.0025 0.001 0.0017"/>'
        f'<geom type="box" size="0.025 0.1 0.03" pos="0 0 0.03" rgba="0.92 0.92 0.92 1" '
        f'{col} mass="0"/>'
        + "".join(fingers)
        + f'<site name="{name}/tcp" pos="0 0 {fr3.TCP_D}" size="0.005" rgba="1 0 0 0.5"/>'
        "</body>"
    )


def _body(b: Body) -> str:
    joint = f'<freejoint name="{b.name}"/>' if b.free else ""
    return f'<body name="{b.name}" pos="{_f(b.pos)}" {b.extra}>{joint}{b.geoms}</body>'


def _equilibrium(name: str) -> str:
    """The impedance controller's equilibrium pose: a mocap body the controller moves."""
    return (
        f'<body name="{name}/equilibrium" mocap="true">'
        f'<site name="{name}/equilibrium" size="0.004" rgba="0 1 0 0.3"/></body>'
    )


def build_mjcf(spec: SceneSpec) -> str:
    """The whole lab as one MJCF document."""
    arms = "\n".join(_arm(n, b) + _equilibrium(n) for n, b in spec.bases.items())
    bodies = "\n".join(_body(b) for b in spec.bodies)
    actuators = []
    for n in spec.bases:
        for i, j in enumerate(fr3.JOINT_NAMES):
            t = fr3.TAU_MAX[i]
            actuators.append(
                f'<motor name="{n}/tau{i + 1}" joint="{n}/{j}" ctrlrange="{-t} {t}" '
                f'ctrllimited="true"/>'
            )
        # The impedance law, F = K (ctrl - l) - K l... as K ctrl - K l - D l', per TCP axis
        # relative to the equilibrium's frame; gains are set at run time (`control.Arm`).
        for a, gear in zip(
            ("x", "y", "z", "rx", "ry", "rz"), np.eye(6), strict=True
        ):
            actuators.append(
                f'<general name="{n}/imp_{a}" site="{n}/tcp" refsite="{n}/equilibrium" '
                f'gear="{_f(gear)}" gaintype="fixed" gainprm="0" biastype="affine" '
                f'biasprm="0 0 0" ctrllimited="false"/>'
            )
        for k, j in enumerate(fr3.FINGER_NAMES, start=1):
            actuators.append(
                f'<position name="{n}/finger{k}" joint="{n}/{j}" kp="5000" kv="60" '
                f'ctrlrange="0 {fr3.FINGER_TRAVEL}" forcerange="-20 20" forcelimited="true"/>'
            )
    camera = (
        '<camera name="scene" pos="1.45 0 0.9" xyaxes="0 1 0 -0.5 0 0.866" fovy="55"/>'
        if spec.camera
        else ""
    )
    return f"""<mujoco model="dynamac_twin">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{spec.timestep}" integrator="implicitfast" cone="elliptic"
          impratio="10" gravity="0 0 -9.81"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <default><geom solref="0.01 1" solimp="0.9 0.95 0.001"/></default>
  <worldbody>
    <light pos="0.4 0 2" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" type="box" size="{_f(TABLE_HALF)}" pos="{_f(TABLE_CENTRE)}"
          rgba="0.55 0.45 0.35 1" friction="0.6 0.01 0.0001"
          contype="{WORLD_CONTYPE}" conaffinity="{WORLD_CONAFFINITY}"/>
    {camera}
    {arms}
    {bodies}
  </worldbody>
  <actuator>
    {"".join(actuators)}
  </actuator>
  {spec.extra}
</mujoco>"""
