//! `dynamac._native`: the Rust half of the `dynamac` Python package. It converts at the
//! boundary only: poses cross as 7 floats `[x, y, z, qw, qx, qy, qz]` (metres; a unit
//! quaternion, w first, as our model files write it), dictionaries are keyed by arm and frame
//! name, and every error becomes a Python exception carrying the Rust error's message (no
//! panic crosses: a panic inside a call is caught by pyo3 and raised as `PanicException`).
//!
//! The Python half (`pysrc/dynamac/`) wraps these in numpy arrays and gymnasium spaces.

use std::collections::BTreeMap;

use dynamac_core::{ArmTrack, Dataset, Demonstration, Pose, PoseTrack, ScalarTrack};
use dynamac_sim::{ArmCommand, Command, Condition, ControlledEpisode, EpisodeResult};
use dynamac_trainer::{
    Method, Model as RsModel, Observation, Overrides, Policy as RsPolicy, PolicyOptions,
    TrainConfig,
};
use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A pose from 7 floats `[x, y, z, qw, qx, qy, qz]`; the quaternion is normalised, and a
/// zero or non-finite one refused.
fn pose_from(what: &str, v: &[f64]) -> PyResult<Pose> {
    if v.len() != 7 {
        return Err(value_error(format!(
            "{what}: a pose is 7 numbers [x, y, z, qw, qx, qy, qz], got {}",
            v.len()
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(value_error(format!("{what}: not finite: {v:?}")));
    }
    let q = UnitQuaternion::try_new(Quaternion::new(v[3], v[4], v[5], v[6]), 1e-9)
        .ok_or_else(|| value_error(format!("{what}: quaternion of zero norm")))?;
    Ok(Pose::from_parts(Translation3::new(v[0], v[1], v[2]), q))
}

fn pose_to(p: &Pose) -> [f64; 7] {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    [t.x, t.y, t.z, q.w, q.i, q.j, q.k]
}

fn poses_from(what: &str, d: &Bound<'_, PyAny>) -> PyResult<BTreeMap<String, Pose>> {
    let d = d.cast::<PyDict>().map_err(|_| {
        value_error(format!(
            "{what}: a dict of name → [x, y, z, qw, qx, qy, qz]"
        ))
    })?;
    let mut out = BTreeMap::new();
    for (k, v) in d.iter() {
        let name: String = k.extract()?;
        let v: Vec<f64> = v.extract()?;
        out.insert(name.clone(), pose_from(&format!("{what}[{name:?}]"), &v)?);
    }
    Ok(out)
}

fn poses_to<'py>(py: Python<'py>, poses: &BTreeMap<String, Pose>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, p) in poses {
        d.set_item(k, PyList::new(py, pose_to(p))?)?;
    }
    Ok(d)
}

/// A DynaMAC model file, validated on load.
#[pyclass(module = "dynamac._native", frozen)]
#[derive(Clone)]
struct Model {
    inner: RsModel,
}

#[pymethods]
impl Model {
    /// Loads and validates a model file; a bad file raises `ValueError` naming the file and
    /// the problem, as `dynamac inspect` does.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Model> {
        RsModel::load(&path)
            .map(|inner| Model { inner })
            .map_err(value_error)
    }

    /// Its task.
    #[getter]
    fn task(&self) -> String {
        self.inner.task.clone()
    }

    /// The arms it commands, in name order.
    #[getter]
    fn arms(&self) -> Vec<String> {
        self.inner.arms.iter().map(|a| a.name.clone()).collect()
    }

    /// The rate its policy steps at, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.inner.config.rate_hz
    }

    /// Writes the model file (validated again on load).
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.inner.save(&path).map_err(value_error)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(task={:?}, arms={:?}, rate_hz={})",
            self.inner.task,
            self.arms(),
            self.inner.config.rate_hz
        )
    }
}

/// The policy runtime a robot runs (`dynamac_trainer::Policy`), with the options `dynamac
/// evaluate` uses.
#[pyclass(module = "dynamac._native")]
struct Policy {
    inner: RsPolicy,
}

