"""The twin's ROS 2 node: franka_ros2's topics for each arm, the lab's node-wide topics, and
the command inputs, over Cyclone DDS. No ROS installation: the wire is what rmw_cyclonedds
puts on it (topic `rt/...`, type `pkg::msg::dds_::Type_`, plain CDR).

Rates are in SIM time: `publish(snapshot, t_ns)` is called as often as the physics likes and
publishes each topic whose period, on a grid of sim time, has come round since its last
message; every stamp is the snapshot's `t_ns`. So a recording's rates and stamps do not depend
on how fast the machine runs the twin.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet

from . import cdr, dds
from . import msgs as m
from .cdr import write_raw

ARM_JOINTS = [f"fr3_joint{i}" for i in range(1, 8)]
FINGER_JOINTS = ["fr3_finger_joint1", "fr3_finger_joint2"]
_ALL_JOINTS = ARM_JOINTS + FINGER_JOINTS
_ZERO2 = [0.0, 0.0]
CAMERA_TOPIC = "/camera/color/image_raw"
CAMERA_FRAME = "camera_color_optical_frame"
CLOCK_TOPIC = "/clock"
EPISODE_TOPIC = "/dynamac/episode"
SCENE_TOPIC = "/dynamac/scene"
GROUND_TRUTH_TOPIC = "/dynamac/ground_truth"
TF_STATIC_TOPIC = "/tf_static"
TASK_TOPIC = "/dynamac/task"
WORLD_FRAME = "world"
SKILL_CHANGE_KINDS = ("closed", "opened", "rest")


def base_frame(arm: str) -> str:
    """The arm's base link as franka_description names it with `arm_prefix` = the arm
    (`left_fr3_link0`); franka_robot_state_broadcaster stamps current_pose and
    measured_joint_states with the URDF's root link."""
    return f"{arm}_fr3_link0"


@dataclass
class Rates:
    """Publishing rates, Hz of sim time. 0 publishes at every `publish` call.

    franka_robot_state_broadcaster's `convenience_publish_rate` defaults to 1000 Hz; the twin
    defaults to deploy's 100 Hz control rate, since a Python publisher cannot keep 1 kHz per
    arm at 8x real time (see /tmp/notes/twin-ros.md for the cost per message)."""

    pose_hz: float = 100.0  # current_pose and measured_joint_states
    gripper_hz: float = 15.0  # franka_gripper/joint_states (the 15 Hz)
    joint_states_hz: float = 30.0  # joint_states, arm and fingers merged
    clock_hz: float = 100.0
    objects_hz: float = 100.0  # a motion-capture bridge's rate
    camera_hz: float = 15.0
    ground_truth_hz: float = 1.0  # as `sim-robot --ground-truth`: once a second


@dataclass
class ArmSnapshot:
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    tau: np.ndarray  # (7,) measured joint torques, Nm
    ee_pos_base: np.ndarray  # (3,) TCP position in the arm's base frame, m
    ee_quat_base: np.ndarray  # (4,) TCP orientation in the base frame, w x y z
    finger_width: float  # opening between the fingers, m
    reflex: str | None = None  # why the arm stopped, None while it runs


@dataclass
class Snapshot:
    t_ns: int  # sim time
    arms: dict[str, ArmSnapshot]
    objects: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # (pos, wxyz)
    image: np.ndarray | None = None  # (H, W, 3) uint8 RGB, or None when not rendered
    #: The clock the topics' rates tick on (the lab's scene clock, on which it decides what
    #: is due); None: `t_ns`.
    grid_ns: int | None = None


@dataclass
class Commands:
    """What arrived for one arm since the last `take_commands`: the newest of each."""

    equilibrium: tuple[np.ndarray, np.ndarray, int] | None = None  # (pos, quat wxyz, stamp ns)
    gripper: float | None = None  # opening, m
    error_recovery: bool = False  # a message arrived on {arm}/twin/error_recovery


class Tick:
    """Due when sim time enters a new period of the grid (t // period), so the mean rate is
    exact whatever the physics step, and a step back in time (a new scene) publishes."""

    __slots__ = ("period_ns", "last")

    def __init__(self, hz: float):
        self.period_ns = int(round(1e9 / hz)) if hz > 0 else 0
        self.last: int | None = None

    def due(self, t_ns: int) -> bool:
        k = t_ns // self.period_ns if self.period_ns else t_ns
        if k == self.last:
            return False
        self.last = k
        return True


