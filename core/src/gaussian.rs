//! Riemannian Gaussians on R3×S3 (6-D tangent covariance at the mean).
//!
//! The three operations a multi-stream policy needs:
//! * [`Gaussian::estimate`] — Karcher mean and covariance of weighted samples (one stream
//!   step over the demonstrations);
//! * [`Gaussian::to_world`] — moving a Gaussian learned in frame `f` into the world with the
//!   frame's current pose (paper eq. 2);
//! * [`fuse`] / [`Gaussian::product`] — the Gauss–Newton product of experts (paper eq. 3),
//!   with the iteration of riepybdlib so its reference values apply.

use nalgebra::{Matrix3, Matrix6, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::GeometryError;
use crate::pose::{self, Pose, Tangent};

/// A Gaussian on R3×S3: mean pose and covariance in the tangent space at the mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gaussian {
    /// Mean pose.
    #[serde(with = "crate::pose::serde_pose")]
    pub mean: Pose,
    /// Covariance, 6×6, in the tangent space at `mean` (`[px,py,pz,rx,ry,rz]`).
    pub cov: Matrix6<f64>,
}

/// Which covariance [`Gaussian::estimate`] computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceKind {
    /// Full 6×6 sample covariance. With N ≤ 6 samples it has rank ≤ N−1: its determinant is
    /// then set by the regularisation, not the data.
    Full,
    /// Per-axis variances only (MiDiGaP's choice): meaningful determinants from 5 demos.
    #[default]
    Diagonal,
}

/// How [`Gaussian::estimate`] turns samples into a covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimation {
    /// Full or diagonal covariance.
    pub kind: CovarianceKind,
    /// Variance added to every diagonal entry (m² and rad²): keeps the covariance invertible
    /// when all demos agree exactly. Keep it far below τ_M² so it cannot create or hide a link.
    pub floor: f64,
    /// Use the unbiased 1/(N−1) (for weights: 1/(1−Σw²)) correction.
    pub unbiased: bool,
    /// From fewer samples than this, a diagonal covariance has one variance per block
    /// (position, rotation), the mean of its three axes'.
    ///
    /// Two demos differ by one vector per step, and how its length splits among the axes is
    /// only the direction it happens to point: where the two demos cross in one axis, that
    /// axis looks as precise as the floor, and the frame takes over the product there. From
    /// three, an axis's variance has two degrees of freedom and falls below a tenth of the
    /// truth one time in ten (χ²₂); a block's has six (one time in 500). On DynaBench
    /// (200 episodes per cell) DynaMAC from two demos scored 0.59 / 0.60 dynamic / static with
    /// per-axis variances and 0.98 / 1.00 with per-block ones (seed 0); from three, per-block
    /// variances give 0.988 / 0.983 / 0.952 dynamic on seeds 0 / 7 / 21 against 0.973 / 0.956
    /// / 0.919 per axis (a dust frame that happened to agree in x across three demos pulled
    /// the brush grasp 16 mm off its handle). Five demos keep per-axis variances
    /// (docs/benchmark.md, "Two demonstrations").
    #[serde(default = "Estimation::default_isotropic_below")]
    pub isotropic_below: usize,
}

impl Estimation {
    fn default_isotropic_below() -> usize {
        4
    }
}

impl Default for Estimation {
    fn default() -> Self {
        Self {
            kind: CovarianceKind::Diagonal,
            floor: 1e-10,
            unbiased: true,
            isotropic_below: Self::default_isotropic_below(),
        }
    }
}

/// Stopping rule of the Gauss–Newton product.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProductOptions {
    /// Stop when the update satisfies `δᵀδ ≤ tol`.
    pub tol: f64,
    /// At most this many iterations.
    pub max_iter: usize,
}

impl ProductOptions {
    /// riepybdlib's setting (`δᵀδ < 1e-5`, 50 iterations); loose (a last step of up to
    /// ~3 mrad is not taken), kept for reproducing its reference values.
    pub const RIEPYBDLIB: ProductOptions = ProductOptions {
        tol: 1e-5,
        max_iter: 50,
    };
}

