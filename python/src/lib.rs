//! `exosynth._native`: the exosynth library seen from Python. This layer only converts: files
//! are read, searched, fitted and written by the library exactly as the CLI does, and the
//! answers come back as numpy arrays, dicts and lists. The Python half (`exosynth/__init__.py`)
//! adds the dataclass-like wrappers and `to_pandas`.
//!
//! Every entry point runs inside [`guarded`]: bad input becomes `exosynth.InputError` (a
//! `ValueError` with `.file`, `.key` and `.line`), a failure of the solver, a read or a write
//! `exosynth.SolverError`, and a panic `SolverError` too, never a crash of the interpreter.
//! Long work ([`run_search`]) releases the GIL, reports progress to a callback and stops at the
//! search's next check when Ctrl-C arrives, raising `KeyboardInterrupt`.

use exosynth::Error;
use exosynth::analysis::PatientOverrides;
use exosynth::gait::opensim::{KneeSign, Side};
use exosynth::optimise::RunContext;
use exosynth::problem::{Family, Problem, ProblemError, SweepPatient};
use exosynth::report::{self, Provenance};
use numpy::{PyArray1, PyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

create_exception!(
    _native,
    InputError,
    PyValueError,
    "Bad input: a file, key or value exosynth refuses (the CLI's exit code 2)."
);
create_exception!(
    _native,
    SolverError,
    PyRuntimeError,
    "A search, fit, read or write that failed (the CLI's exit code 1), or an internal error."
);

/// The Python exception of a library error: `InputError` with the file, key and line of a
/// refusal, else `SolverError`.
fn to_py(py: Python<'_>, e: impl Into<Error>) -> PyErr {
    match e.into() {
        Error::Input(p) => input_error(py, &p),
        other => SolverError::new_err(other.to_string()),
    }
}

fn input_error(py: Python<'_>, p: &ProblemError) -> PyErr {
    let err = InputError::new_err(p.to_string());
    let value = err.value(py);
    // the attributes are plain data; setting them cannot fail on a fresh exception
    let _ = value.setattr("file", p.file.display().to_string());
    let _ = value.setattr("key", p.key.clone());
    let _ = value.setattr("line", p.line);
    let _ = value.setattr("reason", p.reason.clone());
    err
}

/// Runs `work`, turning a panic into `SolverError` (a panic must not cross into Python).
fn guarded<T>(work: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(work)) {
        Ok(r) => r,
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            Err(SolverError::new_err(format!(
                "internal error (a panic, caught): {what}"
            )))
        }
    }
}

fn read_text(py: Python<'_>, path: &Path) -> PyResult<String> {
    exosynth::problem::read_text(path).map_err(|e| to_py(py, e))
}

/// Parses a JSON text the library wrote into Python objects.
fn json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A serde value as Python objects (through JSON, so that the keys are the CLI's).
fn to_object<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| SolverError::new_err(e.to_string()))?;
    json(py, &text)
}

fn side_of(side: &str) -> PyResult<Side> {
    match side {
        "left" => Ok(Side::Left),
        "right" => Ok(Side::Right),
        other => Err(InputError::new_err(format!(
            "side: {other:?} is not a side: give \"left\" or \"right\""
        ))),
    }
}

/// Refuses a count outside the CLI's range for the same flag.
fn within(key: &str, v: usize, lo: usize, hi: usize) -> PyResult<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(InputError::new_err(format!(
            "{key}: {v} is outside {lo}..={hi}"
        )))
    }
}

/// The sizes of a `patient={...}` dict (`height_mm`, `thigh_mm`, `shank_mm`), under the
/// keywords given beside it; an unknown key is refused by name.
fn sizes_of(
    patient: Option<&Bound<'_, PyDict>>,
    height_mm: Option<f64>,
    thigh_mm: Option<f64>,
    shank_mm: Option<f64>,
) -> PyResult<(Option<f64>, Option<f64>, Option<f64>)> {
    let Some(d) = patient else {
        return Ok((height_mm, thigh_mm, shank_mm));
    };
    let (mut h, mut t, mut s) = (None, None, None);
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let value: f64 = v
            .extract()
            .map_err(|_| InputError::new_err(format!("patient.{key}: a size is a number in mm")))?;
        match key.as_str() {
            "height_mm" => h = Some(value),
            "thigh_mm" => t = Some(value),
            "shank_mm" => s = Some(value),
            other => {
                return Err(InputError::new_err(format!(
                    "patient.{other}: unknown key (a patient is height_mm, or thigh_mm and shank_mm)"
                )));
            }
        }
    }
    Ok((height_mm.or(h), thigh_mm.or(t), shank_mm.or(s)))
}

