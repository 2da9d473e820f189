"""franka_gripper's action servers (`franka_msgs/action/Move`, `Grasp`, `Homing`) over Cyclone
DDS, wire-compatible with rmw_cyclonedds_cpp and with ros2-client's Cyclone service mapping.

A ROS 2 action is three services and two topics under `<action>/_action/`:
- `send_goal`, `get_result`, `cancel_goal`: DDS topics `rq/<action>/_action/<srv>Request` and
  `rr/<action>/_action/<srv>Reply`. rmw_cyclonedds prepends to every request and reply a
  16-byte header, `cdds_request_header_t {uint64_t guid; int64_t seq;}` (serdata.hpp), CDR
  serialized before the message's first field (serdata.cpp serializes `cdds_request_wrapper_t`:
  the header, then the message, in one CDR stream). The client writes its request writer's
  instance handle and a sequence number; the server copies both into the reply unchanged,
  which is how the client picks its replies (rmw_take_response filters on the guid). We
  decode the header as two integers and write them back as read, so it round-trips
  bit-exactly whatever a client put in it (ros2-client writes the seq as i32 high, u32 low).
- `feedback`: `rt/<action>/_action/feedback`, reliable keep-last 10 (rmw_qos_profile_default);
- `status`: `rt/<action>/_action/status`, reliable keep-last 1 transient-local
  (rcl_action_qos_profile_status_default), the whole GoalStatusArray on every change;
- the services: reliable keep-last 10 volatile (rmw_qos_profile_services_default).
Endpoints carry `serviceid=…;` user data, as rmw_cyclonedds's do, so an rmw_cyclonedds client's
`service_is_ready` pairs our request reader with our reply writer; and a reply is held back
until the requesting client's reply reader has matched (rmw_send_response does the same), or
it would be lost on a volatile topic.

Semantics as franka_gripper (gripper_action_server.cpp, v3.4.0): every goal is accepted and
executed at once; feedback `current_width` at 10 Hz; the result is `success` and `error`, and
a goal that did not succeed is ABORTED (not SUCCEEDED with success=false); a cancel stops the
gripper and ends the goal CANCELED. A Grasp succeeds iff the fingers stop with the width in
[width - epsilon.inner, width + epsilon.outer] (libfranka's Gripper::grasp); a Move when the
width is reached; Homing opens fully. A new goal on an arm preempts the arm's running goal
(ABORTED, error "preempted"): one gripper runs one command.

No threads: the twin's loop calls `spin_once()`, which takes what arrived, polls the
backend, and publishes feedback, status and results.
"""