fn observation(obs: &Bound<'_, PyAny>) -> PyResult<Observation> {
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        obs.get_item(k)
            .map_err(|_| PyKeyError::new_err(format!("the observation has no {k:?}")))
    };
    Ok(Observation {
        ee: poses_from("observation['ee']", &get("ee")?)?,
        frames: poses_from("observation['frames']", &get("frames")?)?,
    })
}

#[pymethods]
impl Policy {
    #[new]
    fn new(model: &Model) -> PyResult<Policy> {
        RsPolicy::new(&model.inner, PolicyOptions::default())
            .map(|inner| Policy { inner })
            .map_err(value_error)
    }

    /// Starts an episode from the first observation (`{"ee": {arm: pose}, "frames": {name:
    /// pose}}`; other keys are ignored).
    fn reset(&mut self, obs: &Bound<'_, PyAny>) -> PyResult<()> {
        let o = observation(obs)?;
        self.inner.reset(&o).map_err(value_error)
    }

    /// One step at the model's rate: per arm `{"target": pose, "gripper": opening}`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let o = observation(obs)?;
        let cmds = self.inner.step(&o).map_err(value_error)?;
        let out = PyDict::new(py);
        for (arm, c) in cmds {
            let d = PyDict::new(py);
            d.set_item("target", PyList::new(py, pose_to(&c.target))?)?;
            d.set_item("gripper", c.gripper)?;
            out.set_item(arm, d)?;
        }
        Ok(out)
    }

    /// Whether every arm has played its last skill to the end.
    #[getter]
    fn finished(&self) -> bool {
        self.inner.finished()
    }
}

/// One DynaBench evaluation episode stepped one control period (50 ms) at a time
/// (`dynamac_sim::ControlledEpisode`): its results equal `dynamac evaluate`'s for the same
/// commands.
#[pyclass(module = "dynamac._native", unsendable)]
struct Episode {
    inner: ControlledEpisode,
}

fn result_dict<'py>(py: Python<'py>, r: &EpisodeResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("success", r.success)?;
    d.set_item("failure", r.failure.clone())?;
    d.set_item("final_position_error", r.final_position_error)?;
    d.set_item("steps", r.steps)?;
    Ok(d)
}