/// The patient a call names, as the CLI's patient flags.
fn overrides(
    height_mm: Option<f64>,
    thigh_mm: Option<f64>,
    shank_mm: Option<f64>,
    gait: Option<Vec<PathBuf>>,
    side: Option<&str>,
) -> PyResult<PatientOverrides> {
    Ok(PatientOverrides {
        height_mm,
        thigh_mm,
        shank_mm,
        gait: gait.unwrap_or_default(),
        side: side.map(side_of).transpose()?,
        ..PatientOverrides::default()
    })
}

/// Runs a search off the GIL on `threads` threads (all by default), calling `progress(done)`
/// with the evaluations so far about ten times a second and stopping the search at its next
/// check on Ctrl-C (then `KeyboardInterrupt` is raised) or when the callback raises.
fn run_search<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
    work: impl FnOnce(&RunContext) -> Result<T, Error> + Send,
) -> PyResult<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| SolverError::new_err(e.to_string()))?;
    let ctx = RunContext::default();
    let outcome = std::thread::scope(|s| -> PyResult<_> {
        let worker = s.spawn(|| pool.install(|| catch_unwind(AssertUnwindSafe(|| work(&ctx)))));
        let mut interrupted: Option<PyErr> = None;
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if interrupted.is_some() {
                continue;
            }
            if let Some(cb) = &progress
                && let Err(e) = cb.call1(py, (ctx.evaluations(),))
            {
                ctx.stop();
                interrupted = Some(e);
                continue;
            }
            if let Err(e) = py.check_signals() {
                ctx.stop();
                interrupted = Some(e);
            }
        }
        let joined = worker
            .join()
            .map_err(|_| SolverError::new_err("internal error: the search thread died"))?;
        if let Some(e) = interrupted {
            return Err(e);
        }
        Ok(joined)
    })?;
    match outcome {
        Ok(r) => r.map_err(|e| to_py(py, e)),
        Err(_) => Err(SolverError::new_err(
            "internal error (a panic in the search, caught)",
        )),
    }
}

/// A design file (`analyse` takes it): a topology with its values and modes, and a goal.
#[pyclass(module = "exosynth._native", frozen)]
struct Design {
    design: exosynth::problem::Design,
}

#[pymethods]
impl Design {
    /// The design's name (its results folder).
    #[getter]
    fn name(&self) -> String {
        self.design.name.clone()
    }

    /// The topology's name.
    #[getter]
    fn topology(&self) -> String {
        self.design.mechanism.topology.name.clone()
    }