impl Default for ProductOptions {
    /// Stop once an update is below 1 µm / 1 µrad (`δᵀδ ≤ 1e-12`). The iteration converges
    /// quadratically, so the mean is then within ~1e-9 of the fixed point (measured on the
    /// benchmark's 8 experts: 5e-10 rad after 2 iterations, 5e-13 after 3); every further
    /// iteration costs ~1 µs of an 8-stream policy step for nothing a robot can resolve.
    fn default() -> Self {
        Self {
            tol: 1e-12,
            max_iter: 50,
        }
    }
}

/// One expert of a product given by mean and precision (inverse covariance), the form the
/// policy runtime keeps so that no matrix is inverted per stream per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Expert {
    /// Mean pose.
    pub mean: Pose,
    /// Precision at `mean`.
    pub precision: Matrix6<f64>,
}

impl Gaussian {
    /// A Gaussian after checking that the mean is finite and the covariance symmetric positive
    /// definite.
    pub fn new(mean: Pose, cov: Matrix6<f64>) -> Result<Self, GeometryError> {
        let g = Gaussian { mean, cov };
        g.validate("gaussian")?;
        Ok(g)
    }

    /// Checks finiteness, unit quaternion, symmetry and positive definiteness.
    pub fn validate(&self, what: &str) -> Result<(), GeometryError> {
        let t = self.mean.translation.vector;
        for v in t.iter().chain(self.mean.rotation.coords.iter()) {
            GeometryError::check_finite(|| format!("{what}: mean"), *v)?;
        }
        let n = self.mean.rotation.coords.norm();
        if (n - 1.0).abs() > crate::quat::UNIT_TOLERANCE {
            return Err(GeometryError::NonUnitQuaternion {
                what: format!("{what}: mean"),
                q: crate::quat::to_wxyz(&self.mean.rotation),
                norm: n,
            });
        }
        for v in self.cov.iter() {
            GeometryError::check_finite(|| format!("{what}: covariance"), *v)?;
        }
        let asym = (self.cov - self.cov.transpose()).amax();
        if asym > 1e-9 * self.cov.amax().max(1e-300) {
            return Err(GeometryError::NotPositiveDefinite {
                what: format!("{what} (asymmetric)"),
            });
        }
        if self.cov.cholesky().is_none() {
            return Err(GeometryError::NotPositiveDefinite {
                what: what.to_string(),
            });
        }
        Ok(())
    }

    /// Precision matrix `Σ⁻¹`.
    pub fn precision(&self) -> Result<Matrix6<f64>, GeometryError> {
        self.cov
            .cholesky()
            .map(|c| c.inverse())
            .ok_or_else(|| GeometryError::NotPositiveDefinite {
                what: "gaussian".into(),
            })
    }

    /// This Gaussian as a product expert.
    pub fn expert(&self) -> Result<Expert, GeometryError> {
        Ok(Expert {
            mean: self.mean,
            precision: self.precision()?,
        })
    }

    /// Natural log of `det Σ`.
    pub fn log_det_cov(&self) -> f64 {
        match self.cov.cholesky() {
            Some(c) => 2.0 * c.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>(),
            None => f64::NEG_INFINITY,
        }
    }

    /// Geometric-mean standard deviation `M = |det Λ|^(−1/(2d)) = det(Σ)^(1/12)` (paper eq. 5):
    /// the average spread over the six axes, in metres / radians.
    pub fn gmsd(&self) -> f64 {
        (self.log_det_cov() / 12.0).exp()
    }

    /// Moves a Gaussian expressed in a frame into the world, given the frame's pose
    /// (paper eq. 2).
    ///
    /// The mean is `frame · mean`. The position block of the covariance turns with the frame's
    /// rotation (position tangents are world-frame differences); the rotation block is in body
    /// coordinates, which left-multiplication by the frame leaves unchanged, so only the
    /// position–rotation cross terms turn. This is the exact push-forward of the local
    /// distribution; riepybdlib's `homogeneous_trans` instead parallel-transports the rotation
    /// block from the frame's orientation to the new mean, which agrees with this for isotropic
    /// rotation covariances (as in the riepybdlib reference values, `core/tests/data/`) and differs by a rotation otherwise.
    pub fn to_world(&self, frame: &Pose) -> Gaussian {
        Gaussian {
            mean: frame * self.mean,
            cov: rotate_position_block(
                &self.cov,
                &frame.rotation.to_rotation_matrix().into_inner(),
            ),
        }
    }

