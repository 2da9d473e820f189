//! Decimation of long curves for display: a plot is a few hundred pixels wide, so drawing
//! 2000 points per curve for 160 curves wastes the frame budget. Each bucket keeps its
//! minimum and maximum, so spikes stay visible.

/// At most about `max_points` of `(x, y)`, keeping each bucket's extremes in order.
pub fn min_max(points: &[[f64; 2]], max_points: usize) -> Vec<[f64; 2]> {
    let buckets = (max_points / 2).max(1);
    if points.len() <= max_points.max(2) {
        return points.to_vec();
    }
    let mut out = Vec::with_capacity(buckets * 2 + 2);
    let per = points.len().div_ceil(buckets);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p[1] < chunk[lo][1] {
                lo = i;
            }
            if p[1] > chunk[hi][1] {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    if let (Some(last), Some(end)) = (out.last(), points.last())
        && last != end
    {
        out.push(*end);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_spikes_and_ends() {
        let mut pts: Vec<[f64; 2]> = (0..2000).map(|i| [i as f64, 0.0]).collect();
        pts[1234][1] = 5.0;
        pts[777][1] = -3.0;
        let d = min_max(&pts, 200);
        assert!(d.len() <= 202, "{}", d.len());
        assert!(d.iter().any(|p| p == &[1234.0, 5.0]));
        assert!(d.iter().any(|p| p == &[777.0, -3.0]));
        assert_eq!(d.first(), Some(&[0.0, 0.0]));
        assert_eq!(d.last(), Some(&[1999.0, 0.0]));
        assert!(d.windows(2).all(|w| w[0][0] < w[1][0]), "x stays ordered");
    }

    #[test]
    fn short_curves_pass_through() {
        let pts = vec![[0.0, 1.0], [1.0, 2.0]];
        assert_eq!(min_max(&pts, 100), pts);
    }
}
