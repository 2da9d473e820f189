//! The ROS 2 messages an episode holds, as plain Rust structs.
//!
//! Field order and types follow the `.msg` files exactly, because CDR has no field names: a
//! struct that drifts from its definition text decodes garbage without any error.
//!
//! The serde derives exist for the live DDS path (feature `ros2`): ros2-client only hands out
//! typed samples, deserialised by RustDDS's serde CDR decoder, so the same field order serves
//! both decoders; a test checks the two agree byte for byte.

use dynamac_core::Pose;
use nalgebra::{Quaternion, Translation3, UnitQuaternion};

use super::cdr::{CdrError, CdrReader, CdrWriter};
use super::defs;

/// A message type we can encode, decode and describe in a rosbag2 schema.
pub trait RosMessage: Sized {
    /// Full type name as rosbag2 writes it, e.g. `geometry_msgs/msg/PoseStamped`.
    const TYPE: &'static str;
    /// The `ros2msg` schema text: the type's definition followed by its dependencies.
    const DEFINITION: &'static str;
    /// The RIHS01 type-description hash ROS 2 Iron and later put in bag metadata.
    const TYPE_HASH: &'static str;

    /// Appends the fields (no encapsulation header) to `w`.
    fn write_fields(&self, w: &mut CdrWriter);
    /// Reads the fields (after the encapsulation header) from `r`.
    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// Serialized CDR message with the little-endian encapsulation header.
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write_fields(&mut w);
        w.into_bytes()
    }

    /// Decodes a serialized message; never panics on malformed input.
    fn from_cdr(data: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(data)?;
        Self::read_fields(&mut r)
    }
}

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Time {
    /// Seconds (since the epoch for wall-clock stamps).
    pub sec: i32,
    /// Nanoseconds within the second, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds; `sec` saturates outside the `int32` range ROS 2 can represent.
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        let sec = i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX });
        Self { sec, nanosec }
    }

    /// Nanoseconds (may be negative for stamps before the epoch).
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32("stamp.sec")?,
            nanosec: r.u32("stamp.nanosec")?,
        })
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Header {
    /// Acquisition time of the data.
    pub stamp: Time,
    /// Frame the data is expressed in.
    pub frame_id: String,
}

