//! The pyo3 module `harness._native`: [`NativeEnvs`] (a batch of episodes that fills numpy arrays
//! with the GIL released) and the engine's facts the Python side builds its spaces from.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyReadonlyArray2, PyReadwriteArray2, PyReadwriteArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use results::episodes_csv::EpisodeWriter;
use results::EpisodeRecord;

use crate::slots::{
    check_action, find_task, parse_action_mode, split_outputs, task_cameras, Command, SlotReport,
    Slots, SpecError, SpecRequest, AGENT_POS_DIM,
};

fn value_error(e: SpecError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A batch of `count` episodes of one task and settings, stepped on `threads` threads.
#[pyclass(module = "harness._native")]
struct NativeEnvs {
    slots: Mutex<Slots>,
}

/// One episode's report as a dict: seed, steps, success, progress (None where the task has
/// none), instruction, error (None unless the episode cannot go on), sim_time, control_steps,
/// physics_seconds, render_seconds.
fn report_dict<'py>(py: Python<'py>, r: SlotReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("seed", r.seed)?;
    d.set_item("steps", r.steps)?;
    d.set_item("success", r.success)?;
    d.set_item("progress", r.progress)?;
    d.set_item("instruction", r.instruction)?;
    d.set_item("error", r.error)?;
    d.set_item("sim_time", r.sim_time)?;
    d.set_item("control_steps", r.control_steps)?;
    d.set_item("physics_seconds", r.physics_seconds)?;
    d.set_item("render_seconds", r.render_seconds)?;
    Ok(d)
}

