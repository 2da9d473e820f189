//! `ros2msg` schema texts, in the concatenated form rosbag2 writes into MCAP schema records:
//! the type's own definition, then each dependency after a line of 80 `=` and `MSG: pkg/Type`.
//!
//! Readers (Foxglove, `mcap-ros2-support`, `rosbags`) parse these texts to decode CDR, so
//! they must match the struct layouts in [`super::types`] field for field.

// The texts share their dependency blocks; building them from one copy of each keeps the
// three schemas consistent (rosbag2 lists every dependency once, depth first).
macro_rules! msg {
    ($name:literal) => {
        concat!(
            "================================================================================\n",
            "MSG: ",
            $name,
            "\n"
        )
    };
}
macro_rules! header_and_time {
    () => {
        concat!(
            msg!("std_msgs/Header"),
            "builtin_interfaces/Time stamp\n",
            "string frame_id\n",
            msg!("builtin_interfaces/Time"),
            "int32 sec\n",
            "uint32 nanosec\n"
        )
    };
}
macro_rules! xyz {
    () => {
        "float64 x\nfloat64 y\nfloat64 z\n"
    };
}
macro_rules! quaternion {
    () => {
        concat!(msg!("geometry_msgs/Quaternion"), xyz!(), "float64 w\n")
    };
}

/// Schema text of `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: &str = concat!(
    "std_msgs/Header header\n",
    "geometry_msgs/Pose pose\n",
    header_and_time!(),
    msg!("geometry_msgs/Pose"),
    "geometry_msgs/Point position\n",
    "geometry_msgs/Quaternion orientation\n",
    msg!("geometry_msgs/Point"),
    xyz!(),
    quaternion!()
);
/// RIHS01 type hash of `geometry_msgs/msg/PoseStamped` (Iron and later).
pub const POSE_STAMPED_HASH: &str =
    "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8";

/// Schema text of `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = concat!(
    "std_msgs/Header header\n",
    "string[] name\n",
    "float64[] position\n",
    "float64[] velocity\n",
    "float64[] effort\n",
    header_and_time!()
);
/// RIHS01 type hash of `sensor_msgs/msg/JointState` (Iron and later).
pub const JOINT_STATE_HASH: &str =
    "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e";

/// Schema text of `tf2_msgs/msg/TFMessage`.
pub const TF_MESSAGE: &str = concat!(
    "geometry_msgs/TransformStamped[] transforms\n",
    msg!("geometry_msgs/TransformStamped"),
    "std_msgs/Header header\n",
    "string child_frame_id\n",
    "geometry_msgs/Transform transform\n",
    header_and_time!(),
    msg!("geometry_msgs/Transform"),
    "geometry_msgs/Vector3 translation\n",
    "geometry_msgs/Quaternion rotation\n",
    msg!("geometry_msgs/Vector3"),
    xyz!(),
    quaternion!()
);
/// RIHS01 type hash of `tf2_msgs/msg/TFMessage` (Iron and later).
pub const TF_MESSAGE_HASH: &str =
    "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087";

/// Schema text of `sensor_msgs/msg/Image` (as `rosbags` generates it for Humble).
pub const IMAGE: &str = concat!(
    "std_msgs/Header header\n",
    "uint32 height\n",
    "uint32 width\n",
    "string encoding\n",
    "uint8 is_bigendian\n",
    "uint32 step\n",
    "uint8[] data\n",
    header_and_time!()
);
/// RIHS01 type hash of `sensor_msgs/msg/Image` (Iron and later; `rosbags` `hash_rihs01`).
pub const IMAGE_HASH: &str =
    "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47";

/// Schema text of `sensor_msgs/msg/CompressedImage`.
pub const COMPRESSED_IMAGE: &str = concat!(
    "std_msgs/Header header\n",
    "string format\n",
    "uint8[] data\n",
    header_and_time!()
);
/// RIHS01 type hash of `sensor_msgs/msg/CompressedImage` (Iron and later).
pub const COMPRESSED_IMAGE_HASH: &str =
    "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a";

/// Schema text of `std_msgs/msg/String` (no dependencies).
pub const STRING: &str = "string data\n";
/// RIHS01 type hash of `std_msgs/msg/String` (Iron and later; `rosbags` `hash_rihs01`).
pub const STRING_HASH: &str =
    "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";

/// Schema text of `geometry_msgs/msg/TwistStamped` (MoveIt Servo's `delta_twist_cmds`).
pub const TWIST_STAMPED: &str = concat!(
    "std_msgs/Header header\n",
    "geometry_msgs/Twist twist\n",
    header_and_time!(),
    msg!("geometry_msgs/Twist"),
    "geometry_msgs/Vector3 linear\n",
    "geometry_msgs/Vector3 angular\n",
    msg!("geometry_msgs/Vector3"),
    xyz!()
);
/// RIHS01 type hash of `geometry_msgs/msg/TwistStamped` (`rosbags` `hash_rihs01`).
pub const TWIST_STAMPED_HASH: &str =
    "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64";

/// Schema text of `std_msgs/msg/Float64` (no dependencies).
pub const FLOAT64: &str = "float64 data\n";
/// RIHS01 type hash of `std_msgs/msg/Float64` (`rosbags` `hash_rihs01`).
pub const FLOAT64_HASH: &str =
    "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a";

/// Schema text of `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: &str = concat!(
    "std_msgs/MultiArrayLayout layout\n",
    "float64[] data\n",
    msg!("std_msgs/MultiArrayLayout"),
    "std_msgs/MultiArrayDimension[] dim\n",
    "uint32 data_offset\n",
    msg!("std_msgs/MultiArrayDimension"),
    "string label\n",
    "uint32 size\n",
    "uint32 stride\n"
);
/// RIHS01 type hash of `std_msgs/msg/Float64MultiArray` (`rosbags` `hash_rihs01`).
pub const FLOAT64_MULTI_ARRAY_HASH: &str =
    "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f";

/// Schema text of `geometry_msgs/msg/Twist` (spacenav_node's `/spacenav/twist`).
pub const TWIST: &str = concat!(
    "geometry_msgs/Vector3 linear\n",
    "geometry_msgs/Vector3 angular\n",
    msg!("geometry_msgs/Vector3"),
    xyz!()
);
/// RIHS01 type hash of `geometry_msgs/msg/Twist` (`rosbags` `hash_rihs01`).
pub const TWIST_HASH: &str =
    "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a";

/// Schema text of `sensor_msgs/msg/Joy` (spacenav_node's `/spacenav/joy`, joysticks).
pub const JOY: &str = concat!(
    "std_msgs/Header header\n",
    "float32[] axes\n",
    "int32[] buttons\n",
    header_and_time!()
);
/// RIHS01 type hash of `sensor_msgs/msg/Joy` (`rosbags` `hash_rihs01`).
pub const JOY_HASH: &str =
    "RIHS01_0d356c79cad3401e35ffeb75a96a96e08be3ef896b8b83841d73e890989372c5";

/// Schema text of `rosgraph_msgs/msg/Clock` (`/clock` of a simulator).
pub const CLOCK: &str = concat!(
    "builtin_interfaces/Time clock\n",
    msg!("builtin_interfaces/Time"),
    "int32 sec\n",
    "uint32 nanosec\n"
);
/// RIHS01 type hash of `rosgraph_msgs/msg/Clock` (`rosbags` `hash_rihs01`, Jazzy).
pub const CLOCK_HASH: &str =
    "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564";
