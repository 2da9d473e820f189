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


@dataclass
@annotate.final
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
@annotate.final
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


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



# RIHS01 type hashes (ROS 2 Iron+ type description hashes) of every type above, as rosidl
# computes them for Jazzy; rmw_cyclonedds announces them in each endpoint's USER_DATA as
# `typehash=<hash>;` and `ros2 topic info -v` shows them. Checked against rosbags' own RIHS01
# implementation in tests/test_ros_rosbags.py (and against the published values of
# PoseStamped and CancelGoal).
TYPE_HASHES = {
    "builtin_interfaces::msg::dds_::Time_":
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    "builtin_interfaces::msg::dds_::Duration_":
        "RIHS01_e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b",
    "std_msgs::msg::dds_::Header_":
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    "std_msgs::msg::dds_::String_":
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
    "std_msgs::msg::dds_::Float64_":
        "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
    "geometry_msgs::msg::dds_::Point_":
        "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
    "geometry_msgs::msg::dds_::Quaternion_":
        "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    "geometry_msgs::msg::dds_::Pose_":
        "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
    "geometry_msgs::msg::dds_::PoseStamped_":
        "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    "geometry_msgs::msg::dds_::Vector3_":
        "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    "geometry_msgs::msg::dds_::Twist_":
        "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    "geometry_msgs::msg::dds_::TwistStamped_":
        "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
    "sensor_msgs::msg::dds_::JointState_":
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    "sensor_msgs::msg::dds_::Image_":
        "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    "rosgraph_msgs::msg::dds_::Clock_":
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    "unique_identifier_msgs::msg::dds_::UUID_":
        "RIHS01_1b8e8aca958cbea28fe6ef60bf6c19b683c97a9ef60bb34752067d0f2f7ab437",
    "action_msgs::msg::dds_::GoalInfo_":
        "RIHS01_6398fe763154554353930716b225947f93b672f0fb2e49fdd01bb7a7e37933e9",
    "action_msgs::msg::dds_::GoalStatus_":
        "RIHS01_32f4cfd717735d17657e1178f24431c1ce996c878c515230f6c5b3476819dbb9",
    "action_msgs::msg::dds_::GoalStatusArray_":
        "RIHS01_6c1684b00f177d37438febe6e709fc4e2b0d4248dca4854946f9ed8b30cda83e",
    "action_msgs::srv::dds_::CancelGoal_Request_":
        "RIHS01_3d3c84653c1f96918086887e1dcb236faec88b81a5b14fd4cf4840065bcdf8af",
    "action_msgs::srv::dds_::CancelGoal_Response_":
        "RIHS01_35e682cf3f510e83c70a82a4aac888496dedee56773bf9d8e5e0aa81f9e1c960",
    "franka_msgs::msg::dds_::GraspEpsilon_":
        "RIHS01_387fda91ae7324c144958fa617e7d5dc21f99d6b054b141b073ead3d082f46d3",
    "franka_msgs::action::dds_::Move_Goal_":
        "RIHS01_16b42fe0e773dfad5429e6e58affa1614d4dbb1fa3af99da69311a3ad5557b94",
    "franka_msgs::action::dds_::Move_Result_":
        "RIHS01_ead952993d2a1f18328c138c4ace43a460d235051f15924308a7885e4d4356bd",
    "franka_msgs::action::dds_::Move_Feedback_":
        "RIHS01_b06c651bb0f95f0f618e8051e5a9dd5face58ef2828e1dd50446df2a5fac3e1a",
    "franka_msgs::action::dds_::Move_SendGoal_Request_":
        "RIHS01_49daa2f3f3e4ef7fdec15ab39e4a4ddd12937bb7788ba1ba5d698b9f70aa73da",
    "franka_msgs::action::dds_::Move_SendGoal_Response_":
        "RIHS01_e0054fb364ace7a2e6a2d354d389318156387d84384fb5aae0638b10e9798bf9",
    "franka_msgs::action::dds_::Move_GetResult_Request_":
        "RIHS01_3c4686c2e865833ea58717079c042c07086691f3c40bfd0378494a11d80a1f3d",
    "franka_msgs::action::dds_::Move_GetResult_Response_":
        "RIHS01_44821ab75a3ceacb1a6d3c65cb54c732e7c8fb180d914a219a787fbcfd0f0e3e",
    "franka_msgs::action::dds_::Move_FeedbackMessage_":
        "RIHS01_a9aef57c8a41e87a07a3536d9d7f3369c22d93f06e6709e29df4e3cb15c770ae",
    "franka_msgs::action::dds_::Grasp_Goal_":
        "RIHS01_428f419ee476685cacb4eb11299e26f3a2ffa1229aa9d7e4489eb4706d070e71",
    "franka_msgs::action::dds_::Grasp_Result_":
        "RIHS01_f2294990e5deb93e76692e787a35fd8d692f22982e21f2f3f488c92cef5bd713",
    "franka_msgs::action::dds_::Grasp_Feedback_":
        "RIHS01_98e46899b441d2f450da39a69d2518312fefaf7e4ba7d24e4128ba5c2649f4a1",
    "franka_msgs::action::dds_::Grasp_SendGoal_Request_":
        "RIHS01_c8b2543a6fe8e2990d0d16eb0d0dc4f7c3a453d976f97a60aae3314612b3a650",
    "franka_msgs::action::dds_::Grasp_SendGoal_Response_":
        "RIHS01_e6483222c5973b7e307627bcd6bedac7113dceacfed3f725240a6b96da75af7d",
    "franka_msgs::action::dds_::Grasp_GetResult_Request_":
        "RIHS01_9402ab508fd220f534157bab706e961013a7bb55b64dce97f2e71730b21bc68a",
    "franka_msgs::action::dds_::Grasp_GetResult_Response_":
        "RIHS01_c7c610ee4fa8346a0ed82701603971d82ea452e2e3063678ddc0debe96ce15f2",
    "franka_msgs::action::dds_::Grasp_FeedbackMessage_":
        "RIHS01_7b7a00a66aed431831ac3b2fda6e165401a3f9789c4f9dbdd2092ba75961b603",
    "franka_msgs::action::dds_::Homing_Goal_":
        "RIHS01_e2b6f7bbb4241246e69b6ca8170f8d4693697f253b94f8ffdd3b7b65c3d9bb56",
    "franka_msgs::action::dds_::Homing_Result_":
        "RIHS01_e7f036b116a3a48e456b028fdb35b908f294dfd78adfc941b777b0335156d490",
    "franka_msgs::action::dds_::Homing_Feedback_":
        "RIHS01_dbb1d527b591131dd7323edfe471ba2e47a3e6e69ac25ed4ce6f7b01cca97c27",
    "franka_msgs::action::dds_::Homing_SendGoal_Request_":
        "RIHS01_e510ecdafc76e2dde00bc256c24677dbe8e8c6585bf7a6f664650fbca5b911ca",
    "franka_msgs::action::dds_::Homing_SendGoal_Response_":
        "RIHS01_f1922a434b2674c16f41f89d8527320615bbe2705221ebec3739b7fb5972c4d6",
    "franka_msgs::action::dds_::Homing_GetResult_Request_":
        "RIHS01_be789e9511b8eb75c52f564ee17d60fd3ac08953e73889e6b935b04234b97c8d",
    "franka_msgs::action::dds_::Homing_GetResult_Response_":
        "RIHS01_ec4b9bb5fb74beb996c44482b514bab4f147a932ea0140e127b41b5525f49179",
    "franka_msgs::action::dds_::Homing_FeedbackMessage_":
        "RIHS01_29366add0149e62983fa231761329e9bed4e50a1c6f57de471f531e3c2075b83",
}
