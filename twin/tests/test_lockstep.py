"""Serving in lockstep sim time: the twin stands still until every arm's controller has
answered the control period, then advances exactly one period. Here a small controller in
this process plays deploy's part on the wire (it holds each arm where it stands)."""

import subprocess
import sys
import time

from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader

from dynamac_twin.ros import dds
from dynamac_twin.ros import msgs as m

ARMS = ("left", "right")


def _controller(domain: int):
    """deploy's side of the wire: a /clock reader, each arm's pose reader and command
    writer."""
    dp = dds.participant(domain, True)
    e = dds.Entities(dp)
    clock = DataReader(dp, e.topic(dds.dds_topic_name("/clock"), m.Clock),
                       qos=dds.best_effort(1))
    poses = {a: DataReader(dp, e.topic(dds.dds_topic_name(
        f"/{a}/franka_robot_state_broadcaster/current_pose"), m.PoseStamped),
        qos=dds.best_effort(1)) for a in ARMS}
    out = {a: DataWriter(dp, e.topic(dds.dds_topic_name(
        f"/{a}/cartesian_impedance_controller/equilibrium_pose"), m.PoseStamped),
        qos=dds.best_effort(1)) for a in ARMS}
    return clock, poses, out


def test_the_twin_waits_for_each_answer_and_then_steps_one_period():
    domain = dds.test_domain()
    proc = subprocess.Popen(
        [sys.executable, "-m", "dynamac_twin", "serve", "--task", "handover", "--episodes", "1",
         "--loopback", "--domain", str(domain), "--time-limit", "0.5", "--connect-timeout",
         "30", "--no-tracker-noise"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        clock, poses, out = _controller(domain)

        def clock_stamps(seconds):
            seen = set()
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                for s in clock.take(N=100):
                    if isinstance(s, m.Clock):
                        seen.add(m.stamp_ns(s.clock))
                time.sleep(0.005)
            return seen

        # Unanswered, the twin republishes the same instant.
        first = clock_stamps(2.0)
        assert len(first) == 1, first
        t0 = first.pop()
        last = {}
        answered = 0
        stamps = [t0]
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            for a in ARMS:
                for s in poses[a].take(N=10):
                    if isinstance(s, m.PoseStamped):
                        last[a] = s
            got = [m.stamp_ns(s.clock) for s in clock.take(N=10) if isinstance(s, m.Clock)]
            fresh = bool(got) and got[-1] not in stamps
            if fresh:
                stamps.append(got[-1])
            # As deploy does: one answer per new instant (and one to start).
            if len(last) == 2 and (answered == 0 or fresh):
                for a in ARMS:
                    out[a].write(m.PoseStamped(header=last[a].header, pose=last[a].pose))
                answered += 1
            time.sleep(0.0005)
        text = proc.communicate(timeout=30)[0]
        assert proc.returncode == 0, text
        steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
        # Every new instant is exactly one 10 ms period after the one before.
        odd = [s for s in steps[1:] if s != 10_000_000]
        assert steps and not odd, odd
        assert "success 0/1" in text, text
    finally:
        if proc.poll() is None:
            proc.kill()


def test_answers_that_stop_for_good_end_the_serve_instead_of_crawling_on():
    """Each missing answer is taken as lost after 0.5 s, so a link that died mid-episode
    once made the twin crawl on at one period per 0.5 s for ever; lost answers one after
    another for --connect-timeout end it as "stopped answering" (the bench then restarts)."""
    domain = dds.test_domain()
    proc = subprocess.Popen(
        [sys.executable, "-m", "dynamac_twin", "serve", "--task", "handover", "--episodes", "1",
         "--loopback", "--domain", str(domain), "--connect-timeout", "3",
         "--no-tracker-noise"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        clock, poses, out = _controller(domain)
        last, seen, answered = {}, set(), 0
        deadline = time.monotonic() + 30
        while answered < 20 and time.monotonic() < deadline:
            for a in ARMS:
                for s in poses[a].take(N=10):
                    if isinstance(s, m.PoseStamped):
                        last[a] = s
            fresh = [m.stamp_ns(s.clock) for s in clock.take(N=10) if isinstance(s, m.Clock)]
            new = [t for t in fresh if t not in seen]
            seen.update(fresh)
            if len(last) == 2 and (answered == 0 or new):
                for a in ARMS:
                    out[a].write(m.PoseStamped(header=last[a].header, pose=last[a].pose))
                answered += 1
            time.sleep(0.0005)
        assert answered == 20
        t0 = time.monotonic()
        text = proc.communicate(timeout=30)[0]
        took = time.monotonic() - t0
        assert proc.returncode == 2, text
        assert "deploy stopped answering" in text
        assert 2.5 < took < 10, took
    finally:
        if proc.poll() is None:
            proc.kill()
