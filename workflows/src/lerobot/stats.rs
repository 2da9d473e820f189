//! The statistics LeRobot keeps per feature (`meta/stats.json`, and per episode in
//! `meta/episodes/`), computed as lerobot 0.4's `compute_stats` does, so a policy trained on
//! an export normalises exactly as on a dataset LeRobot wrote itself: per dimension min, max,
//! mean, std (population), count, and the quantiles q01–q99 read off a 5000-bin histogram
//! between min and max; across episodes count-weighted means, pooled variances and
//! count-weighted quantiles.

use serde_json::{Value, json};

/// The quantiles LeRobot keeps, with their keys.
pub const QUANTILES: [(f64, &str); 5] = [
    (0.01, "q01"),
    (0.10, "q10"),
    (0.50, "q50"),
    (0.90, "q90"),
    (0.99, "q99"),
];

/// LeRobot's histogram resolution for quantiles.
const BINS: usize = 5000;

/// The statistics of one feature, per dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureStats {
    /// Minimum per dimension.
    pub min: Vec<f64>,
    /// Maximum per dimension.
    pub max: Vec<f64>,
    /// Mean per dimension.
    pub mean: Vec<f64>,
    /// Population standard deviation per dimension.
    pub std: Vec<f64>,
    /// Samples counted (frames; for a camera, the frames sampled).
    pub count: u64,
    /// Per quantile of [`QUANTILES`], per dimension.
    pub quantiles: Vec<Vec<f64>>,
}

/// How a feature's statistics are written: integers keep integer min and max; a camera's
/// are per channel, nested `(3, 1, 1)`, as LeRobot shapes image statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatsShape {
    /// A float vector.
    Float,
    /// An integer scalar (`frame_index`, `index`, …).
    Int,
    /// A camera, per channel.
    Image,
}

impl FeatureStats {
    /// Statistics of `rows` samples of `dim` values each (`values` row-major), counted as
    /// `count` samples.
    pub fn of(values: &[f64], dim: usize, count: u64) -> FeatureStats {
        let rows = values.len().checked_div(dim).unwrap_or(0);
        let column = |j: usize| values.iter().skip(j).step_by(dim.max(1)).copied();
        let mut s = FeatureStats {
            min: vec![0.0; dim],
            max: vec![0.0; dim],
            mean: vec![0.0; dim],
            std: vec![0.0; dim],
            count,
            quantiles: vec![vec![0.0; dim]; QUANTILES.len()],
        };
        for j in 0..dim {
            let (lo, hi) = column(j).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            let n = rows as f64;
            let mean = column(j).sum::<f64>() / n;
            s.min[j] = lo;
            s.max[j] = hi;
            s.mean[j] = mean;
            if rows < 2 {
                // LeRobot's `_compute_basic_stats`: numpy's std, quantiles at the mean.
                s.std[j] = (column(j).map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
                for q in &mut s.quantiles {
                    q[j] = mean;
                }
                continue;
            }
            let mean_sq = column(j).map(|v| v * v).sum::<f64>() / n;
            s.std[j] = (mean_sq - mean * mean).max(0.0).sqrt();
            let hist = Histogram::of(column(j), lo, hi);
            for (k, (q, _)) in QUANTILES.iter().enumerate() {
                s.quantiles[k][j] = hist.quantile(q * n);
            }
        }
        s
    }

    /// The statistics of episodes together, as LeRobot's `aggregate_feature_stats`.
    pub fn aggregate(parts: &[FeatureStats]) -> Option<FeatureStats> {
        let first = parts.first()?;
        let dim = first.mean.len();
        let total: u64 = parts.iter().map(|p| p.count).sum();
        let n = total as f64;
        let mut s = FeatureStats {
            min: vec![f64::INFINITY; dim],
            max: vec![f64::NEG_INFINITY; dim],
            mean: vec![0.0; dim],
            std: vec![0.0; dim],
            count: total,
            quantiles: vec![vec![0.0; dim]; QUANTILES.len()],
        };
        for j in 0..dim {
            for p in parts {
                s.min[j] = s.min[j].min(p.min[j]);
                s.max[j] = s.max[j].max(p.max[j]);
            }
            let mean = parts
                .iter()
                .map(|p| p.mean[j] * p.count as f64)
                .sum::<f64>()
                / n;
            let var = parts
                .iter()
                .map(|p| (p.std[j].powi(2) + (p.mean[j] - mean).powi(2)) * p.count as f64)
                .sum::<f64>()
                / n;
            s.mean[j] = mean;
            s.std[j] = var.sqrt();
            for k in 0..QUANTILES.len() {
                s.quantiles[k][j] = parts
                    .iter()
                    .map(|p| p.quantiles[k][j] * p.count as f64)
                    .sum::<f64>()
                    / n;
            }
        }
        Some(s)
    }

    /// The statistics as LeRobot's JSON: `{min, max, mean, std, count, q01, …}`.
    pub fn to_json(&self, shape: StatsShape) -> Value {
        let values = |v: &[f64], int: bool| -> Value {
            match shape {
                StatsShape::Image => Value::Array(v.iter().map(|x| json!([[x]])).collect()),
                StatsShape::Int if int => {
                    Value::Array(v.iter().map(|x| json!(*x as i64)).collect())
                }
                _ => json!(v),
            }
        };
        let mut m = serde_json::Map::new();
        m.insert("min".into(), values(&self.min, true));
        m.insert("max".into(), values(&self.max, true));
        m.insert("mean".into(), values(&self.mean, false));
        m.insert("std".into(), values(&self.std, false));
        m.insert("count".into(), json!([self.count]));
        for (k, (_, key)) in QUANTILES.iter().enumerate() {
            m.insert((*key).into(), values(&self.quantiles[k], false));
        }
        Value::Object(m)
    }
}

/// A histogram of `BINS` equal bins over `[lo - 1e-10, hi + 1e-10]`, as numpy's
/// `histogram` with LeRobot's edges (the last bin closed).
struct Histogram {
    counts: Vec<f64>,
    lo: f64,
    width: f64,
}

impl Histogram {
    fn of(values: impl Iterator<Item = f64>, lo: f64, hi: f64) -> Histogram {
        let (lo, hi) = (lo - 1e-10, hi + 1e-10);
        let width = (hi - lo) / BINS as f64;
        let mut counts = vec![0.0; BINS];
        for v in values {
            let b = (((v - lo) / width) as usize).min(BINS - 1);
            counts[b] += 1.0;
        }
        Histogram { counts, lo, width }
    }

