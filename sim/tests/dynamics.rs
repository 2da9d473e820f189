//! DynaBench dynamics: objects stay in the workspace, held objects are never moved by the
//! environment, and the moves actually happen.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use dynamac_sim::dynamics::Dynamics;
use dynamac_sim::tasks::Task;
use dynamac_sim::{Agent, CONTROL_EVERY, Condition, ExpertAgent, NullAgent, task, task_names};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Runs one episode step by step, calling `check(world_before, world_after_dynamics)` at
/// every physics step.
fn run(
    t: &dyn Task,
    condition: Condition,
    seed: u64,
    agent: &mut dyn Agent,
    mut check: impl FnMut(&dynamac_sim::World, &dynamac_sim::World),
) -> dynamac_sim::World {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let config = t.sample_config(&mut rng).unwrap();
    let mut world = t.build_world(&config).unwrap();
    let mut dynamics = Dynamics::realise(t, &t.dynamics(condition), &mut rng).unwrap();
    agent.reset(&world.observe());
    let steps = (t.time_limit() / dynamac_sim::DT) as usize;
    for step in 0..steps {
        if step % CONTROL_EVERY == 0 {
            let cmd = agent.act(&world.observe());
            world.command(&cmd);
        }
        let before = world.clone();
        dynamics.apply(&mut world);
        check(&before, &world);
        world.step();
    }
    world
}

#[test]
fn smooth_and_teleport_keep_objects_in_the_workspace_and_move_them() {
    for name in task_names() {
        let t = task(name).unwrap();
        let ws = t.object_workspace();
        for condition in [Condition::Smooth, Condition::Teleport] {
            let mut moved = 0;
            for seed in 0..20 {
                let mut start = None;
                let end = run(
                    t.as_ref(),
                    condition,
                    seed,
                    &mut NullAgent::new(),
                    |_, w| {
                        start.get_or_insert_with(|| w.frames());
                        for o in w.objects.values() {
                            let p = o.pose.translation.vector;
                            assert!(
                                ws.contains(&p, 1e-9),
                                "{name} {condition}: {} left the workspace at {p:?}",
                                o.name
                            );
                        }
                    },
                );
                let start = start.unwrap();
                let end = end.frames();
                if start
                    .iter()
                    .any(|(k, p)| (p.translation.vector - end[k].translation.vector).norm() > 0.01)
                {
                    moved += 1;
                }
            }
            assert_eq!(
                moved, 20,
                "{name} {condition}: objects must move in every episode"
            );
        }
    }
}

#[test]
fn grasped_objects_are_never_moved_by_the_environment() {
    for name in task_names() {
        let t = task(name).unwrap();
        for condition in [Condition::Smooth, Condition::Teleport] {
            let mut held_steps = 0;
            for seed in 0..10 {
                let mut agent = ExpertAgent::new(name, seed).unwrap();
                run(t.as_ref(), condition, seed, &mut agent, |before, after| {
                    for o in before.objects.values() {
                        if !o.holders.is_empty() || o.support.is_some() {
                            held_steps += 1;
                            assert_eq!(
                                o.pose, after.objects[&o.name].pose,
                                "{name} {condition}: held {} moved",
                                o.name
                            );
                        }
                    }
                });
            }
            assert!(
                held_steps > 0,
                "{name} {condition}: the expert never held anything"
            );
        }
    }
}

#[test]
fn perturb_arm_offsets_the_arm_for_a_window_only() {
    for name in task_names() {
        let t = task(name).unwrap();
        if !Condition::for_task(t.as_ref()).contains(&Condition::PerturbArm) {
            continue;
        }
        let mut agent = ExpertAgent::new(name, 1).unwrap();
        let mut perturbed = 0;
        let end = run(t.as_ref(), Condition::PerturbArm, 3, &mut agent, |_, w| {
            if w.arms.values().any(|a| a.offset.norm() > 0.0) {
                let n = w
                    .arms
                    .values()
                    .find(|a| a.offset.norm() > 0.0)
                    .unwrap()
                    .offset
                    .norm();
                assert!((0.05..=0.08).contains(&n), "{name}: offset {n}");
                perturbed += 1;
            }
        });
        assert!(perturbed > 50, "{name}: perturbed for {perturbed} steps");
        assert!(
            end.arms.values().all(|a| a.offset.norm() == 0.0),
            "{name}: perturbation released"
        );
    }
}