impl Header {
    /// A header stamped at `stamp_ns` in frame `frame_id`.
    pub fn new(stamp_ns: i64, frame_id: &str) -> Self {
        Self {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frame_id.to_string(),
        }
    }

    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `geometry_msgs/Point` / `geometry_msgs/Vector3` (same layout).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`, stored `x, y, z, w` as on the wire.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Quat {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quat {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

fn write_vec3(w: &mut CdrWriter, v: &Vector3) {
    w.f64(v.x);
    w.f64(v.y);
    w.f64(v.z);
}

fn read_vec3(r: &mut CdrReader<'_>, what: &str) -> Result<Vector3, CdrError> {
    let [x, y, z] = r.f64s(what)?;
    Ok(Vector3 { x, y, z })
}

fn write_quat(w: &mut CdrWriter, q: &Quat) {
    w.f64(q.x);
    w.f64(q.y);
    w.f64(q.z);
    w.f64(q.w);
}

fn read_quat(r: &mut CdrReader<'_>, what: &str) -> Result<Quat, CdrError> {
    let [x, y, z, w] = r.f64s(what)?;
    Ok(Quat { x, y, z, w })
}

/// `geometry_msgs/Pose` (also the layout of `geometry_msgs/Transform`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RosPose {
    /// Position (or translation).
    pub position: Vector3,
    /// Orientation (or rotation).
    pub orientation: Quat,
}

impl RosPose {
    /// From a core pose.
    pub fn from_pose(p: &Pose) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.quaternion();
        Self {
            position: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            orientation: Quat {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        }
    }

    /// To a core pose *without* checks (callers validate through core's checked
    /// constructors, which name the offending message).
    pub fn to_pose_unchecked(&self) -> Pose {
        let q = Quaternion::new(
            self.orientation.w,
            self.orientation.x,
            self.orientation.y,
            self.orientation.z,
        );
        Pose::from_parts(
            Translation3::new(self.position.x, self.position.y, self.position.z),
            UnitQuaternion::new_unchecked(q),
        )
    }

    /// Position and `[w, x, y, z]` quaternion, the order core's checked constructors take.
    pub fn parts(&self) -> ([f64; 3], [f64; 4]) {
        let (p, q) = (self.position, self.orientation);
        ([p.x, p.y, p.z], [q.w, q.x, q.y, q.z])
    }
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: RosPose,
}

impl PoseStamped {
    /// The stamp and pose of a serialized message, without allocating its frame id: the
    /// demonstration reader decodes ~100k of these per topic at 1 kHz. It accepts and rejects
    /// exactly the messages [`RosMessage::from_cdr`] does.
    pub fn stamp_and_pose(data: &[u8]) -> Result<(Time, RosPose), CdrError> {
        let mut r = CdrReader::new(data)?;
        let stamp = Time::read(&mut r)?;
        r.str("header.frame_id")?;
        let position = read_vec3(&mut r, "pose.position")?;
        let orientation = read_quat(&mut r, "pose.orientation")?;
        Ok((
            stamp,
            RosPose {
                position,
                orientation,
            },
        ))
    }
}

impl RosMessage for PoseStamped {
    const TYPE: &'static str = "geometry_msgs/msg/PoseStamped";
    const DEFINITION: &'static str = defs::POSE_STAMPED;
    const TYPE_HASH: &'static str = defs::POSE_STAMPED_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vec3(w, &self.pose.position);
        write_quat(w, &self.pose.orientation);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let header = Header::read(r)?;
        let position = read_vec3(r, "pose.position")?;
        let orientation = read_quat(r, "pose.orientation")?;
        Ok(Self {
            header,
            pose: RosPose {
                position,
                orientation,
            },
        })
    }
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m), same order as `name`.
    pub position: Vec<f64>,
    /// Velocities (may be empty).
    pub velocity: Vec<f64>,
    /// Efforts (may be empty).
    pub effort: Vec<f64>,
}

impl JointState {
    /// Position of the named joint, if present.
    pub fn position_of(&self, joint: &str) -> Option<f64> {
        self.name
            .iter()
            .position(|n| n == joint)
            .and_then(|i| self.position.get(i).copied())
    }
}

impl JointState {
    /// The stamp and the summed positions of `joints` (`None` when one is missing), read
    /// straight from a serialized message: a demonstration at 1 kHz holds ~100k gripper
    /// states per arm, and decoding each into names and vectors was a sixth of opening it.
    /// It accepts and rejects exactly the messages [`RosMessage::from_cdr`] does.
    pub fn stamp_and_position_sum(
        data: &[u8],
        joints: &[String],
    ) -> Result<(Time, Option<f64>), CdrError> {
        /// More wanted joints than this take the allocating path (a gripper has one or two).
        const MAX: usize = 8;
        if joints.len() > MAX {
            let js = Self::from_cdr(data)?;
            let vals: Option<Vec<f64>> = joints.iter().map(|j| js.position_of(j)).collect();
            return Ok((js.header.stamp, vals.map(|v| v.iter().sum())));
        }
        let mut r = CdrReader::new(data)?;
        let stamp = Time::read(&mut r)?;
        r.str("header.frame_id")?;
        let n = r.seq_len("name", 4)?;
        // Index in `name` of each wanted joint: the first match, as `position_of`.
        let mut index = [usize::MAX; MAX];
        for i in 0..n {
            let name = r.str("name")?;
            for (ix, j) in index.iter_mut().zip(joints) {
                if *ix == usize::MAX && j == name {
                    *ix = i;
                }
            }
        }
        let m = r.seq_len("position", 8)?;
        let mut value = [None; MAX];
        for i in 0..m {
            let p = r.f64("position")?;
            for (v, ix) in value.iter_mut().zip(&index[..joints.len()]) {
                if *ix == i {
                    *v = Some(p);
                }
            }
        }
        for what in ["velocity", "effort"] {
            for _ in 0..r.seq_len(what, 8)? {
                r.f64(what)?;
            }
        }
        // Summed in joint order like `position_of`'s callers, so the result is bit-identical.
        Ok((stamp, value[..joints.len()].iter().copied().sum()))
    }
}

impl RosMessage for JointState {
    const TYPE: &'static str = "sensor_msgs/msg/JointState";
    const DEFINITION: &'static str = defs::JOINT_STATE;
    const TYPE_HASH: &'static str = defs::JOINT_STATE_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string_seq(&self.name);
        w.f64_seq(&self.position);
        w.f64_seq(&self.velocity);
        w.f64_seq(&self.effort);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            name: r.string_seq("name")?,
            position: r.f64_seq("position")?,
            velocity: r.f64_seq("velocity")?,
            effort: r.f64_seq("effort")?,
        })
    }
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Translation and rotation (same layout as a pose).
    pub transform: RosPose,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TfMessage {
    const TYPE: &'static str = "tf2_msgs/msg/TFMessage";
    const DEFINITION: &'static str = defs::TF_MESSAGE;
    const TYPE_HASH: &'static str = defs::TF_MESSAGE_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        w.seq_len(self.transforms.len());
        for t in &self.transforms {
            t.header.write(w);
            w.string(&t.child_frame_id);
            write_vec3(w, &t.transform.position);
            write_quat(w, &t.transform.orientation);
        }
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        // A transform is at least 4+4+4+4 + 7*8 bytes; 64 keeps the count check honest.
        let n = r.seq_len("transforms", 64)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            let header = Header::read(r)?;
            let child_frame_id = r.string("child_frame_id")?;
            let position = read_vec3(r, "transform.translation")?;
            let orientation = read_quat(r, "transform.rotation")?;
            transforms.push(TransformStamped {
                header,
                child_frame_id,
                transform: RosPose {
                    position,
                    orientation,
                },
            });
        }
        Ok(Self { transforms })
    }
}

/// `sensor_msgs/msg/Image`: an uncompressed camera frame. Recorded for review and for
/// policies that want pixels; the trainer's [`dynamac_core::Demonstration`] does not use it.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Image {
    /// Stamp (exposure time) and camera optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`rgb8`, `bgr8`, `mono8`, `16UC1`, ...).
    pub encoding: String,
    /// Whether multi-byte pixels are big-endian.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// `step * height` bytes.
    pub data: Vec<u8>,
}

impl RosMessage for Image {
    const TYPE: &'static str = "sensor_msgs/msg/Image";
    const DEFINITION: &'static str = defs::IMAGE;
    const TYPE_HASH: &'static str = defs::IMAGE_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        w.reserve(64 + self.encoding.len() + self.header.frame_id.len() + self.data.len());
        self.header.write(w);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.encoding);
        w.u8(self.is_bigendian);
        w.u32(self.step);
        w.bytes(&self.data);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            encoding: r.string("encoding")?,
            is_bigendian: r.u8("is_bigendian")?,
            step: r.u32("step")?,
            data: r.bytes("data")?,
        })
    }
}

/// `sensor_msgs/msg/CompressedImage`: a JPEG or PNG camera frame.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct CompressedImage {
    /// Stamp (exposure time) and camera optical frame.
    pub header: Header,
    /// `jpeg`, `png` (image_transport may add `rgb8; jpeg compressed bgr8`).
    pub format: String,
    /// The compressed bytes.
    pub data: Vec<u8>,
}

impl RosMessage for CompressedImage {
    const TYPE: &'static str = "sensor_msgs/msg/CompressedImage";
    const DEFINITION: &'static str = defs::COMPRESSED_IMAGE;
    const TYPE_HASH: &'static str = defs::COMPRESSED_IMAGE_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        w.reserve(32 + self.format.len() + self.header.frame_id.len() + self.data.len());
        self.header.write(w);
        w.string(&self.format);
        w.bytes(&self.data);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            format: r.string("format")?,
            data: r.bytes("data")?,
        })
    }
}

/// `std_msgs/msg/String`: a simulator's ground truth (JSON) travels on one.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl RosMessage for StringMsg {
    const TYPE: &'static str = "std_msgs/msg/String";
    const DEFINITION: &'static str = defs::STRING;
    const TYPE_HASH: &'static str = defs::STRING_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        w.reserve(8 + self.data.len());
        w.string(&self.data);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            data: r.string("data")?,
        })
    }
}

/// `rosgraph_msgs/msg/Clock`: simulated time, as a simulator publishes it on `/clock` for
/// nodes with `use_sim_time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Clock {
    /// The current simulated time.
    pub clock: Time,
}

impl RosMessage for Clock {
    const TYPE: &'static str = "rosgraph_msgs/msg/Clock";
    const DEFINITION: &'static str = defs::CLOCK;
    const TYPE_HASH: &'static str = defs::CLOCK_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        self.clock.write(w);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            clock: Time::read(r)?,
        })
    }
}

