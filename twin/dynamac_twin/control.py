"""What runs on each arm: the Cartesian impedance controller that franka_ros2's example
controller is, libfranka's saturation and reflexes around it, and the Franka Hand.

The impedance law F = -K (x - x_d) - D (v - v_d) runs inside MuJoCo at every physics step:
six actuators per arm with a site transmission from the TCP to a reference site that the
equilibrium pose moves (MuJoCo computes J^T F itself, with the TCP Jacobian of that step).
Each joint's total actuator torque is clamped to the FR3's limits by `actuatorfrcrange`.
Python only moves the equilibrium (a first-order hold of the stream, every step), the
null-space pull toward the rest posture, and the reflex checks; a Python torque loop per
step ran the twin at 3 000 steps/s, below the 8x real time the benchmarks need.

Gravity is compensated the way the robot does it, for the arm and hand only (the bodies'
`gravcomp`): a held object is payload the controller does not know about, so it sags by
m g / K, as on the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import mujoco
import numpy as np

from . import fr3
from .geom import mat_to_quat, quat_conj, quat_mul, quat_to_mat

AXES = ("x", "y", "z", "rx", "ry", "rz")


def _span(ids) -> slice:
    """Consecutive model indices as a slice, so indexing the data gives views, not copies."""
    ids = [int(i) for i in ids]
    if ids != list(range(ids[0], ids[0] + len(ids))):
        raise ValueError(f"indices {ids} are not consecutive in the model")
    return slice(ids[0], ids[-1] + 1)


@dataclass
class Gains:
    """Cartesian impedance, as a lab sets it.

    franka's example uses 150 N/m and 10 Nm/rad, which leaves 17 mm of error 1 s after a
    2 cm step against the joints' Coulomb friction, and 10 cm of lag at 0.25 m/s; labs that
    track a policy raise the translational stiffness. 2000 N/m leaves 1.5 mm and 6.4 mm
    (`python -m dynamac_twin.perf`, docs/twin.md): inside the runtime's 5 mm settle before a
    gripper change and its 2 cm lag wait. Damping is franka's 2 sqrt(K).
    """

    translational: float = 2000.0
    rotational: float = 60.0
    nullspace: float = 2.0
    #: Use the equilibrium stream's own motion (finite differences) as the damping term's
    #: velocity feed-forward, so a moving equilibrium is tracked without a D v / K lag.
    feedforward: bool = True


class Mode(Enum):
    """What the arm's torque loop does."""

    #: Zero stiffness: gravity is compensated and a person (the teacher) moves the arm.
    GRAVITY = "gravity"
    #: Cartesian impedance toward the equilibrium pose.
    IMPEDANCE = "impedance"
    #: A reflex fired: the brakes hold the joints until an explicit recovery.
    REFLEX = "reflex"


@dataclass
class Reflex:
    """Why an arm stopped, as libfranka names its reflexes."""

    reason: str
    joint: int
    value: float
    limit: float

    def describe(self) -> str:
        return f"{self.reason}: joint {self.joint + 1} at {self.value:.3g} (limit {self.limit:.3g})"


