//! Every listed task's scripted expert solves 100 sampled static instances.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use dynamac_sim::{demonstrate, task, task_names};

fn expert_solves(name: &str, n: u64) {
    let t = task(name).unwrap();
    let failures: Vec<String> = (0..n)
        .filter_map(|seed| demonstrate(t.as_ref(), seed).err().map(|e| e.to_string()))
        .collect();
    assert!(
        failures.is_empty(),
        "{name}: {} of {n} failed, e.g. {:?}",
        failures.len(),
        &failures[..failures.len().min(5)]
    );
}

#[test]
fn handover_expert_succeeds_on_100_instances() {
    expert_solves("handover", 100);
}

#[test]
fn every_listed_task_is_covered() {
    for name in task_names() {
        assert!(task(name).is_ok(), "{name}");
    }
}

#[test]
fn place_cup_expert_succeeds_on_100_instances() {
    expert_solves("place_cup", 100);
}

#[test]
fn lift_tray_expert_succeeds_on_100_instances() {
    expert_solves("lift_tray", 100);
}

#[test]
fn open_microwave_expert_succeeds_on_100_instances() {
    expert_solves("open_microwave", 100);
}

#[test]
fn stack_wine_expert_succeeds_on_100_instances() {
    expert_solves("stack_wine", 100);
}

#[test]
fn wipe_desk_expert_succeeds_on_100_instances() {
    expert_solves("wipe_desk", 100);
}

#[test]
fn sweep_dust_expert_succeeds_on_100_instances() {
    expert_solves("sweep_dust", 100);
}

#[test]
fn store_bottle_expert_succeeds_on_100_instances() {
    expert_solves("store_bottle", 100);
}
