//! The records exosynth keeps about its runs (manifest.json, job.json, device.toml): one serde
//! type per record, used both to write it and to read it back, so that a field cannot be
//! written under one name and looked up under another.

use crate::Error;
use crate::fit::{Constraints, Metrics, Rank};
use crate::problem::{Budget, ProblemError};
use serde::{Deserialize, Serialize, de::DeserializeOwned};
use std::collections::BTreeMap;
use std::path::Path;

/// The tool's name and version, as every record gives them.
///
/// ```
/// let t = exosynth::report::records::Tool::this();
/// assert_eq!(t.tool, "exosynth");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tool {
    /// Always "exosynth".
    pub tool: String,
    /// The crate version that wrote the record.
    pub version: String,
}

impl Tool {
    /// This build.
    ///
    /// ```
    /// assert_eq!(exosynth::report::records::Tool::this().version, env!("CARGO_PKG_VERSION"));
    /// ```
    pub fn this() -> Self {
        Tool {
            tool: "exosynth".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// An input file a result depends on, with its hash.
///
/// ```
/// use exosynth::report::records::InputFile;
/// let f = InputFile { file: "seeds.csv".into(), sha256: "ab".into(), designs: Some(2) };
/// assert_eq!(f.designs, Some(2));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputFile {
    /// Its path as the problem names it.
    pub file: String,
    /// sha256 of its bytes, hex.
    pub sha256: String,
    /// How many designs it holds (seed designs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub designs: Option<usize>,
}

impl InputFile {
    /// The record of a mechanism problem's seed designs, if it has any.
    ///
    /// ```
    /// # let path = "problems/stephenson-leg-synthesis.toml";
    /// # let p = exosynth::problem::parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// let f = exosynth::report::records::InputFile::seeds(&p.seed_designs).unwrap();
    /// assert_eq!(f.designs, Some(p.seed_designs.unwrap().designs.len()));
    /// ```
    pub fn seeds(seeds: &Option<crate::problem::Seeds>) -> Option<Self> {
        seeds
            .as_ref()
            .map(|s| Self::of_seeds(&s.file, &s.sha256, s.designs.len()))
    }

    fn of_seeds(file: &std::path::Path, sha256: &str, designs: usize) -> Self {
        InputFile {
            file: file.display().to_string(),
            sha256: sha256.to_string(),
            designs: Some(designs),
        }
    }
}

/// One local refinement, as the manifest gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefinementRecord {
    /// The start it ran in.
    pub start: String,
    /// QPs solved.
    pub iterations: usize,
    /// Steps kept.
    pub steps_kept: usize,
    /// KKT residual at the last QP.
    pub kkt_residual: f64,
    /// Why it stopped.
    pub stopped: crate::optimise::SqpStop,
    /// The design's rank before.
    pub before: Rank,
    /// After.
    pub after: Rank,
}

/// manifest.json of a `family` run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyManifest {
    /// Tool and version.
    #[serde(flatten)]
    pub tool: Tool,
    /// The command that reproduces the run.
    pub command: String,
    /// sha256 of the family file.
    pub family_sha256: String,
    /// The problem it shares.
    pub problem: String,
    /// Its topology's name.
    pub topology: String,
    /// sha256 of the topology's text.
    pub topology_sha256: String,
    /// The seed designs file, if any.
    pub seed_designs: Option<InputFile>,
    /// The aggregate over patients.
    pub aggregate: String,
    /// The adjustments, in the layout's order: name, kind and travel.
    pub adjustments: Vec<String>,
    /// The seed.
    pub seed: u64,
    /// The global stage's budget.
    pub evaluations_budget: u64,
    /// Patients.
    pub patients: usize,
    /// Patients served.
    pub served: usize,
    /// Weighted share served, 0 to 1.
    pub served_share: f64,
    /// Global-stage and polish evaluations.
    pub evaluations: u64,
    /// Evaluations of the settings' inner optimisation.
    pub inner_evaluations: u64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Threads used.
    pub threads: usize,
    /// Every tunable number of the search (the problem's `[search]` table over its defaults).
    #[serde(default)]
    pub search: crate::problem::SearchSettings,
    /// How the global stage ended: its budget spent, its deadline, or stopped.
    pub termination: String,
    /// False when a time limit or a stop made the outcome depend on the machine.
    pub reproducible: bool,
    /// The global stage's starts.
    pub starts: Vec<StartRecord>,
}

