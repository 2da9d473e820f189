//! Gaussian mixtures on manifolds: EM with Karcher means, and regression on time (GMR).
//!
//! TAPAS-GMM models a skill in one frame as a mixture over (time, local pose) on R × R3 × S3
//! ([`TimePose`]). Each component has a mean on the manifold and a covariance in the tangent
//! space at that mean, so EM is the Euclidean algorithm with differences replaced by `Log` at
//! the component's mean and the weighted mean by a weighted Karcher mean. [`Euclidean`] is
//! the same algorithm on R^D: it is what the check against scikit-learn runs.
//!
//! At run time, [`Mixture::regress`] conditions every component on the step's time and merges
//! them into the one Gaussian per step that DynaMAC's layer (links, ω, the product) needs.

use dynamac_core::gaussian::Gaussian;
use dynamac_core::pose::{self, Pose, Tangent};
use nalgebra::{Matrix6, SMatrix, SVector, Vector6};

use crate::error::TrainError;

/// A manifold with `Log`/`Exp` maps whose tangent space is R^D.
pub trait Manifold<const D: usize>: Sync {
    /// A point.
    type Point: Copy + Send + Sync;
    /// `Log_at(x)`: `x` in the tangent space at `at`.
    fn log(&self, at: &Self::Point, x: &Self::Point) -> SVector<f64, D>;
    /// `Exp_at(u)`.
    fn exp(&self, at: &Self::Point, u: &SVector<f64, D>) -> Self::Point;
    /// The first coordinate of `Log_at(x)` (time, on [`TimePose`]), without the others.
    fn log_first(&self, at: &Self::Point, x: &Self::Point) -> f64 {
        self.log(at, x)[0]
    }
}

/// R^D with `Log_a(x) = x − a`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Euclidean;

impl<const D: usize> Manifold<D> for Euclidean {
    type Point = SVector<f64, D>;
    fn log(&self, at: &Self::Point, x: &Self::Point) -> SVector<f64, D> {
        x - at
    }
    fn exp(&self, at: &Self::Point, u: &SVector<f64, D>) -> Self::Point {
        at + u
    }
    fn log_first(&self, at: &Self::Point, x: &Self::Point) -> f64 {
        x[0] - at[0]
    }
}

/// Dimension of the tangent space of R × R3 × S3: time, position, rotation.
pub const TP: usize = 7;

/// A point of R × R3 × S3: a (normalised) time and a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPose {
    /// Time.
    pub t: f64,
    /// Pose.
    pub pose: Pose,
}

/// R × R3 × S3, tangent `[t, px, py, pz, rx, ry, rz]` (rotation in the body frame, as
/// [`dynamac_core::pose::log_at`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct TimePose;

impl Manifold<TP> for TimePose {
    type Point = TimedPose;
    fn log(&self, at: &TimedPose, x: &TimedPose) -> SVector<f64, TP> {
        let p = pose::log_at(&at.pose, &x.pose);
        SVector::<f64, TP>::from([x.t - at.t, p[0], p[1], p[2], p[3], p[4], p[5]])
    }
    fn exp(&self, at: &TimedPose, u: &SVector<f64, TP>) -> TimedPose {
        let p: Tangent = u.fixed_rows::<6>(1).into_owned();
        TimedPose {
            t: at.t + u[0],
            pose: pose::exp_at(&at.pose, &p),
        }
    }
    fn log_first(&self, at: &TimedPose, x: &TimedPose) -> f64 {
        x.t - at.t
    }
}

/// One component: weight, mean on the manifold, covariance in the tangent space at the mean.
#[derive(Debug, Clone, PartialEq)]
pub struct Component<P, const D: usize> {
    /// Mixing weight (the weights sum to 1).
    pub weight: f64,
    /// Mean.
    pub mean: P,
    /// Covariance at `mean`.
    pub cov: SMatrix<f64, D, D>,
}