    fn edge(&self, i: usize) -> f64 {
        self.lo + i as f64 * self.width
    }

    /// LeRobot's `_compute_single_quantile`: the first bin whose cumulative count reaches
    /// `target`, linear within it.
    fn quantile(&self, target: f64) -> f64 {
        let mut before = 0.0;
        for (i, c) in self.counts.iter().enumerate() {
            let after = before + c;
            if after >= target {
                if i == 0 {
                    return self.edge(0);
                }
                if *c == 0.0 {
                    return self.edge(i);
                }
                return self.edge(i) + (target - before) / c * self.width;
            }
            before = after;
        }
        self.edge(BINS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_a_ramp_match_lerobots_numbers() {
        // lerobot 0.4.4's compute_episode_stats on [0, 1, 2, 3, 4] (float64).
        let s = FeatureStats::of(&[0.0, 1.0, 2.0, 3.0, 4.0], 1, 5);
        assert_eq!((s.min[0], s.max[0], s.mean[0]), (0.0, 4.0, 2.0));
        assert!((s.std[0] - 2f64.sqrt()).abs() < 1e-12);
        // q01 falls in the first bin: its lower edge.
        assert!((s.quantiles[0][0] + 1e-10).abs() < 1e-15);
        // q50: target 2.5 samples; the bin holding 2.0 has the third, linear inside it.
        let w = (4.0 + 2e-10) / 5000.0;
        let bin: f64 = ((2.0f64 + 1e-10) / w).floor();
        let expect = -1e-10 + bin * w + 0.5 * w;
        assert!(
            (s.quantiles[2][0] - expect).abs() < 1e-12,
            "{}",
            s.quantiles[2][0]
        );
    }

    #[test]
    fn aggregating_episodes_pools_their_variances() {
        let a = FeatureStats::of(&[0.0, 2.0], 1, 2);
        let b = FeatureStats::of(&[4.0, 6.0, 8.0], 1, 3);
        let all = FeatureStats::aggregate(&[a, b]).expect("two parts");
        let direct = FeatureStats::of(&[0.0, 2.0, 4.0, 6.0, 8.0], 1, 5);
        assert_eq!(all.count, 5);
        assert!((all.mean[0] - direct.mean[0]).abs() < 1e-12);
        assert!((all.std[0] - direct.std[0]).abs() < 1e-12);
        assert_eq!((all.min[0], all.max[0]), (0.0, 8.0));
    }

    #[test]
    fn a_single_sample_has_its_value_for_every_quantile() {
        let s = FeatureStats::of(&[3.0, -1.0], 2, 1);
        assert_eq!(s.quantiles[4], vec![3.0, -1.0]);
        assert_eq!(s.std, vec![0.0, 0.0]);
    }

    #[test]
    fn image_stats_nest_per_channel_and_integers_stay_integers() {
        let s = FeatureStats::of(&[1.0, 2.0], 1, 2);
        let j = s.to_json(StatsShape::Int);
        assert_eq!(j["min"], json!([1]));
        assert_eq!(j["count"], json!([2]));
        let s = FeatureStats::of(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], 3, 2);
        let j = s.to_json(StatsShape::Image);
        assert_eq!(j["max"], json!([[[0.4]], [[0.5]], [[0.6]]]));
    }
}