class Arm:
    """One FR3: its indices in the model and its controller state."""

    def __init__(self, m: mujoco.MjModel, name: str, gains: Gains | None = None):
        self.name = name
        self.gains = gains or Gains()
        jid = [m.joint(f"{name}/{j}").id for j in fr3.JOINT_NAMES]
        self.qadr = _span(m.jnt_qposadr[j] for j in jid)
        self.dadr = _span(m.jnt_dofadr[j] for j in jid)
        self.act = _span(m.actuator(f"{name}/tau{i}").id for i in range(1, 8))
        self.cart = _span(m.actuator(f"{name}/imp_{a}").id for a in AXES)
        self.site = m.site(f"{name}/tcp").id
        self.base_body = m.body(f"{name}/link0").id
        if m.body_parentid[self.base_body] != 0:
            raise ValueError(f"{name}'s base must stand in the world, not on another body")
        # The base is fixed in the world: its pose is the model's, before any forward pass.
        self._base = (m.body_pos[self.base_body].copy(), m.body_quat[self.base_body].copy())
        self._base_mat = quat_to_mat(self._base[1])
        self._base_conj = quat_conj(self._base[1])
        self.mocap = int(m.body_mocapid[m.body(f"{name}/equilibrium").id])
        self.mode = Mode.GRAVITY
        #: The newest equilibrium pose in the world (position, (w, x, y, z)) and its stamp.
        self.equilibrium: tuple[np.ndarray, np.ndarray] | None = None
        self._prev: tuple[np.ndarray, np.ndarray] | None = None
        self._step = (np.zeros(3), np.zeros(4))
        self._stamp = 0.0
        self._period = 0.0
        self._velocity = np.zeros(6)
        self.q_rest = fr3.Q_READY.copy()
        self.reflex: Reflex | None = None
        self._brake_q = np.zeros(7)
        self._jac = np.zeros((6, m.nv))
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        #: The gains last written to the model; None after a reset writes them anew.
        self._gains_set: tuple[float, float] | None = None
        #: Per axis D / K of the impedance actuators (the feed-forward's scale).
        self._ff_scale = np.zeros(6)
        self._inv_dq_max = 1.0 / fr3.DQ_MAX
        self._inv_tau_max = 1.0 / fr3.TAU_MAX
        self._chol = np.zeros((6, 6))
        self._z = np.zeros(6)
        self._rmat = np.zeros(9)

    # -- state -----------------------------------------------------------------------------
    # q, dq and tau are views into the data, live until the next step: copy what you keep.
    def q(self, d: mujoco.MjData) -> np.ndarray:
        return d.qpos[self.qadr]

    def dq(self, d: mujoco.MjData) -> np.ndarray:
        return d.qvel[self.dadr]

    def tau(self, d: mujoco.MjData) -> np.ndarray:
        """The joint torques the actuators apply (what the robot measures, less gravity)."""
        return d.qfrc_actuator[self.dadr]

    def tcp(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The TCP in the world: position and (w, x, y, z)."""
        return d.site_xpos[self.site].copy(), mat_to_quat(d.site_xmat[self.site])

    def base(self, d: mujoco.MjData | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Where the base stands in the world (fixed; `d` is not needed)."""
        return self._base[0].copy(), self._base[1].copy()

    def tcp_in_base(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The TCP in this arm's base frame: what franka_robot_state_broadcaster publishes."""
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, d.site_xmat[self.site])
        out = np.empty(4)
        mujoco.mju_mulQuat(out, self._base_conj, q)
        return self._base_mat.T @ (d.site_xpos[self.site] - self._base[0]), out

    # -- commands --------------------------------------------------------------------------
    def set_equilibrium_base(self, d: mujoco.MjData, pos, quat, stamp_s: float,
                             offset: np.ndarray | None = None) -> None:
        """A new equilibrium pose in the base frame, as the controller's topic carries it;
        `offset` (world) displaces it, as an outside push that stays."""
        bp, bq = self._base
        p = self._base_mat @ np.asarray(pos, float) + bp
        if offset is not None:
            p = p + offset
        self.set_equilibrium(p, quat_mul(bq, quat), stamp_s)

    def set_equilibrium(self, pos, quat, stamp_s: float) -> None:
        """A new equilibrium pose in the world, stamped; the stream's velocity is the
        difference to the last one over their stamps."""
        pos = np.asarray(pos, dtype=float)
        quat = np.array(quat, dtype=float)
        mujoco.mju_normalize4(quat)
        prev = self.equilibrium
        dt = stamp_s - self._stamp
        if prev is not None and 0.0 < dt <= 0.1:
            if prev[1] @ quat < 0.0:
                quat = -quat
            conj, rel, w = np.empty(4), np.empty(4), np.empty(3)
            mujoco.mju_negQuat(conj, prev[1])
            mujoco.mju_mulQuat(rel, conj, quat)
            mujoco.mju_quat2Vel(w, rel, dt)
            v = np.empty(6)
            v[:3] = (pos - prev[0]) / dt
            mujoco.mju_rotVecQuat(v[3:], w, prev[1])
            self._velocity = v
            self._period = dt
            self._prev = prev
            # The first-order hold's increments, for `_reference` at every tick.
            self._step = (pos - prev[0], quat - prev[1])
        else:
            self._velocity = np.zeros(6)
            self._period = 0.0
            self._prev = None
        self.equilibrium = (pos, quat)
        self._stamp = stamp_s

    def hold_here(self, d: mujoco.MjData) -> None:
        """Impedance toward where the TCP is now, standing still."""
        p, q = self.tcp(d)
        self.equilibrium = (p, q)
        self._prev = None
        self._velocity = np.zeros(6)
        self._period = 0.0
        self._stamp = float(d.time)
        self.mode = Mode.IMPEDANCE

    def recover(self, d: mujoco.MjData) -> bool:
        """franka's error recovery: clears a reflex and holds where the arm stands."""
        if self.mode is not Mode.REFLEX:
            return False
        self.reflex = None
        self.hold_here(d)
        return True

    def trip(self, d: mujoco.MjData, reflex: Reflex) -> None:
        """A reflex: the brakes take over where the arm stands until `recover`."""
        self.mode = Mode.REFLEX
        self.reflex = reflex
        self._brake_q = self.q(d).copy()

    # -- every physics step ------------------------------------------------------------------
    def control(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Checks the limits, then sets what MuJoCo's actuators do in the coming step.

        Runs at the controller's tick for every arm, so it keeps to a few numpy calls on
        preallocated arrays: this loop is most of the twin's time when it serves."""
        q, dq = self.q(d), self.dq(d)
        if self.mode is not Mode.REFLEX:
            speed = np.abs(dq) * self._inv_dq_max
            j = int(speed.argmax())
            if speed[j] > 1.0:
                self.trip(d, Reflex("joint_velocity_violation", j, float(abs(dq[j])),
                                    float(fr3.DQ_MAX[j])))
            elif self.mode is Mode.IMPEDANCE:
                # The impedance asked for more than a joint can give: clamped this step,
                # and libfranka's torque-limit reflex stops the arm.
                tau = self.tau(d)
                load = np.abs(tau) * self._inv_tau_max
                j = int(load.argmax())
                if load[j] > 1.0 - 1e-9:
                    self.trip(d, Reflex("joint_torque_limit", j, float(tau[j]),
                                        float(fr3.TAU_MAX[j])))
        if self.mode is Mode.REFLEX:
            self._set_gains(m, 0.0, 0.0)
            d.ctrl[self.act] = 400.0 * (self._brake_q - q) - 40.0 * dq
            return
        if self.mode is Mode.GRAVITY or self.equilibrium is None:
            self._set_gains(m, 0.0, 0.0)
            d.ctrl[self.act] = 0.0
            return
        g = self.gains
        self._set_gains(m, g.translational, g.rotational)
        t = float(d.time)
        if self._period > 0.0 and t - self._stamp > 1.5 * self._period:
            # The stream stopped: the equilibrium stands still where it last was.
            self._velocity = np.zeros(6)
            self._prev = None
            self._period = 0.0
        pos, quat = self._reference(t)
        d.mocap_pos[self.mocap] = pos
        d.mocap_quat[self.mocap] = quat
        # Feed-forward: ctrl = (D / K) v_d makes the actuator K (ctrl - l) - D l' into
        # -K l - D (l' - v_d), the velocity expressed in the equilibrium's frame.
        if g.feedforward and self._prev is not None:
            mujoco.mju_quat2Mat(self._rmat, quat)
            v = self._velocity.reshape(2, 3) @ self._rmat.reshape(3, 3)
            d.ctrl[self.cart] = self._ff_scale * v.reshape(6)
        else:
            d.ctrl[self.cart] = 0.0
        d.ctrl[self.act] = self._nullspace(m, d, q, dq)

    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The equilibrium at time t: the stream held first-order, from the previous sample
        to the newest over one period, as a controller interpolates its setpoints."""
        assert self.equilibrium is not None
        if self._prev is None or self._period <= 0.0:
            return self.equilibrium
        s = min(max((t - self._stamp) / self._period, 0.0), 1.0)
        p0, q0 = self._prev
        dp, dq = self._step
        quat = q0 + s * dq
        mujoco.mju_normalize4(quat)
        return p0 + s * dp, quat

    def _set_gains(self, m: mujoco.MjModel, kt: float, kr: float) -> None:
        if self._gains_set == (kt, kr):
            return
        self._gains_set = (kt, kr)
        for i in range(6):
            a = self.cart.start + i
            k = kt if i < 3 else kr
            self._ff_scale[i] = 2.0 / math.sqrt(k) if k > 0.0 else 0.0
            if m.actuator_gainprm[a, 0] != k:
                m.actuator_gainprm[a, 0] = k
                m.actuator_biasprm[a, 1] = -k
                m.actuator_biasprm[a, 2] = -2.0 * math.sqrt(k)

    def _nullspace(self, m, d, q, dq) -> np.ndarray:
        """franka's null-space term (I - J^T J^T+) (K_n (q_rest - q) - D_n dq), as
        v - J^T (J J^T + eps)^-1 J v: one 6x6 Cholesky solve instead of a projector."""
        kn = self.gains.nullspace
        if kn <= 0.0:
            return np.zeros(7)
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self.site)
        jac = self._jac[:, self.dadr]
        v = kn * (self.q_rest - q) - 2.0 * math.sqrt(kn) * dq
        a = self._chol
        np.matmul(jac, jac.T, out=a)
        a.flat[::7] += 1e-6
        mujoco.mju_cholFactor(a, 0.0)
        mujoco.mju_cholSolve(self._z, a, jac @ v)
        return v - jac.T @ self._z


@dataclass
class GripperProgress:
    done: bool
    width: float
    success: bool
    error: str = ""


@dataclass
class Gripper:
    """The Franka Hand: fingers driven together at a speed, squeezing with a force limit.

    `move` drives to a width; `grasp` closes until blocked and succeeds when the width it
    stops at is within [width - eps_inner, width + eps_outer], as franka_gripper decides.
    """

    act: tuple[int, int]
    qadr: tuple[int, int]
    dadr: tuple[int, int]
    target: float = fr3.MAX_WIDTH
    _goal: float = fr3.MAX_WIDTH
    _speed: float = 0.1
    _kind: str = "idle"
    _spec: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _still: float = 0.0
    _elapsed: float = 0.0
    progress: GripperProgress = field(
        default_factory=lambda: GripperProgress(True, fr3.MAX_WIDTH, True)
    )

    @classmethod
    def of(cls, m: mujoco.MjModel, arm: str) -> Gripper:
        acts = tuple(m.actuator(f"{arm}/finger{k}").id for k in (1, 2))
        jids = [m.joint(f"{arm}/{j}").id for j in fr3.FINGER_NAMES]
        return cls(
            act=acts,  # type: ignore[arg-type]
            qadr=tuple(int(m.jnt_qposadr[j]) for j in jids),  # type: ignore[arg-type]
            dadr=tuple(int(m.jnt_dofadr[j]) for j in jids),  # type: ignore[arg-type]
        )

    def reset(self, width: float) -> None:
        """Open at `width`, idle, as after homing."""
        self.target = self._goal = width
        self._kind = "idle"
        self.progress = GripperProgress(True, width, True)

    def width(self, d: mujoco.MjData) -> float:
        return float(d.qpos[self.qadr[0]] + d.qpos[self.qadr[1]])

    def move(self, m: mujoco.MjModel, width: float, speed: float) -> None:
        width = min(max(width, 0.0), fr3.MAX_WIDTH)
        self._start(m, "move", width, speed, force=fr3.GRASP_FORCE_MAX)

    def grasp(self, m, width: float, speed: float, force: float, eps_in: float, eps_out: float):
        self._spec = (width, eps_in, eps_out)
        self._start(m, "grasp", 0.0, speed, force=min(force, fr3.GRASP_FORCE_MAX))

    def command_width(self, m: mujoco.MjModel, width: float, force: float) -> None:
        """A plain opening command (`dynamac/gripper_command`): closing squeezes with `force`."""
        width = min(max(width, 0.0), fr3.MAX_WIDTH)
        if self._kind != "idle" and abs(width - self._goal) < 1e-6:
            return
        if width < 0.5 * fr3.MAX_WIDTH and width < self.target:
            self._start(m, "command", width, 0.1, force=force)
        else:
            self._start(m, "command", width, 0.1, force=fr3.GRASP_FORCE_MAX)

    def _start(self, m, kind: str, goal: float, speed: float, force: float) -> None:
        self._kind, self._goal = kind, goal
        self._speed = min(max(speed, 1e-3), 2 * fr3.FINGER_SPEED_MAX)
        self._still = 0.0
        self._elapsed = 0.0
        for a in self.act:
            m.actuator_forcerange[a] = (-force, force)
        self.progress = GripperProgress(False, self.progress.width, False)

    def step(self, m: mujoco.MjModel, d: mujoco.MjData, dt: float) -> None:
        """Advances the fingers' target by `dt` and judges a move or grasp that has ended."""
        w = self.width(d)
        delta = self._goal - self.target
        reach = self._speed * dt
        self.target += min(max(delta, -reach), reach)
        half = self.target / 2
        d.ctrl[self.act[0]] = half
        d.ctrl[self.act[1]] = half
        if self.progress.done:
            self.progress.width = w
            return
        self._elapsed += dt
        moving = abs(d.qvel[self.dadr[0]]) + abs(d.qvel[self.dadr[1]]) > 1e-3
        self._still = 0.0 if moving else self._still + dt
        at_goal = self.target == self._goal
        if (at_goal and self._still >= 0.05) or self._elapsed > 5.0:
            if self._kind == "grasp":
                width, e_in, e_out = self._spec
                ok = width - e_in <= w <= width + e_out
                err = "" if ok else f"object not grasped: width {w:.4f} m, wanted {width:.4f}"
            elif self._kind == "move":
                ok = abs(w - self._goal) < 0.002
                err = "" if ok else f"move blocked at {w:.4f} m"
            else:
                ok, err = True, ""
            self.progress = GripperProgress(True, w, ok, err)
            self._kind = "idle" if self._kind != "grasp" else "holding"
        else:
            self.progress.width = w
