"""Our message types against an independent implementation of ROS 2's: rosbags' Jazzy type
store (plus franka_msgs, registered here from franka_ros2 v3.4.0's definitions, and the
types rosidl generates for an action). Field order and CDR bytes must agree, and the RIHS01
type hashes in msgs.TYPE_HASHES (which our endpoints announce, as rmw_cyclonedds does) must be
the ones rosbags computes. rosbags is a test-only dependency; without it these skip."""

import dataclasses

import numpy as np
import pytest

from dynamac_twin.ros import cdr
from dynamac_twin.ros import msgs as m

typesys = pytest.importorskip("rosbags.typesys")

# franka_msgs (v3.4.0) action/Move.action, Grasp.action, Homing.action and msg/GraspEpsilon,
# with package-relative names written out (rosbags would resolve them inside `action`).
FRANKA = {
    "franka_msgs/msg/GraspEpsilon": "float64 inner 0.005\nfloat64 outer 0.005",
    "franka_msgs/action/Move_Goal": "float64 width\nfloat64 speed",
    "franka_msgs/action/Grasp_Goal": ("float64 width\nfranka_msgs/msg/GraspEpsilon epsilon\n"
                                      "float64 speed\nfloat64 force"),
    # rosidl gives an empty section its placeholder octet, and hashes it.
    "franka_msgs/action/Homing_Goal": "uint8 structure_needs_at_least_one_member",
}
for _a in ("Move", "Grasp", "Homing"):
    FRANKA[f"franka_msgs/action/{_a}_Result"] = "bool success\nstring error"
    FRANKA[f"franka_msgs/action/{_a}_Feedback"] = "float64 current_width"
    # rosidl_parser's action: three services and the feedback message around the sections.
    FRANKA[f"franka_msgs/action/{_a}_SendGoal_Request"] = (
        f"unique_identifier_msgs/msg/UUID goal_id\nfranka_msgs/action/{_a}_Goal goal")
    FRANKA[f"franka_msgs/action/{_a}_SendGoal_Response"] = (
        "bool accepted\nbuiltin_interfaces/msg/Time stamp")
    FRANKA[f"franka_msgs/action/{_a}_GetResult_Request"] = "unique_identifier_msgs/msg/UUID goal_id"
    FRANKA[f"franka_msgs/action/{_a}_GetResult_Response"] = (
        f"int8 status\nfranka_msgs/action/{_a}_Result result")
    FRANKA[f"franka_msgs/action/{_a}_FeedbackMessage"] = (
        f"unique_identifier_msgs/msg/UUID goal_id\nfranka_msgs/action/{_a}_Feedback feedback")
FRANKA["action_msgs/srv/CancelGoal_Request"] = "action_msgs/msg/GoalInfo goal_info"
FRANKA["action_msgs/srv/CancelGoal_Response"] = (
    "int8 return_code\naction_msgs/msg/GoalInfo[] goals_canceling")


@pytest.fixture(scope="module")
def store():
    ts = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    types = {}
    for name, text in FRANKA.items():
        # Keyed by our name: rosbags would file `pkg/srv/T` under `pkg/srv/msg/T`, and the
        # name is part of the hash.
        (parsed,) = typesys.get_types_from_msg(text, name).values()
        types[name] = parsed
    ts.register(types)
    return ts


def ros_name(cls) -> str:
    pkg, kind, _, t = cls.__idl_typename__.split("::")
    return f"{pkg}/{kind}/{t[:-1]}"


def all_types():
    out = [m.Time, m.Duration, m.Header, m.String, m.Float64, m.Point, m.Quaternion, m.Pose,
           m.PoseStamped, m.Vector3, m.Twist, m.TwistStamped, m.JointState, m.Image, m.Clock,
           m.UUID, m.GoalInfo, m.GoalStatus, m.GoalStatusArray, m.CancelGoal_Request,
           m.CancelGoal_Response, m.GraspEpsilon]
    for a in (m.MOVE, m.GRASP, m.HOMING):
        out += [a.goal, a.result, a.feedback, a.send_goal_request, a.send_goal_response,
                a.get_result_request, a.get_result_response, a.feedback_message]
    return out


