"""A ROS 2 action client over Cyclone DDS, as rmw_cyclonedds_cpp + rcl_action would drive an
action: for tests of the gripper servers, and for poking a twin (or a real franka_gripper on
rmw_cyclonedds) by hand.

Written apart from `actions.py` on purpose: the request header is packed here by hand
(`struct`, guid then seq, both 64-bit little-endian, before the message's CDR) and replies
are unpacked by hand, so a mistake in the server's header type cannot cancel out against the
same mistake here. Only the message types (`msgs`) are shared.

    python -m dynamac_twin.ros.client --domain 7 --loopback grasp /left/franka_gripper/grasp \
        --width 0.05 --speed 0.1 --force 20
prints one JSON line: accepted, status, result, feedback count and widths.
"""


import argparse
import json
import os
import struct
import sys
import time
import uuid as uuidlib

from cyclonedds._clayer import ddspy_take
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet

from . import dds
from . import msgs as m
from .actions import wrapped
from .cdr import write_raw

_HEADER = struct.Struct("<Qq")
_ANY = SampleState.Any | ViewState.Any | InstanceState.Any


def topic_type(body_t: type) -> type:
    # The DDS topic needs a type whose layout is the server's: Cyclone-python announces XTypes
    # information and matches on it. Only the declaration is shared with actions.py; the
    # header is packed and unpacked by hand below.
    return wrapped(body_t)


class _Call:
    """One service, client end."""

    def __init__(self, e: dds.Entities, service: str, req_t: type, rep_t: type, cid: str):
        self.rep_t = rep_t
        ud = f"clientid={cid};".encode()
        self.writer = e.writer(service + "Request", topic_type(req_t),
                               dds.reliable(10, userdata=ud), prefix="rq")
        self.reader = e.reader(service + "Reply", topic_type(rep_t),
                               dds.reliable(10, userdata=ud), prefix="rr")
        self.guid = self.writer.get_instance_handle() & 0xFFFF_FFFF_FFFF_FFFF
        self.seq = 0
        self.ws = WaitSet(e.dp)
        self.cond = ReadCondition(self.reader,
                                  SampleState.NotRead | ViewState.Any | InstanceState.Any)
        self.ws.attach(self.cond)

    def ready(self) -> bool:
        return bool(self.writer.get_matched_subscriptions()) and bool(
            self.reader.get_matched_publications())

    def call(self, request, timeout_s: float):
        self.seq += 1
        seq = self.seq
        body = request.serialize(use_version_2=False)
        # The 4-byte encapsulation header, then rmw_cyclonedds's {guid, seq}, then the request.
        write_raw(self.writer, body[:4] + _HEADER.pack(self.guid, seq) + body[4:])
        deadline = time.monotonic() + timeout_s
        while True:
            for raw, info in ddspy_take(self.reader._ref, _ANY, 32):
                if not info.valid_data:
                    continue
                guid, rseq = _HEADER.unpack_from(raw, 4)
                if guid == self.guid and rseq == seq:
                    return self.rep_t.deserialize(raw[:4] + raw[4 + _HEADER.size:])
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no reply within {timeout_s} s")
            self.ws.wait(int(left * 1e9))


