//! The DDS side of live recording: participant, topics, QoS, typed subscriptions and
//! publishers for the three message types a topic map uses.
//!
//! ros2-client has no raw-bytes subscription, so samples arrive typed (RustDDS's serde CDR
//! decoder into the structs of [`crate::msg`]) and the writer re-encodes them with our own
//! encoder; a unit test in `msg::types` checks both agree byte for byte.

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::dds::rustdds::mio1::{Events, Poll, Token};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
    qos::{Durability, History, WhenFull},
};

use crate::error::{RecorderError, Result};
use crate::msg::{
    Clock, CompressedImage, Float64, Float64MultiArray, Image, JointState, Joy, MsgType,
    PoseStamped, StringMsg, TfMessage, Twist, TwistStamped,
};

/// Where the DDS participant talks; the default is domain 0 on every interface.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DdsOptions {
    /// ROS 2 domain (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Use only the loopback interface (127.0.0.1): a simulated robot on this machine, tests,
    /// benchmarks. A real robot on the LAN needs `false`.
    pub loopback_only: bool,
}

pub(crate) fn dds_err(
    action: &'static str,
    topic: Option<&str>,
    e: impl std::fmt::Display,
) -> RecorderError {
    RecorderError::Dds {
        action,
        topic: topic.map(str::to_string),
        problem: e.to_string(),
    }
}

/// The largest domain id the RTPS port mapping allows: its ports are 7400 + 250 × id + a
/// few, and above 232 they run past 65535 (RustDDS would panic).
pub const MAX_DOMAIN_ID: u16 = 232;

/// A ROS 2 context on the configured domain and interfaces.
pub fn context(opts: &DdsOptions) -> Result<Context> {
    if opts.domain_id > MAX_DOMAIN_ID {
        return Err(dds_err(
            "creating the DDS participant",
            None,
            format!(
                "domain id {} is above {MAX_DOMAIN_ID}: its RTPS ports (7400 + 250 x id) run past 65535",
                opts.domain_id
            ),
        ));
    }
    let mut b = DomainParticipantBuilder::new(opts.domain_id);
    if opts.loopback_only {
        b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dp = b
        .build()
        .map_err(|e| dds_err("creating the DDS participant", None, e))?;
    Context::from_domain_participant(dp).map_err(|e| dds_err("creating the ROS 2 context", None, e))
}

/// A plain node: no rosout, no parameter services (nothing here spins them).
pub fn node(ctx: &Context, name: &str) -> Result<Node> {
    let n = NodeName::new("/", name).map_err(|e| dds_err("naming the node", None, e))?;
    ctx.new_node(
        n,
        NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false),
    )
    .map_err(|e| dds_err("creating the node", None, e))
}

/// Subscriber QoS. Best-effort, because franka_ros2 publishes its 1 kHz state best-effort and
/// a reliable reader never matches a best-effort writer (a best-effort reader matches both).
/// Keep-last 2000 (two seconds at 1 kHz) so a scheduling hiccup of the receive thread does
/// not overwrite samples in the reader cache before they are taken.
pub fn subscriber_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 2000 })
}

/// Publisher QoS for 1 kHz state: best-effort, as franka_ros2 does, so `publish` never
/// waits for acknowledgements.
pub fn fast_publisher_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// Publisher QoS for slower topics (object trackers): reliable, keep-last 100, failing
/// rather than blocking when the send window is full.
pub fn reliable_publisher_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// Subscriber QoS for latched topics (`/tf_static`, `/dynamac/task`): reliable and
/// transient-local, so the samples a publisher sent before this reader existed still arrive
/// (tf2's static listener subscribes the same way; a volatile reader would never see them).
/// Keep-last 100: a keyless topic keeps one history for every static broadcaster.
pub fn latched_subscriber_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 100 })
}