    /// Every dimension by its topology name (angles in degrees).
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        values_dict(py, &self.design.mechanism)
    }

    /// Analyses the design as `exosynth analyse` does; returns a dict: `metrics` (the CLI's
    /// `--json` keys), `modes`, and numpy arrays over the crank turn: `crank_deg`, `t_s`,
    /// `trace` (n x 2, mm), `hip_deg`, `knee_deg`, `transmission_deg` (n x dyads),
    /// `crank_torque_nm`; for a leg with a patient, `ankle` and `target_ankle` at the gait
    /// samples (n x 2, human frame, mm).
    #[pyo3(signature = (samples=360, height_mm=None, thigh_mm=None, shank_mm=None, gait=None, side=None, patient=None))]
    #[allow(clippy::too_many_arguments)]
    fn analyse<'py>(
        &self,
        py: Python<'py>,
        samples: usize,
        height_mm: Option<f64>,
        thigh_mm: Option<f64>,
        shank_mm: Option<f64>,
        gait: Option<Vec<PathBuf>>,
        side: Option<&str>,
        patient: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            within("samples", samples, 8, 1_000_000)?;
            let (height_mm, thigh_mm, shank_mm) = sizes_of(patient, height_mm, thigh_mm, shank_mm)?;
            let o = overrides(height_mm, thigh_mm, shank_mm, gait, side)?;
            let design = self.design.clone();
            let a = py
                .detach(|| exosynth::analysis::analyse(design, samples, &o))
                .map_err(|e| input_error(py, &e))?;
            let out = PyDict::new(py);
            out.set_item("metrics", json(py, &report::analysis_json(&a))?)?;
            let t = &a.design.mechanism.topology;
            let angles = a.grid.angles().to_vec();
            let omega = a.design.mechanism.omega_rad_s;
            let t_s: Vec<f64> = angles.iter().map(|th| th / omega).collect();
            let crank_deg: Vec<f64> = angles.iter().map(|th| th.to_degrees()).collect();
            out.set_item("crank_deg", PyArray1::from_vec(py, crank_deg))?;
            out.set_item("t_s", PyArray1::from_vec(py, t_s))?;
            let trace: Vec<Vec<f64>> = (0..a.cycle.len())
                .map(|i| {
                    let p = a.cycle.joint(i, t.trace);
                    vec![p.x, p.y]
                })
                .collect();
            out.set_item("trace", array2(py, &trace)?)?;
            let transmission: Vec<Vec<f64>> = (0..a.cycle.len())
                .map(|i| {
                    (0..a.cycle.dyad_count())
                        .map(|k| a.cycle.dyad(i, k).transmission_deg())
                        .collect()
                })
                .collect();
            out.set_item("transmission_deg", array2(py, &transmission)?)?;
            if let Some((hip, knee)) = &a.flexion {
                out.set_item("hip_deg", PyArray1::from_vec(py, hip.clone()))?;
                out.set_item("knee_deg", PyArray1::from_vec(py, knee.clone()))?;
            }
            if let Some(f) = &a.forces {
                out.set_item("crank_torque_nm", PyArray1::from_vec(py, f.crank.totals()))?;
            }
            if let Some(p) = &a.patient {
                out.set_item("ankle", points(py, &p.fit.ankle)?)?;
                out.set_item("target_ankle", points(py, &p.target.ankle)?)?;
            }
            Ok(out)
        })
    }
}

fn array2<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray2::from_vec2(py, rows).map_err(|e| SolverError::new_err(e.to_string()))
}

/// Points as an n x 2 array (x, y in mm).
fn points<'py>(
    py: Python<'py>,
    v: &[nalgebra::Point2<f64>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = v.iter().map(|q| vec![q.x, q.y]).collect();
    array2(py, &rows)
}

/// A design's dimensions by their topology names (angles in degrees).
fn values_dict<'py>(
    py: Python<'py>,
    m: &exosynth::linkage::Mechanism,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in m.named_values() {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// A patient's settings on a device, as `fit` and a family's rows give them: `values`,
/// `offsets_mm`, `metrics` and `violation`.
fn setting_dict<'py>(
    py: Python<'py>,
    s: &exosynth::optimise::Setting,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("values", values_dict(py, &s.mechanism)?)?;
    d.set_item("offsets_mm", s.offsets_mm.clone())?;
    d.set_item("metrics", to_object(py, &s.metrics)?)?;
    d.set_item("violation", s.violation)?;
    Ok(d)
}

/// Reads a design file.
#[pyfunction]
fn load_design(py: Python<'_>, path: PathBuf) -> PyResult<Design> {
    guarded(|| {
        let text = read_text(py, &path)?;
        let design = exosynth::problem::parse_design(&path, &text).map_err(|e| to_py(py, e))?;
        Ok(Design { design })
    })
}

/// A problem file (`optimise` takes it), with the file's bytes for the results' provenance.
#[pyclass(module = "exosynth._native", frozen)]
struct ProblemFile {
    path: PathBuf,
    text: String,
    problem: Problem,
}

#[pymethods]
impl ProblemFile {
    /// The problem's name (its results folder).
    #[getter]
    fn name(&self) -> String {
        self.problem.name.clone()
    }

    /// The topology's name.
    #[getter]
    fn topology(&self) -> String {
        self.problem.topology.name.clone()
    }

    /// The file's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.problem.budget.seed
    }

    /// The file's evaluation budget.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.problem.budget.evaluations
    }
}

/// Reads a problem file.
#[pyfunction]
fn load_problem(py: Python<'_>, path: PathBuf) -> PyResult<ProblemFile> {
    guarded(|| {
        let text = read_text(py, &path)?;
        let problem = exosynth::problem::parse_problem(&path, &text).map_err(|e| to_py(py, e))?;
        Ok(ProblemFile {
            path,
            text,
            problem,
        })
    })
}

