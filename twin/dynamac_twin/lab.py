"""The twin at work: one World, its franka_ros2 node, the gripper's action servers, the
tracker and the camera, stepped together in sim time.

Stamps are sim time, and never go back: each new scene starts where the last one ended
(`t_offset`), so a recorder that cuts episodes by stamps sees one clock across episodes.

Both clocks are counted in integer nanoseconds. What is due is decided once, on the scene's
clock, and the node's per-topic rates tick on that same clock: two grids a scene offset apart,
compared in floating point, agree on some instants and not on the next, and then every other
100 Hz sample went unsent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from . import fr3
from .control import Mode
from .ros.actions import GripperActionServer, GripperProgress
from .ros.node import ArmSnapshot, Rates, Snapshot, Tick, TwinNode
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
        self._offset_ns = 0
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
        self._last_publish_ns = 0  # scene clock
        r = opts.rates
        # On the scene's clock, as the node's rates: a snapshot is built once per period of
        # the fastest topic, a camera frame once per camera period.
        self._due = Tick(max(r.pose_hz, r.objects_hz, r.clock_hz, r.joint_states_hz))
        self._camera_due = Tick(r.camera_hz)
        self.reflexes: list[tuple[float, str, str]] = []

    # -- time --------------------------------------------------------------------------------
    @property
    def t_offset(self) -> float:
        """Sim time at which the current scene began, seconds."""
        return self._offset_ns * 1e-9

    def scene_ns(self) -> int:
        """The scene's clock. MuJoCo sums its steps in floating point; the sum is within far
        less than a nanosecond of the step count's, so rounding gives the exact instant."""
        return int(round(self.world.time * 1e9))

    def now_ns(self) -> int:
        """Sim time across scenes, ns."""
        return self._offset_ns + self.scene_ns()

    @property
    def t(self) -> float:
        """Sim time across scenes, seconds."""
        return self.now_ns() * 1e-9

    # -- scenes ------------------------------------------------------------------------------
    def new_scene(self, inst: Instance, tracker_rng: np.random.Generator | None = None) -> None:
        """Arms at the ready pose with open hands, the instance's objects placed; time goes on
        from where the last scene ended. `tracker_rng`: the scene's own stream of tracker
        errors (serve gives each episode one and teach each demonstration, so episode k is the
        same in any run)."""
        self._offset_ns = self.now_ns() + int(round(self.world.dt * 1e9))
        self.world.reset()
        self.task.place(self.world, inst)
        mujoco.mj_forward(self.world.model, self.world.data)
        self.tracker.reset(tracker_rng)
        # The scene's first instant is due, and what follows is due on the scene's own clock,
        # so what is sent at which instant of a scene does not depend on how long the lab ran
        # before it (a recorder's wait, the scenes served first).
        self._due.last = self._camera_due.last = None
        self._last_publish_ns = 0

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
        # The tracker runs on the scene's clock: its latency compares times, and on the lab's
        # clock `t - latency` rounded one way 88 s into a run and the other in a fresh one, so
        # a third of a scene's reports came from a sample one period older or newer.
        now = self.scene_ns()
        dt = (now - self._last_publish_ns) * 1e-9
        self._last_publish_ns = now
        seen = self.tracker.observe(now * 1e-9, truth, max(dt, 0.0))
        return Snapshot(t_ns=self._offset_ns + now, arms=arms, objects=seen, image=image,
                        grid_ns=now)

    def due_snapshot(self, force: bool = False) -> Snapshot | None:
        """What is due now (`force`: due anyway), or None between the fastest topics' periods,
        where nothing is built. Due times run on the scene's clock."""
        now = self.scene_ns()
        if not self._due.due(now) and not force:
            return None
        image = None
        if self._renderer is not None and self._camera_due.due(now):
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