/// Publisher QoS for latched topics: reliable, transient-local, keep-last 1 (tf2's
/// `StaticBroadcasterQoS`): a late subscriber still gets the last sample.
pub fn latched_publisher_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `/clock`'s QoS (rclcpp's `ClockQoS`): best-effort, volatile, keep-last 1. A reliable
/// reader would not match a simulator's best-effort writer; keep-last 1 because only the
/// newest time matters.
pub fn clock_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// How a topic is subscribed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SubQos {
    /// [`subscriber_qos`]: best-effort, matches every writer.
    Stream,
    /// [`latched_subscriber_qos`]: reliable, transient-local.
    Latched,
    /// Reliable, volatile, keep-last 100: events that must not be lost (episode markers).
    Reliable,
    /// [`clock_qos`].
    Clock,
}

impl SubQos {
    pub(crate) fn profile(self) -> QosProfile {
        match self {
            SubQos::Stream => subscriber_qos(),
            SubQos::Latched => latched_subscriber_qos(),
            SubQos::Reliable => QosProfile::subscription_default()
                .reliability_reliable(WhenFull::DEFAULT)
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 100 }),
            SubQos::Clock => clock_qos(),
        }
    }
}

fn type_name(t: MsgType) -> MessageTypeName {
    match t {
        MsgType::PoseStamped => MessageTypeName::new("geometry_msgs", "PoseStamped"),
        MsgType::JointState => MessageTypeName::new("sensor_msgs", "JointState"),
        MsgType::TfMessage => MessageTypeName::new("tf2_msgs", "TFMessage"),
        MsgType::Image => MessageTypeName::new("sensor_msgs", "Image"),
        MsgType::CompressedImage => MessageTypeName::new("sensor_msgs", "CompressedImage"),
        MsgType::String => MessageTypeName::new("std_msgs", "String"),
        MsgType::TwistStamped => MessageTypeName::new("geometry_msgs", "TwistStamped"),
        MsgType::Float64 => MessageTypeName::new("std_msgs", "Float64"),
        MsgType::Float64MultiArray => MessageTypeName::new("std_msgs", "Float64MultiArray"),
        MsgType::Twist => MessageTypeName::new("geometry_msgs", "Twist"),
        MsgType::Joy => MessageTypeName::new("sensor_msgs", "Joy"),
        MsgType::Clock => MessageTypeName::new("rosgraph_msgs", "Clock"),
    }
}

fn topic(
    node: &Node,
    topic: &str,
    t: MsgType,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic> {
    let name = Name::parse(topic).map_err(|e| dds_err("parsing the topic name", Some(topic), e))?;
    node.create_topic(&name, type_name(t), qos)
        .map_err(|e| dds_err("creating the topic", Some(topic), e))
}

/// A received message of one of the supported types.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// `geometry_msgs/msg/PoseStamped`.
    Pose(PoseStamped),
    /// `sensor_msgs/msg/JointState`.
    Joints(JointState),
    /// `tf2_msgs/msg/TFMessage`.
    Tf(TfMessage),
    /// `sensor_msgs/msg/Image`.
    Image(Image),
    /// `sensor_msgs/msg/CompressedImage`.
    CompressedImage(CompressedImage),
    /// `std_msgs/msg/String`.
    Text(StringMsg),
    /// `geometry_msgs/msg/TwistStamped`.
    Twist(TwistStamped),
    /// `std_msgs/msg/Float64`.
    Float(Float64),
    /// `std_msgs/msg/Float64MultiArray`.
    FloatArray(Float64MultiArray),
    /// `geometry_msgs/msg/Twist`.
    BareTwist(Twist),
    /// `sensor_msgs/msg/Joy`.
    Joy(Joy),
    /// `rosgraph_msgs/msg/Clock`.
    Clock(Clock),
}

impl Payload {
    /// Header stamp in ns (the first transform's for TF; 0 for an empty TF message).
    pub fn stamp_ns(&self) -> i64 {
        match self {
            Payload::Pose(m) => m.header.stamp.as_nanos(),
            Payload::Joints(m) => m.header.stamp.as_nanos(),
            Payload::Tf(m) => m
                .transforms
                .first()
                .map_or(0, |t| t.header.stamp.as_nanos()),
            Payload::Image(m) => m.header.stamp.as_nanos(),
            Payload::CompressedImage(m) => m.header.stamp.as_nanos(),
            Payload::Twist(m) => m.header.stamp.as_nanos(),
            Payload::Joy(m) => m.header.stamp.as_nanos(),
            Payload::Clock(m) => m.clock.as_nanos(),
            // No header: the receive time stands in (see the writer).
            Payload::Text(_)
            | Payload::Float(_)
            | Payload::FloatArray(_)
            | Payload::BareTwist(_) => 0,
        }
    }
}