#[pymethods]
impl NativeEnvs {
    #[new]
    #[pyo3(signature = (task, count = 1, threads = 1, variation = 0, action_mode = None,
        cameras = None, image_size = None, grasp = None, appearance = None, perturb = None,
        depth = false, segmentation = false, max_steps = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        task: String,
        count: usize,
        threads: usize,
        variation: usize,
        action_mode: Option<String>,
        cameras: Option<Vec<String>>,
        image_size: Option<u32>,
        grasp: Option<String>,
        appearance: Option<String>,
        perturb: Option<String>,
        depth: bool,
        segmentation: bool,
        max_steps: Option<usize>,
    ) -> PyResult<NativeEnvs> {
        if count == 0 {
            return Err(PyValueError::new_err("num_envs: must be at least 1"));
        }
        if threads == 0 {
            return Err(PyValueError::new_err("num_threads: must be at least 1"));
        }
        let spec = SpecRequest {
            task,
            variation,
            action_mode,
            cameras,
            image_size,
            grasp,
            appearance,
            perturb,
            depth,
            segmentation,
            max_steps,
        }
        .resolve()
        .map_err(value_error)?;
        let slots = py
            .detach(|| Slots::new(spec, count, threads))
            .map_err(|e| PyRuntimeError::new_err(format!("the environment cannot start: {e}")))?;
        Ok(NativeEnvs {
            slots: Mutex::new(slots),
        })
    }

    #[getter]
    fn task(&self) -> String {
        self.lock().spec.task.to_string()
    }

    #[getter]
    fn variation(&self) -> usize {
        self.lock().spec.variation
    }

    #[getter]
    fn action_mode(&self) -> String {
        self.lock().spec.action_mode.name().to_string()
    }

    #[getter]
    fn action_dim(&self) -> usize {
        self.lock().spec.action_mode.dim()
    }

    #[getter]
    fn cameras(&self) -> Vec<String> {
        self.lock().spec.cameras.clone()
    }

    #[getter]
    fn image_size(&self) -> u32 {
        self.lock().spec.image_size
    }

    #[getter]
    fn grasp(&self) -> String {
        self.lock().spec.grasp.name().to_string()
    }

    #[getter]
    fn appearance(&self) -> String {
        self.lock().spec.appearance.name().to_string()
    }

    #[getter]
    fn perturb(&self) -> String {
        self.lock().spec.perturbations.to_string()
    }

    #[getter]
    fn depth(&self) -> bool {
        self.lock().spec.depth
    }

    #[getter]
    fn segmentation(&self) -> bool {
        self.lock().spec.segmentation
    }

    #[getter]
    fn max_steps(&self) -> usize {
        self.lock().spec.max_steps
    }

    /// Episode i's scripted-expert keyframes as `ee_pose` actions (privileged information, for
    /// demonstrations and checks; empty before the first reset).
    fn expert_plan(&self, i: usize) -> PyResult<Vec<Vec<f64>>> {
        let slots = self.lock();
        if i >= slots.len() {
            return Err(PyValueError::new_err(format!(
                "index: {i} is not an environment of {}",
                slots.len()
            )));
        }
        Ok(slots.slot(i).expert_plan())
    }

    /// Episode i's state hash (every body's pose and velocity), for reproducibility checks.
    fn state_hash(&self, i: usize) -> PyResult<Option<u64>> {
        let slots = self.lock();
        if i >= slots.len() {
            return Err(PyValueError::new_err(format!(
                "index: {i} is not an environment of {}",
                slots.len()
            )));
        }
        Ok(slots.slot(i).state_hash())
    }

    fn __len__(&self) -> usize {
        self.lock().len()
    }

    /// Episode i is reset to `seeds[i]` when that is not None, else stepped with `actions[i]`;
    /// every episode's observation is written into the arrays (episode first: `agent_pos`
    /// (N, 8), per camera `rgb` (N, H, W, 3) uint8, `depth` (N, H, W, 1) float32, `segmentation`
    /// (N, H, W, 1) int32). The GIL is released while the episodes run.
    #[pyo3(signature = (seeds, actions, agent_pos, rgb, depth, segmentation))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        actions: Option<PyReadonlyArray2<'py, f64>>,
        mut agent_pos: PyReadwriteArray2<'py, f64>,
        mut rgb: Vec<PyReadwriteArrayDyn<'py, u8>>,
        mut depth: Vec<PyReadwriteArrayDyn<'py, f32>>,
        mut segmentation: Vec<PyReadwriteArrayDyn<'py, i32>>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let mut slots = self.lock();
        let spec = slots.spec.clone();
        let count = slots.len();
        if seeds.len() != count {
            return Err(PyValueError::new_err(format!(
                "seeds: one per environment ({count}), got {}",
                seeds.len()
            )));
        }
        let dim = spec.action_mode.dim();
        let action_rows: Vec<Option<&[f64]>> = match &actions {
            Some(a) => {
                if a.shape() != [count, dim] {
                    return Err(PyValueError::new_err(format!(
                        "action: {} takes shape ({count}, {dim}) here, got {:?}",
                        spec.action_mode.name(),
                        a.shape()
                    )));
                }
                let all = a
                    .as_slice()
                    .map_err(|_| PyValueError::new_err("action: not a contiguous array"))?;
                all.chunks(dim).map(Some).collect()
            }
            None => vec![None; count],
        };
        let mut commands = Vec::with_capacity(count);
        for (i, (seed, action)) in seeds.iter().zip(&action_rows).enumerate() {
            commands.push(match (seed, action) {
                (Some(seed), _) => Command::Reset(*seed),
                (None, Some(action)) => {
                    check_action(spec.action_mode, action).map_err(|e| {
                        PyValueError::new_err(if count == 1 {
                            format!("action: {e}")
                        } else {
                            format!("action[{i}]: {e}")
                        })
                    })?;
                    Command::Step(action)
                }
                (None, None) => {
                    return Err(PyValueError::new_err(format!(
                        "action: environment {i} is stepped but no actions were given"
                    )))
                }
            });
        }
        let size = spec.image_size as usize;
        let expect = |name: &str, shape: &[usize], want: &[usize]| -> PyResult<()> {
            if shape == want {
                Ok(())
            } else {
                Err(PyValueError::new_err(format!(
                    "{name}: expected an array of shape {want:?}, got {shape:?}"
                )))
            }
        };
        expect("agent_pos", agent_pos.shape(), &[count, AGENT_POS_DIM])?;
        let cameras = spec.cameras.len();
        let wanted = [
            ("rgb", rgb.len(), cameras),
            ("depth", depth.len(), if spec.depth { cameras } else { 0 }),
            (
                "segmentation",
                segmentation.len(),
                if spec.segmentation { cameras } else { 0 },
            ),
        ];
        for (name, got, want) in wanted {
            if got != want {
                return Err(PyValueError::new_err(format!(
                    "{name}: one array per camera ({want}), got {got}"
                )));
            }
        }
        for a in &rgb {
            expect("rgb", a.shape(), &[count, size, size, 3])?;
        }
        for a in &depth {
            expect("depth", a.shape(), &[count, size, size, 1])?;
        }
        for a in &segmentation {
            expect("segmentation", a.shape(), &[count, size, size, 1])?;
        }
        let contiguous = |name: &str| PyValueError::new_err(format!("{name}: not contiguous"));
        let agent = agent_pos
            .as_slice_mut()
            .map_err(|_| contiguous("agent_pos"))?;
        let rgb: Vec<&mut [u8]> = rgb
            .iter_mut()
            .map(|a| a.as_slice_mut().map_err(|_| contiguous("rgb")))
            .collect::<PyResult<_>>()?;
        let depth: Vec<&mut [f32]> = depth
            .iter_mut()
            .map(|a| a.as_slice_mut().map_err(|_| contiguous("depth")))
            .collect::<PyResult<_>>()?;
        let segmentation: Vec<&mut [i32]> = segmentation
            .iter_mut()
            .map(|a| a.as_slice_mut().map_err(|_| contiguous("segmentation")))
            .collect::<PyResult<_>>()?;
        let outs = split_outputs(&spec, count, agent, rgb, depth, segmentation);
        let slots: &mut Slots = &mut slots;
        let reports = py.detach(move || slots.run(&commands, outs));
        reports.into_iter().map(|r| report_dict(py, r)).collect()
    }
}