/// The ranked designs of one `optimise` run, with what `save` needs to write the CLI's files.
#[pyclass(module = "exosynth._native", frozen)]
struct Ranked {
    problem: Problem,
    target: Option<exosynth::gait::Target>,
    outcome: exosynth::optimise::Outcome,
    provenance: Provenance,
    wall_s: f64,
}

#[pymethods]
impl Ranked {
    /// The ranked designs, best first: the CLI's `--json` keys (`rank`, `feasible`,
    /// `violation`, `objective`, `values`, `modes`) and a leg design's `metrics`.
    fn designs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = json(py, &report::ranked_json(&self.outcome))?;
        for (row, d) in rows.try_iter()?.zip(&self.outcome.designs) {
            if let exosynth::optimise::Score::Leg(m) = &d.score {
                row?.set_item("metrics", to_object(py, m)?)?;
            }
        }
        Ok(rows)
    }

    /// Objective evaluations spent.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.outcome.evaluations
    }

    /// Why the search stopped: "budget", "deadline" or "requested".
    #[getter]
    fn termination(&self) -> String {
        format!("{:?}", self.outcome.termination).to_lowercase()
    }

    /// Writes the run's result folder, `<dir>/<name>/`, as `exosynth optimise` does (the
    /// same bytes in every file but manifest.json's wall time); returns the folder.
    fn save(&self, py: Python<'_>, dir: PathBuf) -> PyResult<PathBuf> {
        guarded(|| {
            let files = report::optimise_files(
                &self.problem,
                &self.outcome,
                self.target.as_ref(),
                &self.provenance,
                self.wall_s,
            )
            .map_err(|e| to_py(py, e))?;
            let folder = dir.join(&self.problem.name);
            exosynth::store::write_files(&folder, &files).map_err(|e| to_py(py, e))?;
            Ok(folder)
        })
    }
}

