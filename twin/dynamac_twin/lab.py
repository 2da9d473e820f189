"""The twin at work: one World, its franka_ros2 node, the gripper's action servers, the
tracker and the camera, stepped together in sim time.

Stamps are sim time, and never go back: each new scene starts where the last one ended
(`t_offset`), so a recorder that cuts episodes by stamps sees one clock across episodes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from . import fr3
from .control import Mode
from .ros.actions import GripperActionServer, GripperProgress
from .ros.node import ArmSnapshot, Rates, Snapshot, TwinNode
from .scene import SceneSpec
from .tasks import Instance, Task
from .tracker import Tracker, TrackerSpec
from .world import World


@dataclass
class LabOptions:
    domain: int = 0
    loopback: bool = True
    rates: Rates = field(default_factory=Rates)
    camera: bool = False
    camera_size: tuple[int, int] = (320, 240)
    tracker: TrackerSpec = field(default_factory=TrackerSpec)
    seed: int = 0
    #: Force of a grasp commanded by `dynamac/gripper_command` (a plain opening), N.
    command_force: float = 40.0


def announcement(task: Task) -> dict:
    """What `/dynamac/task` says of a task: enough for a recorder to set up its dataset."""
    return {
        "source": "dynamac_twin",
        "task": task.name,
        "arms": list(task.arms),
        "objects": list(task.tracked),
        "symmetries": dict(task.symmetries),
        "jaw_symmetry": task.jaw_symmetry,
    }


class Lab:
    """The lab on the network."""

    def __init__(self, task: Task, opts: LabOptions, network: bool = True):
        self.task = task
        self.opts = opts
        self.world = World(SceneSpec(bodies=task.bodies(), camera=opts.camera))
        self.arms = list(self.world.arms)
        self.t_offset = 0.0
        self.tracker = Tracker(opts.tracker, np.random.default_rng([opts.seed, 7]))
        self.node: TwinNode | None = None
        self.actions: GripperActionServer | None = None
        if network:
            self.node = TwinNode(opts.domain, opts.loopback, self.arms, list(task.tracked),
                                 opts.rates, camera=opts.camera)
            self.actions = GripperActionServer(self.node.entities, self.arms, self,
                                               now_ns=self.now_ns)
            self.node.publish_bases(
                {n: (np.array(b.pos), b.quat()) for n, b in self.world.spec.bases.items()}, 0)
            self.node.announce_task(announcement(task))
        self._renderer = None
        if opts.camera:
            w, h = opts.camera_size
            self._renderer = mujoco.Renderer(self.world.model, h, w)
        self._camera_period = 1.0 / opts.rates.camera_hz if opts.rates.camera_hz > 0 else 0.0
        self._camera_next = 0.0
        self._last_publish = 0.0
        r = opts.rates
        self._fastest = 1.0 / max(r.pose_hz, r.objects_hz, r.clock_hz, r.joint_states_hz)
        self._next_due = 0.0
        self.reflexes: list[tuple[float, str, str]] = []

    # -- time --------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Sim time across scenes, seconds."""
        return self.t_offset + self.world.time

    def now_ns(self) -> int:
        return int(round(self.t * 1e9))

    # -- scenes ------------------------------------------------------------------------------
    def new_scene(self, inst: Instance, tracker_rng: np.random.Generator | None = None) -> None:
        """Arms at the ready pose with open hands, the instance's objects placed; time goes on
        from where the last scene ended. `tracker_rng`: the scene's own stream of tracker
        errors (serve gives each episode one and teach each demonstration, so episode k is the
        same in any run)."""
        self.t_offset = self.t + self.world.dt
        self.world.reset()
        self.task.place(self.world, inst)
        mujoco.mj_forward(self.world.model, self.world.data)
        self.tracker.reset(tracker_rng)
        # The scene's first instant is due, and what follows is due on the scene's own clock,
        # so what is sent at which instant of a scene does not depend on how long the lab ran
        # before it (a recorder's wait, the scenes served first).
        self._next_due = 0.0
        self._camera_next = 0.0
        self._last_publish = self.t

    # -- GripperBackend for franka_gripper's actions ------------------------------------------
    def start_move(self, arm: str, width: float, speed: float) -> None:
        self.world.grippers[arm].move(self.world.model, width, speed)

    def start_grasp(self, arm: str, width: float, speed: float, force: float,
                    eps_inner: float, eps_outer: float) -> None:
        self.world.grippers[arm].grasp(self.world.model, width, speed, force, eps_inner,
                                       eps_outer)

    def poll(self, arm: str) -> GripperProgress:
        p = self.world.grippers[arm].progress
        return GripperProgress(p.done, p.width, p.success, p.error)

    def start_homing(self, arm: str) -> None:
        self.world.grippers[arm].move(self.world.model, fr3.MAX_WIDTH, 0.1)

    # -- what the robot reports --------------------------------------------------------------
    def snapshot(self, image: np.ndarray | None = None) -> Snapshot:
        w = self.world
        d = w.data
        arms = {}
        for name, arm in w.arms.items():
            p, q = arm.tcp_in_base(d)
            arms[name] = ArmSnapshot(
                q=arm.q(d).copy(), dq=arm.dq(d).copy(), tau=arm.tau(d).copy(),
                ee_pos_base=p, ee_quat_base=q, finger_width=w.grippers[name].width(d),
                reflex=arm.reflex.describe() if arm.reflex is not None else None)
        truth = self.task.observe(w)
        dt = self.t - self._last_publish
        self._last_publish = self.t
        seen = self.tracker.observe(self.t, truth, max(dt, 0.0))
        return Snapshot(t_ns=self.now_ns(), arms=arms, objects=seen, image=image)

    def due_snapshot(self, force: bool = False) -> Snapshot | None:
        """What is due now (`force`: due anyway), or None between the fastest topics' periods,
        where nothing is built. Due times run on the scene's clock."""
        now = self.world.time
        if not force and now < self._next_due:
            return None
        self._next_due = (math.floor(now / self._fastest) + 1) * self._fastest
        image = None
        if self._renderer is not None and now >= self._camera_next:
            self._camera_next = (math.floor(now / self._camera_period) + 1) \
                * self._camera_period
            self._renderer.update_scene(self.world.data, camera="scene")
            image = self._renderer.render()
        return self.snapshot(image)

    def publish(self, force: bool = False) -> None:
        """Everything that is due now, and the gripper actions' progress."""
        if self.node is None:
            return
        snap = self.due_snapshot(force)
        if snap is not None:
            self.node.publish(snap)
        if self.actions is not None:
            self.actions.spin_once()
        if snap is None:
            return
        for name, arm in self.world.arms.items():
            if arm.reflex is not None and (not self.reflexes or self.reflexes[-1][1] != name):
                self.reflexes.append((self.t, name, arm.reflex.describe()))

    # -- what the robot is told --------------------------------------------------------------
    def apply_commands(self, offsets: dict[str, np.ndarray] | None = None) -> int:
        """The newest equilibrium poses (base frame) and gripper openings; an offset per arm
        displaces that arm's path (the coordination conditions). Returns how many arms got a
        new equilibrium."""
        if self.node is None:
            return 0
        w = self.world
        n = 0
        for arm, c in self.node.take_commands().items():
            a = w.arms[arm]
            if c.error_recovery and a.recover(w.data):
                continue
            if c.equilibrium is not None and a.mode is not Mode.REFLEX:
                pos, quat, _stamp = c.equilibrium
                # Arrival in sim time, not the stamp: in lockstep they are the same period,
                # and in real time the stamp is another machine's clock.
                a.set_equilibrium_base(w.data, pos, quat, w.time,
                                       offset=(offsets or {}).get(arm))
                a.mode = Mode.IMPEDANCE
                n += 1
            if c.gripper is not None:
                w.grippers[arm].command_width(w.model, c.gripper, self.opts.command_force)
        return n

    def close(self) -> None:
        if self.node is not None:
            self.node.close()
        if self._renderer is not None:
            self._renderer.close()


class Pacer:
    """Keeps a loop at `factor` times real time (0: as fast as it goes)."""

    def __init__(self, factor: float):
        self.factor = factor
        self.wall0 = time.monotonic()
        self.sim0: float | None = None

    def wait(self, sim_t: float) -> None:
        if self.factor <= 0:
            return
        if self.sim0 is None:
            self.sim0 = sim_t
            self.wall0 = time.monotonic()
            return
        due = self.wall0 + (sim_t - self.sim0) / self.factor
        left = due - time.monotonic()
        if left > 0:
            time.sleep(left)