    /// Inverse of [`Gaussian::to_world`]: expresses a world Gaussian in a frame.
    pub fn to_local(&self, frame: &Pose) -> Gaussian {
        let r = frame.rotation.to_rotation_matrix().into_inner().transpose();
        Gaussian {
            mean: frame.inv_mul(&self.mean),
            cov: rotate_position_block(&self.cov, &r),
        }
    }

    /// The distribution of `x · offset` for `x` drawn from this Gaussian: the same randomness
    /// seen from another point rigidly attached to the pose (a held object, a turned gripper).
    ///
    /// Linearised at the mean: with `x = μ · Exp(u)` (body rotation tangent `u`, half-angle
    /// units as in [`crate::quat`]) and `offset = (t, q_t)`, the new rotation tangent is
    /// `R_tᵀ u` (exact) and the new position moves by `δp − 2 R_μ [t]× u` (first order).
    pub fn right_mul(&self, offset: &Pose) -> Gaussian {
        let r_mu = self.mean.rotation.to_rotation_matrix().into_inner();
        let r_t = offset.rotation.to_rotation_matrix().into_inner();
        let t = offset.translation.vector;
        let mut j = Matrix6::identity();
        j.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-2.0 * r_mu * t.cross_matrix()));
        j.fixed_view_mut::<3, 3>(3, 3).copy_from(&r_t.transpose());
        let cov = j * self.cov * j.transpose();
        Gaussian {
            mean: self.mean * offset,
            cov: 0.5 * (cov + cov.transpose()),
        }
    }

    /// Karcher mean and covariance of samples with optional weights (normalised here).
    ///
    /// The mean iterates `μ ← Exp_μ(Σ wᵢ Log_μ(xᵢ))` from the first sample until the update is
    /// below 1e-12 (or 100 iterations).
    pub fn estimate(
        samples: &[Pose],
        weights: Option<&[f64]>,
        opts: &Estimation,
    ) -> Result<Gaussian, GeometryError> {
        if samples.is_empty() {
            return Err(GeometryError::TooFew {
                what: "Gaussian estimate".into(),
                needed: 1,
                got: 0,
            });
        }
        let n = samples.len();
        let w: Vec<f64> = match weights {
            Some(w) => {
                if w.len() != n {
                    return Err(GeometryError::LengthMismatch {
                        what: "Gaussian estimate weights".into(),
                        left: n,
                        right: w.len(),
                    });
                }
                let s: f64 = w.iter().sum();
                if !(s > 0.0) || w.iter().any(|v| !v.is_finite() || *v < 0.0) {
                    return Err(GeometryError::Invalid { what: "Gaussian estimate: weights must be finite, non-negative and not all zero".into() });
                }
                w.iter().map(|v| v / s).collect()
            }
            None => vec![1.0 / n as f64; n],
        };
        let mut mu = samples[0];
        for _ in 0..100 {
            let mut delta = Tangent::zeros();
            for (x, wi) in samples.iter().zip(&w) {
                delta += pose::log_at(&mu, x) * *wi;
            }
            mu = pose::exp_at(&mu, &delta);
            if delta.norm_squared() < 1e-24 {
                break;
            }
        }
        let mut cov = Matrix6::zeros();
        for (x, wi) in samples.iter().zip(&w) {
            let d = pose::log_at(&mu, x);
            match opts.kind {
                CovarianceKind::Full => cov += d * d.transpose() * *wi,
                CovarianceKind::Diagonal => {
                    for k in 0..6 {
                        cov[(k, k)] += d[k] * d[k] * *wi;
                    }
                }
            }
        }
        if opts.unbiased {
            let sw2: f64 = w.iter().map(|v| v * v).sum();
            if sw2 < 1.0 {
                cov /= 1.0 - sw2;
            }
        }
        if opts.kind == CovarianceKind::Diagonal && n < opts.isotropic_below {
            for b in [0, 3] {
                let mean = (cov[(b, b)] + cov[(b + 1, b + 1)] + cov[(b + 2, b + 2)]) / 3.0;
                for k in b..b + 3 {
                    cov[(k, k)] = mean;
                }
            }
        }
        for k in 0..6 {
            cov[(k, k)] += opts.floor;
        }
        Gaussian::new(mu, cov)
    }

    /// Product of Gaussians (see [`fuse`]).
    pub fn product(gs: &[Gaussian], opts: &ProductOptions) -> Result<Gaussian, GeometryError> {
        let experts: Vec<Expert> = gs.iter().map(|g| g.expert()).collect::<Result<_, _>>()?;
        fuse(&experts, opts)
    }
}