/// Searches a problem as `exosynth optimise` does; `seed` and `evaluations` override the
/// file's, as the CLI's flags do.
#[pyfunction]
#[pyo3(signature = (problem, seed=None, evaluations=None, threads=None, progress=None))]
fn optimise(
    py: Python<'_>,
    problem: &ProblemFile,
    seed: Option<u64>,
    evaluations: Option<u64>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Ranked> {
    guarded(|| {
        let mut p = problem.problem.clone();
        if let Some(s) = seed {
            p.budget.seed = s;
        }
        if let Some(e) = evaluations {
            p.budget.evaluations = e;
        }
        let target = match &p.goal {
            exosynth::problem::Goal::Leg { patient, .. } => {
                Some(patient.target().map_err(|e| to_py(py, e))?)
            }
            exosynth::problem::Goal::Points { .. } => None,
        };
        let provenance = Provenance::new(
            report::optimise_command(&problem.path, seed, evaluations, false),
            problem.text.as_bytes(),
        );
        let started = Instant::now();
        let outcome = run_search(py, threads, progress, |ctx| {
            exosynth::optimise::optimise(&p, target.as_ref(), ctx)
        })?;
        Ok(Ranked {
            problem: p,
            target,
            outcome,
            provenance,
            wall_s: started.elapsed().as_secs_f64(),
        })
    })
}

/// A family file (`family` takes it).
#[pyclass(module = "exosynth._native", frozen)]
struct FamilyFile {
    path: PathBuf,
    text: String,
    family: Family,
}

#[pymethods]
impl FamilyFile {
    /// The family's name (its results folder).
    #[getter]
    fn name(&self) -> String {
        self.family.name.clone()
    }

    /// Its patients' ids, in order.
    #[getter]
    fn patients(&self) -> Vec<String> {
        self.family.patients.iter().map(|p| p.id.clone()).collect()
    }
}

/// Reads a family file.
#[pyfunction]
fn load_family(py: Python<'_>, path: PathBuf) -> PyResult<FamilyFile> {
    guarded(|| {
        let text = read_text(py, &path)?;
        let family = exosynth::problem::parse_family(&path, &text).map_err(|e| to_py(py, e))?;
        Ok(FamilyFile { path, text, family })
    })
}

/// One family search: the device and each patient's settings.
#[pyclass(module = "exosynth._native", frozen)]
struct FamilyRun {
    family: Family,
    outcome: exosynth::optimise::FamilyOutcome,
    provenance: Provenance,
    wall_s: f64,
    threads: usize,
}

#[pymethods]
impl FamilyRun {
    /// One dict per patient: `patient`, `height_mm`, `weight`, `served`, `violation`,
    /// `offsets_mm` (each adjustment's setting), `values` (the patient's design) and `metrics`.
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        let threshold = self.family.threshold_mm;
        for s in &self.outcome.settings {
            let d = setting_dict(py, s)?;
            d.set_item("patient", s.patient.id.clone())?;
            d.set_item("height_mm", s.patient.height_mm)?;
            d.set_item("weight", s.weight)?;
            d.set_item("served", s.served(threshold))?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Writes `<dir>/<name>/` as `exosynth family` does (the same bytes in every file but
    /// manifest.json); returns the folder.
    fn save(&self, py: Python<'_>, dir: PathBuf) -> PyResult<PathBuf> {
        guarded(|| {
            let mut files = report::family_files(&self.family, &self.outcome, &self.provenance)
                .map_err(|e| to_py(py, e))?;
            files.push(exosynth::store::ResultFile::new(
                "manifest.json",
                report::family_manifest(
                    &self.family,
                    &self.outcome,
                    &self.provenance,
                    self.wall_s,
                    self.threads,
                ),
            ));
            let folder = dir.join(&self.family.name);
            exosynth::store::write_files(&folder, &files).map_err(|e| to_py(py, e))?;
            Ok(folder)
        })
    }
}

/// Searches a family as `exosynth family` does.
#[pyfunction]
#[pyo3(signature = (family, evaluations=None, threads=None, progress=None))]
fn family(
    py: Python<'_>,
    family: &FamilyFile,
    evaluations: Option<u64>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<FamilyRun> {
    guarded(|| {
        let mut f = family.family.clone();
        if let Some(e) = evaluations {
            f.problem.budget.evaluations = e;
        }
        let provenance = Provenance::new(
            report::family_command(&family.path, "", evaluations),
            family.text.as_bytes(),
        );
        let started = Instant::now();
        let (outcome, used) = run_search(py, threads, progress, |ctx| {
            exosynth::optimise::optimise_family(&f, ctx).map(|o| (o, rayon::current_num_threads()))
        })?;
        Ok(FamilyRun {
            family: f,
            outcome,
            provenance,
            wall_s: started.elapsed().as_secs_f64(),
            threads: used,
        })
    })
}

/// A sweep file (`sweep` takes it).
#[pyclass(module = "exosynth._native", frozen)]
struct SweepFile {
    path: PathBuf,
    sweep: exosynth::sweep::Sweep,
}

#[pymethods]
impl SweepFile {
    /// The sweep's name (its results folder).
    #[getter]
    fn name(&self) -> String {
        self.sweep.name.clone()
    }

    /// How many jobs it runs (patients x variants x seeds).
    #[getter]
    fn jobs(&self) -> usize {
        self.sweep.jobs().len()
    }
}

/// Reads a sweep file.
#[pyfunction]
fn load_sweep(py: Python<'_>, path: PathBuf) -> PyResult<SweepFile> {
    guarded(|| {
        let text = read_text(py, &path)?;
        let sweep = exosynth::sweep::parse_sweep(&path, &text).map_err(|e| to_py(py, e))?;
        Ok(SweepFile { path, sweep })
    })
}

/// Runs a sweep as `exosynth sweep` does, into `<out>/<name>/` (a sweep is a folder of
/// committed jobs, so it always writes); returns each job's record (job.json's keys), in job
/// order. `progress(done)` counts jobs; Ctrl-C stops after the running job, as the CLI's
/// does, and raises `KeyboardInterrupt` (run again with `resume=True`).
#[pyfunction]
#[pyo3(signature = (sweep, out, resume=false, threads=None, progress=None))]
fn sweep<'py>(
    py: Python<'py>,
    sweep: &SweepFile,
    out: PathBuf,
    resume: bool,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    guarded(|| {
        let report = run_search(py, threads, progress, |ctx| {
            let stop = ctx.stop_flag();
            let options = exosynth::sweep::SweepOptions {
                resume,
                ..exosynth::sweep::SweepOptions::new(&out, &stop)
            };
            exosynth::sweep::run_sweep(&sweep.sweep, &sweep.path, options, |done, _, _, _| {
                ctx.progress
                    .store(done as u64, std::sync::atomic::Ordering::Relaxed);
            })
        })?;
        to_object(py, &report.records)
    })
}

/// A built device (a family's device.toml, its folder or a `--frames` folder).
#[pyclass(module = "exosynth._native", frozen)]
struct Device {
    frames: Vec<exosynth::problem::DeviceFrame>,
}

#[pymethods]
impl Device {
    /// The device's name.
    #[getter]
    fn name(&self) -> String {
        self.frames[0].device.name.clone()
    }

    /// Its frames' labels (one `None` for a one-frame device).
    #[getter]
    fn frames(&self) -> Vec<Option<String>> {
        self.frames.iter().map(|f| f.label.clone()).collect()
    }

    /// Fits a new patient as `exosynth fit` does; returns a dict: `frame`, `values` (the
    /// patient's design, by dimension name), `offsets_mm`, `metrics`, `violation`, the same
    /// for every adjustment at its centre under `centre`, and the fitted design's curves:
    /// `ankle` and `target_ankle` at the gait samples and `path` over a turn (n x 2, human
    /// frame, mm), `hip_deg` and `knee_deg`.
    #[pyo3(signature = (height_mm=None, thigh_mm=None, shank_mm=None, gait=None, side=None, seed=1, patient=None))]
    #[allow(clippy::too_many_arguments)]
    fn fit<'py>(
        &self,
        py: Python<'py>,
        height_mm: Option<f64>,
        thigh_mm: Option<f64>,
        shank_mm: Option<f64>,
        gait: Option<Vec<PathBuf>>,
        side: Option<&str>,
        seed: u64,
        patient: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let (height_mm, thigh_mm, shank_mm) = sizes_of(patient, height_mm, thigh_mm, shank_mm)?;
            let o = overrides(height_mm, thigh_mm, shank_mm, gait, side)?;
            let mut spec = o.apply(None).map_err(|e| to_py(py, e))?.ok_or_else(|| {
                InputError::new_err(
                    "fit needs the patient: give height_mm, or thigh_mm and shank_mm",
                )
            })?;
            if o.gait.is_empty() {
                spec.gait = self.frames[0].device.gait.clone();
            }
            if o.reference.is_none() {
                spec.reference = self.frames[0].device.reference;
            }
            let who = SweepPatient {
                id: "patient".into(),
                height_mm: spec.height_mm,
                thigh_mm: spec.thigh_mm,
                shank_mm: spec.shank_mm,
                gait: None,
            };
            let frames = &self.frames;
            let choice = py
                .detach(|| exosynth::optimise::fit_frames(frames, &who, &spec, seed))
                .map_err(|e| to_py(py, e))?;
            let best = choice.best();
            let out = setting_dict(py, &best.setting)?;
            out.set_item("frame", best.frame.clone())?;
            // the settled design's curves against the patient, as analyse gives them
            let target = spec.target().map_err(|e| to_py(py, e))?;
            let curves =
                exosynth::fit::evaluate(&best.setting.mechanism, &target).map_err(|e| {
                    SolverError::new_err(format!("the fitted design does not build: {e}"))
                })?;
            out.set_item("ankle", points(py, &curves.ankle)?)?;
            out.set_item("target_ankle", points(py, &target.ankle)?)?;
            out.set_item("path", points(py, &curves.path)?)?;
            out.set_item("hip_deg", PyArray1::from_vec(py, curves.hip_deg))?;
            out.set_item("knee_deg", PyArray1::from_vec(py, curves.knee_deg))?;
            out.set_item("centre", setting_dict(py, &best.centre)?)?;
            Ok(out)
        })
    }
}