impl NativeEnvs {
    fn lock(&self) -> std::sync::MutexGuard<'_, Slots> {
        // A panic inside an episode thread poisons the lock; the batch is still consistent
        // per episode, so later calls go on rather than failing forever.
        self.slots.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// A run folder written as `harness run` writes one: `episodes.csv` a row per episode as it
/// finishes (through the results crate, so `harness compare` and `harness report` read it), then
/// `summary.json` and `summary.csv`.
#[pyclass(module = "harness._native")]
struct RunWriter {
    dir: PathBuf,
    state: Mutex<(EpisodeWriter, Vec<EpisodeRecord>)>,
}

#[pymethods]
impl RunWriter {
    #[new]
    fn new(out: PathBuf) -> PyResult<RunWriter> {
        let csv = out.join("episodes.csv");
        if csv.metadata().is_ok_and(|m| m.len() > 0) {
            return Err(PyValueError::new_err(format!(
                "out: {} already holds a run (episodes.csv); choose a new folder",
                out.display()
            )));
        }
        std::fs::create_dir_all(&out).map_err(|e| {
            PyOSError::new_err(format!("out: cannot create {}: {e}", out.display()))
        })?;
        let writer = EpisodeWriter::append(&csv).map_err(|e| PyOSError::new_err(e.to_string()))?;
        Ok(RunWriter {
            dir: out,
            state: Mutex::new((writer, Vec::new())),
        })
    }

    /// Appends one episode (a JSON object with `episodes.csv`'s columns; null for a rate that
    /// is not a number, as JSON has no NaN) and flushes it.
    fn write(&self, record: &str) -> PyResult<()> {
        let record =
            record_from_json(record).map_err(|e| PyValueError::new_err(format!("record: {e}")))?;
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state
            .0
            .write(&record)
            .map_err(|e| PyOSError::new_err(e.to_string()))?;
        state.1.push(record);
        Ok(())
    }