/// A typed subscription to one topic.
pub(crate) enum TypedSubscription {
    Pose(Subscription<PoseStamped>),
    Joints(Subscription<JointState>),
    Tf(Subscription<TfMessage>),
    Image(Subscription<Image>),
    CompressedImage(Subscription<CompressedImage>),
    Text(Subscription<StringMsg>),
    Twist(Subscription<TwistStamped>),
    Float(Subscription<Float64>),
    FloatArray(Subscription<Float64MultiArray>),
    BareTwist(Subscription<Twist>),
    Joy(Subscription<Joy>),
    Clock(Subscription<Clock>),
}

impl TypedSubscription {
    pub(crate) fn new(node: &mut Node, name: &str, t: MsgType) -> Result<Self> {
        Self::with_qos(node, name, t, subscriber_qos())
    }

    pub(crate) fn with_qos(
        node: &mut Node,
        name: &str,
        t: MsgType,
        qos: QosProfile,
    ) -> Result<Self> {
        let tp = topic(node, name, t, &qos)?;
        let e = |e| dds_err("creating the subscription", Some(name), e);
        Ok(match t {
            MsgType::PoseStamped => {
                Self::Pose(node.create_subscription(&tp, Some(qos)).map_err(e)?)
            }
            MsgType::JointState => {
                Self::Joints(node.create_subscription(&tp, Some(qos)).map_err(e)?)
            }
            MsgType::TfMessage => Self::Tf(node.create_subscription(&tp, Some(qos)).map_err(e)?),
            MsgType::Image => Self::Image(node.create_subscription(&tp, Some(qos)).map_err(e)?),
            MsgType::CompressedImage => {
                Self::CompressedImage(node.create_subscription(&tp, Some(qos)).map_err(e)?)
            }
            MsgType::String => Self::Text(node.create_subscription(&tp, Some(qos)).map_err(e)?),
            MsgType::TwistStamped => {
                Self::Twist(node.create_subscription(&tp, Some(qos)).map_err(e)?)
            }
            MsgType::Float64 => Self::Float(node.create_subscription(&tp, Some(qos)).map_err(e)?),
            MsgType::Float64MultiArray => {
                Self::FloatArray(node.create_subscription(&tp, Some(qos)).map_err(e)?)
            }
            MsgType::Twist => Self::BareTwist(node.create_subscription(&tp, Some(qos)).map_err(e)?),
            MsgType::Joy => Self::Joy(node.create_subscription(&tp, Some(qos)).map_err(e)?),
            MsgType::Clock => Self::Clock(node.create_subscription(&tp, Some(qos)).map_err(e)?),
        })
    }

    /// The next sample, if any; decoding errors are returned as text (the caller logs them
    /// with the topic and keeps going).
    pub(crate) fn take(&self) -> std::result::Result<Option<Payload>, String> {
        let r = match self {
            Self::Pose(s) => s.take().map(|o| o.map(|(m, _)| Payload::Pose(m))),
            Self::Joints(s) => s.take().map(|o| o.map(|(m, _)| Payload::Joints(m))),
            Self::Tf(s) => s.take().map(|o| o.map(|(m, _)| Payload::Tf(m))),
            Self::Image(s) => s.take().map(|o| o.map(|(m, _)| Payload::Image(m))),
            Self::CompressedImage(s) => s
                .take()
                .map(|o| o.map(|(m, _)| Payload::CompressedImage(m))),
            Self::Text(s) => s.take().map(|o| o.map(|(m, _)| Payload::Text(m))),
            Self::Twist(s) => s.take().map(|o| o.map(|(m, _)| Payload::Twist(m))),
            Self::Float(s) => s.take().map(|o| o.map(|(m, _)| Payload::Float(m))),
            Self::FloatArray(s) => s.take().map(|o| o.map(|(m, _)| Payload::FloatArray(m))),
            Self::BareTwist(s) => s.take().map(|o| o.map(|(m, _)| Payload::BareTwist(m))),
            Self::Joy(s) => s.take().map(|o| o.map(|(m, _)| Payload::Joy(m))),
            Self::Clock(s) => s.take().map(|o| o.map(|(m, _)| Payload::Clock(m))),
        };
        r.map_err(|e| e.to_string())
    }

