"""The twin's physics: one MuJoCo model of the lab, its arms' torque loops and grippers,
stepped together.
"""

from __future__ import annotations

import mujoco
import numpy as np

from . import fr3
from .control import Arm, Gains, Gripper, Mode, mat_to_quat
from .scene import SceneSpec, build_mjcf


class World:
    """The lab: model, data, one `Arm` and `Gripper` per arm, and the task's free bodies."""

    def __init__(self, spec: SceneSpec, gains: Gains | None = None):
        self.spec = spec
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(spec))
        self.data = mujoco.MjData(self.model)
        self.arms = {n: Arm(self.model, n, gains) for n in spec.bases}
        self.grippers = {n: Gripper.of(self.model, n) for n in spec.bases}
        self.objects = [b.name for b in spec.bodies if b.free]
        self._obj_body = {n: self.model.body(n).id for n in self.objects}
        self.dt = float(self.model.opt.timestep)
        self._ids: dict[tuple[str, str], int] = {}
        self._geom_body = self.model.geom_bodyid.tolist()
        self.substeps = max(1, round(0.004 / self.dt))
        self._phase = 0
        # Model fields the controllers change at run time, restored by every reset so a scene
        # runs the same whatever came before it.
        m = self.model
        self._pristine = (m.actuator_forcerange.copy(), m.actuator_gainprm.copy(),
                          m.actuator_biasprm.copy())

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, q: dict[str, np.ndarray] | None = None, width: float = fr3.MAX_WIDTH) -> None:
        """Arms at `q` (default: ready) with open hands, at rest, holding where they stand."""
        mujoco.mj_resetData(self.model, self.data)
        self._phase = 0
        fr, gp, bp = self._pristine
        self.model.actuator_forcerange[:] = fr
        self.model.actuator_gainprm[:] = gp
        self.model.actuator_biasprm[:] = bp
        for arm in self.arms.values():
            arm._gains_set = None
            arm.mode = Mode.IMPEDANCE
        for n, arm in self.arms.items():
            self.data.qpos[arm.qadr] = (q or {}).get(n, fr3.Q_READY)
            g = self.grippers[n]
            for a in g.qadr:
                self.data.qpos[a] = width / 2
            g.reset(width)
        for b in self.spec.bodies:
            if b.free:
                self.set_object(b.name, np.array(b.pos), np.array([1.0, 0.0, 0.0, 0.0]))
        mujoco.mj_forward(self.model, self.data)
        for arm in self.arms.values():
            arm.reflex = None
            arm.hold_here(self.data)

    def set_object(self, name: str, pos: np.ndarray, quat: np.ndarray) -> None:
        """Places a free body (a re-placed object): pose set, velocity zeroed."""
        j = self.model.joint(name)
        a, v = self.model.jnt_qposadr[j.id], self.model.jnt_dofadr[j.id]
        self.data.qpos[a : a + 3] = pos
        self.data.qpos[a + 3 : a + 7] = quat
        self.data.qvel[v : v + 6] = 0.0

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        b = self._obj_body[name]
        return self.data.xpos[b].copy(), self.data.xquat[b].copy()

    def object_velocity(self, name: str) -> np.ndarray:
        j = self.model.joint(name)
        v = self.model.jnt_dofadr[j.id]
        return self.data.qvel[v : v + 6].copy()

    def push(self, name: str, force: np.ndarray) -> None:
        """An outside agent's force on a body's centre of mass for the next steps."""
        self.data.xfrc_applied[self._obj_body[name], :3] = force

    def step(self, n: int = 1) -> None:
        """`n` physics steps. The impedance law runs inside MuJoCo at every step; the
        controllers' Python part (equilibrium, null space, reflexes, fingers) runs once per
        `substeps` steps, a 250 Hz tick at the default 2 ms."""
        m, d = self.model, self.data
        k = self.substeps
        done = 0
        while done < n:
            todo = min(k - self._phase, n - done)
            if self._phase == 0:
                for arm in self.arms.values():
                    arm.control(m, d)
                for g in self.grippers.values():
                    g.step(m, d, k * self.dt)
            mujoco.mj_step(m, d, nstep=todo)
            done += todo
            self._phase = (self._phase + todo) % k

    def _id(self, kind: str, name: str) -> int:
        key = (kind, name)
        i = self._ids.get(key)
        if i is None:
            i = self._ids[key] = (self.model.geom if kind == "geom" else self.model.body)(name).id
        return i

    def contacts(self, geom_a: str, body_b: str) -> int:
        """How many contacts a geom has with a body's geoms."""
        n = self.data.ncon
        if n == 0:
            return 0
        return self._contacts(self.data.contact.geom.tolist(), self._id("geom", geom_a),
                              self._id("body", body_b))

    def _contacts(self, pairs: list[list[int]], ga: int, bb: int) -> int:
        # A few contacts a step: a loop over Python ints beats numpy's per-call cost here.
        body = self._geom_body
        return sum(1 for g0, g1 in pairs
                   if (g0 == ga and body[g1] == bb) or (g1 == ga and body[g0] == bb))

    def holding(self, arm: str, body: str) -> bool:
        """Both of an arm's pads touch the body: it is in that hand."""
        if self.data.ncon == 0:
            return False
        pairs = self.data.contact.geom.tolist()
        bb = self._id("body", body)
        return all(self._contacts(pairs, self._id("geom", f"{arm}/pad{k}"), bb) > 0
                   for k in (1, 2))

    def tcp(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        return self.arms[arm].tcp(self.data)

    def site_quat(self, site: str) -> np.ndarray:
        return mat_to_quat(self.data.site_xmat[self.model.site(site).id])

    def modes(self) -> dict[str, Mode]:
        return {n: a.mode for n, a in self.arms.items()}
