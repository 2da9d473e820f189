//! Frame time of the Review screen at lab scale: 10 demos × 2 arms × 8 frames × 2000 steps
//! per skill curve, laid out and tessellated by egui as the window would each frame (the GPU
//! upload is not included; on a software rasterizer it depends on the window size only).

use criterion::{Criterion, criterion_group, criterion_main};
use dynamac_annotator::review::{ArmReview, Boundary, DemoBoundaries, Review};
use dynamac_studio::{Studio, StudioOptions, Tab};
use dynamac_trainer::FrameKind;
use dynamac_trainer::decision::{Decision, Dropped, Linked, Selected};
use dynamac_trainer::report::{FrameReport, SkillReport};
use dynamac_trainer::segment::BoundaryCause;

const DEMOS: usize = 10;
const FRAMES: usize = 8;
const STEPS: usize = 2000;
const SKILLS: usize = 3;

fn review() -> Review {
    let arm = |name: &str| ArmReview {
        arm: name.into(),
        demos: (0..DEMOS)
            .map(|n| DemoBoundaries {
                episode: format!("{n:04}.mcap"),
                duration_s: 100.0,
                boundaries: vec![
                    Boundary {
                        t: 33.0,
                        cause: BoundaryCause::Gripper,
                    },
                    Boundary {
                        t: 66.0,
                        cause: BoundaryCause::Gripper,
                    },
                ],
                truth: vec![33.0, 66.0],
            })
            .collect(),
        skills: (0..SKILLS)
            .map(|k| SkillReport {
                index: k,
                n_steps: STEPS,
                spans: (0..DEMOS)
                    .map(|_| (k as f64 * 33.3, (k + 1) as f64 * 33.3))
                    .collect(),
                frames: (0..FRAMES)
                    .map(|f| FrameReport {
                        name: format!("frame{f}"),
                        kind: FrameKind::Object,
                        m_curve: (0..STEPS)
                            .map(|s| 1e-3 * (1.0 + ((s * (f + 1)) as f64 * 0.01).sin().abs()))
                            .collect(),
                        local_mean: vec![0.0; STEPS],
                        local_std: vec![0.0; STEPS],
                        evidence: None,
                        omega: 1.0 / (f + 1) as f64,
                        decision: match f {
                            0 => Decision::Linked(Linked::Analysis),
                            1 | 2 => Decision::Selected(Selected::ByOmega {
                                omega: 1.0 / (f + 1) as f64,
                                tau: 0.1,
                            }),
                            _ => Decision::Dropped(Dropped::BelowTau {
                                omega: 1.0 / (f + 1) as f64,
                                tau: 0.1,
                            }),
                        },
                        history: Vec::new(),
                        same_as: Vec::new(),
                        shared_by: 1,
                    })
                    .collect(),
                hand: Default::default(),
            })
            .collect(),
    };
    Review {
        task: "bench".into(),
        rate_hz: 20.0,
        tau_m: 0.01,
        tau_omega: 0.1,
        episodes: (0..DEMOS).map(|n| format!("{n:04}.mcap")).collect(),
        excluded: Vec::new(),
        arms: vec![arm("left"), arm("right")],
        scores: None,
        fit_ms: 0.0,
    }
}

fn bench(c: &mut Criterion) {
    let ctx = egui::Context::default();
    let mut studio = Studio::new(
        &ctx,
        StudioOptions {
            screen: Some(Tab::Review),
            ..Default::default()
        },
    );
    studio.review.review = Some(review());
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1400.0, 900.0),
        )),
        ..Default::default()
    };
    // Fonts and layout caches warm up over the first frames, as in the window.
    for _ in 0..3 {
        let _ = ctx.run_ui(input(), |ui| studio.frame(ui));
    }
    c.bench_function(
        "review frame (10 demos × 2 arms × 8 frames × 2000 steps)",
        |b| {
            b.iter(|| {
                let out = ctx.run_ui(input(), |ui| studio.frame(ui));
                let prims = ctx.tessellate(out.shapes, out.pixels_per_point);
                std::hint::black_box(prims.len())
            })
        },
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
