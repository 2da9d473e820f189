"""franka_gripper's actions served from a kinematic gripper: grasp on a 5 cm object, a grasp
far from the object's width, a move that opens, cancel, and unknown goals — in-process and
once across processes (RTPS over loopback, the client in a subprocess)."""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from cyclonedds.core import Policy

from dynamac_twin.ros import dds
from dynamac_twin.ros import msgs as m
from dynamac_twin.ros.actions import GripperActionServer, GripperBackend, GripperProgress
from dynamac_twin.ros.client import ActionClient

TWIN = Path(__file__).resolve().parents[1]
fresh_domain = dds.test_domain


class KinematicGripper:
    """Fingers move at the commanded speed (wall time) and stop on an object of a given
    width between them; a Move blocked by the object fails as libfranka's move throws."""

    def __init__(self, objects: dict[str, float | None], width: float = 0.08):
        self.objects = objects
        self.width = {a: width for a in objects}
        self.cmd: dict[str, tuple] = {}

    def _start(self, arm, kind, width, speed):
        self.cmd[arm] = (kind, width, speed, time.monotonic(), self.width[arm])

    def start_move(self, arm, width, speed):
        self._start(arm, "move", width, speed)

    def start_grasp(self, arm, width, speed, force, eps_inner, eps_outer):
        self._start(arm, "grasp", width, speed)

    def stop(self, arm):
        self.poll(arm)
        self.cmd.pop(arm, None)

    def poll(self, arm) -> GripperProgress:
        if arm not in self.cmd:
            return GripperProgress(done=True, width=self.width[arm], success=True)
        kind, target, speed, t0, w0 = self.cmd[arm]
        travel = speed * (time.monotonic() - t0)
        w = max(target, w0 - travel) if target < w0 else min(target, w0 + travel)
        obj = self.objects.get(arm)
        blocked = obj is not None and target < obj <= w0 and w <= obj
        if blocked:
            w = obj
        self.width[arm] = w
        if blocked:
            del self.cmd[arm]
            if kind == "move":
                return GripperProgress(True, w, False, "command failed: blocked")
            return GripperProgress(True, w)
        if w == target:
            del self.cmd[arm]
            return GripperProgress(True, w, success=True)
        return GripperProgress(False, w)


def test_the_kinematic_gripper_is_a_backend():
    assert isinstance(KinematicGripper({"left": None}), GripperBackend)


@pytest.fixture
def rig():
    """A server spun on a thread (the test's main thread plays the client)."""
    domain = fresh_domain()
    backend = KinematicGripper({"left": 0.05, "right": None})
    sdp = dds.participant(domain, True)
    server = GripperActionServer(sdp, ["left", "right"], backend)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            server.spin_once()
            time.sleep(0.002)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    dp = dds.participant(domain, True)
    yield domain, dp, backend, server
    stop.set()
    th.join(2)
    dp.__del__()
    sdp.__del__()


def _client(dp, arm, kind):
    c = ActionClient(dp, f"/{arm}/franka_gripper/{kind}",
                     {"move": m.MOVE, "grasp": m.GRASP, "homing": m.HOMING}[kind])
    assert c.wait_for_server(5.0)
    return c


def test_grasp_on_a_5cm_object_succeeds_and_a_2cm_grasp_fails(rig):
    _, dp, backend, server = rig
    grasp = _client(dp, "left", "grasp")
    gid, accepted = grasp.send_goal(m.Grasp_Goal(width=0.05, speed=0.3, force=20.0))
    assert accepted
    status, result = grasp.get_result(gid)
    assert (status, result.success, result.error) == (m.STATUS_SUCCEEDED, True, "")
    assert abs(backend.width["left"] - 0.05) < 1e-9
    fb = grasp.take_feedback(gid)
    assert fb and all(0.05 <= w <= 0.08 for w in fb)
    assert grasp.wait_status(gid, m.TERMINAL_STATUSES) == m.STATUS_SUCCEEDED

    # Open again, then close on the same object asking for 2 cm +- 5 mm: the fingers stop
    # at 5 cm, outside [1.5, 2.5] cm, so franka_gripper aborts with success false.
    move = _client(dp, "left", "move")
    gid, _ = move.send_goal(m.Move_Goal(width=0.08, speed=0.3))
    assert move.get_result(gid)[0] == m.STATUS_SUCCEEDED
    gid, accepted = grasp.send_goal(m.Grasp_Goal(
        width=0.02, epsilon=m.GraspEpsilon(inner=0.005, outer=0.005), speed=0.3, force=20.0))
    status, result = grasp.get_result(gid)
    assert accepted and (status, result.success, result.error) == (m.STATUS_ABORTED, False, "")
    assert abs(backend.width["left"] - 0.05) < 1e-9
    assert ("left", "grasp", "aborted", False, "") in server.events