class _ArmIo:
    def __init__(self, e: dds.Entities, arm: str):
        ns = f"/{arm}/"
        self.frame = base_frame(arm)
        # franka_robot_state_broadcaster: rclcpp::QoS(1).best_effort() since v3.3.0.
        self.pose = e.writer(ns + "franka_robot_state_broadcaster/current_pose", m.PoseStamped,
                             dds.best_effort(1))
        self.measured = e.writer(ns + "franka_robot_state_broadcaster/measured_joint_states",
                                 m.JointState, dds.best_effort(1))
        # franka_gripper: create_publisher("~/joint_states", 1): reliable, depth 1.
        self.gripper = e.writer(ns + "franka_gripper/joint_states", m.JointState,
                                dds.reliable(1))
        # joint_state_publisher (merging arm and fingers): the default profile.
        self.joints = e.writer(ns + "joint_states", m.JointState, dds.reliable(10))
        # The twin's own reflex report: transient-local so a late joiner sees a stopped arm.
        self.reflex = e.writer(ns + "twin/reflex", m.String,
                               dds.reliable(1, transient_local=True))
        # Inputs: best-effort readers match best-effort and reliable writers alike.
        self.equilibrium_in = e.reader(ns + "cartesian_impedance_controller/equilibrium_pose",
                                       m.PoseStamped, dds.best_effort(16))
        self.gripper_in = e.reader(ns + "dynamac/gripper_command", m.Float64,
                                   dds.best_effort(16))
        self.recovery_in = e.reader(ns + "twin/error_recovery", m.String, dds.best_effort(16))
        self.new_equilibrium = ReadCondition(
            self.equilibrium_in, SampleState.NotRead | ViewState.Any | InstanceState.Any)
        self.last_reflex: str | None = None
        self.pending = Commands()


