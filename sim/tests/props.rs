//! Properties over random inputs: interval statistics, time scaling, and that any sampled
//! configuration of any task is feasible and inside its workspace.

// Tests may unwrap: a panic with the value is the clearest failure report.
#![allow(clippy::unwrap_used)]

use dynamac_sim::geometry::min_jerk;
use dynamac_sim::{task, task_names, wilson_interval};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

proptest! {
    #[test]
    fn wilson_contains_the_rate(n in 1usize..500, k in 0usize..500) {
        let k = k.min(n);
        let (lo, hi) = wilson_interval(k, n);
        let p = k as f64 / n as f64;
        prop_assert!(0.0 <= lo && lo <= p + 1e-12 && p <= hi + 1e-12 && hi <= 1.0);
    }

    #[test]
    fn min_jerk_is_monotone_from_0_to_1(a in 0.0f64..1.0, b in 0.0f64..1.0) {
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        prop_assert!(min_jerk(a) <= min_jerk(b) + 1e-15);
        prop_assert_eq!(min_jerk(0.0), 0.0);
        prop_assert!((min_jerk(1.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn sampled_configurations_are_in_the_workspace(seed in any::<u64>()) {
        for name in task_names() {
            let t = task(name).unwrap();
            let c = t.sample_config(&mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
            let ws = t.object_workspace();
            for (obj, p) in &c {
                prop_assert!(ws.contains(&p.translation.vector, 1e-12), "{} {} {:?}", name, obj, p.translation.vector);
            }
            prop_assert!(t.build_world(&c).is_ok());
        }
    }
}
