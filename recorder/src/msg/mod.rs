//! ROS 2 message types an episode holds, their CDR encoding and their schema texts.
//!
//! Hand-written rather than generated: a few small, frozen message types do not justify a
//! code generator or a ROS installation at build time, and owning the decoder lets every
//! malformed byte become an error with an offset instead of a panic.

mod cdr;
pub mod defs;
mod types;

pub use cdr::{CDR_LE_HEADER, CdrError, CdrReader, CdrWriter};
pub use types::{
    Clock, CompressedImage, Float64, Float64MultiArray, Header, Image, JointState, Joy,
    MultiArrayDimension, MultiArrayLayout, PoseStamped, Quat, RosMessage, RosPose, StringMsg,
    TfMessage, Time, TransformStamped, Twist, TwistStamped, Vector3,
};

/// Message encoding of every channel we write (rosbag2's name for plain CDR).
pub const MESSAGE_ENCODING: &str = "cdr";
/// Schema encoding of every schema we write.
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// The message types the recorder understands, by their rosbag2 type names.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum MsgType {
    /// `geometry_msgs/msg/PoseStamped`.
    PoseStamped,
    /// `sensor_msgs/msg/JointState`.
    JointState,
    /// `tf2_msgs/msg/TFMessage`.
    TfMessage,
    /// `sensor_msgs/msg/Image`.
    Image,
    /// `sensor_msgs/msg/CompressedImage`.
    CompressedImage,
    /// `std_msgs/msg/String`.
    String,
    /// `geometry_msgs/msg/TwistStamped`.
    TwistStamped,
    /// `std_msgs/msg/Float64`.
    Float64,
    /// `std_msgs/msg/Float64MultiArray`.
    Float64MultiArray,
    /// `geometry_msgs/msg/Twist`.
    Twist,
    /// `sensor_msgs/msg/Joy`.
    Joy,
    /// `rosgraph_msgs/msg/Clock`.
    Clock,
}

impl MsgType {
    /// Full type name, e.g. `geometry_msgs/msg/PoseStamped`.
    pub fn name(self) -> &'static str {
        match self {
            MsgType::PoseStamped => PoseStamped::TYPE,
            MsgType::JointState => JointState::TYPE,
            MsgType::TfMessage => TfMessage::TYPE,
            MsgType::Image => Image::TYPE,
            MsgType::CompressedImage => CompressedImage::TYPE,
            MsgType::String => StringMsg::TYPE,
            MsgType::TwistStamped => TwistStamped::TYPE,
            MsgType::Float64 => Float64::TYPE,
            MsgType::Float64MultiArray => Float64MultiArray::TYPE,
            MsgType::Twist => Twist::TYPE,
            MsgType::Joy => Joy::TYPE,
            MsgType::Clock => Clock::TYPE,
        }
    }

    /// Whether this is a camera type: optional, recorded for review, payloads skipped by
    /// the demonstration reader.
    pub fn is_image(self) -> bool {
        matches!(self, MsgType::Image | MsgType::CompressedImage)
    }

    /// Schema text.
    pub fn definition(self) -> &'static str {
        match self {
            MsgType::PoseStamped => PoseStamped::DEFINITION,
            MsgType::JointState => JointState::DEFINITION,
            MsgType::TfMessage => TfMessage::DEFINITION,
            MsgType::Image => Image::DEFINITION,
            MsgType::CompressedImage => CompressedImage::DEFINITION,
            MsgType::String => StringMsg::DEFINITION,
            MsgType::TwistStamped => TwistStamped::DEFINITION,
            MsgType::Float64 => Float64::DEFINITION,
            MsgType::Float64MultiArray => Float64MultiArray::DEFINITION,
            MsgType::Twist => Twist::DEFINITION,
            MsgType::Joy => Joy::DEFINITION,
            MsgType::Clock => Clock::DEFINITION,
        }
    }

    /// RIHS01 type hash.
    pub fn type_hash(self) -> &'static str {
        match self {
            MsgType::PoseStamped => PoseStamped::TYPE_HASH,
            MsgType::JointState => JointState::TYPE_HASH,
            MsgType::TfMessage => TfMessage::TYPE_HASH,
            MsgType::Image => Image::TYPE_HASH,
            MsgType::CompressedImage => CompressedImage::TYPE_HASH,
            MsgType::String => StringMsg::TYPE_HASH,
            MsgType::TwistStamped => TwistStamped::TYPE_HASH,
            MsgType::Float64 => Float64::TYPE_HASH,
            MsgType::Float64MultiArray => Float64MultiArray::TYPE_HASH,
            MsgType::Twist => Twist::TYPE_HASH,
            MsgType::Joy => Joy::TYPE_HASH,
            MsgType::Clock => Clock::TYPE_HASH,
        }
    }

    /// Parses a type name; accepts the ROS 1-style short form (`geometry_msgs/PoseStamped`)
    /// some tools write too.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "geometry_msgs/msg/PoseStamped" | "geometry_msgs/PoseStamped" => {
                Some(MsgType::PoseStamped)
            }
            "sensor_msgs/msg/JointState" | "sensor_msgs/JointState" => Some(MsgType::JointState),
            "tf2_msgs/msg/TFMessage" | "tf2_msgs/TFMessage" => Some(MsgType::TfMessage),
            "sensor_msgs/msg/Image" | "sensor_msgs/Image" => Some(MsgType::Image),
            "sensor_msgs/msg/CompressedImage" | "sensor_msgs/CompressedImage" => {
                Some(MsgType::CompressedImage)
            }
            "std_msgs/msg/String" | "std_msgs/String" => Some(MsgType::String),
            "geometry_msgs/msg/TwistStamped" | "geometry_msgs/TwistStamped" => {
                Some(MsgType::TwistStamped)
            }
            "std_msgs/msg/Float64" | "std_msgs/Float64" => Some(MsgType::Float64),
            "std_msgs/msg/Float64MultiArray" | "std_msgs/Float64MultiArray" => {
                Some(MsgType::Float64MultiArray)
            }
            "geometry_msgs/msg/Twist" | "geometry_msgs/Twist" => Some(MsgType::Twist),
            "sensor_msgs/msg/Joy" | "sensor_msgs/Joy" => Some(MsgType::Joy),
            "rosgraph_msgs/msg/Clock" | "rosgraph_msgs/Clock" => Some(MsgType::Clock),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definitions_name_their_dependencies() {
        for t in [
            MsgType::PoseStamped,
            MsgType::JointState,
            MsgType::TfMessage,
            MsgType::Image,
            MsgType::CompressedImage,
        ] {
            let d = t.definition();
            assert!(d.contains("MSG: std_msgs/Header"), "{}", t.name());
            assert!(d.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"));
            assert!(d.contains(&format!("{}\nMSG: ", "=".repeat(80))));
            assert_eq!(MsgType::from_name(t.name()), Some(t));
            assert!(t.type_hash().starts_with("RIHS01_"));
        }
        assert_eq!(
            MsgType::from_name("std_msgs/msg/String"),
            Some(MsgType::String)
        );
        assert_eq!(MsgType::String.definition(), "string data\n");
    }
}
