//! `--gripper actions`: a Franka Hand driven through franka_gripper's own actions
//! (`/{arm}/franka_gripper/move` and `grasp`, `franka_msgs/action/Move` and `Grasp`) with
//! ros2-client's action client, so a real FR3's gripper works without a bridge.
//!
//! Each change of an arm's commanded opening becomes one goal: a closing command a `Grasp`
//! (width, epsilon, speed and force from the safety file's `[grasp]`), an opening one a
//! `Move` to that opening. Nothing blocks the control loop: [`GripperActions::poll`] is
//! called every period and takes what arrived. A grasp that fails (franka_gripper aborts a
//! goal whose width ends outside `[width - epsilon.inner, width + epsilon.outer]`) shows in
//! the status and the policy goes on, as a person at the robot would see it.
//!
//! The request/reply wire format is rmw_cyclonedds_cpp's (a 16-byte `{guid, seq}` header
//! before each message), which ros2-client calls [`ServiceMapping::Cyclone`]; the twin's
//! server (twin/dynamac_twin/ros/actions.py) and franka_ros2 on rmw_cyclonedds speak it.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use dynamac_recorder::live::ros2_client;
use dynamac_recorder::live::{DdsOptions, dds};
use dynamac_safety::GraspConfig;
use ros2_client::action::ActionClientQosPolicies;
use ros2_client::action_msgs::GoalStatusEnum;
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{
    ActionClient, ActionTypeName, Context, Message, Name, Node, RmwRequestId, ServiceMapping,
};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// `franka_msgs/action/Move` goal (`float64 width`, `float64 speed`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MoveGoal {
    /// Opening to move to, m.
    pub width: f64,
    /// m/s.
    pub speed: f64,
}
impl Message for MoveGoal {}

/// `franka_msgs/msg/GraspEpsilon`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspEpsilon {
    /// How much smaller than `width` the grasp may end, m.
    pub inner: f64,
    /// How much larger, m.
    pub outer: f64,
}

/// `franka_msgs/action/Grasp` goal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspGoal {
    /// Expected width of the grasped object, m.
    pub width: f64,
    /// Tolerances around it.
    pub epsilon: GraspEpsilon,
    /// m/s.
    pub speed: f64,
    /// Grasping force, N.
    pub force: f64,
}
impl Message for GraspGoal {}

/// The result both actions share (`bool success`, `string error`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripperResult {
    /// Whether the command did what it was asked.
    pub success: bool,
    /// libfranka's message when it did not.
    pub error: String,
}
impl Message for GripperResult {}

/// The feedback both actions share (`float64 current_width`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripperFeedback {
    /// Opening now, m.
    pub current_width: f64,
}
impl Message for GripperFeedback {}

/// RIHS01 type hashes of the goals (rosidl's, for Jazzy's franka_msgs v3.4; the twin's
/// msgs.py checks the same values against rosbags' implementation).
pub const MOVE_GOAL_HASH: &str =
    "RIHS01_16b42fe0e773dfad5429e6e58affa1614d4dbb1fa3af99da69311a3ad5557b94";
/// See [`MOVE_GOAL_HASH`].
pub const GRASP_GOAL_HASH: &str =
    "RIHS01_428f419ee476685cacb4eb11299e26f3a2ffa1229aa9d7e4489eb4706d070e71";

/// What one arm's gripper is doing, for the status.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct GripperState {
    /// Arm name.
    pub arm: String,
    /// One line: `grasp sent`, `grasp ok`, `grasp FAILED: …`, `move ok`, `no server`.
    pub state: String,
    /// Grasps that failed since the node started.
    pub failed_grasps: u64,
}

enum Phase {
    Accepting(RmwRequestId),
    Running(RmwRequestId),
}

struct Pending {
    kind: &'static str,
    goal: ros2_client::action::GoalId,
    phase: Phase,
    since: Instant,
}

struct Arm {
    mv: ActionClient<MoveGoal, GripperResult, GripperFeedback>,
    grasp: ActionClient<GraspGoal, GripperResult, GripperFeedback>,
    last: Option<f64>,
    pending: Option<Pending>,
    state: GripperState,
}

/// The grippers of a set of arms over franka_gripper's actions.
pub struct GripperActions {
    // Field order: the clients before the node before the context.
    arms: BTreeMap<String, Arm>,
    config: GraspConfig,
    _node: Node,
    _ctx: Context,
}

impl std::fmt::Debug for GripperActions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GripperActions")
            .field("arms", &self.arms.keys().collect::<Vec<_>>())
            .finish_non_exhaustive()
    }
}

/// A goal without an answer after this long is reported (`no answer`) and forgotten.
const GOAL_TIMEOUT: Duration = Duration::from_secs(10);

fn qos() -> ActionClientQosPolicies {
    // rmw_qos_profile_services_default, rmw_qos_profile_default and
    // rcl_action_qos_profile_status_default, as franka_gripper's server has them.
    let service = QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    ActionClientQosPolicies {
        goal_service: service.clone(),
        result_service: service.clone(),
        cancel_service: service.clone(),
        feedback_subscription: service,
        status_subscription: QosProfile::subscription_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 }),
    }
}

impl GripperActions {
    /// The clients when `wanted` (`--gripper actions`), else `None`: the gripper is then
    /// commanded on its topic.
    pub fn when(
        wanted: bool,
        dds_opts: &DdsOptions,
        arms: &[String],
        config: GraspConfig,
    ) -> Result<Option<Self>> {
        wanted
            .then(|| Self::new(dds_opts, arms, config))
            .transpose()
    }