    /// Writes the summary files; returns the summary table the CLI prints.
    fn finish(&self) -> PyResult<String> {
        let state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let summary = harness::run::write_summary(&self.dir, &state.1)
            .map_err(|e| PyOSError::new_err(e.to_string()))?;
        Ok(summary.to_table())
    }
}

/// The columns that are plain numbers in [`EpisodeRecord`] but may be NaN (a rate of no steps).
const MAYBE_NAN: [&str; 7] = [
    "sim_time_s",
    "wall_time_s",
    "policy_hz",
    "control_hz",
    "sim_ms_per_step",
    "render_ms_per_step",
    "policy_ms_per_step",
];

/// An episode from the JSON Python writes. The time and rate columns come as the strings of
/// Python's `repr` (null for NaN): serde_json reads a JSON number only to within a unit in the
/// last place, and Rust's `str::parse` reads `repr` exactly, so a Python evaluation's row equals
/// the CLI's bit for bit.
fn record_from_json(text: &str) -> Result<EpisodeRecord, String> {
    let mut value: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let mut exact: Vec<(&str, f64)> = Vec::new();
    if let Some(fields) = value.as_object_mut() {
        for key in MAYBE_NAN {
            let number = match fields.get(key) {
                Some(serde_json::Value::Null) => f64::NAN,
                Some(serde_json::Value::String(text)) => text
                    .parse()
                    .map_err(|_| format!("{key}: '{text}' is not a number"))?,
                _ => continue,
            };
            fields.insert(key.to_string(), serde_json::json!(0.0));
            exact.push((key, number));
        }
    }
    let mut record: EpisodeRecord = serde_json::from_value(value).map_err(|e| e.to_string())?;
    for (key, number) in exact {
        let field = match key {
            "sim_time_s" => &mut record.sim_time_s,
            "wall_time_s" => &mut record.wall_time_s,
            "policy_hz" => &mut record.policy_hz,
            "control_hz" => &mut record.control_hz,
            "sim_ms_per_step" => &mut record.sim_ms_per_step,
            "render_ms_per_step" => &mut record.render_ms_per_step,
            _ => &mut record.policy_ms_per_step,
        };
        *field = number;
    }
    Ok(record)
}

/// A variation's name (`cube_to_bowl`), or its index where it has none.
#[pyfunction]
fn variation_name(task: &str, variation: usize) -> PyResult<String> {
    let task = find_task(task).map_err(value_error)?;
    Ok(task.variation_name(variation))
}

/// A task as Python sees it: (name, suite, default action mode, variations, cameras, step limit
/// per action mode).
type TaskInfo = (
    String,
    String,
    String,
    usize,
    Vec<String>,
    Vec<(String, usize)>,
);

/// Every task, as [`TaskInfo`].
#[pyfunction(name = "tasks")]
fn task_list() -> PyResult<Vec<TaskInfo>> {
    tasks::all()
        .iter()
        .map(|t| {
            let cameras = task_cameras(t.as_ref()).map_err(PyRuntimeError::new_err)?;
            let limits = robots::ActionMode::ALL
                .iter()
                .map(|m| (m.name().to_string(), t.step_limit(*m)))
                .collect();
            Ok((
                t.name().to_string(),
                t.suite().name().to_string(),
                t.default_action_mode().name().to_string(),
                t.variations(),
                cameras,
                limits,
            ))
        })
        .collect()
}

/// A task's instructions for one variation (the episode's is chosen by its seed).
#[pyfunction]
#[pyo3(signature = (task, variation = 0))]
fn instructions(task: &str, variation: usize) -> PyResult<Vec<String>> {
    let task = find_task(task).map_err(value_error)?;
    if variation >= task.variations() {
        return Err(PyValueError::new_err(format!(
            "variation: {} has {} variation(s), got {variation}",
            task.name(),
            task.variations()
        )));
    }
    Ok(task
        .instructions(variation)
        .iter()
        .map(|s| s.to_string())
        .collect())
}

/// The box an action of `mode` lies in: (low, high), gripper last.
#[pyfunction]
fn action_bounds(mode: &str) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let mode = parse_action_mode(mode).map_err(value_error)?;
    Ok(harness::engine::action_bounds(mode))
}

/// The seed `harness run --seed base` gives episode (task, variation, run, trial).
#[pyfunction]
#[pyo3(signature = (task, trial, base = 0, variation = 0, run = 0))]
fn episode_seed(
    task: &str,
    trial: usize,
    base: u64,
    variation: usize,
    run: usize,
) -> PyResult<u64> {
    let task = find_task(task).map_err(value_error)?;
    Ok(harness::run::plan::episode_seed(
        base,
        task.name(),
        variation,
        run,
        trial,
    ))
}

/// The `harness` command with `argv` (the program name first); returns its exit code. The GIL is
/// released while it runs.
#[pyfunction]
fn main(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(move || harness::cli::main(argv))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnvs>()?;
    m.add_class::<RunWriter>()?;
    m.add_function(wrap_pyfunction!(variation_name, m)?)?;
    m.add_function(wrap_pyfunction!(task_list, m)?)?;
    m.add_function(wrap_pyfunction!(instructions, m)?)?;
    m.add_function(wrap_pyfunction!(action_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(main, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