/// A Gaussian mixture on a manifold.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture<P, const D: usize> {
    /// Components.
    pub components: Vec<Component<P, D>>,
}

/// Which covariances the M step estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Full covariances (scikit-learn's `covariance_type="full"`).
    Full,
    /// Every coordinate but the first is linear in the first (time) plus independent noise:
    /// the regression on time is as with full covariances, the residual covariance is
    /// diagonal. With 5 demos a residual covariance has rank ≤ 4 across demos, so a full
    /// one claims, in the directions the demos did not vary, the precision of the floor
    /// (the reason MiDiGaP's per-step covariances are diagonal too).
    #[default]
    DiagonalGivenFirst,
}

/// How EM runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmOptions {
    /// At most this many iterations (an iteration is an E step and an M step).
    pub max_iter: usize,
    /// Stop once the mean log-likelihood per datum rises by less than this (0: run all
    /// `max_iter` iterations, as the scikit-learn check needs).
    pub tol: f64,
    /// Added to every diagonal entry of every covariance after the M step (scikit-learn's
    /// `reg_covar`): keeps a component that collapses onto a few data invertible.
    pub floor: f64,
    /// Karcher-mean iterations per M step at most (a Euclidean mean needs one).
    pub mean_iter: usize,
    /// Which covariances the M step estimates.
    pub shape: Shape,
}

impl Default for EmOptions {
    fn default() -> Self {
        Self {
            max_iter: 30,
            tol: 1e-6,
            floor: 1e-8,
            mean_iter: 10,
            shape: Shape::DiagonalGivenFirst,
        }
    }
}

/// What EM did.
#[derive(Debug, Clone, PartialEq)]
pub struct EmTrace {
    /// Mean log-likelihood per datum before each M step (that is, of the parameters each
    /// iteration started from), one per iteration.
    pub log_likelihood: Vec<f64>,
}

/// `ln((2π)^D det Σ)` and the Cholesky factor, or why there is none.
fn factor<const D: usize>(
    cov: &SMatrix<f64, D, D>,
) -> Result<(f64, nalgebra::Cholesky<f64, nalgebra::Const<D>>), TrainError> {
    let ch = cov.cholesky().ok_or_else(|| {
        TrainError::Gmm("a component's covariance is not positive definite".into())
    })?;
    let log_det = 2.0 * ch.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>();
    Ok((D as f64 * (2.0 * std::f64::consts::PI).ln() + log_det, ch))
}

/// Keeps the regression of every coordinate on the first and makes the residual covariance
/// diagonal: with `b = Σ_r0 / Σ_00`, `Σ_rr ← b bᵀ Σ_00 + diag(Σ_rr − b bᵀ Σ_00)`. This is the
/// maximum-likelihood covariance of that family for the same weighted scatter, so EM stays EM.
fn diagonal_given_first<const D: usize>(cov: &mut SMatrix<f64, D, D>) {
    let s00 = cov[(0, 0)];
    if !(s00 > 0.0) {
        // No spread in time: nothing to regress on; the rest is plain diagonal.
        for i in 1..D {
            for j in 0..D {
                if i != j {
                    cov[(i, j)] = 0.0;
                    cov[(j, i)] = 0.0;
                }
            }
        }
        return;
    }
    for i in 1..D {
        for j in 1..D {
            let explained = cov[(i, 0)] * cov[(j, 0)] / s00;
            if i != j {
                cov[(i, j)] = explained;
            } else {
                cov[(i, i)] = explained + (cov[(i, i)] - explained).max(0.0);
            }
        }
    }
}

/// A Karcher mean stops once its update is below 1e-8 (m, rad): far below a component's
/// spread, and a third of the iterations of 1e-12 (riepybdlib stops at 1e-3).
const KARCHER_TOL: f64 = 1e-16;

/// Log-likelihood gap to a datum's best component beyond which a component's
/// responsibility is taken as 0 (`e^-40 ≈ 4e-18`, below an ulp of the best's share).
pub const NEGLIGIBLE: f64 = 40.0;