    pub(crate) fn register(
        &mut self,
        registry: &ros2_client::dds::rustdds::mio1::Registry,
        token: ros2_client::dds::rustdds::mio1::Token,
    ) -> std::io::Result<()> {
        use ros2_client::dds::rustdds::mio1::{Interest, event::Source};
        match self {
            Self::Pose(s) => s.register(registry, token, Interest::READABLE),
            Self::Joints(s) => s.register(registry, token, Interest::READABLE),
            Self::Tf(s) => s.register(registry, token, Interest::READABLE),
            Self::Image(s) => s.register(registry, token, Interest::READABLE),
            Self::CompressedImage(s) => s.register(registry, token, Interest::READABLE),
            Self::Text(s) => s.register(registry, token, Interest::READABLE),
            Self::Twist(s) => s.register(registry, token, Interest::READABLE),
            Self::Float(s) => s.register(registry, token, Interest::READABLE),
            Self::FloatArray(s) => s.register(registry, token, Interest::READABLE),
            Self::BareTwist(s) => s.register(registry, token, Interest::READABLE),
            Self::Joy(s) => s.register(registry, token, Interest::READABLE),
            Self::Clock(s) => s.register(registry, token, Interest::READABLE),
        }
    }
}

enum TypedPublisher {
    Pose(Publisher<PoseStamped>),
    Joints(Publisher<JointState>),
    Tf(Publisher<TfMessage>),
    Image(Publisher<Image>),
    CompressedImage(Publisher<CompressedImage>),
    Text(Publisher<StringMsg>),
    Twist(Publisher<TwistStamped>),
    Float(Publisher<Float64>),
    FloatArray(Publisher<Float64MultiArray>),
    BareTwist(Publisher<Twist>),
    Joy(Publisher<Joy>),
    Clock(Publisher<Clock>),
}

/// Publishes the topics of a topic map: what a simulated robot (`dynamac sim-robot`), the
/// tests and the benchmark use to stand in for franka_ros2 and an object tracker.
pub struct TopicPublisher {
    // Field order: publishers before the node before the context, so they drop in that order.
    publishers: std::collections::BTreeMap<String, TypedPublisher>,
    _node: Node,
    _ctx: Context,
}