/// Reads a built device.
#[pyfunction]
fn load_device(py: Python<'_>, path: PathBuf) -> PyResult<Device> {
    guarded(|| {
        let frames = exosynth::problem::read_devices(&path).map_err(|e| to_py(py, e))?;
        Ok(Device { frames })
    })
}

/// Reads gait-lab trials (C3D, OpenSim .mot/.sto) of one side as `exosynth gait import`
/// does; returns a dict: `phase`, `hip_deg`, `knee_deg` (and their `_sd_deg` spreads and
/// `pelvic_tilt_deg` where the files give them), `strides`, `median_stride_s`,
/// `thigh_mm`/`shank_mm` from the joint centres, `mass_kg`, `height_mm` and `notes`.
#[pyfunction]
#[pyo3(signature = (paths, side="right", samples=50))]
fn import_lab<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    side: &str,
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        within("samples", samples, 8, 10_000)?;
        let options = exosynth::gait::lab::LabOptions {
            side: side_of(side)?,
            knee: KneeSign::Detect,
            labels: Default::default(),
            samples,
        };
        exosynth::gait::lab::only_lab_files(&paths).map_err(|e| input_error(py, &e))?;
        let lab = py
            .detach(|| exosynth::gait::lab::import_lab(&paths, &options))
            .map_err(|e| to_py(py, e))?;
        let t = &lab.averaged.table;
        let out = PyDict::new(py);
        out.set_item("phase", PyArray1::from_vec(py, t.phase.clone()))?;
        out.set_item("hip_deg", PyArray1::from_vec(py, t.hip_deg.clone()))?;
        out.set_item("knee_deg", PyArray1::from_vec(py, t.knee_deg.clone()))?;
        if let Some(v) = &t.hip_spread_deg {
            out.set_item("hip_sd_deg", PyArray1::from_vec(py, v.clone()))?;
        }
        if let Some(v) = &t.knee_spread_deg {
            out.set_item("knee_sd_deg", PyArray1::from_vec(py, v.clone()))?;
        }
        if let Some(v) = &t.pelvic_tilt_deg {
            out.set_item("pelvic_tilt_deg", PyArray1::from_vec(py, v.clone()))?;
        }
        out.set_item("strides", lab.averaged.strides.len())?;
        out.set_item("median_stride_s", lab.averaged.median_s)?;
        out.set_item("thigh_mm", lab.segments_mm.map(|s| s.0))?;
        out.set_item("shank_mm", lab.segments_mm.map(|s| s.1))?;
        out.set_item("mass_kg", lab.mass_kg)?;
        out.set_item("height_mm", lab.height_mm)?;
        out.set_item("notes", lab.notes.clone())?;
        Ok(out)
    })
}