/// `T Σ Tᵀ` with `T = blockdiag(R, I)`: written out by blocks, because this runs per stream
/// per control step.
fn rotate_position_block(cov: &Matrix6<f64>, r: &Matrix3<f64>) -> Matrix6<f64> {
    let pp = cov.fixed_view::<3, 3>(0, 0);
    let pr = cov.fixed_view::<3, 3>(0, 3);
    let rr = cov.fixed_view::<3, 3>(3, 3);
    let new_pp = r * pp * r.transpose();
    let new_pr = r * pr;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&new_pp);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&new_pr);
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&new_pr.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&rr);
    out
}

/// Moves an expert (mean and precision) into the world with a frame pose. Same as
/// [`Gaussian::to_world`], on the precision (the position block turns by the same orthogonal
/// matrix, so `T Λ Tᵀ` is the transformed precision).
pub fn expert_to_world(e: &Expert, frame: &Pose) -> Expert {
    Expert {
        mean: frame * e.mean,
        precision: rotate_position_block(
            &e.precision,
            &frame.rotation.to_rotation_matrix().into_inner(),
        ),
    }
}

/// How much experts disagree about a pose: `Σᵢ Log_{μᵢ}(x)ᵀ Λᵢ Log_{μᵢ}(x)`, the squared
/// Mahalanobis distances of `x` from every expert. At a product's mean it is the residual the
/// product could not reconcile; comparing it across alternatives (which side of a symmetric
/// object) picks the one under which the streams agree.
pub fn disagreement(experts: &[Expert], x: &Pose) -> f64 {
    experts
        .iter()
        .map(|e| {
            let u = crate::pose::log_at(&e.mean, x);
            (u.transpose() * e.precision * u)[(0, 0)]
        })
        .sum()
}

/// Adds one expert's precision, transported by `T = blockdiag(I, r)`, to `lambda_sum` and its
/// `Λ d` to `eta`, block by block (no 6×6 temporaries on the policy's hot path).
fn accumulate(
    lambda: &Matrix6<f64>,
    r: &Matrix3<f64>,
    dp: &nalgebra::Vector3<f64>,
    dr: &nalgebra::Vector3<f64>,
    lambda_sum: &mut Matrix6<f64>,
    eta: &mut Vector6<f64>,
) {
    let pp = lambda.fixed_view::<3, 3>(0, 0);
    let pr = lambda.fixed_view::<3, 3>(0, 3) * r.transpose();
    let rr = r * lambda.fixed_view::<3, 3>(3, 3) * r.transpose();
    let ep = pp * dp + pr * dr;
    let er = pr.transpose() * dp + rr * dr;
    let mut top = eta.fixed_rows_mut::<3>(0);
    top += ep;
    let mut bottom = eta.fixed_rows_mut::<3>(3);
    bottom += er;
    let mut b = lambda_sum.fixed_view_mut::<3, 3>(0, 0);
    b += pp;
    let mut b = lambda_sum.fixed_view_mut::<3, 3>(0, 3);
    b += pr;
    let mut b = lambda_sum.fixed_view_mut::<3, 3>(3, 0);
    b += pr.transpose();
    let mut b = lambda_sum.fixed_view_mut::<3, 3>(3, 3);
    b += rr;
}