    /// Action clients for each arm's `/{arm}/franka_gripper/move` and `grasp` (the
    /// namespace `{arm}` as in the presets: `franka-single`'s arm `arm` has none).
    pub fn new(dds_opts: &DdsOptions, arms: &[String], config: GraspConfig) -> Result<Self> {
        let ctx = dds::context(dds_opts)?;
        let mut node = dds::node(&ctx, "dynamac_gripper")?;
        let mut out = BTreeMap::new();
        let bad = |what: String| Error::Invalid {
            field: "gripper",
            problem: what,
        };
        for arm in arms {
            let ns = if arm == "arm" {
                String::new()
            } else {
                format!("/{arm}")
            };
            let name = |a: &str| {
                Name::parse(&format!("{ns}/franka_gripper/{a}"))
                    .map_err(|e| bad(format!("action name of arm {arm}: {e}")))
            };
            let mv = node
                .create_action_client(
                    ServiceMapping::Cyclone,
                    &name("move")?,
                    &ActionTypeName::new("franka_msgs", "Move"),
                    qos(),
                )
                .map_err(|e| bad(format!("the move client of arm {arm}: {e}")))?;
            let grasp = node
                .create_action_client(
                    ServiceMapping::Cyclone,
                    &name("grasp")?,
                    &ActionTypeName::new("franka_msgs", "Grasp"),
                    qos(),
                )
                .map_err(|e| bad(format!("the grasp client of arm {arm}: {e}")))?;
            out.insert(
                arm.clone(),
                Arm {
                    mv,
                    grasp,
                    last: None,
                    pending: None,
                    state: GripperState {
                        arm: arm.clone(),
                        state: "idle".into(),
                        failed_grasps: 0,
                    },
                },
            );
        }
        Ok(Self {
            arms: out,
            config,
            _node: node,
            _ctx: ctx,
        })
    }

    /// The arm's commanded opening this period: a change starts a goal (closing: a grasp;
    /// opening: a move), a repeat does nothing.
    pub fn command(&mut self, arm: &str, opening: f64) {
        let Some(a) = self.arms.get_mut(arm) else {
            return;
        };
        if !opening.is_finite() || a.last.is_some_and(|l| (l - opening).abs() < 1e-4) {
            return;
        }
        let closing = match a.last {
            Some(l) => opening < l,
            None => opening <= self.config.width + self.config.epsilon_outer,
        };
        a.last = Some(opening);
        let c = &self.config;
        let sent = if closing {
            a.grasp
                .send_goal(GraspGoal {
                    width: c.width,
                    epsilon: GraspEpsilon {
                        inner: c.epsilon_inner,
                        outer: c.epsilon_outer,
                    },
                    speed: c.speed,
                    force: c.force,
                })
                .map(|r| ("grasp", r))
        } else {
            a.mv.send_goal(MoveGoal {
                width: opening,
                speed: c.speed,
            })
            .map(|r| ("move", r))
        };
        match sent {
            Ok((kind, (req, goal))) => {
                a.pending = Some(Pending {
                    kind,
                    goal,
                    phase: Phase::Accepting(req),
                    since: Instant::now(),
                });
                a.state.state = format!("{kind} sent");
            }
            Err(e) => a.state.state = format!("gripper goal not sent: {e:?}"),
        }
    }

    /// Takes the servers' answers (goal accepted, result) without waiting.
    pub fn poll(&mut self) {
        for a in self.arms.values_mut() {
            let Some(p) = a.pending.as_mut() else {
                continue;
            };
            let grasp = p.kind == "grasp";
            match p.phase {
                Phase::Accepting(req) => {
                    let r = if grasp {
                        a.grasp.receive_goal_response(req)
                    } else {
                        a.mv.receive_goal_response(req)
                    };
                    match r {
                        Ok(Some(resp)) if resp.accepted => {
                            let sent = if grasp {
                                a.grasp.request_result(p.goal)
                            } else {
                                a.mv.request_result(p.goal)
                            };
                            match sent {
                                Ok(rq) => p.phase = Phase::Running(rq),
                                Err(e) => {
                                    a.state.state =
                                        format!("{}: result not requested: {e:?}", p.kind);
                                    a.pending = None;
                                    continue;
                                }
                            }
                        }
                        Ok(Some(_)) => {
                            a.state.state = format!("{} rejected by the server", p.kind);
                            if grasp {
                                a.state.failed_grasps += 1;
                            }
                            a.pending = None;
                            continue;
                        }
                        Ok(None) => {}
                        Err(e) => tracing::debug!("gripper goal response: {e:?}"),
                    }
                }
                Phase::Running(rq) => {
                    let r = if grasp {
                        a.grasp.receive_result(rq)
                    } else {
                        a.mv.receive_result(rq)
                    };
                    match r {
                        Ok(Some((status, result))) => {
                            let ok = result.success && status == GoalStatusEnum::Succeeded;
                            a.state.state = if ok {
                                format!("{} ok", p.kind)
                            } else {
                                let why = if result.error.is_empty() {
                                    format!("{status:?}")
                                } else {
                                    result.error.clone()
                                };
                                format!("{} FAILED: {why}", p.kind)
                            };
                            if grasp && !ok {
                                a.state.failed_grasps += 1;
                                tracing::warn!(arm = %a.state.arm, "{}", a.state.state);
                            }
                            a.pending = None;
                            continue;
                        }
                        Ok(None) => {}
                        Err(e) => tracing::debug!("gripper result: {e:?}"),
                    }
                }
            }
            if p.since.elapsed() > GOAL_TIMEOUT {
                a.state.state = format!(
                    "{}: no answer in {} s (is franka_gripper running?)",
                    p.kind,
                    GOAL_TIMEOUT.as_secs()
                );
                a.pending = None;
            }
        }
    }

    /// Each arm's gripper state.
    pub fn states(&self) -> Vec<GripperState> {
        self.arms.values().map(|a| a.state.clone()).collect()
    }
}