def test_move_opens_and_homing_opens_fully(rig):
    _, dp, backend, _ = rig
    backend.width["right"] = 0.01
    move = _client(dp, "right", "move")
    gid, _ = move.send_goal(m.Move_Goal(width=0.06, speed=0.5))
    status, result = move.get_result(gid)
    assert (status, result.success) == (m.STATUS_SUCCEEDED, True)
    assert backend.width["right"] == pytest.approx(0.06)
    homing = _client(dp, "right", "homing")
    gid, _ = homing.send_goal(m.Homing_Goal())
    assert homing.get_result(gid)[0] == m.STATUS_SUCCEEDED
    assert backend.width["right"] == pytest.approx(0.08)
    # Out of range: refused with an error, as libfranka throws.
    gid, accepted = move.send_goal(m.Move_Goal(width=0.2, speed=0.1))
    status, result = move.get_result(gid)
    assert accepted and status == m.STATUS_ABORTED and "outside" in result.error


def test_cancel_and_unknown_goals(rig):
    _, dp, backend, _ = rig
    move = _client(dp, "right", "move")
    gid, _ = move.send_goal(m.Move_Goal(width=0.0, speed=0.01))  # 8 s to close
    time.sleep(0.1)
    r = move.cancel(gid)
    assert r.return_code == m.CANCEL_ERROR_NONE
    assert [bytes(g.goal_id.uuid) for g in r.goals_canceling] == [gid]
    status, result = move.get_result(gid)
    assert status == m.STATUS_CANCELED and not result.success
    assert 0.07 < backend.width["right"] < 0.08
    assert move.cancel(gid).return_code == m.CANCEL_ERROR_GOAL_TERMINATED
    unknown = b"\x01" * 16
    assert move.cancel(unknown).return_code == m.CANCEL_ERROR_UNKNOWN_GOAL_ID
    assert move.get_result(unknown)[0] == m.STATUS_UNKNOWN


def test_a_client_in_another_process_over_loopback():
    """Both grasps through RTPS on 127.0.0.1, the client a separate process with its own
    Cyclone domain instance; the server runs in this test's loop (no threads)."""
    domain = fresh_domain()
    backend = KinematicGripper({"left": 0.05, "right": 0.05})
    server = GripperActionServer(dds.participant(domain, True), ["left", "right"], backend)
    env = dict(os.environ, PYTHONPATH=str(TWIN))
    env.pop("CYCLONEDDS_URI", None)
    cmd = [sys.executable, "-m", "dynamac_twin.ros.client", "--domain", str(domain),
           "--loopback", "grasp"]
    procs = [subprocess.Popen(cmd + [f"/{arm}/franka_gripper/grasp", "--width", w,
                                     "--speed", "0.3"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
             for arm, w in (("left", "0.05"), ("right", "0.02"))]
    deadline = time.monotonic() + 25
    while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
        server.spin_once()
        time.sleep(0.002)
    outs = []
    for p in procs:
        if p.poll() is None:
            p.kill()
        out, err = p.communicate()
        assert p.returncode == 0, err
        outs.append(json.loads(out.strip().splitlines()[-1]))
    ok, bad = outs
    assert ok["accepted"] and ok["status"] == m.STATUS_SUCCEEDED and ok["success"]
    assert ok["feedback"] >= 1 and ok["final_status"] == m.STATUS_SUCCEEDED
    assert bad["accepted"] and bad["status"] == m.STATUS_ABORTED and not bad["success"]
    assert bad["final_status"] == m.STATUS_ABORTED


def test_endpoints_announce_service_id_and_type_hash(rig):
    """rmw_cyclonedds's USER_DATA: `serviceid=<csid>;typehash=RIHS01_…;` on the server's
    request reader, which is how its clients pair request reader and reply writer."""
    _, dp, _, _ = rig
    c = _client(dp, "left", "grasp")
    w = c.send_goal_srv.writer
    (h,) = w.get_matched_subscriptions()
    ud = bytes(w.get_matched_subscription_data(h).qos[Policy.Userdata].data).decode()
    sid, th, tail = ud.split(";")
    assert sid.startswith("serviceid=") and len(sid.split("=")[1].split(".")) == 16
    assert th == "typehash=" + m.TYPE_HASHES["franka_msgs::action::dds_::Grasp_SendGoal_Request_"]
    assert tail == ""
