//! One period of the deploy controller (`workflows::deploy::Controller::tick`): the safety
//! layer alone, as in 19 of 20 periods of a 1 kHz loop over a 20 Hz model, and with the policy
//! step of both arms, as in the 20th. The 1 kHz loop's budget is 1 ms; the policy's is 50 µs
//! at p99 (docs/perf.md, "Deploy loop").

use criterion::{Criterion, criterion_group, criterion_main};
use dynamac_core::Control;
use dynamac_safety::{GateCommand, SafetyConfig};
use dynamac_sim::{Condition, SteppedEpisode};
use dynamac_trainer::{Observation, PolicyOptions};
use dynamac_workflows::deploy::Controller;
use dynamac_workflows::deploy::controller::{ee_input, frame_input};
use dynamac_workflows::{dataset, sim_data, training};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tmp");
    let task = dynamac_sim::task("handover").expect("task");
    let ds = dir.path().join("dataset");
    sim_data::simulate_dataset(&ds, task.as_ref(), 5, 0, &Default::default()).expect("demos");
    let loaded = dataset::open(&ds).expect("open");
    let (model, _) = training::train(&loaded, &training::TrainOptions::default(), Control::none())
        .expect("train");
    let o = SteppedEpisode::new(task, Condition::Static, 1)
        .expect("scene")
        .observe();
    let obs = Observation {
        ee: o.ee.clone(),
        frames: o.frames.clone(),
    };
    let fresh = |ctl: &mut Controller, now: f64| {
        for (arm, p) in &obs.ee {
            ctl.feed_pose(&ee_input(arm), p, now);
        }
        for (f, p) in &obs.frames {
            ctl.feed_pose(&frame_input(f), p, now);
        }
    };
    let make = || {
        let mut ctl = Controller::new(&model, PolicyOptions::default(), SafetyConfig::default())
            .expect("controller");
        ctl.gate(GateCommand::Start, "bench").expect("start");
        ctl
    };

    let mut ctl = make();
    let mut now = 0.0;
    c.bench_function("deploy tick, safety layer only (2 arms)", |b| {
        b.iter(|| {
            now += 1e-6;
            fresh(&mut ctl, now);
            // A period far shorter than the model's: the policy is not due.
            std::hint::black_box(ctl.tick(now, 1e-6, &obs))
        })
    });

    let mut ctl = make();
    let mut now = 0.0;
    let mut steps = 0usize;
    c.bench_function("deploy tick with the policy step of both arms", |b| {
        b.iter(|| {
            now += 0.05;
            steps += 1;
            // Restart before the policy runs out of skills, so every step is a real one.
            if steps.is_multiple_of(100) {
                ctl.scene_reset(now - 0.025);
            }
            fresh(&mut ctl, now);
            std::hint::black_box(ctl.tick(now, 0.05, &obs))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