/// One start of a search in its manifest: its modes and direction, evaluations, why it
/// stopped and its best rank.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartRecord {
    /// Its modes and crank direction.
    pub start: String,
    /// Evaluations it spent.
    pub evaluations: u64,
    /// How its restarts stopped.
    pub stopped: crate::optimise::RestartStops,
    /// Whether its best meets the stage's constraints.
    pub best_feasible: bool,
    /// Its best objective (the largest float where none is finite).
    pub best_objective: f64,
    /// Its best shortfall.
    pub best_violation: f64,
}

impl StartRecord {
    /// The record of one start, named by the topology's modes.
    pub fn of(s: &crate::optimise::StageReport, modes: &[String]) -> Self {
        StartRecord {
            start: s.start.label(modes),
            evaluations: s.evaluations,
            stopped: s.stopped,
            best_feasible: s.best.feasible(),
            best_objective: if s.best.objective.is_finite() {
                s.best.objective
            } else {
                f64::MAX
            },
            best_violation: s.best.violation,
        }
    }
}

/// manifest.json of a `family --frames` run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FramesManifest {
    /// Tool and version.
    #[serde(flatten)]
    pub tool: Tool,
    /// sha256 of the family file.
    pub family_sha256: String,
    /// The problem it shares.
    pub problem: String,
    /// Frame sizes found.
    pub frames: usize,
    /// Family searches tried.
    pub tries: usize,
    /// Global-stage evaluations per try.
    pub evaluations_per_try: u64,
    /// A patient is served under this path RMS, mm.
    pub path_rms_threshold_mm: Option<f64>,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Threads used.
    pub threads: usize,
    /// False when a time limit made the outcome depend on the machine.
    pub reproducible: bool,
}

/// manifest.json of `family --plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanManifest {
    /// Tool and version.
    #[serde(flatten)]
    pub tool: Tool,
    /// The command that reproduces it.
    pub command: String,
    /// sha256 of the family file.
    pub family_sha256: String,
    /// The problem it shares.
    pub problem: String,
    /// The candidates, in the topology's order.
    pub candidates: Vec<String>,
    /// The adjustments chosen, in the order chosen.
    pub chosen: Vec<String>,
    /// Family searches run.
    pub searches: usize,
    /// Global-stage evaluations per search.
    pub evaluations_per_search: u64,
    /// A patient is served under this path RMS, mm.
    pub path_rms_threshold_mm: Option<f64>,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Threads used.
    pub threads: usize,
    /// False when a time limit or a stop made the outcome depend on the machine.
    pub reproducible: bool,
}

/// A sweep's variant, as its manifest gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantRecord {
    /// Its name.
    pub name: String,
    /// Its problem file.
    pub problem: String,
    /// Its constraints.
    pub constraints: Constraints,
    /// Its budget.
    pub budget: Budget,
}

/// manifest.json of a sweep run (one shard, or the whole sweep).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    /// Tool and version.
    #[serde(flatten)]
    pub tool: Tool,
    /// The git commit the binary was built from, where known.
    pub git_commit: String,
    /// The sweep's name.
    pub sweep: String,
    /// The sweep file.
    pub sweep_file: String,
    /// Its sha256: a resume into this folder must come from the same file.
    pub sweep_sha256: String,
    /// Every file the sweep reads, with its hash.
    pub inputs: Vec<InputFile>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// The variants.
    pub variants: Vec<VariantRecord>,
    /// Threads used.
    pub threads: usize,
    /// When it started, Unix seconds.
    pub started_unix_s: u64,
    /// When it finished (none while it runs).
    pub finished_unix_s: Option<u64>,
    /// Jobs in the whole sweep.
    pub jobs: usize,
    /// The shard, "i/n", if one.
    pub shard: Option<String>,
    /// Stopped by Ctrl-C.
    pub stopped_early: bool,
    /// Jobs done.
    pub jobs_done: usize,
    /// Jobs failed.
    pub jobs_failed: usize,
    /// Jobs kept from an earlier run.
    pub jobs_skipped_on_resume: usize,
}

/// manifest.json of a folder `merge` made from a sweep's shards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergedManifest {
    /// Tool and version.
    #[serde(flatten)]
    pub tool: Tool,
    /// The sweep's name.
    pub sweep: String,
    /// The sweep file's sha256.
    pub sweep_sha256: String,
    /// The folders merged.
    pub merged_from: Vec<String>,
    /// Each shard's own manifest.
    pub runs: Vec<SweepManifest>,
    /// Jobs done.
    pub jobs_done: usize,
    /// Jobs failed.
    pub jobs_failed: usize,
}