class TwinNode:
    """franka_ros2's topics for `arms` (namespaces `/{arm}/`), the objects' motion-capture
    poses, /clock, the episode and scene markers, the ground truth, an optional camera, and
    the command inputs. Not thread-safe: one thread calls `publish`, `take_commands` and
    `wait_commands` (the twin's main loop)."""

    def __init__(self, domain: int, loopback: bool, arms: list[str], objects: list[str],
                 rates: Rates | None = None, camera: bool = False):
        self.rates = rates or Rates()
        self.arms = list(arms)
        self.participant = dds.participant(domain, loopback)
        self.entities = e = dds.Entities(self.participant)
        self._arm = {a: _ArmIo(e, a) for a in self.arms}
        # rclcpp's ClockQoS (what TimeSource subscribes with, and rosbag2 and ros_gz publish
        # with): best-effort, keep-last 1, volatile. A reliable /clock reader would not match.
        self._clock = e.writer(CLOCK_TOPIC, m.Clock, dds.best_effort(1))
        # A mocap bridge's poses, reliable as the issue has them (and as sim-robot does).
        self._objects = {o: e.writer(f"/objects/{o}/pose", m.PoseStamped, dds.reliable(10))
                         for o in objects}
        # Markers and truth: reliable, volatile (as sim-robot publishes /dynamac/scene).
        self._episode = e.writer(EPISODE_TOPIC, m.String, dds.reliable(10))
        self._scene = e.writer(SCENE_TOPIC, m.String, dds.reliable(10))
        self._truth = e.writer(GROUND_TRUTH_TOPIC, m.String, dds.reliable(10))
        # tf2's StaticTransformBroadcaster: reliable, transient-local, keep-last 1, so a
        # recorder or deploy that starts later still gets the calibration.
        self._tf_static = e.writer(TF_STATIC_TOPIC, m.TFMessage,
                                   dds.reliable(1, transient_local=True))
        # What task this is, for a recorder that starts later: transient-local too.
        self._task = e.writer(TASK_TOPIC, m.String, dds.reliable(1, transient_local=True))
        # Reliable, depth 2: realsense-ros publishes images with the default (reliable)
        # profile, and on loopback a lost fragment of a best-effort 900 kB frame loses it.
        self._camera = e.writer(CAMERA_TOPIC, m.Image, dds.reliable(2)) if camera else None
        r = self.rates
        self._tick_pose = Tick(r.pose_hz)
        self._tick_gripper = Tick(r.gripper_hz)
        self._tick_joints = Tick(r.joint_states_hz)
        self._tick_clock = Tick(r.clock_hz)
        self._tick_objects = Tick(r.objects_hz)
        self._tick_camera = Tick(r.camera_hz)
        self._tick_truth = Tick(r.ground_truth_hz)
        self._truth_msg: m.String | None = None
        self._clock_ns: int | None = None  # the instant /clock was last written for
        self._waitset = WaitSet(self.participant)
        for io in self._arm.values():
            self._waitset.attach(io.new_equilibrium)
        self.published: dict[str, int] = {}  # messages per kind, for logs and tests
        #: Lockstep sets it: an equilibrium stamped farther than this from the instant last
        #: written on /clock was not an answer of this simulator's deploy (deploy stamps
        #: its answer with the instant it answers). Such commands are dropped, counted in
        #: `foreign`, and the first one's stamp kept in `first_foreign_ns`.
        self.own_clock_within_ns: int | None = None
        self.received = 0  # equilibria taken, stale and foreign ones included
        self.foreign = 0
        self.first_foreign_ns: int | None = None

    # ------------------------------------------------------------------ publishing

    def _count(self, kind: str, n: int = 1):
        self.published[kind] = self.published.get(kind, 0) + n

    def publish(self, state: Snapshot) -> None:
        """Publish every topic that is due at sim time `state.t_ns`, each topic's rate ticking
        on `state.grid_ns` when given."""
        t = int(state.t_ns)
        g = t if state.grid_ns is None else int(state.grid_ns)
        pose_due = self._tick_pose.due(g)
        grip_due = self._tick_gripper.due(g)
        joints_due = self._tick_joints.due(g)
        for arm, a in state.arms.items():
            io = self._arm[arm]
            if pose_due or joints_due:
                q = np.asarray(a.q, float).tolist()
                dq = np.asarray(a.dq, float).tolist()
                tau = np.asarray(a.tau, float).tolist()
            if pose_due:
                write_raw(io.pose, cdr.pose_stamped(t, io.frame, a.ee_pos_base, a.ee_quat_base))
                write_raw(io.measured, cdr.joint_state(t, io.frame, ARM_JOINTS, q, dq, tau))
                self._count("pose", 2)
            half = float(a.finger_width) / 2.0
            if grip_due:
                # franka_gripper: each finger at width / 2, velocity and effort zero.
                write_raw(io.gripper, cdr.joint_state(t, "", FINGER_JOINTS, [half, half],
                                                      _ZERO2, _ZERO2))
                self._count("gripper")
            if joints_due:
                write_raw(io.joints, cdr.joint_state(t, "", _ALL_JOINTS, q + [half, half],
                                                     dq + _ZERO2, tau + _ZERO2))
                self._count("joint_states")
            if a.reflex != io.last_reflex:
                io.last_reflex = a.reflex
                io.reflex.write(m.String(data=json.dumps(
                    {"arm": arm, "active": a.reflex is not None, "reflex": a.reflex,
                     "stamp_ns": t})))
                self._count("reflex")
        if self._objects and self._tick_objects.due(g):
            for name, (pos, quat) in state.objects.items():
                w = self._objects.get(name)
                if w is not None:
                    write_raw(w, cdr.pose_stamped(t, WORLD_FRAME, pos, quat))
                    self._count("objects")
        if self._camera is not None and state.image is not None and self._tick_camera.due(g):
            write_raw(self._camera, image_cdr(state.image, t))
            self._count("camera")
        if self._truth_msg is not None and self._tick_truth.due(g):
            self._truth.write(self._truth_msg)
            self._count("ground_truth")
        # The clock last: a node that acts on an instant's /clock has been sent everything
        # of that instant before it.
        if self._tick_clock.due(g):
            self.publish_clock(t)

    def publish_bases(self, bases: dict[str, tuple[np.ndarray, np.ndarray]], t_ns: int) -> None:
        """/tf_static: world -> `{arm}_fr3_link0` for every arm, as a lab's calibration
        (static_transform_publisher) gives where each base stands."""
        tfs = []
        for arm, (pos, quat) in bases.items():
            tfs.append(m.TransformStamped(
                header=m.Header(stamp=m.stamp(int(t_ns)), frame_id=WORLD_FRAME),
                child_frame_id=base_frame(arm),
                transform=m.Transform(
                    translation=m.Vector3(*map(float, pos)),
                    rotation=m.Quaternion(x=float(quat[1]), y=float(quat[2]), z=float(quat[3]),
                                          w=float(quat[0])))))
        self._tf_static.write(m.TFMessage(transforms=tfs))
        self._count("tf_static")

    def announce_task(self, announcement: dict) -> None:
        """/dynamac/task: the task's name, arms, tracked objects and symmetries as JSON, so a
        recorder learns them without hand-written flags."""
        self._task.write(m.String(data=json.dumps(announcement)))
        self._count("task")

    def publish_clock(self, t_ns: int, again: bool = True) -> None:
        """/clock now, whatever the rate (lockstep: tell deploy the step it must answer).
        With `again` false, an instant the clock was just written for is not written twice:
        deploy takes a repeated instant as a request to answer it again."""
        t = int(t_ns)
        if not again and t == self._clock_ns:
            return
        write_raw(self._clock, cdr.clock(t))
        self._clock_ns = t
        self._count("clock")

    def episode(self, event: str, episode: int, t_ns: int) -> None:
        """A demonstration's start or end on /dynamac/episode, as a foot pedal marks it:
        `{"event": "start"|"end", "episode": k, "stamp_ns": t}`."""
        if event not in ("start", "end"):
            raise ValueError(f"episode event must be start or end, got {event!r}")
        self._episode.write(m.String(data=json.dumps(
            {"event": event, "episode": int(episode), "stamp_ns": int(t_ns)})))
        self._count("episode")

    def scene(self, episode: int, t_ns: int, ack_timeout_s: float = 1.0) -> None:
        """/dynamac/scene: `{"episode": k, "stamp_ns": t}` (deploy's `SceneReset`): poses
        stamped before t are the old scene's, and deploy restarts its policy from the first
        skill on poses after it.

        Returns once every matched reader has acknowledged it (or after `ack_timeout_s`): a
        reliable sample can reach deploy after best-effort ones written behind it, and a
        first instant of the new scene answered before the announcement got the old scene's
        gripper (measured: the right hand closing at 0.01 s in one lockstep run of six)."""
        self._scene.write(m.String(data=json.dumps(
            {"episode": int(episode), "stamp_ns": int(t_ns)})))
        self._scene.wait_for_acks(int(ack_timeout_s * 1e9))
        self._count("scene")

    def set_ground_truth(self, truth: dict | None, publish_now: bool = True) -> None:
        """The current episode's ground truth (see `ground_truth`), re-published at
        `rates.ground_truth_hz`; `record` keeps the last message of an episode, so set it
        again as grasps and skill changes happen, and once more before the episode ends."""
        self._truth_msg = None if truth is None else m.String(data=json.dumps(truth))
        if publish_now and self._truth_msg is not None:
            self._truth.write(self._truth_msg)
            self._count("ground_truth")

    # ------------------------------------------------------------------ commands

    def _drain(self) -> None:
        for io in self._arm.values():
            for b in cdr.take_raw(io.equilibrium_in, 64):
                pos, quat, stamp = cdr.read_pose_stamped(b)
                self.received += 1
                if self._foreign(stamp):
                    continue
                # The newest stamp wins: a late duplicate of an older answer (deploy answers a
                # re-sent instant again) must not replace the answer to the current one.
                old = io.pending.equilibrium
                if old is None or stamp >= old[2]:
                    io.pending.equilibrium = (pos, quat, stamp)
            for b in cdr.take_raw(io.gripper_in, 64):
                io.pending.gripper = cdr.read_float64(b)
            if cdr.take_raw(io.recovery_in, 64):
                io.pending.error_recovery = True

    def _foreign(self, stamp_ns: int) -> bool:
        g, c = self.own_clock_within_ns, self._clock_ns
        if g is None or c is None or abs(stamp_ns - c) <= g:
            return False
        self.foreign += 1
        if self.first_foreign_ns is None:
            self.first_foreign_ns = stamp_ns
        return True

    def take_commands(self) -> dict[str, Commands]:
        """Per arm, the newest target pose (base frame, as the controller takes it) and
        gripper opening that arrived since the last call, and whether recovery was asked."""
        self._drain()
        out = {}
        for arm, io in self._arm.items():
            out[arm] = io.pending
            io.pending = Commands()
        return out

    def wait_commands(self, timeout_s: float, arms: list[str] | None = None,
                      at_ns: int | None = None) -> bool:
        """Block until every arm (or `arms`) has a new equilibrium_pose since the last
        `take_commands` — stamped `at_ns` or later when given, so only an answer to that
        instant counts in lockstep — or `timeout_s` of wall time passed; True if they all
        have. Sleeps in a Cyclone WaitSet on the readers' not-read conditions, not by
        polling."""
        want = [self._arm[a] for a in (arms or self.arms)]
        deadline = time.monotonic() + max(0.0, timeout_s)

        def answered(io: _ArmIo) -> bool:
            eq = io.pending.equilibrium
            return eq is not None and (at_ns is None or eq[2] >= at_ns)

        while True:
            self._drain()
            if all(answered(io) for io in want):
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self._waitset.wait(int(left * 1e9))

    def matched_subscriptions(self, ros_topic: str) -> int:
        """How many readers match the twin's writer of `ros_topic` (e.g. EPISODE_TOPIC: a
        recorder is listening), so a caller need not reach into the writers."""
        w = {EPISODE_TOPIC: self._episode, SCENE_TOPIC: self._scene, CLOCK_TOPIC: self._clock,
             TF_STATIC_TOPIC: self._tf_static, TASK_TOPIC: self._task,
             GROUND_TRUTH_TOPIC: self._truth, CAMERA_TOPIC: self._camera}.get(ros_topic)
        if w is None:
            w = self._objects.get(ros_topic.removeprefix("/objects/").removesuffix("/pose"))
        if w is None:
            for arm, io in self._arm.items():
                w = {f"/{arm}/franka_robot_state_broadcaster/current_pose": io.pose,
                     f"/{arm}/franka_robot_state_broadcaster/measured_joint_states":
                         io.measured,
                     f"/{arm}/franka_gripper/joint_states": io.gripper,
                     f"/{arm}/joint_states": io.joints,
                     f"/{arm}/twin/reflex": io.reflex}.get(ros_topic)
                if w is not None:
                    break
        if w is None:
            raise KeyError(f"the twin publishes no {ros_topic}")
        return len(w.get_matched_subscriptions())

    def link_report(self) -> str:
        """Which way a link to deploy still works, for a log line while an answer is
        missing: the readers matched to /clock (deploy's), the writers matched to each arm's
        equilibrium reader (deploy's), and the equilibria taken so far, stale ones included."""
        writers = ", ".join(f"{a} {len(io.equilibrium_in.get_matched_publications())}"
                            for a, io in self._arm.items())
        return (f"/clock readers matched {len(self._clock.get_matched_subscriptions())}, "
                f"equilibrium writers matched {writers}, equilibria received "
                f"{self.received}")

    def close(self) -> None:
        """Delete the participant and everything in it (Cyclone deletes children)."""
        self.participant.__del__()