/// `ln Σ exp(v)`, stable.
fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

impl<P: Copy + Send + Sync, const D: usize> Mixture<P, D> {
    /// Per datum and component, `ln(w_k N(x_i; μ_k, Σ_k))`, row-major `[i][k]`; `−∞` where
    /// it is certainly more than [`NEGLIGIBLE`] below the datum's best.
    ///
    /// Along a trajectory most data are far in time from most components. The Mahalanobis
    /// distance of a vector is at least that of its first coordinate under the marginal
    /// (`uᵀΣ⁻¹u ≥ u₀²/Σ₀₀`), so that bound, cheap and without a `Log`, shows which
    /// components would get a responsibility below `e^-40` of the datum's best (less than
    /// an ulp of the sum it is added to): they are skipped, and their responsibility is 0.
    fn log_joint<M: Manifold<D, Point = P>>(
        &self,
        m: &M,
        data: &[P],
    ) -> Result<Vec<f64>, TrainError> {
        let k = self.components.len();
        let factors = self
            .components
            .iter()
            .map(|c| factor(&c.cov).map(|(log_norm, ch)| (c.weight.ln(), log_norm, ch)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut out = vec![f64::NEG_INFINITY; data.len() * k];
        let mut bound = vec![0.0; k];
        let mut order: Vec<usize> = (0..k).collect();
        for (i, x) in data.iter().enumerate() {
            for (j, (c, (lw, log_norm, _))) in self.components.iter().zip(&factors).enumerate() {
                let u0 = m.log_first(&c.mean, x);
                bound[j] = lw - 0.5 * (log_norm + u0 * u0 / c.cov[(0, 0)]);
            }
            order.sort_unstable_by(|a, b| bound[*b].total_cmp(&bound[*a]));
            let mut best = f64::NEG_INFINITY;
            for &j in &order {
                if bound[j] < best - NEGLIGIBLE {
                    break;
                }
                let (lw, log_norm, ch) = &factors[j];
                let u = m.log(&self.components[j].mean, x);
                let y = ch.l_dirty().solve_lower_triangular(&u).unwrap_or(u);
                let lj = lw - 0.5 * (log_norm + y.norm_squared());
                out[i * k + j] = lj;
                best = best.max(lj);
            }
        }
        Ok(out)
    }

    /// Mean log-likelihood per datum.
    pub fn mean_log_likelihood<M: Manifold<D, Point = P>>(
        &self,
        m: &M,
        data: &[P],
    ) -> Result<f64, TrainError> {
        let k = self.components.len();
        let lj = self.log_joint(m, data)?;
        Ok(lj.chunks(k).map(log_sum_exp).sum::<f64>() / data.len().max(1) as f64)
    }

    /// Runs EM from `self` (the initial weights, means and covariances).
    ///
    /// E step: responsibilities `r_ik ∝ w_k N(Log_{μ_k}(x_i); 0, Σ_k)`. M step: `w_k = N_k/N`,
    /// `μ_k` the `r_ik`-weighted Karcher mean (started at the old mean), `Σ_k` the weighted
    /// scatter of `Log_{μ_k}(x_i)` plus the floor.
    pub fn em<M: Manifold<D, Point = P>>(
        mut self,
        m: &M,
        data: &[P],
        opts: &EmOptions,
    ) -> Result<(Self, EmTrace), TrainError> {
        let n = data.len();
        let k = self.components.len();
        if n == 0 || k == 0 {
            return Err(TrainError::Gmm(format!(
                "EM needs data and components, has {n} data and {k} components"
            )));
        }
        let mut trace = EmTrace {
            log_likelihood: Vec::with_capacity(opts.max_iter),
        };
        let mut resp = vec![0.0; n * k];
        let mut members: Vec<usize> = Vec::with_capacity(n);
        for _ in 0..opts.max_iter {
            // E step.
            let lj = self.log_joint(m, data)?;
            let mut ll = 0.0;
            for i in 0..n {
                let row = &lj[i * k..(i + 1) * k];
                let l = log_sum_exp(row);
                ll += l;
                for j in 0..k {
                    resp[i * k + j] = (row[j] - l).exp();
                }
            }
            let ll = ll / n as f64;
            let converged = trace
                .log_likelihood
                .last()
                .is_some_and(|prev| (ll - prev).abs() < opts.tol);
            trace.log_likelihood.push(ll);
            if converged {
                break;
            }
            // M step. Data whose responsibility underflowed to exactly 0 add exactly nothing,
            // so they are skipped: along a trajectory most data are far in time from most
            // components, and the sums over all of them were most of the fit.
            for (j, c) in self.components.iter_mut().enumerate() {
                // scikit-learn adds 10 ε to every N_k so an empty component divides safely.
                let nk: f64 = (0..n).map(|i| resp[i * k + j]).sum::<f64>() + 10.0 * f64::EPSILON;
                c.weight = nk / n as f64;
                members.clear();
                members.extend((0..n).filter(|i| resp[i * k + j] != 0.0));
                for _ in 0..opts.mean_iter.max(1) {
                    let mut delta = SVector::<f64, D>::zeros();
                    for &i in &members {
                        delta += m.log(&c.mean, &data[i]) * resp[i * k + j];
                    }
                    delta /= nk;
                    c.mean = m.exp(&c.mean, &delta);
                    if delta.norm_squared() < KARCHER_TOL {
                        break;
                    }
                }
                let mut cov = SMatrix::<f64, D, D>::zeros();
                for &i in &members {
                    let u = m.log(&c.mean, &data[i]);
                    cov.ger(resp[i * k + j], &u, &u, 1.0);
                }
                cov /= nk;
                if opts.shape == Shape::DiagonalGivenFirst {
                    diagonal_given_first(&mut cov);
                }
                for d in 0..D {
                    cov[(d, d)] += opts.floor;
                }
                c.cov = 0.5 * (cov + cov.transpose());
            }
            let total: f64 = self.components.iter().map(|c| c.weight).sum();
            for c in &mut self.components {
                c.weight /= total;
            }
        }
        Ok((self, trace))
    }
}

impl Mixture<TimedPose, TP> {
    /// TAPAS's initialisation: `k` equal bins of time, each component the Karcher mean and
    /// covariance (of `shape`, plus `floor`) of the data in its bin, weighted by the bin's
    /// share.
    pub fn k_bins(
        data: &[TimedPose],
        k: usize,
        floor: f64,
        shape: Shape,
    ) -> Result<Self, TrainError> {
        let (lo, hi) = data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x.t), hi.max(x.t))
            });
        if data.is_empty() || k == 0 || !(hi >= lo) {
            return Err(TrainError::Gmm(format!(
                "k-bins needs data and components, has {} data and {k} components",
                data.len()
            )));
        }
        let width = (hi - lo) / k as f64;
        let mut bins: Vec<Vec<TimedPose>> = vec![Vec::new(); k];
        for x in data {
            let b = if width > 0.0 {
                (((x.t - lo) / width) as usize).min(k - 1)
            } else {
                0
            };
            bins[b].push(*x);
        }
        let mut components = Vec::with_capacity(k);
        for bin in bins.iter().filter(|b| !b.is_empty()) {
            let weight = bin.len() as f64 / data.len() as f64;
            let uniform = Component {
                weight: 1.0,
                mean: bin[0],
                cov: SMatrix::<f64, TP, TP>::identity(),
            };
            // One EM iteration of a single component is exactly its weighted mean and
            // covariance: the same code as the M step.
            let one = Mixture {
                components: vec![uniform],
            };
            let opts = EmOptions {
                max_iter: 2,
                tol: f64::INFINITY,
                floor,
                mean_iter: 50,
                shape,
            };
            let (fitted, _) = one.em(&TimePose, bin, &opts)?;
            let mut c = fitted.components[0].clone();
            c.weight = weight;
            components.push(c);
        }
        Ok(Mixture { components })
    }

    /// Gaussian mixture regression on time: the pose Gaussian at time `t`.
    ///
    /// Each component is conditioned on `t` in closed form (Euclidean input):
    /// mean `Exp_{μ_p}(Σ_pt Σ_tt⁻¹ (t − μ_t))`, covariance the Schur complement
    /// `Σ_pp − Σ_pt Σ_tt⁻¹ Σ_tp` moved to that mean by parallel transport; this is the fixed
    /// point of riepybdlib's iterative conditioning. The components, weighted by
    /// `h_k ∝ w_k N(t; μ_t, Σ_tt)`, are merged into one Gaussian as riepybdlib (TAPAS's
    /// library) merges them: the `h`-weighted Karcher mean, and `Σ h_k T_k Σ_k Tᵀ_k`, the
    /// conditional covariances moved there. The law of total covariance would add the
    /// components' spread `h_k d_k dᵀ_k` (`d_k = Log_μ(μ_k)`); measured on DynaBench (seed 0,
    /// 50 episodes) that lowered DynaMAC from 0.987/1.000 to 0.967/0.985 (dynamic/static),
    /// so the per-step marginal stays TAPAS's.
    pub fn regress(&self, t: f64) -> Result<Gaussian, TrainError> {
        let k = self.components.len();
        if k == 0 {
            return Err(TrainError::Gmm("regression on an empty mixture".into()));
        }
        let mut logh = Vec::with_capacity(k);
        for c in &self.components {
            let stt = c.cov[(0, 0)];
            if !(stt > 0.0) {
                return Err(TrainError::Gmm(format!(
                    "a component's time variance is {stt}, not positive"
                )));
            }
            let dt = t - c.mean.t;
            logh.push(
                c.weight.ln() - 0.5 * ((2.0 * std::f64::consts::PI * stt).ln() + dt * dt / stt),
            );
        }
        let best = logh.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // Components [`NEGLIGIBLE`] below the best at `t` are left out (their weight would be
        // below e^-40): most of a skill's components are far from any one step's time.
        for lh in &mut logh {
            if *lh < best - NEGLIGIBLE {
                *lh = f64::NEG_INFINITY;
            }
        }
        let l = log_sum_exp(&logh);
        let mut h = Vec::with_capacity(k);
        let mut cond: Vec<(Pose, Matrix6<f64>)> = Vec::with_capacity(k);
        for (c, lh) in self.components.iter().zip(&logh) {
            if *lh == f64::NEG_INFINITY {
                continue;
            }
            let w = (lh - l).exp();
            let stt = c.cov[(0, 0)];
            let dt = t - c.mean.t;
            let spt: Vector6<f64> = c.cov.fixed_view::<6, 1>(1, 0).into_owned();
            let spp: Matrix6<f64> = c.cov.fixed_view::<6, 6>(1, 1).into_owned();
            let mean = pose::exp_at(&c.mean.pose, &(spt * (dt / stt)));
            let schur = spp - spt * spt.transpose() / stt;
            let tr = pose::transport(&c.mean.pose, &mean);
            h.push(w);
            cond.push((mean, tr * schur * tr.transpose()));
        }
        // Start the merged mean at the most responsible component's.
        let start = h
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        let mut mu = cond[start].0;
        for _ in 0..50 {
            let mut delta = Tangent::zeros();
            for ((m, _), w) in cond.iter().zip(&h) {
                delta += pose::log_at(&mu, m) * *w;
            }
            mu = pose::exp_at(&mu, &delta);
            if delta.norm_squared() < KARCHER_TOL {
                break;
            }
        }
        let mut cov = Matrix6::zeros();
        for ((m, s), w) in cond.iter().zip(&h) {
            let tr = pose::transport(m, &mu);
            cov += tr * s * tr.transpose() * *w;
        }
        Gaussian::new(mu, 0.5 * (cov + cov.transpose())).map_err(TrainError::from)
    }
}