/// How a sweep's job ended.
///
/// ```
/// use exosynth::report::records::JobStatus;
/// assert_eq!(serde_json::to_string(&JobStatus::Done).unwrap(), "\"done\"");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobStatus {
    /// It ran and ranked designs (the best may still miss the constraints).
    Done,
    /// Its problem failed for this patient, or no design could be evaluated.
    Failed,
}

/// The best design of a job: its dimensions by their designs.csv names, its assembly modes,
/// its metrics and its constraint shortfall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct BestDesign {
    /// Every dimension, by its designs.csv column name.
    pub parameters: BTreeMap<String, f64>,
    /// Each dyad's assembly mode (+1 or -1) by its name: mode_B and mode_G for the paper's
    /// leg, the topology's own names otherwise.
    #[serde(flatten)]
    pub modes: BTreeMap<String, i8>,
    /// Its metrics.
    pub metrics: Metrics,
    /// Constraint shortfall (0 when feasible).
    pub violation: f64,
}

impl BestDesign {
    /// The record of a leg design of any topology (`None` for a point target's).
    ///
    /// ```
    /// # use exosynth::optimise::{RankedDesign, Score};
    /// # let path = "results/four-bar-leg-synthesis/design-1.toml";
    /// # let d = exosynth::problem::parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    /// # let a = exosynth::analysis::analyse(d.clone(), 360, &Default::default()).unwrap();
    /// let metrics = a.patient.unwrap().fit.metrics;
    /// let r = RankedDesign { mechanism: d.mechanism, score: Score::Leg(metrics), violation: 0.0 };
    /// let b = exosynth::report::records::BestDesign::of(&r).unwrap();
    /// assert!(b.parameters.contains_key("FE") && b.modes.contains_key("mode_F"));
    /// ```
    pub fn of(d: &crate::optimise::RankedDesign) -> Option<Self> {
        let crate::optimise::Score::Leg(metrics) = &d.score else {
            return None;
        };
        Some(BestDesign {
            parameters: d.mechanism.named_values().into_iter().collect(),
            modes: d.mechanism.named_modes().into_iter().collect(),
            metrics: *metrics,
            violation: d.violation,
        })
    }

    /// Whether it meets every constraint.
    pub fn feasible(&self) -> bool {
        self.violation <= 0.0
    }

    /// A dimension or a metric by its designs.csv name.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.parameters
            .get(name)
            .copied()
            .or_else(|| self.metrics.get(name))
    }
}

/// What a committed job records about itself (job.json): no times, so it is reproducible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The job's place in the sweep's job order.
    pub index: usize,
    /// The job's folder, relative to the sweep's.
    pub dir: String,
    /// The patient's id.
    pub patient: String,
    /// Height, mm, where given.
    pub height_mm: Option<f64>,
    /// Thigh, mm, as used.
    pub thigh_mm: Option<f64>,
    /// Shank, mm, as used.
    pub shank_mm: Option<f64>,
    /// The variant.
    pub variant: String,
    /// The seed.
    pub seed: u64,
    /// How it ended.
    pub status: JobStatus,
    /// Why it failed, or why its best design is not feasible.
    pub reason: Option<String>,
    /// Global-stage evaluations.
    pub evaluations: u64,
    /// The best design, if the job ranked any.
    pub best: Option<BestDesign>,
}

impl JobRecord {
    /// Whether it ran to a ranked list.
    pub fn done(&self) -> bool {
        self.status == JobStatus::Done
    }
}

pub use crate::problem::{AdjustmentRecord, DeviceRecord, ModuleRange, read_device_record};

/// A record as pretty JSON.
///
/// ```
/// let s = exosynth::report::records::to_json(&exosynth::report::records::Tool::this());
/// assert!(s.starts_with("{\n  \"tool\": \"exosynth\""));
/// ```
pub fn to_json<T: Serialize>(record: &T) -> String {
    // Serialising these plain records cannot fail (no maps with non-string keys).
    serde_json::to_string_pretty(record).unwrap_or_default()
}

/// Reads a JSON record: a file that cannot be read is a read error; one that is not the record
/// expected is refused as input, naming the file.
///
/// ```
/// use exosynth::report::records::{read_json, JobRecord};
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("job.json");
/// std::fs::write(&p, "{}").unwrap();
/// let e = read_json::<JobRecord>(&p).unwrap_err();
/// assert_eq!(e.exit_code(), 2);
/// ```
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, Error> {
    let bytes = crate::store::read(path)?;
    serde_json::from_slice(&bytes).map_err(|e| {
        ProblemError::new(
            path,
            Some(e.line()),
            None,
            format!("not the record exosynth wrote here: {e}"),
        )
        .into()
    })
}
