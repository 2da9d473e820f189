"""ROS 2 message types as rosidl lays them out for DDS, written from the .msg/.action files.

rosidl_typesupport maps `pkg/msg/Type` to the DDS type `pkg::msg::dds_::Type_`, a final
struct with the fields in .msg order; constants are not on the wire. Actions are three
services and two topics whose types rosidl generates as `pkg::action::dds_::Name_SendGoal_
Request_` etc. (see rosidl_generator's action.idl template). Matching with the Rust side
(RustDDS) and with rmw_cyclonedds is by type name only, so every name here must be exact.

Sources read: franka_msgs (franka_ros2 v3.4.0) action/Move.action, Grasp.action,
Homing.action, msg/GraspEpsilon.msg; rcl_interfaces (jazzy) action_msgs, builtin_interfaces,
rosgraph_msgs; unique_identifier_msgs/UUID (uint8[16] uuid).
"""

from dataclasses import dataclass, field

import cyclonedds.idl.annotations as annotate
import numpy as np
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int8, int32, sequence, uint8, uint32

# ---------------------------------------------------------------- builtin_interfaces, std_msgs


@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@annotate.final
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
@annotate.final
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64 = 0.0


# ---------------------------------------------------------------- geometry_msgs


@dataclass
@annotate.final
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    # .msg order is x, y, z, w (w defaults to 1 in the .msg).
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@annotate.final
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
@annotate.final
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


# ---------------------------------------------------------------- sensor_msgs, rosgraph_msgs


@dataclass
@annotate.final
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
@annotate.final
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header = field(default_factory=Header)
    height: uint32 = 0
    width: uint32 = 0
    encoding: str = ""
    is_bigendian: uint8 = 0
    step: uint32 = 0
    # uint8[] data. The twin writes images through cdr.image (one copy of the pixels);
    # cyclonedds-python's serializer would pack the sequence element by element.
    data: sequence[uint8] = field(default_factory=list)


@dataclass
@annotate.final
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


# ---------------------------------------------------------------- unique_identifier, action_msgs


@dataclass
@annotate.final
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    # uint8[16]: a fixed array of octets, no length on the wire.
    uuid: array[uint8, 16] = b"\0" * 16