def image_cdr(img: np.ndarray, t_ns: int, frame_id: str = CAMERA_FRAME) -> bytes:
    """sensor_msgs/Image rgb8 of an (H, W, 3) uint8 array, serialized."""
    a = np.ascontiguousarray(img, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"image must be (H, W, 3) uint8 RGB, got shape {a.shape}")
    h, w, _ = a.shape
    return cdr.image(int(t_ns), frame_id, h, w, "rgb8", 3 * w, a.tobytes())


def ground_truth(grasps: list[dict], skill_changes: list[dict]) -> dict:
    """The ground truth as `sim-robot --ground-truth` publishes it (`dynamac_core::
    GroundTruth` as JSON): `{"grasps": [{"arm", "object", "start", "end"}], "skill_changes":
    [{"arm", "t", "kind"}]}`, times in header-stamp SECONDS (the twin's sim time t_ns * 1e-9),
    kind one of closed / opened / rest. The recorder rebases them onto the episode."""
    g = [{"arm": str(x["arm"]), "object": str(x["object"]), "start": float(x["start"]),
          "end": float(x["end"])} for x in grasps]
    c = []
    for x in skill_changes:
        if x["kind"] not in SKILL_CHANGE_KINDS:
            raise ValueError(f"skill change kind must be one of {SKILL_CHANGE_KINDS}")
        c.append({"arm": str(x["arm"]), "t": float(x["t"]), "kind": x["kind"]})
    return {"grasps": g, "skill_changes": c}
