"""The bytes on the wire: type names as rosidl generates them, the hand-written CDR encoders
against cyclonedds-python's serializer, and the rmw_cyclonedds request header."""

import struct

import numpy as np
import pytest

from dynamac_twin.ros import cdr
from dynamac_twin.ros import msgs as m
from dynamac_twin.ros.actions import grasp_succeeded, unwrap, wrap
from dynamac_twin.ros.node import image_cdr


def _ser(msg) -> bytes:
    b = msg.serialize(use_version_2=False)
    return b + b"\0" * (-len(b) % 4)  # DataWriter.write pads to whole words the same way


@pytest.mark.parametrize("frame", ["", "w", "world", "left_fr3_link0", "abcdefg"])
def test_pose_stamped_encoder_matches_the_generic_serializer(frame):
    pos, quat = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.5, -0.5, 0.5])
    t = 1_765_000_123_456_789_012
    assert cdr.pose_stamped(t, frame, pos, quat) == _ser(m.pose_stamped(pos, quat, t, frame))


@pytest.mark.parametrize("n", [0, 1, 2, 7, 9])
@pytest.mark.parametrize("frame", ["", "left_fr3_link0", "ab"])
def test_joint_state_encoder_matches_the_generic_serializer(n, frame):
    names = [f"fr3_joint{i}" * (i % 3 + 1) for i in range(n)]
    pos = [0.1 * i for i in range(n)]
    vel = [] if n == 2 else [-0.2 * i for i in range(n)]
    eff = [3.0 * i for i in range(n)]
    t = 42_000_000_017
    ref = m.JointState(header=m.Header(stamp=m.stamp(t), frame_id=frame), name=names,
                       position=pos, velocity=vel, effort=eff)
    assert cdr.joint_state(t, frame, names, pos, vel, eff) == _ser(ref)


def test_clock_encoder_and_stamps():
    for t in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234):
        assert cdr.clock(t) == _ser(m.Clock(clock=m.stamp(t)))
        assert m.stamp_ns(m.stamp(t)) == t
    assert m.stamp(-1) == m.Time(sec=-1, nanosec=999_999_999)


@pytest.mark.parametrize("hw", [(1, 1), (2, 3), (5, 7)])
def test_image_encoder_matches_the_generic_serializer(hw):
    img = np.arange(hw[0] * hw[1] * 3, dtype=np.uint8).reshape(hw[0], hw[1], 3)
    ref = m.Image(header=m.Header(stamp=m.stamp(123), frame_id="camera_color_optical_frame"),
                  height=hw[0], width=hw[1], encoding="rgb8", is_bigendian=0, step=3 * hw[1],
                  data=img.ravel().tolist())
    assert image_cdr(img, 123) == _ser(ref)


def test_pose_helpers_round_trip_wxyz():
    pos, quat = np.array([1.0, 2.0, 3.0]), np.array([0.9, 0.1, -0.3, 0.3])
    msg = m.pose_msg(pos, quat)
    assert (msg.orientation.w, msg.orientation.x) == (0.9, 0.1)
    p, q = m.pose_arrays(msg)
    assert np.array_equal(p, pos) and np.array_equal(q, quat)


def test_type_names_are_rosidls():
    names = {t.__idl_typename__ for t in (
        m.PoseStamped, m.JointState, m.Clock, m.Image, m.UUID, m.GoalStatusArray,
        m.CancelGoal_Request, m.CancelGoal_Response, m.GraspEpsilon,
        m.GRASP.send_goal_request, m.GRASP.send_goal_response, m.GRASP.get_result_request,
        m.GRASP.get_result_response, m.GRASP.feedback_message, m.MOVE.goal, m.HOMING.result)}
    assert names == {
        "geometry_msgs::msg::dds_::PoseStamped_", "sensor_msgs::msg::dds_::JointState_",
        "rosgraph_msgs::msg::dds_::Clock_", "sensor_msgs::msg::dds_::Image_",
        "unique_identifier_msgs::msg::dds_::UUID_", "action_msgs::msg::dds_::GoalStatusArray_",
        "action_msgs::srv::dds_::CancelGoal_Request_",
        "action_msgs::srv::dds_::CancelGoal_Response_", "franka_msgs::msg::dds_::GraspEpsilon_",
        "franka_msgs::action::dds_::Grasp_SendGoal_Request_",
        "franka_msgs::action::dds_::Grasp_SendGoal_Response_",
        "franka_msgs::action::dds_::Grasp_GetResult_Request_",
        "franka_msgs::action::dds_::Grasp_GetResult_Response_",
        "franka_msgs::action::dds_::Grasp_FeedbackMessage_",
        "franka_msgs::action::dds_::Move_Goal_", "franka_msgs::action::dds_::Homing_Result_"}


def test_grasp_request_layout_is_rmw_cyclonedds_wrapper():
    """cdds_request_wrapper_t: uint64 guid, int64 seq, then the request, one CDR stream."""
    gid = bytes(range(16))
    req = m.GRASP.send_goal_request(goal_id=m.UUID(uuid=gid), goal=m.Grasp_Goal(
        width=0.05, epsilon=m.GraspEpsilon(inner=0.004, outer=0.006), speed=0.1, force=20.0))
    w = wrap(0x0102030405060708, -3, req)
    want = (b"\x00\x01\x00\x00" + struct.pack("<Qq", 0x0102030405060708, -3) + gid
            + struct.pack("<6d", 0.05, 0.004, 0.006, 0.1, 20.0, 0.0)[:40])
    assert _ser(w) == want
    assert unwrap(w) == req and type(w).__idl_typename__ == type(req).__idl_typename__
    # The reply of a request keeps the header bit for bit (what the client filters on).
    rep = wrap(2**64 - 1, 2**40, m.GRASP.get_result_response(
        status=m.STATUS_ABORTED, result=m.Grasp_Result(success=False, error="x")))
    raw = _ser(rep)
    assert raw[4:20] == struct.pack("<Qq", 2**64 - 1, 2**40)
    assert raw[20:] == b"\x06\x00\x00\x00\x02\x00\x00\x00x\x00\x00\x00"


def test_grasp_verdict_is_width_within_epsilon():
    g = m.Grasp_Goal(width=0.02, epsilon=m.GraspEpsilon(inner=0.005, outer=0.005))
    assert grasp_succeeded(g, 0.02) and grasp_succeeded(g, 0.0151) and grasp_succeeded(g, 0.0249)
    assert not grasp_succeeded(g, 0.05) and not grasp_succeeded(g, 0.0149)


@pytest.mark.parametrize("frame", ["", "w", "world", "left_fr3_link0", "abcdefg"])
@pytest.mark.parametrize("big_endian", [False, True])
def test_pose_stamped_decoder_reads_what_the_generic_serializer_writes(frame, big_endian):
    from cyclonedds.idl._support import Endianness

    pos, quat = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.5, -0.5, 0.5])
    t = 1_765_000_123_456_789_012
    msg = m.pose_stamped(pos, quat, t, frame)
    b = msg.serialize(use_version_2=False,
                      endianness=Endianness.Big if big_endian else Endianness.Little)
    p, q, stamp = cdr.read_pose_stamped(b)
    assert stamp == t
    assert p.tolist() == pos.tolist() and q.tolist() == quat.tolist()


@pytest.mark.parametrize("big_endian", [False, True])
def test_float64_decoder_reads_what_the_generic_serializer_writes(big_endian):
    from cyclonedds.idl._support import Endianness

    b = m.Float64(data=0.0375).serialize(
        use_version_2=False, endianness=Endianness.Big if big_endian else Endianness.Little)
    assert cdr.read_float64(b) == 0.0375
