"""The twin's command inputs: take_commands returns the newest of each, and wait_commands
blocks (in a WaitSet, not spinning) until every arm answered, as lockstep needs."""

import threading
import time

import numpy as np
from cyclonedds.pub import DataWriter

from dynamac_twin.ros import dds
from dynamac_twin.ros import msgs as m
from dynamac_twin.ros.node import TwinNode

fresh_domain = dds.test_domain


class Deploy:
    """Stands in for `dynamac deploy`: best-effort writers of the command topics."""

    def __init__(self, domain, arms, reliable_pose=False):
        dp = dds.participant(domain, True)
        e = dds.Entities(dp)
        qos = dds.reliable(10) if reliable_pose else dds.best_effort(10)
        self.pose = {a: DataWriter(dp, e.topic(dds.dds_topic_name(
            f"/{a}/cartesian_impedance_controller/equilibrium_pose"), m.PoseStamped), qos=qos)
            for a in arms}
        self.grip = {a: DataWriter(dp, e.topic(dds.dds_topic_name(
            f"/{a}/dynamac/gripper_command"), m.Float64), qos=dds.best_effort(10)) for a in arms}
        self.recover = {a: DataWriter(dp, e.topic(dds.dds_topic_name(
            f"/{a}/twin/error_recovery"), m.String), qos=dds.reliable(10)) for a in arms}
        self.dp = dp

    def matched(self, timeout=5.0):
        end = time.monotonic() + timeout
        ws = list(self.pose.values()) + list(self.grip.values()) + list(self.recover.values())
        while time.monotonic() < end:
            if all(w.get_matched_subscriptions() for w in ws):
                return
            time.sleep(0.01)
        raise AssertionError("the twin's readers never matched")

    def target(self, arm, x, t_ns):
        self.pose[arm].write(m.pose_stamped([x, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0], t_ns,
                                            f"{arm}_fr3_link0"))


def test_take_commands_returns_the_newest_of_each():
    domain = fresh_domain()
    node = TwinNode(domain, True, ["left", "right"], [])
    d = Deploy(domain, ["left", "right"], reliable_pose=True)  # a reliable writer matches too
    d.matched()
    for k in range(5):
        d.target("left", 0.1 * k, 1000 + k)
    d.grip["left"].write(m.Float64(data=0.02))
    d.grip["left"].write(m.Float64(data=0.07))
    d.recover["right"].write(m.String(data="recover"))
    time.sleep(0.1)
    c = node.take_commands()
    pos, quat, stamp = c["left"].equilibrium
    assert np.allclose(pos, [0.4, 0.0, 0.3]) and np.allclose(quat, [1, 0, 0, 0])
    assert stamp == 1004 and c["left"].gripper == 0.07 and not c["left"].error_recovery
    assert c["right"].equilibrium is None and c["right"].gripper is None
    assert c["right"].error_recovery
    again = node.take_commands()
    assert again["left"].equilibrium is None and again["left"].gripper is None
    # Deploy quits: its writers' departure reaches the readers as invalid samples, which are
    # no commands.
    d.dp.__del__()
    time.sleep(0.2)
    gone = node.take_commands()
    assert gone["left"] == gone["right"] == type(gone["left"])()
    node.close()


def test_wait_commands_blocks_until_every_arm_answered():
    domain = fresh_domain()
    node = TwinNode(domain, True, ["left", "right"], [])
    d = Deploy(domain, ["left", "right"])
    d.matched()

    # Nothing comes: the wait times out after its timeout, asleep (little CPU).
    t0, c0 = time.monotonic(), time.process_time()
    assert not node.wait_commands(0.3)
    waited, cpu = time.monotonic() - t0, time.process_time() - c0
    assert 0.29 <= waited < 0.5 and cpu < 0.1, (waited, cpu)

    # One arm answers at once, the other after 150 ms: the wait wakes on the second.
    def answer():
        d.target("left", 0.5, 1)
        time.sleep(0.15)
        d.target("right", 0.6, 2)

    th = threading.Thread(target=answer)
    t0 = time.monotonic()
    th.start()
    assert node.wait_commands(2.0)
    woke = time.monotonic() - t0
    th.join()
    assert 0.14 <= woke < 0.5, woke
    c = node.take_commands()
    assert c["left"].equilibrium[2] == 1 and c["right"].equilibrium[2] == 2

    # Consumed: the next wait needs new samples; one arm only is not enough...
    d.target("left", 0.5, 3)
    assert not node.wait_commands(0.1)
    # ...unless only that arm is asked for, and what arrived stays until taken.
    assert node.wait_commands(0.1, arms=["left"])
    d.target("right", 0.5, 4)
    assert node.wait_commands(1.0)
    c = node.take_commands()
    assert (c["left"].equilibrium[2], c["right"].equilibrium[2]) == (3, 4)
    node.close()


def test_in_lockstep_only_an_answer_to_the_instant_counts_and_a_late_old_one_is_ignored():
    """Deploy answers a re-sent instant again, so an answer to an older instant can arrive
    after the one to the current: it neither ends the wait nor replaces the newer target
    (one stale answer at a scene change pulled the arms back into the old scene)."""
    domain = fresh_domain()
    node = TwinNode(domain, True, ["left", "right"], [])
    d = Deploy(domain, ["left", "right"])
    d.matched()
    instant = 5_000_000
    for a in ("left", "right"):
        d.target(a, 0.1, instant - 10_000_000)  # answers to the previous instant
    assert not node.wait_commands(0.3, at_ns=instant)
    for a in ("left", "right"):
        d.target(a, 0.2, instant)
    assert node.wait_commands(2.0, at_ns=instant)
    d.target("left", 0.1, instant - 10_000_000)  # the late duplicate
    time.sleep(0.1)
    c = node.take_commands()
    assert c["left"].equilibrium[2] == instant and np.isclose(c["left"].equilibrium[0][0], 0.2)
    assert c["right"].equilibrium[2] == instant
    node.close()


def test_in_lockstep_a_command_stamped_on_another_clock_is_dropped_and_counted():
    """A bench cell's twin once obeyed another cell's deploy (heard across domains): targets
    stamped 300 s ahead ended its wait at instant 0 and tripped both arms at once. In
    lockstep a command stamped more than 1 s from this twin's /clock is no answer of its
    own deploy: it neither ends the wait nor moves an arm, and it is counted."""
    domain = fresh_domain()
    node = TwinNode(domain, True, ["left", "right"], [])
    node.own_clock_within_ns = 1_000_000_000
    d = Deploy(domain, ["left", "right"])
    d.matched()
    instant = 6_000_000_000
    node.publish_clock(instant)
    for a in ("left", "right"):
        d.target(a, 0.9, 309_000_000_000)  # the other simulator's deploy
    assert not node.wait_commands(0.3, at_ns=instant)
    assert node.foreign == 2 and node.first_foreign_ns == 309_000_000_000
    for a in ("left", "right"):
        d.target(a, 0.2, instant)
    assert node.wait_commands(2.0, at_ns=instant)
    c = node.take_commands()
    assert np.isclose(c["left"].equilibrium[0][0], 0.2) and c["right"].equilibrium[2] == instant
    # While an answer is missing, the log says which way the link still works.
    assert node.link_report() == ("/clock readers matched 0, equilibrium writers matched "
                                  "left 1, right 1, equilibria received 4")
    # Off (real time, teleop: stamps are another machine's clock), it is taken as it comes.
    node.own_clock_within_ns = None
    d.target("left", 0.9, 309_000_000_000)
    time.sleep(0.1)
    assert np.isclose(node.take_commands()["left"].equilibrium[0][0], 0.9)
    node.close()