/// `geometry_msgs/msg/TwistStamped`: a Cartesian velocity command (MoveIt Servo takes one).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TwistStamped {
    /// Stamp and the frame the velocities are expressed in.
    pub header: Header,
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

impl RosMessage for TwistStamped {
    const TYPE: &'static str = "geometry_msgs/msg/TwistStamped";
    const DEFINITION: &'static str = defs::TWIST_STAMPED;
    const TYPE_HASH: &'static str = defs::TWIST_STAMPED_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vec3(w, &self.linear);
        write_vec3(w, &self.angular);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            linear: read_vec3(r, "twist.linear")?,
            angular: read_vec3(r, "twist.angular")?,
        })
    }
}

/// `std_msgs/msg/Float64`: the gripper opening command, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Float64 {
    /// The value.
    pub data: f64,
}

impl RosMessage for Float64 {
    const TYPE: &'static str = "std_msgs/msg/Float64";
    const DEFINITION: &'static str = defs::FLOAT64;
    const TYPE_HASH: &'static str = defs::FLOAT64_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        w.f64(self.data);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            data: r.f64("data")?,
        })
    }
}

/// `std_msgs/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Its size.
    pub size: u32,
    /// Stride of the dimension (elements).
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`: the fused 6×6 covariance for a compliant controller
/// (row-major, tangent order `[px, py, pz, rx, ry, rz]`).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Float64MultiArray {
    /// Shape.
    pub layout: MultiArrayLayout,
    /// Elements.
    pub data: Vec<f64>,
}

impl Float64MultiArray {
    /// A row-major matrix with labelled dimensions.
    pub fn matrix(rows: u32, cols: u32, data: Vec<f64>) -> Self {
        Self {
            layout: MultiArrayLayout {
                dim: vec![
                    MultiArrayDimension {
                        label: "rows".into(),
                        size: rows,
                        stride: rows * cols,
                    },
                    MultiArrayDimension {
                        label: "cols".into(),
                        size: cols,
                        stride: cols,
                    },
                ],
                data_offset: 0,
            },
            data,
        }
    }
}

impl RosMessage for Float64MultiArray {
    const TYPE: &'static str = "std_msgs/msg/Float64MultiArray";
    const DEFINITION: &'static str = defs::FLOAT64_MULTI_ARRAY;
    const TYPE_HASH: &'static str = defs::FLOAT64_MULTI_ARRAY_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        w.seq_len(self.layout.dim.len());
        for d in &self.layout.dim {
            w.string(&d.label);
            w.u32(d.size);
            w.u32(d.stride);
        }
        w.u32(self.layout.data_offset);
        w.f64_seq(&self.data);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        // A dimension is at least 4 (label length) + 1 (NUL) + 4 + 4 bytes.
        let n = r.seq_len("layout.dim", 13)?;
        let mut dim = Vec::with_capacity(n);
        for _ in 0..n {
            dim.push(MultiArrayDimension {
                label: r.string("layout.dim.label")?,
                size: r.u32("layout.dim.size")?,
                stride: r.u32("layout.dim.stride")?,
            });
        }
        Ok(Self {
            layout: MultiArrayLayout {
                dim,
                data_offset: r.u32("layout.data_offset")?,
            },
            data: r.f64_seq("data")?,
        })
    }
}

/// `geometry_msgs/msg/Twist`: a velocity without a stamp (what spacenav_node publishes).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Twist {
    /// Linear velocity.
    pub linear: Vector3,
    /// Angular velocity.
    pub angular: Vector3,
}

impl RosMessage for Twist {
    const TYPE: &'static str = "geometry_msgs/msg/Twist";
    const DEFINITION: &'static str = defs::TWIST;
    const TYPE_HASH: &'static str = defs::TWIST_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        write_vec3(w, &self.linear);
        write_vec3(w, &self.angular);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            linear: read_vec3(r, "linear")?,
            angular: read_vec3(r, "angular")?,
        })
    }
}

/// `sensor_msgs/msg/Joy`: axes and buttons of a joystick or a SpaceMouse.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Joy {
    /// Stamp and frame.
    pub header: Header,
    /// Axes, usually in [-1, 1].
    pub axes: Vec<f32>,
    /// Buttons, 1 pressed.
    pub buttons: Vec<i32>,
}

impl RosMessage for Joy {
    const TYPE: &'static str = "sensor_msgs/msg/Joy";
    const DEFINITION: &'static str = defs::JOY;
    const TYPE_HASH: &'static str = defs::JOY_HASH;

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.f32_seq(&self.axes);
        w.i32_seq(&self.buttons);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            header: Header::read(r)?,
            axes: r.f32_seq("axes")?,
            buttons: r.i32_seq("buttons")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_round_trip_and_truncation_is_an_error() {
        let m = StringMsg {
            data: "{\"grasps\":[]}".into(),
        };
        let b = m.to_cdr();
        assert_eq!(StringMsg::from_cdr(&b).expect("decode"), m);
        for n in 0..b.len() {
            assert!(StringMsg::from_cdr(&b[..n]).is_err());
        }
        #[cfg(feature = "ros2")]
        assert_eq!(serde_decode::<StringMsg>(&b), m);
    }

    #[test]
    fn command_messages_round_trip_and_truncation_is_an_error() {
        let tw = TwistStamped {
            header: Header::new(11, "left_fr3_hand_tcp"),
            linear: Vector3 {
                x: 0.1,
                y: -0.2,
                z: 0.3,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.5,
                z: -0.5,
            },
        };
        let f = Float64 { data: 0.04 };
        let cov = Float64MultiArray::matrix(2, 2, vec![1.0, 0.5, 0.5, 2.0]);
        let (b1, b2, b3) = (tw.to_cdr(), f.to_cdr(), cov.to_cdr());
        assert_eq!(TwistStamped::from_cdr(&b1).expect("twist"), tw);
        assert_eq!(Float64::from_cdr(&b2).expect("float"), f);
        assert_eq!(Float64MultiArray::from_cdr(&b3).expect("array"), cov);
        for n in 0..b1.len() {
            assert!(TwistStamped::from_cdr(&b1[..n]).is_err());
        }
        for n in 0..b3.len() {
            assert!(Float64MultiArray::from_cdr(&b3[..n]).is_err());
        }
        #[cfg(feature = "ros2")]
        {
            assert_eq!(serde_decode::<TwistStamped>(&b1), tw);
            assert_eq!(serde_decode::<Float64>(&b2), f);
            assert_eq!(serde_decode::<Float64MultiArray>(&b3), cov);
        }
    }

    #[test]
    fn spacenav_messages_round_trip_and_truncation_is_an_error() {
        let t = Twist {
            linear: Vector3 {
                x: 0.5,
                y: -0.25,
                z: 1.0,
            },
            angular: Vector3::default(),
        };
        let j = Joy {
            header: Header::new(9, "spacenav"),
            axes: vec![0.5, -1.0, 0.0, 0.25, 0.0, 0.0],
            buttons: vec![1, 0],
        };
        let (bt, bj) = (t.to_cdr(), j.to_cdr());
        assert_eq!(Twist::from_cdr(&bt).expect("twist"), t);
        assert_eq!(Joy::from_cdr(&bj).expect("joy"), j);
        for n in 0..bj.len() {
            assert!(Joy::from_cdr(&bj[..n]).is_err());
        }
        #[cfg(feature = "ros2")]
        {
            assert_eq!(serde_decode::<Twist>(&bt), t);
            assert_eq!(serde_decode::<Joy>(&bj), j);
        }
    }

    #[test]
    fn clock_round_trips_and_truncation_is_an_error() {
        let c = Clock {
            clock: Time::from_nanos(12_345_678_901),
        };
        let b = c.to_cdr();
        // The encapsulation header, then int32 sec and uint32 nanosec.
        assert_eq!(b.len(), 4 + 8);
        assert_eq!(Clock::from_cdr(&b).expect("decode"), c);
        assert!(Clock::from_cdr(&b[..b.len() - 1]).is_err());
    }

    #[test]
    fn time_from_negative_nanos_keeps_nanosec_in_range() {
        let t = Time::from_nanos(-1);
        assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
        assert_eq!(t.as_nanos(), -1);
    }

    #[test]
    fn pose_stamped_has_the_layout_ros2_writes() {
        let m = PoseStamped {
            header: Header::new(1_500_000_002, "w"),
            pose: RosPose {
                position: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                orientation: Quat::default(),
            },
        };
        let b = m.to_cdr();
        // hdr 4 | sec 4 | nsec 4 | strlen 4 | "w\0" 2 | pad 2 (to 16 rel) | 7 f64
        assert_eq!(b.len(), 4 + 4 + 4 + 4 + 2 + 2 + 56);
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(PoseStamped::from_cdr(&b).expect("decode"), m);
    }

    #[test]
    fn joint_state_and_tf_round_trip() {
        let js = JointState {
            header: Header::new(42, "base"),
            name: vec!["fr3_finger_joint1".into(), "fr3_finger_joint2".into()],
            position: vec![0.02, 0.021],
            velocity: vec![],
            effort: vec![0.5, 0.25],
        };
        assert_eq!(JointState::from_cdr(&js.to_cdr()).expect("decode"), js);
        assert_eq!(js.position_of("fr3_finger_joint2"), Some(0.021));
        let tf = TfMessage {
            transforms: vec![
                TransformStamped {
                    header: Header::new(7, "world"),
                    child_frame_id: "cup".into(),
                    ..Default::default()
                },
                TransformStamped {
                    header: Header::new(8, "world"),
                    child_frame_id: "bowl".into(),
                    ..Default::default()
                },
            ],
        };
        assert_eq!(TfMessage::from_cdr(&tf.to_cdr()).expect("decode"), tf);
    }

    #[cfg(feature = "ros2")]
    fn serde_decode<T: serde::de::DeserializeOwned>(b: &[u8]) -> T {
        let (v, used) =
            cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&b[4..]).expect("serde decode");
        assert_eq!(
            used,
            b.len() - 4,
            "serde decoder consumed a different length"
        );
        v
    }

    /// The live path decodes with RustDDS's serde CDR; the file path with our own reader.
    /// Both must see the same bytes as the same message, or live episodes would be garbage.
    #[cfg(feature = "ros2")]
    #[test]
    fn serde_cdr_decodes_what_the_hand_encoder_writes() {
        let js = JointState {
            header: Header::new(1_700_000_000_123_456_789, "base"),
            name: vec!["a".into(), "bc".into()],
            position: vec![0.1, -0.2],
            velocity: vec![],
            effort: vec![3.0],
        };
        let b = js.to_cdr();
        let back: JointState = serde_decode(&b);
        assert_eq!(back, js);
        let ps = PoseStamped {
            header: Header::new(5, "world"),
            pose: RosPose {
                position: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                orientation: Quat {
                    x: 0.5,
                    y: 0.5,
                    z: 0.5,
                    w: 0.5,
                },
            },
        };
        let b = ps.to_cdr();
        let back: PoseStamped = serde_decode(&b);
        assert_eq!(back, ps);
        let tf = TfMessage {
            transforms: vec![TransformStamped {
                header: Header::new(9, "world"),
                child_frame_id: "cup".into(),
                transform: ps.pose,
            }],
        };
        let b = tf.to_cdr();
        let back: TfMessage = serde_decode(&b);
        assert_eq!(back, tf);
    }

    #[test]
    fn images_round_trip_and_have_the_ros2_layout() {
        let img = Image {
            header: Header::new(3, "cam"),
            height: 2,
            width: 3,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 9,
            data: (0..18).collect(),
        };
        let b = img.to_cdr();
        // hdr 4 | stamp 8 | "cam\0" 4+4 | h 4 | w 4 | "rgb8\0" 4+5 | bigendian 1 | pad 2 |
        // step 4 | count 4 | 18 bytes
        assert_eq!(b.len(), 4 + 8 + 8 + 4 + 4 + 9 + 1 + 2 + 4 + 4 + 18);
        assert_eq!(Image::from_cdr(&b).expect("decode"), img);
        for n in 0..b.len() {
            assert!(
                Image::from_cdr(&b[..n]).is_err(),
                "prefix of {n} bytes decoded"
            );
        }
        let c = CompressedImage {
            header: Header::new(4, "cam"),
            format: "jpeg".into(),
            data: vec![0xff, 0xd8, 0xff],
        };
        let b = c.to_cdr();
        assert_eq!(CompressedImage::from_cdr(&b).expect("decode"), c);
        for n in 0..b.len() {
            assert!(CompressedImage::from_cdr(&b[..n]).is_err());
        }
    }

    #[cfg(feature = "ros2")]
    #[test]
    fn serde_cdr_decodes_our_images() {
        let img = Image {
            header: Header::new(3, "cam"),
            height: 1,
            width: 2,
            encoding: "mono8".into(),
            is_bigendian: 0,
            step: 2,
            data: vec![7, 9],
        };
        assert_eq!(serde_decode::<Image>(&img.to_cdr()), img);
        let c = CompressedImage {
            header: Header::new(4, "cam"),
            format: "png".into(),
            data: vec![1, 2, 3, 4, 5],
        };
        assert_eq!(serde_decode::<CompressedImage>(&c.to_cdr()), c);
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let js = JointState {
            header: Header::new(42, "base"),
            name: vec!["a".into(), "b".into()],
            position: vec![0.1, 0.2],
            velocity: vec![0.0, 0.0],
            effort: vec![0.0, 0.0],
        };
        let b = js.to_cdr();
        for n in 0..b.len() {
            assert!(
                JointState::from_cdr(&b[..n]).is_err(),
                "prefix of {n} bytes decoded"
            );
        }
        let ps = PoseStamped::default().to_cdr();
        for n in 0..ps.len() {
            assert!(PoseStamped::from_cdr(&ps[..n]).is_err());
        }
        // Random corruption: flip each byte, must never panic.
        for i in 0..b.len() {
            let mut c = b.clone();
            c[i] ^= 0xff;
            let _ = JointState::from_cdr(&c);
        }
    }

    /// The reader's allocation-free paths against the full decode: on every prefix, every
    /// flipped byte and every byte pair set to extremes, the same messages are accepted with
    /// the same values, and the same are rejected.
    #[test]
    fn fast_paths_decode_exactly_what_from_cdr_does() {
        let joints = vec![
            "fr3_finger_joint2".to_string(),
            "fr3_finger_joint1".to_string(),
        ];
        let js = JointState {
            header: Header::new(1_700_000_000_123_456_789, "fr3_hand"),
            name: vec!["fr3_finger_joint1".into(), "fr3_finger_joint2".into()],
            position: vec![0.0123456789, 0.04],
            velocity: vec![0.5, -0.5],
            effort: vec![],
        };
        let full = |b: &[u8]| {
            JointState::from_cdr(b).map(|m| {
                let v: Option<Vec<f64>> = joints.iter().map(|j| m.position_of(j)).collect();
                (m.header.stamp, v.map(|v| v.iter().sum::<f64>().to_bits()))
            })
        };
        let fast = |b: &[u8]| {
            JointState::stamp_and_position_sum(b, &joints).map(|(t, s)| (t, s.map(f64::to_bits)))
        };
        let ps = PoseStamped {
            header: Header::new(-5, "world"),
            pose: RosPose {
                position: Vector3 {
                    x: 1.0,
                    y: -2.0,
                    z: 3.5,
                },
                orientation: Quat {
                    x: 0.0,
                    y: 0.6,
                    z: 0.0,
                    w: 0.8,
                },
            },
        };
        let full_p = |b: &[u8]| PoseStamped::from_cdr(b).map(|m| (m.header.stamp, m.pose));
        let fast_p = |b: &[u8]| PoseStamped::stamp_and_pose(b);
        let variants = |b: Vec<u8>| {
            let mut out = vec![b.clone()];
            out.extend((0..b.len()).map(|n| b[..n].to_vec()));
            for i in 0..b.len() {
                for v in [0x00, 0xff, b[i] ^ 0x01] {
                    let mut c = b.clone();
                    c[i] = v;
                    out.push(c);
                }
            }
            out
        };
        for b in variants(js.to_cdr()) {
            assert_eq!(full(&b).is_ok(), fast(&b).is_ok(), "{b:?}");
            if let (Ok(a), Ok(f)) = (full(&b), fast(&b)) {
                assert_eq!(a, f, "{b:?}");
            }
        }
        for b in variants(ps.to_cdr()) {
            assert_eq!(full_p(&b).is_ok(), fast_p(&b).is_ok(), "{b:?}");
            if let (Ok(a), Ok(f)) = (full_p(&b), fast_p(&b)) {
                assert_eq!(a.0, f.0);
                assert_eq!(format!("{:?}", a.1), format!("{:?}", f.1));
            }
        }
        // A message lacking a wanted joint is a sample of neither path.
        let lacking = JointState {
            name: vec!["fr3_finger_joint1".into()],
            position: vec![0.01],
            ..js.clone()
        };
        assert_eq!(fast(&lacking.to_cdr()).unwrap().1, None);
        assert_eq!(full(&lacking.to_cdr()).unwrap().1, None);
    }
}
