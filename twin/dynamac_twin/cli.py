"""`python -m dynamac_twin`: teach demonstrations, or serve closed-loop episodes, on ROS 2.

    python -m dynamac_twin teach --task handover --episodes 5 --seed 0 --loopback
    python -m dynamac_twin serve --task handover --episodes 10 --condition dynamic --loopback
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time

import numpy as np

from . import __version__, benchmark, fr3
from .conditions import CONDITIONS
from .control import Mode
from .geom import angle_between
from .lab import Lab, LabOptions, Pacer
from .ros.node import EPISODE_TOPIC, Rates, ground_truth
from .scene import SceneSpec
from .tasks import TASKS, Instance, Task, task
from .teacher import Teacher, teach
from .tracker import TrackerSpec
from .world import World


def _domain() -> int:
    raw = os.environ.get("ROS_DOMAIN_ID", "0")
    try:
        return int(raw)
    except ValueError:
        raise SystemExit(f"ROS_DOMAIN_ID must be a number, got {raw!r}") from None


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", required=True, choices=sorted(TASKS), help="twin task")
    p.add_argument("--episodes", type=int, default=1, help="how many (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the instances (default 0)")
    p.add_argument("--loopback", action="store_true",
                   help="DDS on 127.0.0.1 only (tests, one machine)")
    p.add_argument("--domain", type=int, default=None, help="ROS domain (default ROS_DOMAIN_ID)")
    p.add_argument("--pose-rate", type=float, default=100.0,
                   help="current_pose and measured_joint_states, Hz of sim time (default 100)")
    p.add_argument("--no-tracker-noise", action="store_true",
                   help="publish the objects' true poses (default: 1 mm / 0.5 deg noise, "
                        "10 ms latency, a 50 ms gap about every 5 s)")


def _lab(a: argparse.Namespace, camera: bool) -> Lab:
    if a.episodes < 1:
        raise SystemExit(f"--episodes must be at least 1, got {a.episodes}")
    if not a.pose_rate > 0:
        raise SystemExit(f"--pose-rate must be positive, got {a.pose_rate}")
    opts = LabOptions(
        domain=_domain() if a.domain is None else a.domain,
        loopback=a.loopback,
        rates=Rates(pose_hz=a.pose_rate),
        camera=camera,
        tracker=TrackerSpec.perfect() if a.no_tracker_noise else TrackerSpec(),
        seed=a.seed,
    )
    return Lab(task(a.task), opts)


def _lesson_rng(seed: int, k: int, attempt: int) -> np.random.Generator:
    return np.random.default_rng([seed, k, attempt])


def _teacher(t: Task, w: World, inst: Instance, rng: np.random.Generator) -> Teacher:
    """The arms in gravity compensation and a person's hand on them, for `inst`'s lesson."""
    for arm in w.arms.values():
        arm.mode = Mode.GRAVITY
    return Teacher(w, t.lesson(w, inst, rng), rng)


def begin_lesson(lab: Lab, t: Task, seed: int, k: int, attempt: int) -> Teacher:
    """Sets demonstration `k` up in the lab, as its rehearsal `attempt` found it, with a
    tracker whose errors are the demonstration's own, so demonstration k is recorded the same
    in any run however long the lab waited for a recorder first: a recording that depended on
    that wait would train another model from the same seed."""
    rng = _lesson_rng(seed, k, attempt)
    inst = t.sample(rng)
    lab.new_scene(inst, tracker_rng=np.random.default_rng([seed, 8, k]))
    return _teacher(t, lab.world, inst, rng)


def rehearse(t: Task, seed: int, k: int, attempts: int = 8) -> int | None:
    """The first attempt whose lesson succeeds, tried in a world of its own: a person
    re-teaches a demonstration that went wrong, and only the good one is recorded. Physics is
    deterministic, so the recorded run is the rehearsed one."""
    w = World(SceneSpec(bodies=t.bodies(), camera=False))
    for attempt in range(attempts):
        rng = _lesson_rng(seed, k, attempt)
        inst = t.sample(rng)
        w.reset()
        t.place(w, inst)
        w.step(0)
        if teach(w, _teacher(t, w, inst, rng)) and t.judge(w).success:
            return attempt
    return None


def wait_for_recorder(lab: Lab, timeout: float, settle: float = 3.0) -> bool:
    """Publishes the idle lab in real time until a recorder subscribes to the markers and to
    every topic it records, then `settle` seconds more, so it has seen every topic alive and
    is waiting for a start before the first one comes (a reliable marker sent before the
    other side has matched its writer can be lost)."""
    assert lab.node is not None
    topics = [EPISODE_TOPIC] + [f"/objects/{o}/pose" for o in lab.task.tracked
                                if o in lab.world.objects or o in lab.task.tracked]
    for arm in lab.arms:
        topics += [f"/{arm}/franka_robot_state_broadcaster/current_pose",
                   f"/{arm}/franka_gripper/joint_states"]
    deadline = time.monotonic() + timeout
    pacer = Pacer(1.0)
    seen_at = None
    while time.monotonic() < deadline:
        lab.world.step(lab.world.substeps)
        lab.publish()
        pacer.wait(lab.t)
        if seen_at is None and all(lab.node.matched_subscriptions(t) for t in topics):
            seen_at = lab.t
        if seen_at is not None and lab.t - seen_at >= settle:
            return True
    return False


def cmd_teach(a: argparse.Namespace) -> int:
    t = task(a.task)
    lab = _lab(a, camera=not a.no_camera)
    assert lab.node is not None
    if a.wait_for_recorder > 0:
        print(f"twin: waiting up to {a.wait_for_recorder:.0f} s for a recorder on "
              f"/dynamac/episode", flush=True)
        if not wait_for_recorder(lab, a.wait_for_recorder):
            print("twin: no recorder subscribed to /dynamac/episode; teaching anyway",
                  file=sys.stderr, flush=True)
    pacer = Pacer(a.realtime)
    wall0 = time.monotonic()
    sim0 = lab.t
    for k in range(a.episodes):
        attempt = rehearse(t, a.seed, k)
        if attempt is None:
            print(f"twin: demonstration {k} failed in every rehearsal; giving up",
                  file=sys.stderr)
            return 1
        teacher = begin_lesson(lab, t, a.seed, k, attempt)
        w = lab.world
        t0 = lab.t
        lab.node.episode("start", k, lab.now_ns())

        log = TruthLog(lab, t, teacher)

        def on_tick(lab=lab, log=log):
            if a.ground_truth and log.update():
                lab.node.set_ground_truth(log.truth())
            lab.publish()
            pacer.wait(lab.t)

        lab.publish(force=True)
        teach(w, teacher, on_tick=on_tick)
        verdict = t.judge(w)
        if a.ground_truth:
            log.update()
            lab.node.set_ground_truth(log.truth())
        lab.node.episode("end", k, lab.now_ns())
        lab.publish(force=True)
        print(f"demonstration {k}: {lab.t - t0:.1f} s, "
              f"{'success' if verdict.success else 'FAILED: ' + verdict.reason}"
              f"{'' if attempt == 0 else f' (attempt {attempt + 1})'}", flush=True)
    wall = time.monotonic() - wall0
    print(f"taught {a.episodes} in {lab.t - sim0:.1f} s of sim time, {wall:.1f} s wall "
          f"({(lab.t - sim0) / max(wall, 1e-9):.1f}x real time)", flush=True)
    # Linger so the last messages and markers reach the recorder.
    time.sleep(1.0)
    lab.close()
    return 0


class TruthLog:
    """The ground truth of one demonstration as it happens: the teacher's gripper events,
    each closing with the object the physics puts in that hand, in header-stamp seconds."""

    def __init__(self, lab: Lab, t: Task, teacher: Teacher):
        self.lab, self.task, self.teacher = lab, t, teacher
        self.seen = 0
        self.changes: list[dict] = []
        self.grasps: list[dict] = []
        self.open: dict[str, dict] = {}

    def update(self) -> bool:
        """Takes new events; True if there were any."""
        events = self.teacher.events[self.seen:]
        self.seen = len(self.teacher.events)
        for ts, arm, kind in events:
            stamp = self.lab.t_offset + ts
            self.changes.append({"arm": arm, "t": stamp, "kind": kind})
            if kind == "closed":
                obj = self.task.held(self.lab.world, arm)
                if obj is not None:
                    self.open[arm] = {"arm": arm, "object": obj, "start": stamp}
            elif kind == "opened" and arm in self.open:
                g = self.open.pop(arm)
                self.grasps.append({**g, "end": stamp})
        return bool(events)

    def truth(self) -> dict:
        still = [{**g, "end": self.lab.t} for g in self.open.values()]
        return ground_truth(self.grasps + still, self.changes)


def cmd_serve(a: argparse.Namespace) -> int:
    t = task(a.task)
    if a.condition not in t.conditions():
        raise SystemExit(f"task {t.name} has no condition {a.condition!r}; it has "
                         f"{', '.join(t.conditions())}")
    lab = _lab(a, camera=a.camera)
    assert lab.node is not None
    if a.lockstep:
        # Another simulator's deploy on the domain would otherwise move these arms.
        lab.node.own_clock_within_ns = 1_000_000_000
    period = 1.0 / a.rate
    steps = max(1, round(period / lab.world.dt))
    pacer = Pacer(0.0 if a.lockstep else 1.0)
    successes = 0
    failures: list[str] = []
    wall0 = time.monotonic()
    sim_total = 0.0
    trace = _Trace(a.trace, lab, t) if a.trace else None
    for ep in range(a.first_episode, a.first_episode + a.episodes):
        rng = np.random.default_rng([a.seed, 1_000_000 + ep])
        inst = t.sample(rng)
        pert = t.perturbation(a.condition, rng)
        lab.new_scene(inst, tracker_rng=np.random.default_rng([a.seed, 7, ep]))
        lab.node.take_commands()  # the old scene's late answers are not for this one
        lab.node.scene(ep, lab.now_ns())
        w = lab.world
        ok_since: float | None = None
        reason = detail = ""
        lost = 0
        lost_since: float | None = None
        waited_first = ep > a.first_episode
        while True:
            lab.publish(force=True)
            lab.node.publish_clock(lab.now_ns(), again=False)
            if a.lockstep:
                answer = _await_answer(lab, a, first=not waited_first)
                # Answers lost one after another for --connect-timeout: deploy hears nothing
                # any more (the link, not a late period), as bad as no answer at all.
                now = time.monotonic()
                if answer == "lost":
                    lost_since = now if lost_since is None else lost_since
                    if now - lost_since > a.connect_timeout:
                        answer = "gone"
                else:
                    lost_since = None
                if answer == "gone":
                    print("twin: deploy stopped answering; giving up "
                          f"({lab.node.link_report()})", file=sys.stderr)
                    return 2
                lost += answer == "lost"
                waited_first = True
            offsets = pert.step(w)
            lab.apply_commands(offsets)
            if lab.node.foreign:
                print(f"twin: {lab.node.foreign} commands stamped "
                      f"{lab.node.first_foreign_ns * 1e-9:.2f} s arrived at sim time "
                      f"{lab.t:.2f} s: another simulator's deploy is on this ROS domain "
                      "(or a restarted one); stopping, episode "
                      f"{ep} not judged", file=sys.stderr, flush=True)
                lab.close()
                return 3
            w.step(steps)
            pacer.wait(lab.t)
            if trace is not None:
                trace.row(ep)
            verdict = t.judge(w)
            if verdict.success:
                ok_since = w.time if ok_since is None else ok_since
                if w.time - ok_since >= t.success_hold:
                    break
            else:
                ok_since = None
                reason = verdict.reason
                detail = verdict.detail
            early = t.failed_early(w)
            if early:
                reason = early
                break
            reflex = [f"{n}: {x.reflex.describe()}" for n, x in w.arms.items() if x.reflex]
            if reflex:
                reason = "reflex " + "; ".join(reflex)
                break
            if w.time >= (a.time_limit or t.time_limit):
                reason = f"time out ({reason})"
                break
        sim_total += w.time
        ok = ok_since is not None and w.time - ok_since >= t.success_hold
        successes += ok
        if not ok:
            failures.append(reason)
        fired = f", {pert.describe()} at {pert.fired_at:.1f} s" if pert.fired_at is not None \
            else ""
        lost_note = f", {lost} answers lost" if lost else ""
        print(f"episode {ep}: {'success' if ok else 'failure: ' + reason} "
              f"({w.time:.1f} s{fired}{lost_note})", flush=True)
        if not ok and detail:
            print(f"  {detail}", flush=True)
    wall = time.monotonic() - wall0
    print(f"served {a.episodes} episodes, {sim_total:.1f} s of sim time in {wall:.1f} s "
          f"({sim_total / max(wall, 1e-9):.1f}x real time)", flush=True)
    print(f"success {successes}/{a.episodes}", flush=True)
    if trace is not None:
        trace.close()
    lab.close()
    return 0


class _Trace:
    """`serve --trace FILE`: one CSV row per control period, for tracing a failed episode:
    each arm's TCP, its commanded equilibrium (position, then after the joint angles its
    orientation), the angle between their orientations, its
    hand's opening, how near its joints are to the reflexes (the largest |tau| / limit and
    |dq| / limit, with the joint, 1-based) and its joint angles; then each tracked object's
    true pose (world frame, metres, quaternion w x y z)."""

    def __init__(self, path: str, lab: Lab, t: Task):
        self.lab, self.task = lab, t
        self.f = open(path, "w", newline="")  # noqa: SIM115 (closed in close())
        self.w = csv.writer(self.f)
        arms = list(lab.world.arms)
        head = ["episode", "t"]
        for n in arms:
            head += [f"{n}_{k}" for k in ("x", "y", "z", "cmd_x", "cmd_y", "cmd_z", "rot_err_deg",
                                          "width", "load", "load_joint", "speed",
                                          "speed_joint")]
            head += [f"{n}_q{j}" for j in range(1, 8)]
            head += [f"{n}_cmd_{k}" for k in ("qw", "qx", "qy", "qz")]
        for o in t.tracked:
            head += [f"{o}_{k}" for k in ("x", "y", "z", "qw", "qx", "qy", "qz")]
        self.w.writerow(head)

    def row(self, ep: int) -> None:
        w = self.lab.world
        r: list = [ep, round(w.time, 4)]
        for n, arm in w.arms.items():
            p, q = arm.tcp(w.data)
            if arm.equilibrium is not None:
                eq, eq_q = arm.equilibrium
                rot = round(math.degrees(angle_between(q, eq_q)), 2)
            else:
                eq, eq_q, rot = (np.nan,) * 3, (np.nan,) * 4, np.nan
            load = np.abs(arm.tau(w.data)) / fr3.TAU_MAX
            speed = np.abs(arm.dq(w.data)) / fr3.DQ_MAX
            jl, js = int(load.argmax()), int(speed.argmax())
            r += [*np.round(p, 5), *np.round(eq, 5), rot, round(w.grippers[n].width(w.data), 5),
                  round(float(load[jl]), 3), jl + 1, round(float(speed[js]), 3), js + 1,
                  *np.round(arm.q(w.data), 4), *np.round(eq_q, 5)]
        truth = self.task.observe(w)
        for o in self.task.tracked:
            r += [*np.round(truth[o][0], 5), *np.round(truth[o][1], 5)]
        self.w.writerow(r)

    def close(self) -> None:
        self.f.close()


def cmd_live(a: argparse.Namespace) -> int:
    """The lab in real time, for teleoperation and the studio: arms in impedance holding
    where they stand until commanded (or in gravity compensation with `--gravity`), objects
    where the instance puts them, until Ctrl-C or `--seconds`."""
    t = task(a.task)
    lab = _lab(a, camera=a.camera)
    assert lab.node is not None
    rng = np.random.default_rng([a.seed, 2_000_000])
    lab.new_scene(t.sample(rng))
    if a.gravity:
        for arm in lab.world.arms.values():
            arm.mode = Mode.GRAVITY
    steps = max(1, round(0.01 / lab.world.dt))
    pacer = Pacer(1.0)
    print(f"twin: {t.name} live in real time on domain {lab.opts.domain}; Ctrl-C ends it",
          flush=True)
    try:
        while a.seconds <= 0 or lab.world.time < a.seconds:
            lab.publish(force=True)
            lab.apply_commands()
            lab.world.step(steps)
            pacer.wait(lab.t)
    except KeyboardInterrupt:
        pass
    for n, arm in lab.world.arms.items():
        if arm.reflex is not None:
            print(f"twin: {n} stopped: {arm.reflex.describe()}", flush=True)
    lab.close()
    return 0


def _await_answer(lab: Lab, a: argparse.Namespace, first: bool) -> str:
    """Lockstep: block until deploy answered this control period for every arm: "answered".
    Before deploy's first answer the lab stands still, republishing the instant, so deploy
    finds fresh inputs when it starts. The instant is republished every 0.25 s of wall time
    too, since a best-effort /clock can be lost; an answer still missing after
    `--answer-timeout` is taken as lost ("lost": the last commands stand for this period,
    and the episode line counts it); "gone" once nothing came for `--connect-timeout`."""
    assert lab.node is not None
    instant = lab.now_ns()
    start = time.monotonic()
    said = republished = start
    while True:
        if lab.node.wait_commands(0.05, at_ns=instant):
            return "answered"
        now = time.monotonic()
        if now - start > a.connect_timeout:
            return "gone"
        if not first and now - start > a.answer_timeout:
            return "lost"
        if now - republished > 0.25:
            republished = now
            lab.publish(force=True)
            lab.node.publish_clock(lab.now_ns())
        if now - said > 5.0:
            said = now
            print("twin: waiting for deploy's commands at sim time "
                  f"{lab.t:.2f} s ({lab.node.link_report()})", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m dynamac_twin",
        description="A physics twin of a bimanual FR3 lab: two arms in MuJoCo that speak "
                    "franka_ros2 over Cyclone DDS.")
    p.add_argument("--version", action="version", version=__version__)
    sub = p.add_subparsers(dest="cmd", required=True)
    pt = sub.add_parser("teach", help="teach demonstrations kinesthetically while "
                                      "`dynamac record` records them")
    _common(pt)
    pt.add_argument("--ground-truth", action="store_true",
                    help="publish grasps and skill changes on /dynamac/ground_truth")
    pt.add_argument("--no-camera", action="store_true", help="no scene camera images")
    pt.add_argument("--realtime", type=float, default=0.0,
                    help="pace at this multiple of real time (default 0: as fast as it runs)")
    pt.add_argument("--wait-for-recorder", type=float, default=60.0,
                    help="seconds to wait for a subscriber to /dynamac/episode (default 60; "
                         "0: start at once)")
    pt.set_defaults(func=cmd_teach)
    ps = sub.add_parser("serve", help="run closed-loop episodes against `dynamac deploy`")
    _common(ps)
    ps.add_argument("--condition", default="static", choices=CONDITIONS)
    ps.add_argument("--rate", type=float, default=100.0,
                    help="deploy's control rate, Hz (default 100): one answer per period")
    ps.add_argument("--realtime", dest="lockstep", action="store_false",
                    help="run in real time (teleop, the studio) instead of lockstep sim time")
    ps.add_argument("--camera", action="store_true", help="render the scene camera (slow)")
    ps.add_argument("--time-limit", type=float, default=0.0,
                    help="seconds an episode may last (default: the task's)")
    ps.add_argument("--trace", default="",
                    help="write a CSV row per control period (TCPs, commands, objects)")
    ps.add_argument("--first-episode", type=int, default=0,
                    help="index of the first episode (default 0): episode k is the same "
                         "scene and perturbation whichever run serves it")
    ps.add_argument("--connect-timeout", type=float, default=120.0,
                    help="seconds to wait for deploy's first answer (default 120)")
    ps.add_argument("--answer-timeout", type=float, default=0.5,
                    help="wall seconds after which a missing answer counts as lost and the "
                         "last commands stand (default 0.5)")
    ps.set_defaults(func=cmd_serve)
    pl = sub.add_parser("live", help="the lab in real time for `dynamac teleop` and the "
                                     "studio, until Ctrl-C")
    _common(pl)
    pl.add_argument("--gravity", action="store_true",
                    help="arms in gravity compensation (guided by hand) instead of impedance")
    pl.add_argument("--camera", action="store_true", help="render the scene camera (slow)")
    pl.add_argument("--seconds", type=float, default=0.0, help="stop after this long (0: never)")
    pl.set_defaults(func=cmd_live)
    benchmark.add_parser(sub)
    a = p.parse_args(argv)
    return a.func(a)


if __name__ == "__main__":
    sys.exit(main())