#[pymethods]
impl Episode {
    /// The scene of `task` under `condition` for episode seed `seed`.
    #[new]
    fn new(task: &str, condition: &str, seed: u64) -> PyResult<Episode> {
        let t = dynamac_sim::task(task).map_err(value_error)?;
        let c: Condition = condition.parse().map_err(value_error)?;
        if !Condition::for_task(t.as_ref()).contains(&c) {
            return Err(value_error(format!(
                "task {task} has no condition {condition} (it has {})",
                Condition::for_task(t.as_ref())
                    .iter()
                    .map(|c| c.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        ControlledEpisode::new(t, c, seed)
            .map(|inner| Episode { inner })
            .map_err(value_error)
    }

    /// What a policy sees: `{"t": s, "ee": {arm: pose}, "gripper": {arm: m}, "frames": {name:
    /// pose}}`.
    fn observe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.observe();
        let d = PyDict::new(py);
        d.set_item("t", o.t)?;
        d.set_item("ee", poses_to(py, &o.ee)?)?;
        let g = PyDict::new(py);
        for (k, v) in &o.gripper {
            g.set_item(k, v)?;
        }
        d.set_item("gripper", g)?;
        d.set_item("frames", poses_to(py, &o.frames)?)?;
        Ok(d)
    }

    /// Applies per arm `{"target": pose, "gripper": opening}` for one control period; the
    /// result (`{"success", "failure", "final_position_error", "steps"}`) once the episode
    /// is over, else `None`.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        command: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let d = command
            .cast::<PyDict>()
            .map_err(|_| value_error("a command is a dict of arm → {target, gripper}"))?;
        let mut cmd = Command::new();
        for (k, v) in d.iter() {
            let arm: String = k.extract()?;
            let target: Vec<f64> = v.get_item("target")?.extract()?;
            let gripper: f64 = v.get_item("gripper")?.extract()?;
            if !gripper.is_finite() {
                return Err(value_error(format!(
                    "command[{arm:?}]['gripper'] is not finite"
                )));
            }
            cmd.insert(
                arm.clone(),
                ArmCommand {
                    target: pose_from(&format!("command[{arm:?}]['target']"), &target)?,
                    gripper,
                },
            );
        }
        match self.inner.act(&cmd) {
            Some(r) => Ok(Some(result_dict(py, r)?)),
            None => Ok(None),
        }
    }

    /// The result, once the episode is over.
    #[getter]
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.result().map(|r| result_dict(py, r)).transpose()
    }

    /// Physics steps (10 ms) simulated so far.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }
}

/// The seed of episode `index` of an evaluation with seed `seed`, as `dynamac evaluate
/// --seed` derives it.
#[pyfunction]
fn episode_seed(seed: u64, index: u64) -> u64 {
    dynamac_sim::geometry::episode_seed(seed, index)
}

/// DynaBench's task names.
#[pyfunction]
fn task_names() -> Vec<&'static str> {
    dynamac_sim::task_names().to_vec()
}

/// A task's arms, frames, conditions and time limit.
#[pyfunction]
fn task_info<'py>(py: Python<'py>, task: &str) -> PyResult<Bound<'py, PyDict>> {
    let t = dynamac_sim::task(task).map_err(value_error)?;
    let ep = ControlledEpisode::new(
        dynamac_sim::task(task).map_err(value_error)?,
        Condition::Static,
        0,
    )
    .map_err(value_error)?;
    let o = ep.observe();
    let d = PyDict::new(py);
    d.set_item("arms", o.ee.keys().cloned().collect::<Vec<_>>())?;
    d.set_item("frames", o.frames.keys().cloned().collect::<Vec<_>>())?;
    d.set_item(
        "conditions",
        Condition::for_task(t.as_ref())
            .iter()
            .map(|c| c.as_str())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("time_limit", t.time_limit())?;
    d.set_item("control_dt", dynamac_sim::CONTROL_DT)?;
    d.set_item("gripper_open", dynamac_sim::GRIPPER_OPEN)?;
    Ok(d)
}

/// A demonstration as plain data: `{"t": [s], "ee": {arm: [pose]}, "gripper": {arm: [m]},
/// "frames": {name: [pose]}}`, every track on the times `t`.
fn demo_to<'py>(py: Python<'py>, d: &Demonstration) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let t = d
        .arms
        .values()
        .next()
        .map(|a| a.ee.t.clone())
        .unwrap_or_default();
    out.set_item("t", t)?;
    let ee = PyDict::new(py);
    let gripper = PyDict::new(py);
    for (name, a) in &d.arms {
        let poses: Vec<[f64; 7]> = a.ee.poses.iter().map(pose_to).collect();
        ee.set_item(name, poses)?;
        gripper.set_item(name, a.gripper.v.clone())?;
    }
    out.set_item("ee", ee)?;
    out.set_item("gripper", gripper)?;
    let frames = PyDict::new(py);
    for (name, f) in &d.frames {
        let poses: Vec<[f64; 7]> = f.poses.iter().map(pose_to).collect();
        frames.set_item(name, poses)?;
    }
    out.set_item("frames", frames)?;
    Ok(out)
}

fn track_from(what: &str, t: &[f64], rows: Vec<Vec<f64>>) -> PyResult<PoseTrack> {
    let poses = rows
        .iter()
        .enumerate()
        .map(|(i, r)| pose_from(&format!("{what}[{i}]"), r))
        .collect::<PyResult<Vec<_>>>()?;
    PoseTrack::new(what, t.to_vec(), poses).map_err(value_error)
}

