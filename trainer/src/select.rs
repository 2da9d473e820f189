//! Task-parameter selection by relative precision (TAPAS; paper eq. 6):
//! `ω(f) = max_t det(Σ_t^f)⁻¹ / Σ_c det(Σ_t^c)⁻¹`, keep `ω > τ_ω`.
//!
//! Computed in the log domain: determinants of 6×6 covariances with mm-level stds are ~1e-30,
//! and their inverses overflow nothing only as long as nobody exponentiates them directly.

/// ω for each candidate, from `ln det Σ_t` curves (`log_dets[candidate][step]`, equal lengths).
pub fn omega(log_dets: &[Vec<f64>]) -> Vec<f64> {
    let c = log_dets.len();
    let mut out = vec![0.0f64; c];
    let n = log_dets.first().map_or(0, Vec::len);
    let mut w = vec![0.0f64; c];
    for t in 0..n {
        // det⁻¹ = exp(−ln det); normalise with the largest term for stability.
        let m = log_dets
            .iter()
            .map(|l| -l[t])
            .fold(f64::NEG_INFINITY, f64::max);
        let mut sum = 0.0;
        for (wi, l) in w.iter_mut().zip(log_dets) {
            *wi = (-l[t] - m).exp();
            sum += *wi;
        }
        for (o, wi) in out.iter_mut().zip(&w) {
            *o = o.max(wi / sum);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_precisions_share_and_a_dominant_frame_wins() {
        let w = omega(&[vec![-10.0, -10.0], vec![-10.0, -10.0]]);
        assert!((w[0] - 0.5).abs() < 1e-12 && (w[1] - 0.5).abs() < 1e-12);
        // Frame 0 is far more precise at step 1, frame 1 at step 0.
        let w = omega(&[vec![-10.0, -60.0], vec![-60.0, -10.0], vec![-11.0, -11.0]]);
        assert!(w[0] > 0.999 && w[1] > 0.999 && w[2] < 1e-3);
    }
}
