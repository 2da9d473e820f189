//! Loop timing of a fixed-rate control loop: how late each period woke (jitter), how long
//! the policy took, and how many deadlines were missed, as percentiles over a window.

use std::time::Duration;

/// A window of timing samples, microseconds.
#[derive(Debug, Clone, Default)]
pub struct LoopTiming {
    jitter_us: Vec<f64>,
    policy_us: Vec<f64>,
    /// Periods whose work ended after the next deadline.
    pub missed: u64,
    /// Of those, the ones where the policy step alone took longer than the period.
    pub missed_by_policy: u64,
    /// Periods run.
    pub periods: u64,
}

/// Percentiles of one quantity, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
    /// Samples.
    pub n: usize,
}

/// A summary of a [`LoopTiming`] window.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct TimingSummary {
    /// Wake-up lateness past each deadline.
    pub jitter_us: Percentiles,
    /// Policy step duration.
    pub policy_us: Percentiles,
    /// Deadlines missed.
    pub missed: u64,
    /// Deadlines missed because the policy step alone overran the period.
    pub missed_by_policy: u64,
    /// Periods run.
    pub periods: u64,
}

impl LoopTiming {
    /// Records one period: how late it woke, how long its policy step took (if it
    /// stepped), and whether its work ended after the next deadline.
    pub fn record(
        &mut self,
        late: Duration,
        policy: Option<Duration>,
        period: Duration,
        missed: bool,
    ) {
        self.periods += 1;
        self.jitter_us.push(late.as_secs_f64() * 1e6);
        if let Some(p) = policy {
            self.policy_us.push(p.as_secs_f64() * 1e6);
            if missed && p >= period {
                self.missed_by_policy += 1;
            }
        }
        if missed {
            self.missed += 1;
        }
    }

    /// Percentiles of the window so far.
    pub fn summary(&self) -> TimingSummary {
        TimingSummary {
            jitter_us: percentiles(&self.jitter_us),
            policy_us: percentiles(&self.policy_us),
            missed: self.missed,
            missed_by_policy: self.missed_by_policy,
            periods: self.periods,
        }
    }

    /// Starts a new window (counts included).
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// Nearest-rank percentiles (p50, p99, max) of `v`; zeros for no samples.
pub fn percentiles(v: &[f64]) -> Percentiles {
    if v.is_empty() {
        return Percentiles::default();
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = |q: f64| {
        let i = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
        s[i]
    };
    Percentiles {
        p50: rank(0.50),
        p99: rank(0.99),
        max: s[s.len() - 1],
        n: s.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let p = percentiles(&v);
        assert_eq!((p.p50, p.p99, p.max, p.n), (50.0, 99.0, 100.0, 100));
        assert_eq!(percentiles(&[]).n, 0);
        assert_eq!(percentiles(&[7.0]).p99, 7.0);
    }

    #[test]
    fn misses_are_attributed_to_the_policy_only_when_it_overran() {
        let period = Duration::from_millis(1);
        let mut t = LoopTiming::default();
        t.record(
            Duration::from_micros(10),
            Some(Duration::from_micros(20)),
            period,
            false,
        );
        t.record(
            Duration::from_micros(900),
            Some(Duration::from_micros(20)),
            period,
            true,
        );
        t.record(
            Duration::from_micros(5),
            Some(Duration::from_micros(1500)),
            period,
            true,
        );
        let s = t.summary();
        assert_eq!((s.periods, s.missed, s.missed_by_policy), (3, 2, 1));
        assert_eq!(s.jitter_us.max, 900.0);
        assert_eq!(s.policy_us.n, 3);
    }
}
