//! Reusing streams across trainings gives exactly what training afresh gives, whatever
//! changed in between (thresholds, overrides).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use dynamac_core::Control;
use dynamac_trainer::stream::MiDiGaP;
use dynamac_trainer::{FitCache, Overrides, TrainConfig, train, train_cached};

#[test]
fn cached_trainings_equal_fresh_ones() {
    let ds = dataset("handover", 5, 5, |r| handover(r, 0.003));
    let cache = FitCache::new();
    for tau_omega in [0.1, 0.3, 0.1] {
        for tau_m in [0.01, 0.03] {
            let mut cfg = TrainConfig {
                tau_omega,
                jaw_symmetry: 2,
                ..TrainConfig::default()
            };
            cfg.links.tau_m = tau_m;
            let (fresh, mut fresh_report) = train(&ds, &cfg, &Overrides::default()).unwrap();
            let (cached, mut cached_report) = train_cached(
                &MiDiGaP::from(&cfg),
                &ds,
                &cfg,
                &Overrides::default(),
                Control::none(),
                &cache,
            )
            .unwrap();
            assert_eq!(fresh, cached, "τ_ω {tau_omega}, τ_M {tau_m}");
            fresh_report.fit_ms = 0.0;
            cached_report.fit_ms = 0.0;
            assert_eq!(fresh_report, cached_report);
        }
    }
    assert!(!cache.is_empty());
}