@pytest.mark.parametrize("cls", all_types(), ids=lambda c: c.__name__)
def test_fields_in_msg_order(store, cls):
    _, fields = store.fielddefs[ros_name(cls)]
    assert [f.name for f in dataclasses.fields(cls)] == [f[0] for f in fields]


def _sample(cls, k=1):
    """A message with every field set to something not default."""
    vals = {}
    for f in dataclasses.fields(cls):
        t = f.type
        if isinstance(t, type) and hasattr(t, "__idl_typename__"):
            vals[f.name] = _sample(t, k + 1)
        elif f.name == "uuid":
            vals[f.name] = bytes(range(k, k + 16))
        elif t is str:
            vals[f.name] = "ab" * k
        elif t is bool:
            vals[f.name] = True
        elif "sequence" in repr(t) and "str" in repr(t):
            vals[f.name] = [f"j{i}" for i in range(k + 2)]
        elif "sequence" in repr(t) and "uint8" in repr(t):
            vals[f.name] = list(range(k + 5))
        elif "sequence" in repr(t) and "float64" in repr(t):
            vals[f.name] = [0.5 * i for i in range(k + 3)]
        elif "sequence" in repr(t):
            sub = t.__metadata__[0].subtype if hasattr(t, "__metadata__") else t.subtype
            vals[f.name] = [_sample(sub, k + i) for i in range(2)]
        elif "float" in repr(t):
            vals[f.name] = 0.25 * k + 0.125
        else:
            vals[f.name] = k + 2
    return cls(**vals)


def _to_rosbags(store, typename, obj):
    _, fields = store.fielddefs[typename]
    kw = {}
    for name, (node, spec) in fields:
        kw[name] = _conv(store, node, spec, getattr(obj, name))
    return store.types[typename](**kw)


_DTYPES = {"uint8": np.uint8, "float64": np.float64, "int8": np.int8, "uint32": np.uint32}


def _conv(store, node, spec, v):
    n = node.name
    if n == "BASE":
        return v
    if n == "NAME":
        return _to_rosbags(store, spec, v)
    (sub_node, sub_spec), _ = spec
    if sub_node.name == "BASE" and sub_spec[0] in _DTYPES:
        return np.asarray(list(v), dtype=_DTYPES[sub_spec[0]])
    if sub_node.name == "BASE":
        return list(v)
    return [_to_rosbags(store, sub_spec, x) for x in v]


def _ser(msg) -> bytes:
    b = msg.serialize(use_version_2=False)
    return b + b"\0" * (-len(b) % 4)


@pytest.mark.parametrize("cls", all_types(), ids=lambda c: c.__name__)
def test_cdr_bytes_agree_with_rosbags(store, cls):
    msg = _sample(cls)
    theirs = bytes(store.serialize_cdr(_to_rosbags(store, ros_name(cls), msg), ros_name(cls)))
    ours = _ser(msg)
    # rosbags does not pad the end to a whole word; Cyclone does (and ignores the padding).
    assert ours[: len(theirs)] == theirs and set(ours[len(theirs):]) <= {0}
    assert len(ours) - len(theirs) < 4


def test_fast_encoders_agree_with_rosbags(store):
    ps = store.types["geometry_msgs/msg/PoseStamped"]
    hdr = store.types["std_msgs/msg/Header"]
    tm = store.types["builtin_interfaces/msg/Time"]
    g = store.types
    msg = ps(header=hdr(stamp=tm(sec=3, nanosec=7), frame_id="left_fr3_link0"),
             pose=g["geometry_msgs/msg/Pose"](
                 position=g["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
                 orientation=g["geometry_msgs/msg/Quaternion"](x=0.1, y=0.2, z=0.3, w=0.9)))
    theirs = bytes(store.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
    ours = cdr.pose_stamped(3_000_000_007, "left_fr3_link0", [1, 2, 3], [0.9, 0.1, 0.2, 0.3])
    assert ours[: len(theirs)] == theirs


@pytest.mark.parametrize("cls", all_types(), ids=lambda c: c.__name__)
def test_type_hashes_are_rihs01(store, cls):
    assert m.TYPE_HASHES[cls.__idl_typename__] == store.hash_rihs01(ros_name(cls))