import dataclasses
import os
import time
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import cyclonedds.idl.annotations as annotate
from cyclonedds.core import (
    InstanceState,
    Policy,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import int64, uint64

from . import dds
from . import msgs as m

MAX_WIDTH = 0.08  # Franka Hand's full opening, m
HOMING_SPEED = 0.1  # franka_gripper's default_speed, m/s
ACTIONS = {"move": m.MOVE, "grasp": m.GRASP, "homing": m.HOMING}


@dataclass
class GripperProgress:
    done: bool
    width: float  # current opening, m
    success: bool = False  # read for Move and Homing; a Grasp's verdict is the width check
    error: str = ""  # non-empty: the command failed with this message (libfranka's what())


@runtime_checkable
class GripperBackend(Protocol):
    """The physics side of a gripper. Commands start motion and return at once; `poll` is
    asked every `spin_once` while a goal runs. Optional: `stop(arm)` (cancel) and
    `start_homing(arm)` (else Homing is a Move to the full opening at 0.1 m/s)."""

    def start_move(self, arm: str, width: float, speed: float) -> None: ...

    def start_grasp(self, arm: str, width: float, speed: float, force: float,
                    eps_inner: float, eps_outer: float) -> None: ...

    def poll(self, arm: str) -> GripperProgress: ...


# ---------------------------------------------------------------- the request header

_wrapped: dict[type, type] = {}


def wrapped(body_t: type) -> type:
    """The DDS type of a request or reply as rmw_cyclonedds puts it on the wire: the header's
    guid and seq, then the message's fields. In XCDR1 a final struct is its fields in order,
    and the 16-byte header keeps the message's 8-byte alignment, so these are exactly the
    bytes of `cdds_request_wrapper_t`. The fields are spliced in (not a nested member) since
    the wrapper must carry the message's own type name — rmw_cyclonedds and RustDDS match
    services by name — and Cyclone's type builder refuses a struct holding a member type of
    its own name. `wrap`/`unwrap` convert."""
    w = _wrapped.get(body_t)
    if w is None:
        fields = dataclasses.fields(body_t)
        hints = {"guid": uint64, "seq": int64}
        hints.update({f.name: f.type for f in fields})

        def body(ns):
            ns["__annotations__"] = hints
            ns["guid"] = 0
            ns["seq"] = 0
            for f in fields:
                ns[f.name] = dataclasses.field(default_factory=f.default_factory) \
                    if f.default_factory is not dataclasses.MISSING else f.default

        cls = types.new_class(f"Wrapped_{body_t.__name__}", (IdlStruct,),
                              {"typename": body_t.__idl_typename__}, body)
        w = _wrapped[body_t] = annotate.final(dataclass(cls))
        w._body_t = body_t
        w._body_fields = tuple(f.name for f in fields)
    return w


def wrap(guid: int, seq: int, body):
    w = wrapped(type(body))
    return w(guid=guid, seq=seq, **{k: getattr(body, k) for k in w._body_fields})


def unwrap(sample):
    t = type(sample)
    return t._body_t(**{k: getattr(sample, k) for k in t._body_fields})


_csid_counter = 0


def service_id(dp: DomainParticipant) -> str:
    """A client/service id as rmw_cyclonedds makes one (get_unique_csid): the participant
    GUID's 12-byte prefix and a 4-byte big-endian counter, printed as csid_to_string does
    (hex bytes joined by '.')."""
    global _csid_counter
    _csid_counter += 1
    raw = dp.guid.bytes[:12] + (os.getpid() << 16 | _csid_counter & 0xFFFF).to_bytes(4, "big")
    return f"{raw[0]:02x}" + "".join(f".{b:x}" for b in raw[1:])


def user_data_key(ep, key: str) -> str | None:
    """`key=value;` from a discovered endpoint's user data (rmw's get_user_data_key)."""
    try:
        ud = ep.qos[Policy.Userdata]
    except (KeyError, ValueError, TypeError):
        return None
    if ud is None:
        return None
    for item in bytes(ud.data).decode(errors="replace").split(";"):
        k, _, v = item.partition("=")
        if k == key:
            return v
    return None


class ServiceEnd:
    """The server end of one ROS 2 service: requests in, replies out, with the header."""

    def __init__(self, e: dds.Entities, service: str, req_t: type, rep_t: type):
        self.req_w, self.rep_w = wrapped(req_t), wrapped(rep_t)
        ud = f"serviceid={service_id(e.dp)};".encode()
        self.reader = e.reader(service + "Request", self.req_w, dds.reliable(100, userdata=ud),
                               prefix="rq")
        self.writer = e.writer(service + "Reply", self.rep_w, dds.reliable(100, userdata=ud),
                               prefix="rr")
        self.held: list[tuple[float, int, object]] = []  # (deadline, request writer, reply)

    def take(self) -> list[tuple[int, int, int, object]]:
        """[(guid, seq, request writer's instance handle, request)]."""
        out = []
        for s in self.reader.take(N=100):
            info = getattr(s, "sample_info", None)
            if info is None or not info.valid_data:
                continue
            out.append((s.guid, s.seq, info.publication_handle, unwrap(s)))
        return out

    def _client_ready(self, writer_handle: int) -> bool:
        """rmw_cyclonedds's check_for_response_reader: the requester's `clientid` (if it has
        one) must be on a reply reader we matched."""
        try:
            ep = self.reader.get_matched_publication_data(writer_handle)
        except Exception:
            ep = None
        if ep is None:
            return True  # gone or unknown: send (and let it drop) rather than hold forever
        cid = user_data_key(ep, "clientid")
        if cid is None:
            return True
        for h in self.writer.get_matched_subscriptions():
            try:
                rd = self.writer.get_matched_subscription_data(h)
            except Exception:
                continue
            if rd is not None and user_data_key(rd, "clientid") == cid:
                return True
        return False

    def reply(self, guid: int, seq: int, writer_handle: int, body) -> None:
        msg = wrap(guid, seq, body)
        if self._client_ready(writer_handle):
            self.writer.write(msg)
        else:
            self.held.append((time.monotonic() + 1.0, writer_handle, msg))

    def flush(self) -> None:
        keep = []
        for deadline, wh, msg in self.held:
            if self._client_ready(wh) or time.monotonic() > deadline:
                self.writer.write(msg)
            else:
                keep.append((deadline, wh, msg))
        self.held = keep


@dataclass
class _Goal:
    uuid: bytes
    arm: str
    kind: str
    goal: object
    accepted_ns: int
    status: int = m.STATUS_EXECUTING
    result: object = None
    waiting: list = field(default_factory=list)  # get_result requests: (guid, seq, handle)
    last_feedback_ns: int | None = None

    def info(self) -> m.GoalInfo:
        return m.GoalInfo(goal_id=m.UUID(uuid=self.uuid), stamp=m.stamp(self.accepted_ns))


class _Server:
    """One action (e.g. /left/franka_gripper/grasp)."""

    def __init__(self, e: dds.Entities, name: str, kind: str):
        t = ACTIONS[kind]
        self.name, self.kind, self.types = name, kind, t
        base = name.rstrip("/") + "/_action/"
        self.send_goal = ServiceEnd(e, base + "send_goal", t.send_goal_request,
                                    t.send_goal_response)
        self.get_result = ServiceEnd(e, base + "get_result", t.get_result_request,
                                     t.get_result_response)
        self.cancel = ServiceEnd(e, base + "cancel_goal", m.CancelGoal_Request,
                                 m.CancelGoal_Response)
        self.feedback = e.writer(base + "feedback", t.feedback_message, dds.reliable(10))
        self.status = e.writer(base + "status", m.GoalStatusArray,
                               dds.reliable(1, transient_local=True))
        self.goals: dict[bytes, _Goal] = {}

    def publish_status(self) -> None:
        self.status.write(m.GoalStatusArray(status_list=[
            m.GoalStatus(goal_info=g.info(), status=g.status) for g in self.goals.values()]))

    def flush(self) -> None:
        for s in (self.send_goal, self.get_result, self.cancel):
            s.flush()


class GripperActionServer:
    """franka_gripper's `move`, `grasp` and `homing` for each arm, at
    `/{arm}/franka_gripper/<action>`, served from `backend`.

    `now_ns` is the node clock for stamps and the 10 Hz feedback (pass the twin's sim time;
    default wall time). `participant` may be the TwinNode's (`node.participant`)."""

    def __init__(self, participant: DomainParticipant | dds.Entities, arms: list[str],
                 backend: GripperBackend, now_ns: Callable[[], int] = time.time_ns,
                 feedback_hz: float = 10.0, max_width: float = MAX_WIDTH,
                 namespace: str = "/{arm}/franka_gripper/", keep_goals: int = 32):
        e = participant if isinstance(participant, dds.Entities) else dds.Entities(participant)
        self.backend, self.now_ns, self.max_width = backend, now_ns, max_width
        self.feedback_period_ns = int(1e9 / feedback_hz) if feedback_hz > 0 else 0
        self.keep_goals = keep_goals
        self.servers = {(arm, kind): _Server(e, namespace.format(arm=arm) + kind, kind)
                        for arm in arms for kind in ACTIONS}
        # One WaitSet over every request reader: spin_once asks it (timeout 0) before taking,
        # since 18 empty takes a step cost ~20 us where the check costs ~2.
        self._requests = WaitSet(e.dp)
        self._conds = []
        for srv in self.servers.values():
            for end in (srv.send_goal, srv.get_result, srv.cancel):
                c = ReadCondition(end.reader,
                                  SampleState.NotRead | ViewState.Any | InstanceState.Any)
                self._requests.attach(c)
                self._conds.append(c)
        self.active: dict[str, tuple[_Server, _Goal]] = {}  # the running goal per arm
        self.events: list[tuple[str, str, str, bool, str]] = []  # (arm, kind, how, success, error)

    # ------------------------------------------------------------------ goals

    def _finish(self, srv: _Server, g: _Goal, status: int, success: bool, error: str) -> None:
        g.status = status
        g.result = srv.types.result(success=success, error=error)
        if self.active.get(g.arm, (None, None))[1] is g:
            del self.active[g.arm]
        # Forget the oldest terminal goals beyond keep_goals (rcl_action expires results).
        done = [k for k, x in srv.goals.items() if x.status in m.TERMINAL_STATUSES]
        for k in done[: max(0, len(done) - self.keep_goals)]:
            del srv.goals[k]
        # Status first, then the results: a client that has its result and looks at the
        # status finds the goal terminal there too.
        srv.publish_status()
        for guid, seq, wh in g.waiting:
            srv.get_result.reply(guid, seq, wh, srv.types.get_result_response(
                status=g.status, result=g.result))
        g.waiting.clear()
        how = {m.STATUS_SUCCEEDED: "succeeded", m.STATUS_ABORTED: "aborted",
               m.STATUS_CANCELED: "canceled"}[status]
        self.events.append((g.arm, srv.kind, how, success, error))

    def _start(self, srv: _Server, g: _Goal) -> str | None:
        """Start the backend; an error message if the command is refused as libfranka would."""
        goal, b = g.goal, self.backend
        if srv.kind == "homing":
            if hasattr(b, "start_homing"):
                b.start_homing(g.arm)
            else:
                b.start_move(g.arm, self.max_width, HOMING_SPEED)
            return None
        if not (0.0 <= goal.width <= self.max_width):
            return f"command failed: width {goal.width} m outside [0, {self.max_width}] m"
        if goal.speed <= 0.0:
            return f"command failed: speed {goal.speed} m/s must be positive"
        if srv.kind == "move":
            b.start_move(g.arm, goal.width, goal.speed)
        else:
            b.start_grasp(g.arm, goal.width, goal.speed, goal.force, goal.epsilon.inner,
                          goal.epsilon.outer)
        return None

    def _on_goal(self, srv: _Server, guid, seq, wh, req) -> None:
        now = int(self.now_ns())
        uuid = bytes(req.goal_id.uuid)
        if uuid in srv.goals:  # a duplicate id: rclcpp_action rejects it
            srv.send_goal.reply(guid, seq, wh, srv.types.send_goal_response(
                accepted=False, stamp=m.stamp(now)))
            return
        g = _Goal(uuid=uuid, arm=self._arm_of(srv), kind=srv.kind, goal=req.goal,
                  accepted_ns=now)
        srv.goals[uuid] = g
        # franka_gripper: handleGoal returns ACCEPT_AND_EXECUTE for every goal.
        srv.send_goal.reply(guid, seq, wh, srv.types.send_goal_response(
            accepted=True, stamp=m.stamp(now)))
        prev = self.active.get(g.arm)
        if prev is not None:
            self._finish(prev[0], prev[1], m.STATUS_ABORTED, False, "preempted")
        err = self._start(srv, g)
        if err is not None:
            self._finish(srv, g, m.STATUS_ABORTED, False, err)
            return
        self.active[g.arm] = (srv, g)
        srv.publish_status()

    def _arm_of(self, srv: _Server) -> str:
        for (arm, _), s in self.servers.items():
            if s is srv:
                return arm
        raise KeyError(srv.name)

    def _on_cancel(self, srv: _Server, guid, seq, wh, req) -> None:
        """action_msgs/CancelGoal: a zero id and zero stamp cancel all goals; a zero id and a
        stamp, all accepted at or before it; an id, that goal (and with a stamp, also all at
        or before it)."""
        gid, st = bytes(req.goal_info.goal_id.uuid), m.stamp_ns(req.goal_info.stamp)
        zero = gid == b"\0" * 16
        picked = [g for g in srv.goals.values()
                  if (zero and st == 0) or (not zero and g.uuid == gid)
                  or (st != 0 and g.accepted_ns <= st)]
        live = [g for g in picked if g.status not in m.TERMINAL_STATUSES]
        if not zero and gid not in srv.goals and not live:
            code = m.CANCEL_ERROR_UNKNOWN_GOAL_ID
        elif picked and not live:
            code = m.CANCEL_ERROR_GOAL_TERMINATED
        else:
            code = m.CANCEL_ERROR_NONE
        for g in live:
            g.status = m.STATUS_CANCELING
        srv.cancel.reply(guid, seq, wh, m.CancelGoal_Response(
            return_code=code, goals_canceling=[g.info() for g in live]))
        if live:
            srv.publish_status()
        for g in live:
            # franka_gripper: handleCancel accepts, the execute loop stops the gripper and
            # reports the command's result as canceled.
            if self.active.get(g.arm, (None, None))[1] is g and hasattr(self.backend, "stop"):
                self.backend.stop(g.arm)
            self._finish(srv, g, m.STATUS_CANCELED, False, "")

    def _on_get_result(self, srv: _Server, guid, seq, wh, req) -> None:
        g = srv.goals.get(bytes(req.goal_id.uuid))
        if g is None:  # rcl_action: an unknown goal gets STATUS_UNKNOWN and an empty result
            srv.get_result.reply(guid, seq, wh, srv.types.get_result_response(
                status=m.STATUS_UNKNOWN, result=srv.types.result()))
        elif g.status in m.TERMINAL_STATUSES:
            srv.get_result.reply(guid, seq, wh, srv.types.get_result_response(
                status=g.status, result=g.result))
        else:
            g.waiting.append((guid, seq, wh))

    # ------------------------------------------------------------------ the loop

    def spin_once(self) -> None:
        """Take requests, advance running goals from the backend, publish what changed."""
        if self._requests.wait(0) > 0:
            self._take_requests()
        if self.active:
            self._advance()
        for srv in self.servers.values():
            if srv.send_goal.held or srv.get_result.held or srv.cancel.held:
                srv.flush()

    def _take_requests(self) -> None:
        for srv in self.servers.values():
            for guid, seq, wh, req in srv.send_goal.take():
                self._on_goal(srv, guid, seq, wh, req)
            for guid, seq, wh, req in srv.cancel.take():
                self._on_cancel(srv, guid, seq, wh, req)
            for guid, seq, wh, req in srv.get_result.take():
                self._on_get_result(srv, guid, seq, wh, req)

    def _advance(self) -> None:
        now = int(self.now_ns())
        for arm, (srv, g) in list(self.active.items()):
            p = self.backend.poll(arm)
            if not p.done:
                if (g.last_feedback_ns is None or self.feedback_period_ns == 0
                        or now - g.last_feedback_ns >= self.feedback_period_ns
                        or now < g.last_feedback_ns):
                    g.last_feedback_ns = now
                    srv.feedback.write(srv.types.feedback_message(
                        goal_id=m.UUID(uuid=g.uuid),
                        feedback=srv.types.feedback(current_width=float(p.width))))
                continue
            if p.error:
                ok = False
            elif srv.kind == "grasp":
                ok = grasp_succeeded(g.goal, p.width)
            else:
                ok = bool(p.success)
            self._finish(srv, g, m.STATUS_SUCCEEDED if ok else m.STATUS_ABORTED, ok, p.error)


def grasp_succeeded(goal, width: float) -> bool:
    """libfranka's grasp verdict: the fingers stopped within [width - inner, width + outer]."""
    return goal.width - goal.epsilon.inner <= width <= goal.width + goal.epsilon.outer
