//! The deploy controller (policy at the model's rate behind the safety layer, 100 Hz) driving
//! DynaBench episodes in simulated time, without ROS: what `dynamac deploy` does against
//! `dynamac sim-robot --closed-loop`, minus the network. It must solve what DynaBench's own
//! loop solves, so a closed-loop failure over ROS points at timing, not at the controller.

#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;

use dynamac_core::Control;
use dynamac_safety::{GateCommand, SafetyConfig};
use dynamac_sim::{ArmCommand, Condition, DT, SteppedEpisode, geometry::episode_seed};
use dynamac_trainer::{Model, Observation, Policy, PolicyOptions};
use dynamac_workflows::agent::PolicyAgent;
use dynamac_workflows::deploy::Controller;
use dynamac_workflows::deploy::controller::{ee_input, frame_input};
use dynamac_workflows::{dataset, sim_data, training};

fn handover_model() -> Model {
    let task = dynamac_sim::task("handover").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("dataset");
    sim_data::simulate_dataset(&ds, task.as_ref(), 5, 0, &Default::default()).unwrap();
    let loaded = dataset::open(&ds).unwrap();
    training::train(&loaded, &training::TrainOptions::default(), Control::none())
        .unwrap()
        .0
}

fn sim_safety() -> SafetyConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/safety/sim-robot.toml");
    let mut c = SafetyConfig::load(&path).unwrap();
    c.watchdog.follow_jumps = true;
    c
}

/// One episode under the controller; its setpoints reach the sim one physics step after the
/// observation they answer (the network's delay) and are streamed, one per physics step, as
/// the closed-loop sim robot applies them.
fn controlled(
    ctl: &mut Controller,
    condition: Condition,
    seed: u64,
    t0: f64,
    last: &mut Observation,
) -> (bool, usize) {
    let mut ep =
        SteppedEpisode::new(dynamac_sim::task("handover").unwrap(), condition, seed).unwrap();
    let mut pending: BTreeMap<String, ArmCommand> = BTreeMap::new();
    let mut k = 0usize;
    loop {
        let now = t0 + k as f64 * DT;
        let o = ep.observe();
        for (arm, p) in &o.ee {
            ctl.feed_pose(&ee_input(arm), p, now);
        }
        for (f, p) in &o.frames {
            ctl.feed_pose(&frame_input(f), p, now);
        }
        if !pending.is_empty() {
            ep.stream(&pending);
        }
        let tick = ctl.tick(
            now,
            DT,
            &Observation {
                ee: o.ee.clone(),
                frames: o.frames.clone(),
            },
        );
        pending = tick
            .output
            .arms
            .iter()
            .map(|(a, out)| {
                (
                    a.clone(),
                    ArmCommand {
                        target: out.setpoint,
                        gripper: out.gripper,
                    },
                )
            })
            .collect();
        if let Some(r) = ep.step() {
            let (success, steps) = (r.success, r.steps);
            let o = ep.observe();
            *last = Observation {
                ee: o.ee,
                frames: o.frames,
            };
            return (success, steps);
        }
        k += 1;
    }
}

#[test]
fn the_deploy_controller_solves_what_dynabench_solves() {
    let model = handover_model();
    for condition in [Condition::Static, Condition::Teleport] {
        let mut ok = 0;
        let mut bench_ok = 0;
        // Simulated seconds of the episodes both solved, deployed and in DynaBench.
        let (mut deployed_steps, mut bench_steps) = (0usize, 0usize);
        // One controller for every episode, reset between scenes as the node does.
        let mut ctl = Controller::new(&model, PolicyOptions::default(), sim_safety()).unwrap();
        ctl.gate(GateCommand::Start, "test").unwrap();
        let mut t0 = 0.0;
        let mut last = Observation::default();
        for i in 0..10u64 {
            let seed = episode_seed(0, i);
            if i > 0 {
                // The last poses of the old scene arrive in the same period as the reset
                // (the node drains both at once): they must not restart the policy.
                t0 += DT;
                let old = std::mem::take(&mut last);
                for (arm, p) in &old.ee {
                    ctl.feed_pose(&ee_input(arm), p, t0);
                }
                for (f, p) in &old.frames {
                    ctl.feed_pose(&frame_input(f), p, t0);
                }
                ctl.scene_reset(t0);
                let _ = ctl.tick(t0, DT, &old);
                assert!(ctl.awaiting_scene(t0), "restarted on the old scene's poses");
                t0 += 0.2;
            }
            let (s, steps) = controlled(&mut ctl, condition, seed, t0, &mut last);
            t0 += steps as f64 * DT + DT;
            let mut agent =
                PolicyAgent::new(Policy::new(&model, PolicyOptions::default()).unwrap());
            let t = dynamac_sim::task("handover").unwrap();
            let b = dynamac_sim::run_episode(t.as_ref(), condition, seed, &mut agent);
            eprintln!(
                "{condition:?} {i}: controller {s} in {steps} steps, DynaBench {} in {} steps",
                b.success, b.steps
            );
            ok += usize::from(s);
            bench_ok += usize::from(b.success);
            if s && b.success {
                deployed_steps += steps;
                bench_steps += b.steps;
            }
        }
        let slower = deployed_steps as f64 / bench_steps as f64;
        eprintln!(
            "{condition:?}: controller {ok}/10, DynaBench {bench_ok}/10, {slower:.3}× DynaBench's time"
        );
        assert!(
            ok >= bench_ok,
            "{condition:?}: the controller solved {ok}/10, DynaBench {bench_ok}/10"
        );
        // The safety layer within its limits and the setpoint stream add no lag the policy
        // did not meet in evaluation (braking toward each 20 Hz target made it 1.2×, and two
        // arms following each other then oscillated until a grasp timed out).
        assert!(
            slower < 1.05,
            "{condition:?}: the deployed loop took {slower:.3}× DynaBench's time"
        );
    }
}

/// A simulator's reset moves the arms (a person may too): until the policy restarts on the
/// new scene, each arm is held where the new scene has it, not pulled back to the old
/// scene's setpoint. The physics twin's arms tripped their torque reflex on exactly that.
#[test]
fn after_a_scene_reset_the_arms_are_held_where_the_new_scene_has_them() {
    let model = handover_model();
    let mut ctl = Controller::new(&model, PolicyOptions::default(), sim_safety()).unwrap();
    ctl.gate(GateCommand::Start, "test").unwrap();
    let mut last = Observation::default();
    let (_, steps) = controlled(
        &mut ctl,
        Condition::Static,
        episode_seed(0, 0),
        0.0,
        &mut last,
    );
    let mut t = steps as f64 * DT + DT;
    ctl.scene_reset(t);
    // The new scene: every arm 30 cm away from where the old one ended; no object yet.
    let mut moved = last.clone();
    for p in moved.ee.values_mut() {
        p.translation.vector.z += 0.3;
    }
    for _ in 0..3 {
        t += DT;
        for (arm, p) in &moved.ee {
            ctl.feed_pose(&ee_input(arm), p, t);
        }
        let tick = ctl.tick(t, DT, &moved);
        assert!(
            ctl.awaiting_scene(t),
            "the cube of the new scene has not been seen"
        );
        for (arm, out) in &tick.output.arms {
            let d = (out.setpoint.translation.vector - moved.ee[arm].translation.vector).norm();
            assert!(d < 1e-9, "{arm} held {d} m from where the new scene put it");
        }
    }
}