class ActionClient:
    def __init__(self, participant, action: str, types: m.ActionTypes):
        e = participant if isinstance(participant, dds.Entities) else dds.Entities(participant)
        self.types = types
        cid = uuidlib.uuid4().hex
        cid = ".".join(cid[i:i + 2] for i in range(0, 32, 2))
        base = action.rstrip("/") + "/_action/"
        self.send_goal_srv = _Call(e, base + "send_goal", types.send_goal_request,
                                   types.send_goal_response, cid)
        self.get_result_srv = _Call(e, base + "get_result", types.get_result_request,
                                    types.get_result_response, cid)
        self.cancel_srv = _Call(e, base + "cancel_goal", m.CancelGoal_Request,
                                m.CancelGoal_Response, cid)
        self.feedback = e.reader(base + "feedback", types.feedback_message, dds.reliable(100))
        self.status = e.reader(base + "status", m.GoalStatusArray,
                               dds.reliable(1, transient_local=True))
        self._status: dict[bytes, int] = {}

    def wait_for_server(self, timeout_s: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(c.ready() for c in (self.send_goal_srv, self.get_result_srv,
                                       self.cancel_srv)):
                return True
            time.sleep(0.01)
        return False

    def send_goal(self, goal, timeout_s: float = 5.0) -> tuple[bytes, bool]:
        gid = uuidlib.uuid4().bytes
        r = self.send_goal_srv.call(
            self.types.send_goal_request(goal_id=m.UUID(uuid=gid), goal=goal), timeout_s)
        return gid, bool(r.accepted)

    def get_result(self, goal_id: bytes, timeout_s: float = 10.0):
        """(status, result), once the goal is terminal (the server holds the reply)."""
        r = self.get_result_srv.call(
            self.types.get_result_request(goal_id=m.UUID(uuid=goal_id)), timeout_s)
        return int(r.status), r.result

    def cancel(self, goal_id: bytes, timeout_s: float = 5.0):
        return self.cancel_srv.call(m.CancelGoal_Request(
            goal_info=m.GoalInfo(goal_id=m.UUID(uuid=goal_id))), timeout_s)

    def take_feedback(self, goal_id: bytes | None = None) -> list[float]:
        return [s.feedback.current_width for s in self.feedback.take(N=1000)
                if goal_id is None or bytes(s.goal_id.uuid) == goal_id]

    def latest_status(self) -> dict[bytes, int]:
        """Goal id -> status in the newest GoalStatusArray received so far."""
        for s in self.status.take(N=10):
            self._status = {bytes(x.goal_info.goal_id.uuid): int(x.status)
                            for x in s.status_list}
        return self._status

    def wait_status(self, goal_id: bytes, statuses, timeout_s: float = 2.0) -> int | None:
        """Wait until the status topic shows the goal in one of `statuses`; its status (or
        the last seen) then. Status and replies travel on different topics, in no order."""
        deadline = time.monotonic() + timeout_s
        while True:
            st = self.latest_status().get(goal_id)
            if st in statuses or time.monotonic() > deadline:
                return st
            time.sleep(0.005)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--loopback", action="store_true")
    ap.add_argument("--timeout", type=float, default=10.0)
    sub = ap.add_subparsers(dest="kind", required=True)
    for kind in ("move", "grasp", "homing"):
        p = sub.add_parser(kind)
        p.add_argument("action", help="e.g. /left/franka_gripper/" + kind)
        if kind != "homing":
            p.add_argument("--width", type=float, required=True)
            p.add_argument("--speed", type=float, default=0.1)
        if kind == "grasp":
            p.add_argument("--force", type=float, default=20.0)
            p.add_argument("--inner", type=float, default=0.005)
            p.add_argument("--outer", type=float, default=0.005)
    a = ap.parse_args(argv)
    types = {"move": m.MOVE, "grasp": m.GRASP, "homing": m.HOMING}[a.kind]
    if a.kind == "move":
        goal = m.Move_Goal(width=a.width, speed=a.speed)
    elif a.kind == "grasp":
        goal = m.Grasp_Goal(width=a.width, speed=a.speed, force=a.force,
                            epsilon=m.GraspEpsilon(inner=a.inner, outer=a.outer))
    else:
        goal = m.Homing_Goal()
    client = ActionClient(dds.participant(a.domain, a.loopback), a.action, types)
    out: dict = {"pid": os.getpid()}
    if not client.wait_for_server(a.timeout):
        out["error"] = "no server"
        print(json.dumps(out))
        return 2
    gid, accepted = client.send_goal(goal)
    out["accepted"] = accepted
    status, result = client.get_result(gid, a.timeout)
    fb = client.take_feedback(gid)
    out.update(status=status, success=bool(result.success), error=result.error,
               feedback=len(fb), widths=fb[-3:],
               final_status=client.wait_status(gid, m.TERMINAL_STATUSES))
    print(json.dumps(out))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