@dataclass
@annotate.final
class GoalInfo(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: UUID = field(default_factory=UUID)
    stamp: Time = field(default_factory=Time)


# action_msgs/GoalStatus constants.
STATUS_UNKNOWN = 0
STATUS_ACCEPTED = 1
STATUS_EXECUTING = 2
STATUS_CANCELING = 3
STATUS_SUCCEEDED = 4
STATUS_CANCELED = 5
STATUS_ABORTED = 6
TERMINAL_STATUSES = (STATUS_SUCCEEDED, STATUS_CANCELED, STATUS_ABORTED)


@dataclass
@annotate.final
class GoalStatus(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo = field(default_factory=GoalInfo)
    status: int8 = STATUS_UNKNOWN


@dataclass
@annotate.final
class GoalStatusArray(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: sequence[GoalStatus] = field(default_factory=list)


# action_msgs/CancelGoal response codes.
CANCEL_ERROR_NONE = 0
CANCEL_ERROR_REJECTED = 1
CANCEL_ERROR_UNKNOWN_GOAL_ID = 2
CANCEL_ERROR_GOAL_TERMINATED = 3


@dataclass
@annotate.final
class CancelGoal_Request(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Request_"):  # noqa: N801
    goal_info: GoalInfo = field(default_factory=GoalInfo)


@dataclass
@annotate.final
class CancelGoal_Response(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Response_"):  # noqa: N801
    return_code: int8 = CANCEL_ERROR_NONE
    goals_canceling: sequence[GoalInfo] = field(default_factory=list)


# ---------------------------------------------------------------- franka_msgs


@dataclass
@annotate.final
class GraspEpsilon(IdlStruct, typename="franka_msgs::msg::dds_::GraspEpsilon_"):
    # The .msg gives both a default of 0.005 m (franka_gripper's default too).
    inner: float64 = 0.005
    outer: float64 = 0.005


@dataclass
@annotate.final
class Move_Goal(IdlStruct, typename="franka_msgs::action::dds_::Move_Goal_"):  # noqa: N801
    width: float64 = 0.0
    speed: float64 = 0.0


@dataclass
@annotate.final
class Grasp_Goal(IdlStruct, typename="franka_msgs::action::dds_::Grasp_Goal_"):  # noqa: N801
    width: float64 = 0.0
    epsilon: GraspEpsilon = field(default_factory=GraspEpsilon)
    speed: float64 = 0.0
    force: float64 = 0.0


@dataclass
@annotate.final
class Homing_Goal(IdlStruct, typename="franka_msgs::action::dds_::Homing_Goal_"):  # noqa: N801
    # An empty .msg section: rosidl adds `uint8 structure_needs_at_least_one_member`.
    structure_needs_at_least_one_member: uint8 = 0


def _result_and_feedback(action: str):
    """Move, Grasp and Homing share `bool success; string error` / `float64 current_width`."""

    @dataclass
    @annotate.final
    class Result(IdlStruct, typename=f"franka_msgs::action::dds_::{action}_Result_"):
        success: bool = False
        error: str = ""

    @dataclass
    @annotate.final
    class Feedback(IdlStruct, typename=f"franka_msgs::action::dds_::{action}_Feedback_"):
        current_width: float64 = 0.0

    Result.__name__ = Result.__qualname__ = f"{action}_Result"
    Feedback.__name__ = Feedback.__qualname__ = f"{action}_Feedback"
    return Result, Feedback


Move_Result, Move_Feedback = _result_and_feedback("Move")  # noqa: N816
Grasp_Result, Grasp_Feedback = _result_and_feedback("Grasp")  # noqa: N816
Homing_Result, Homing_Feedback = _result_and_feedback("Homing")  # noqa: N816


# ---------------------------------------------------------------- the generated action types


@dataclass(frozen=True)
class ActionTypes:
    """The five wire types of one action, as rosidl generates them for `pkg/action/Name`.

    The request and reply types of the three services are plain structs here; the 16-byte
    header rmw_cyclonedds prepends to every request and reply is added by `actions.py`, not
    part of these types (it is not part of the ROS type either)."""

    name: str
    goal: type
    result: type
    feedback: type
    send_goal_request: type
    send_goal_response: type
    get_result_request: type
    get_result_response: type
    feedback_message: type


def _action_types(pkg: str, action: str, goal_t, result_t, feedback_t) -> ActionTypes:
    prefix = f"{pkg}::action::dds_::{action}_"

    @dataclass
    @annotate.final
    class SendGoal_Request(IdlStruct, typename=prefix + "SendGoal_Request_"):  # noqa: N801
        goal_id: UUID = field(default_factory=UUID)
        goal: goal_t = field(default_factory=goal_t)

    @dataclass
    @annotate.final
    class SendGoal_Response(IdlStruct, typename=prefix + "SendGoal_Response_"):  # noqa: N801
        accepted: bool = False
        stamp: Time = field(default_factory=Time)

    @dataclass
    @annotate.final
    class GetResult_Request(IdlStruct, typename=prefix + "GetResult_Request_"):  # noqa: N801
        goal_id: UUID = field(default_factory=UUID)

    @dataclass
    @annotate.final
    class GetResult_Response(IdlStruct, typename=prefix + "GetResult_Response_"):  # noqa: N801
        status: int8 = STATUS_UNKNOWN
        result: result_t = field(default_factory=result_t)

    @dataclass
    @annotate.final
    class FeedbackMessage(IdlStruct, typename=prefix + "FeedbackMessage_"):
        goal_id: UUID = field(default_factory=UUID)
        feedback: feedback_t = field(default_factory=feedback_t)

    for cls in (SendGoal_Request, SendGoal_Response, GetResult_Request, GetResult_Response,
                FeedbackMessage):
        cls.__name__ = cls.__qualname__ = f"{action}_{cls.__name__}"
    return ActionTypes(
        name=f"{pkg}/action/{action}",
        goal=goal_t,
        result=result_t,
        feedback=feedback_t,
        send_goal_request=SendGoal_Request,
        send_goal_response=SendGoal_Response,
        get_result_request=GetResult_Request,
        get_result_response=GetResult_Response,
        feedback_message=FeedbackMessage,
    )


MOVE = _action_types("franka_msgs", "Move", Move_Goal, Move_Result, Move_Feedback)
GRASP = _action_types("franka_msgs", "Grasp", Grasp_Goal, Grasp_Result, Grasp_Feedback)
HOMING = _action_types("franka_msgs", "Homing", Homing_Goal, Homing_Result, Homing_Feedback)

# ---------------------------------------------------------------- helpers


def stamp(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds (floor division, so negative times
    keep 0 <= nanosec < 1e9 as rclcpp's Time does)."""
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(t: Time) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def pose_msg(pos, quat_wxyz) -> Pose:
    """geometry_msgs/Pose from a position (3) and a quaternion in w, x, y, z order (the
    twin's and MuJoCo's order; the message's is x, y, z, w)."""
    p = np.asarray(pos, dtype=float)
    q = np.asarray(quat_wxyz, dtype=float)
    return Pose(
        position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
        orientation=Quaternion(x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0])),
    )


def pose_stamped(pos, quat_wxyz, t_ns: int, frame_id: str) -> PoseStamped:
    return PoseStamped(header=Header(stamp=stamp(t_ns), frame_id=frame_id),
                       pose=pose_msg(pos, quat_wxyz))


def pose_arrays(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(position (3), quaternion w, x, y, z (4)) of a geometry_msgs/Pose."""
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z])

