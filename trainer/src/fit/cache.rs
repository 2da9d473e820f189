//! What repeated trainings of the same demonstrations can share: the resampled demos and every
//! stream already fitted to the same local poses. A review that changes a threshold (τ_M, τ_ω,
//! the co-motion tolerances) trains again; most streams see exactly the poses they saw before,
//! and fitting them is most of the work.
//!
//! A stream is reused only for bit-identical inputs (the key is a hash, checked by comparing
//! the stored poses), so a cached training gives exactly what an uncached one gives.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};

use dynamac_core::{Dataset, Pose};

/// The demos as given and as resampled, under the hash of the given ones.
struct Resampled {
    key: u64,
    given: Arc<Dataset>,
    resampled: Arc<Dataset>,
}

/// Streams under the hash of their local poses, each with the poses it was fitted to.
type Streams<S> = HashMap<u64, Vec<(Arc<Vec<Vec<Pose>>>, S)>>;

/// Shared by the trainings of one dataset (see the module docs). `S` is the base policy's
/// stream.
pub struct FitCache<S> {
    resampled: Mutex<Option<Resampled>>,
    streams: Mutex<Streams<S>>,
    /// The base policy the held streams were fitted by: a training with another base starts
    /// from no streams.
    base: Mutex<Option<crate::stream::BaseConfig>>,
}

impl<S> std::fmt::Debug for FitCache<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FitCache")
            .field(
                "streams",
                &lock(&self.streams).values().map(Vec::len).sum::<usize>(),
            )
            .finish_non_exhaustive()
    }
}

impl<S> Default for FitCache<S> {
    fn default() -> Self {
        Self {
            resampled: Mutex::new(None),
            streams: Mutex::new(HashMap::new()),
            base: Mutex::new(None),
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic elsewhere leaves a cache that is still consistent (entries are inserted whole).
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn mix(h: u64, v: u64) -> u64 {
    let mut z = (h ^ v).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn hash_pose(h: u64, p: &Pose) -> u64 {
    let t = p.translation.vector;
    let q = p.rotation.quaternion().coords;
    [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
        .iter()
        .fold(h, |h, v| mix(h, v.to_bits()))
}

fn hash_samples(samples: &[Vec<Pose>]) -> u64 {
    samples.iter().fold(samples.len() as u64, |h, d| {
        d.iter().fold(mix(h, d.len() as u64), hash_pose)
    })
}

fn hash_dataset(ds: &Dataset, rate_hz: f64) -> u64 {
    let mut h = mix(ds.demos.len() as u64, rate_hz.to_bits());
    for d in &ds.demos {
        for (name, arm) in &d.arms {
            h = name.bytes().fold(h, |h, b| mix(h, u64::from(b)));
            h = arm.ee.t.iter().fold(h, |h, t| mix(h, t.to_bits()));
            h = arm.ee.poses.iter().fold(h, hash_pose);
            h = arm.gripper.v.iter().fold(h, |h, v| mix(h, v.to_bits()));
        }
        for (name, f) in &d.frames {
            h = name.bytes().fold(h, |h, b| mix(h, u64::from(b)));
            h = f.t.iter().fold(h, |h, t| mix(h, t.to_bits()));
            h = f.poses.iter().fold(h, hash_pose);
        }
    }
    h
}

impl<S: Clone> FitCache<S> {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// Streams held.
    pub fn len(&self) -> usize {
        lock(&self.streams).values().map(Vec::len).sum()
    }

    /// Whether no stream is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Drops the held streams unless they were fitted by `base`.
    pub(super) fn use_base(&self, base: &crate::stream::BaseConfig) {
        let mut held = lock(&self.base);
        if held.as_ref() != Some(base) {
            lock(&self.streams).clear();
            *held = Some(*base);
        }
    }

    /// The demos as the last training resampled them.
    pub fn last_resampled(&self) -> Option<Arc<Dataset>> {
        lock(&self.resampled).as_ref().map(|r| r.resampled.clone())
    }

    /// The dataset resampled at `rate_hz`, from the cache when it was resampled before
    /// (identical demos, identical rate).
    pub(super) fn resampled(
        &self,
        ds: &Dataset,
        rate_hz: f64,
        resample: impl FnOnce() -> Result<Dataset, crate::TrainError>,
    ) -> Result<Arc<Dataset>, crate::TrainError> {
        let key = hash_dataset(ds, rate_hz);
        if let Some(r) = lock(&self.resampled).as_ref()
            && r.key == key
            && *r.given == *ds
        {
            return Ok(r.resampled.clone());
        }
        let d = Arc::new(resample()?);
        *lock(&self.resampled) = Some(Resampled {
            key,
            given: Arc::new(ds.clone()),
            resampled: d.clone(),
        });
        Ok(d)
    }

    /// The stream fitted to exactly `samples`, fitting it with `fit` when it is not held.
    pub(super) fn stream(
        &self,
        samples: &[Vec<Pose>],
        fit: impl FnOnce() -> Result<S, crate::TrainError>,
    ) -> Result<S, crate::TrainError> {
        let key = hash_samples(samples);
        if let Some(hit) = lock(&self.streams)
            .get(&key)
            .and_then(|v| v.iter().find(|(k, _)| k.as_slice() == samples))
        {
            return Ok(hit.1.clone());
        }
        let s = fit()?;
        lock(&self.streams)
            .entry(key)
            .or_default()
            .push((Arc::new(samples.to_vec()), s.clone()));
        Ok(s)
    }
}