/// Gauss–Newton product of experts on R3×S3 (paper eq. 3), riepybdlib's iteration generalised
/// to any number of experts.
///
/// Starting at the first mean `μ`, each iteration transports every precision to `μ`, sets
/// `Σ = (Σᵢ Λᵢ)⁻¹`, `δ = Σ Σᵢ Λᵢ Log_μ(μᵢ)` and `μ ← Exp_μ(δ)`, until `δᵀδ ≤ tol`. As in
/// riepybdlib the returned covariance is the one computed in the last iteration, at the mean
/// before its final update.
///
/// # Example
///
/// Two experts that agree on the rotation and disagree on the position: the product lies
/// between them, nearer the more precise one, and is more precise than either.
///
/// ```
/// use dynamac_core::gaussian::{Expert, ProductOptions, fuse};
/// use dynamac_core::pose::pose;
/// use nalgebra::{Matrix6, UnitQuaternion, Vector3};
///
/// let at = |x: f64| pose(Vector3::new(x, 0.0, 0.0), UnitQuaternion::identity());
/// // Position std 1 cm and 2 cm (precision 1/σ²), rotation std 0.1 rad for both.
/// let expert = |x: f64, std: f64| Expert {
///     mean: at(x),
///     precision: Matrix6::from_diagonal(&nalgebra::Vector6::new(
///         1.0 / (std * std), 1.0 / (std * std), 1.0 / (std * std), 100.0, 100.0, 100.0,
///     )),
/// };
/// let g = fuse(&[expert(0.0, 0.01), expert(0.1, 0.02)], &ProductOptions::default())?;
/// // Precision-weighted: (4 · 0 + 1 · 0.1) / 5 = 0.02 m.
/// assert!((g.mean.translation.x - 0.02).abs() < 1e-9);
/// // Variance 1 / (1/0.01² + 1/0.02²) = 8e-5 m², below either expert's.
/// assert!((g.cov[(0, 0)] - 8e-5).abs() < 1e-12);
/// # Ok::<(), dynamac_core::GeometryError>(())
/// ```
pub fn fuse(experts: &[Expert], opts: &ProductOptions) -> Result<Gaussian, GeometryError> {
    let first = experts.first().ok_or_else(|| GeometryError::TooFew {
        what: "product of Gaussians".into(),
        needed: 1,
        got: 0,
    })?;
    let mut mu = first.mean;
    let mut chol = None;
    for _ in 0..opts.max_iter.max(1) {
        let mut lambda_sum = Matrix6::zeros();
        let mut eta = Vector6::zeros();
        let mu_inv = mu.rotation.inverse();
        for e in experts {
            // Relative rotation μ⁻¹μᵢ on the sheet with w ≥ 0 (the shortest Log's).
            let mut rel = (mu_inv * e.mean.rotation).into_inner();
            if rel.w < 0.0 {
                rel = -rel;
            }
            let rel = nalgebra::UnitQuaternion::new_unchecked(rel);
            let dr = crate::quat::log_e(&rel);
            let dp = e.mean.translation.vector - mu.translation.vector;
            // Transport from μᵢ to μ turns by +Log_e(μ⁻¹μᵢ) = θn (see `quat::transport`): the
            // rotation of the half-way quaternion √rel = (1 + rel)/|1 + rel|, which needs no
            // trigonometry.
            let half = nalgebra::UnitQuaternion::new_normalize(
                rel.into_inner() + nalgebra::Quaternion::identity(),
            );
            let r = half.to_rotation_matrix().into_inner();
            accumulate(&e.precision, &r, &dp, &dr, &mut lambda_sum, &mut eta);
        }
        let c = lambda_sum
            .cholesky()
            .ok_or_else(|| GeometryError::NotPositiveDefinite {
                what: "sum of precisions in product".into(),
            })?;
        // Solve rather than invert inside the loop; the covariance is needed only at the end.
        let delta = c.solve(&eta);
        for v in delta.iter() {
            GeometryError::check_finite(|| "product update".into(), *v)?;
        }
        chol = Some(c);
        mu = pose::exp_at(&mu, &delta);
        if delta.norm_squared() <= opts.tol {
            break;
        }
    }
    let sigma = chol.map(|c| c.inverse()).unwrap_or_else(Matrix6::zeros);
    // Symmetrise away round-off so downstream Cholesky checks see an exactly symmetric matrix.
    let sigma = (sigma + sigma.transpose()) * 0.5;
    Ok(Gaussian {
        mean: mu,
        cov: sigma,
    })
}