impl std::fmt::Debug for TopicPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TopicPublisher")
            .field("topics", &self.publishers.keys().collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

impl TopicPublisher {
    /// A node named `node_name` with one publisher per `(topic, type, fast)`; `fast` topics
    /// are best-effort (1 kHz robot state), the others reliable.
    pub fn new(
        opts: &DdsOptions,
        node_name: &str,
        topics: &[(String, MsgType, bool)],
    ) -> Result<Self> {
        let with: Vec<(String, MsgType, QosProfile)> = topics
            .iter()
            .map(|(t, ty, fast)| {
                let qos = if *fast {
                    fast_publisher_qos()
                } else {
                    reliable_publisher_qos()
                };
                (t.clone(), *ty, qos)
            })
            .collect();
        Self::with_qos(opts, node_name, &with)
    }

    /// [`TopicPublisher::new`] with a QoS per topic ([`latched_publisher_qos`] for
    /// `/tf_static` and `/dynamac/task`).
    pub fn with_qos(
        opts: &DdsOptions,
        node_name: &str,
        topics: &[(String, MsgType, QosProfile)],
    ) -> Result<Self> {
        let ctx = context(opts)?;
        let mut node = node(&ctx, node_name)?;
        let mut publishers = std::collections::BTreeMap::new();
        for (name, t, qos) in topics {
            let qos = qos.clone();
            let tp = topic(&node, name, *t, &qos)?;
            let e = |e| dds_err("creating the publisher", Some(name), e);
            let p = match t {
                MsgType::PoseStamped => {
                    TypedPublisher::Pose(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::JointState => {
                    TypedPublisher::Joints(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::TfMessage => {
                    TypedPublisher::Tf(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::Image => {
                    TypedPublisher::Image(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::CompressedImage => TypedPublisher::CompressedImage(
                    node.create_publisher(&tp, Some(qos)).map_err(e)?,
                ),
                MsgType::String => {
                    TypedPublisher::Text(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::TwistStamped => {
                    TypedPublisher::Twist(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::Float64 => {
                    TypedPublisher::Float(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::Float64MultiArray => {
                    TypedPublisher::FloatArray(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::Twist => {
                    TypedPublisher::BareTwist(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::Joy => {
                    TypedPublisher::Joy(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
                MsgType::Clock => {
                    TypedPublisher::Clock(node.create_publisher(&tp, Some(qos)).map_err(e)?)
                }
            };
            publishers.insert(name.clone(), p);
        }
        Ok(Self {
            publishers,
            _node: node,
            _ctx: ctx,
        })
    }

    /// Publishes `msg` on `topic` (whose type must be the payload's).
    pub fn publish(&self, topic: &str, msg: Payload) -> Result<()> {
        let p = self
            .publishers
            .get(topic)
            .ok_or_else(|| dds_err("publishing", Some(topic), "topic has no publisher"))?;
        let e = |e: String| dds_err("publishing", Some(topic), e);
        match (p, msg) {
            (TypedPublisher::Pose(p), Payload::Pose(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::Joints(p), Payload::Joints(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::Tf(p), Payload::Tf(m)) => p.publish(m).map_err(|x| e(x.to_string())),
            (TypedPublisher::Image(p), Payload::Image(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::CompressedImage(p), Payload::CompressedImage(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::Text(p), Payload::Text(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::Twist(p), Payload::Twist(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::Float(p), Payload::Float(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::FloatArray(p), Payload::FloatArray(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::BareTwist(p), Payload::BareTwist(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            (TypedPublisher::Joy(p), Payload::Joy(m)) => p.publish(m).map_err(|x| e(x.to_string())),
            (TypedPublisher::Clock(p), Payload::Clock(m)) => {
                p.publish(m).map_err(|x| e(x.to_string()))
            }
            _ => Err(e("message type does not match the topic's".into())),
        }
    }
}

/// Subscribes to a set of topics and hands out what arrived since the last call, without
/// blocking: what a fixed-rate control loop (`dynamac deploy`, the closed-loop sim robot)
/// polls once per period. [`TopicSubscriber::wait`] sleeps until something arrives, for a
/// loop driven by its inputs (deploy in sim time) rather than by the wall clock.
pub struct TopicSubscriber {
    // Field order: subscriptions before the node before the context, so they drop in that
    // order.
    subscriptions: Vec<(String, TypedSubscription)>,
    node: Node,
    _ctx: Context,
    /// Every subscription is registered here, token = its index.
    poll: Poll,
    events: Events,
    /// Warned that the poll failed (once; later waits sleep).
    poll_failed: bool,
}

impl std::fmt::Debug for TopicSubscriber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TopicSubscriber")
            .field(
                "topics",
                &self
                    .subscriptions
                    .iter()
                    .map(|(t, _)| t)
                    .collect::<Vec<_>>(),
            )
            .finish_non_exhaustive()
    }
}

impl TopicSubscriber {
    /// A node named `node_name` subscribed (best-effort, so it matches any writer) to each
    /// `(topic, type)`.
    pub fn new(opts: &DdsOptions, node_name: &str, topics: &[(String, MsgType)]) -> Result<Self> {
        let with: Vec<(String, MsgType, SubQos)> = topics
            .iter()
            .map(|(t, ty)| (t.clone(), *ty, SubQos::Stream))
            .collect();
        Self::with_qos(opts, node_name, &with)
    }

    /// [`TopicSubscriber::new`] with a QoS per topic (`/tf_static` latched, `/clock` as
    /// rclcpp subscribes it).
    pub fn with_qos(
        opts: &DdsOptions,
        node_name: &str,
        topics: &[(String, MsgType, SubQos)],
    ) -> Result<Self> {
        let ctx = context(opts)?;
        let mut node = node(&ctx, node_name)?;
        let poll = Poll::new().map_err(|e| dds_err("creating the poll", None, e))?;
        let subscriptions = topics
            .iter()
            .enumerate()
            .map(|(i, (t, ty, q))| {
                let mut sub = TypedSubscription::with_qos(&mut node, t, *ty, q.profile())?;
                sub.register(poll.registry(), Token(i))
                    .map_err(|e| dds_err("registering the subscription", Some(t), e))?;
                Ok((t.clone(), sub))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            subscriptions,
            node,
            _ctx: ctx,
            poll,
            events: Events::with_capacity(64),
            poll_failed: false,
        })
    }

    /// Sleeps until a sample arrives on any topic, or `timeout` passed; true if one came.
    /// A sample that arrived since the last [`drain`](Self::drain) wakes it at once, so a
    /// loop of `wait` then `drain` loses none; it may wake for samples already drained.
    pub fn wait(&mut self, timeout: std::time::Duration) -> bool {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => !self.events.is_empty(),
            // Interrupted by a signal: the caller's loop comes round again.
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => false,
            Err(e) => {
                if !self.poll_failed {
                    self.poll_failed = true;
                    tracing::warn!(error = %e, "waiting for samples failed; sleeping instead");
                }
                std::thread::sleep(timeout);
                false
            }
        }
    }

    /// Replaces the subscription to `topic` by a fresh one with `qos`: a new reader, matched
    /// anew, to which a latched writer sends its history again. Deploy does this when a
    /// late-joining `/tf_static` reader got nothing: RustDDS's transient-local reader now and
    /// then never receives a Cyclone writer's historical sample (1 of about 50 fresh
    /// connections to the twin on a quiet machine; more under load). Returns whether `topic`
    /// was subscribed.
    pub fn resubscribe(&mut self, topic: &str, ty: MsgType, qos: SubQos) -> Result<bool> {
        let Some(i) = self.subscriptions.iter().position(|(t, _)| t == topic) else {
            return Ok(false);
        };
        // The old reader goes first, so the writer never sees two of ours at once.
        self.subscriptions.remove(i);
        let mut sub = TypedSubscription::with_qos(&mut self.node, topic, ty, qos.profile())?;
        sub.register(self.poll.registry(), Token(i))
            .map_err(|e| dds_err("registering the subscription", Some(topic), e))?;
        self.subscriptions.insert(i, (topic.to_string(), sub));
        Ok(true)
    }

    /// Calls `on_message(topic, payload)` for every sample received since the last call, in
    /// arrival order per topic; returns how many samples failed to decode (each is logged
    /// with its topic and skipped).
    pub fn drain(&self, on_message: &mut dyn FnMut(&str, Payload)) -> usize {
        let mut bad = 0;
        for (topic, sub) in &self.subscriptions {
            loop {
                match sub.take() {
                    Ok(Some(m)) => on_message(topic, m),
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!(%topic, error = %e, "undecodable sample skipped");
                        bad += 1;
                        break;
                    }
                }
            }
        }
        bad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Above 232 the RTPS ports overflow and RustDDS panics: the error comes first, naming
    /// the id.
    #[test]
    fn a_domain_id_above_232_is_an_error_not_a_panic() {
        let err = context(&DdsOptions {
            domain_id: MAX_DOMAIN_ID + 1,
            loopback_only: true,
        })
        .err()
        .expect("domain 233 refused");
        assert!(err.to_string().contains("domain id 233"), "{err}");
    }
}