fn demo_from(i: usize, d: &Bound<'_, PyAny>) -> PyResult<Demonstration> {
    let what = format!("demos[{i}]");
    let item = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)
            .map_err(|_| PyKeyError::new_err(format!("{what} has no {k:?}")))
    };
    let t: Vec<f64> = item("t")?.extract()?;
    let ee: BTreeMap<String, Vec<Vec<f64>>> = item("ee")?.extract()?;
    let gripper: BTreeMap<String, Vec<f64>> = item("gripper")?.extract()?;
    let frames: BTreeMap<String, Vec<Vec<f64>>> = item("frames")?.extract()?;
    let mut arms = BTreeMap::new();
    for (arm, rows) in ee {
        let v = gripper
            .get(&arm)
            .cloned()
            .ok_or_else(|| value_error(format!("{what}: arm {arm} has no gripper track")))?;
        let ee = track_from(&format!("{what}['ee'][{arm:?}]"), &t, rows)?;
        let gripper = ScalarTrack { t: t.clone(), v };
        arms.insert(arm, ArmTrack { ee, gripper });
    }
    let mut fr = BTreeMap::new();
    for (name, rows) in frames {
        let track = track_from(&format!("{what}['frames'][{name:?}]"), &t, rows)?;
        fr.insert(name, track);
    }
    let demo = Demonstration {
        arms,
        frames: fr,
        ground_truth: None,
    };
    demo.validate()
        .map_err(|e| value_error(format!("{what}: {e}")))?;
    Ok(demo)
}

/// DynaBench's scripted demonstrations of `task` (`n` of them from `seed`, as `dynamac demo
/// --demos n --seed seed` records them), at the simulator's 100 Hz.
#[pyfunction]
fn demonstrations<'py>(
    py: Python<'py>,
    task: &str,
    n: usize,
    seed: u64,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let t = dynamac_sim::task(task).map_err(value_error)?;
    let demos = dynamac_sim::demonstrations(t.as_ref(), n, seed).map_err(value_error)?;
    demos.iter().map(|d| demo_to(py, d)).collect()
}

/// Trains a model on demonstrations (as [`demonstrations`] gives them). For a DynaBench
/// task the task's declarations (symmetric objects, the jaws' symmetry) are the defaults, as
/// `dynamac demo` and `dynamac bench` train (`dynamac_workflows::evaluate::sim_config`);
/// `jaw_symmetry` and `symmetries` override them.
#[pyfunction]
#[pyo3(signature = (demos, task, method = "dynamac", rate_hz = 20.0, jaw_symmetry = None, symmetries = None))]
fn train(
    demos: Vec<Bound<'_, PyAny>>,
    task: &str,
    method: &str,
    rate_hz: f64,
    jaw_symmetry: Option<u32>,
    symmetries: Option<BTreeMap<String, u32>>,
) -> PyResult<Model> {
    let method = Method::parse(method).ok_or_else(|| {
        value_error(format!(
            "unknown method {method:?} (dynamac, static_frames, …)"
        ))
    })?;
    let demos = demos
        .iter()
        .enumerate()
        .map(|(i, d)| demo_from(i, d))
        .collect::<PyResult<Vec<_>>>()?;
    let sim_task = dynamac_sim::task(task).ok();
    let config = TrainConfig {
        rate_hz,
        symmetries: symmetries
            .or_else(|| sim_task.as_ref().map(|t| t.symmetries()))
            .unwrap_or_default(),
        jaw_symmetry: jaw_symmetry
            .or_else(|| sim_task.as_ref().map(|t| t.jaw_symmetry()))
            .unwrap_or(1),
        ..TrainConfig::for_method(method)
    };
    // As `dynamac_workflows::evaluate::fit`: the trainer resamples at the config's rate.
    let dataset = Dataset {
        task: task.to_string(),
        rate_hz,
        demos,
    };
    dynamac_trainer::train(&dataset, &config, &Overrides::default())
        .map(|(inner, _)| Model { inner })
        .map_err(value_error)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<Policy>()?;
    m.add_class::<Episode>()?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(task_names, m)?)?;
    m.add_function(wrap_pyfunction!(task_info, m)?)?;
    m.add_function(wrap_pyfunction!(demonstrations, m)?)?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    Ok(())
}