/// `Design.analyse` without building a single Python object: what the benchmark subtracts to
/// find the cost of the conversion (python/benches/analyse_overhead.py).
#[pyfunction]
#[pyo3(signature = (design, samples=360))]
fn _analyse_unconverted(py: Python<'_>, design: &Design, samples: usize) -> PyResult<()> {
    guarded(|| {
        let d = design.design.clone();
        exosynth::analysis::analyse(d, samples, &PatientOverrides::default())
            .map(|_| ())
            .map_err(|e| input_error(py, &e))
    })
}

/// Panics inside [`guarded`], so that a test can show a panic arrives as `SolverError`.
#[pyfunction]
fn _panic_for_test() -> PyResult<()> {
    guarded(|| panic!("a deliberate panic"))
}

/// Sleeps `seconds` without the GIL, in the search's thread and stop machinery: a test of
/// the GIL's release and of Ctrl-C that does not depend on a search's length.
#[pyfunction]
#[pyo3(signature = (seconds, progress=None))]
fn _wait_for_test(py: Python<'_>, seconds: f64, progress: Option<Py<PyAny>>) -> PyResult<bool> {
    guarded(|| {
        run_search(py, Some(1), progress, |ctx| {
            let until = Instant::now() + Duration::from_secs_f64(seconds.max(0.0));
            while Instant::now() < until && !ctx.stop_requested() {
                ctx.progress
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(5));
            }
            Ok(ctx.stop_requested())
        })
    })
}

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Design>()?;
    m.add_class::<ProblemFile>()?;
    m.add_class::<Ranked>()?;
    m.add_class::<FamilyFile>()?;
    m.add_class::<FamilyRun>()?;
    m.add_class::<Device>()?;
    m.add_function(wrap_pyfunction!(load_design, m)?)?;
    m.add_function(wrap_pyfunction!(load_problem, m)?)?;
    m.add_function(wrap_pyfunction!(optimise, m)?)?;
    m.add_function(wrap_pyfunction!(load_family, m)?)?;
    m.add_function(wrap_pyfunction!(family, m)?)?;
    m.add_class::<SweepFile>()?;
    m.add_function(wrap_pyfunction!(load_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(load_device, m)?)?;
    m.add_function(wrap_pyfunction!(import_lab, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(_analyse_unconverted, m)?)?;
    m.add_function(wrap_pyfunction!(_wait_for_test, m)?)?;
    Ok(())
}
