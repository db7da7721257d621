//! Patient-size sweeps: one synthesis problem crossed with many patients, variants and seeds,
//! each job committed on its own so that an interrupted sweep loses nothing and resumes.
//!
//! A sweep file:
//!
//! ```toml
//! name = "default-sweep"
//! problem = "leg-synthesis.toml"       # relative to the sweep file
//! seeds = [1]
//! evaluations = 300000                 # per job; overrides the problem's budget
//!
//! [patients]
//! heights_mm = { from = 1500.0, to = 1900.0, step = 50.0 }
//! # or: csv = "patients.csv"   (id,height_mm  or  id,thigh_mm,shank_mm; optional gait_file)
//!
//! [[variants]]
//! name = "paper-topology"
//! # problem = "other.toml", min_transmission_deg = 35.0, rom_tolerance_deg = 3.0
//! ```
//!
//! The module is the sweep's life: [`parse_sweep`] reads the file, [`run_sweep`] runs and
//! commits the jobs, [`merge`] combines the folders of shards, [`verify`] re-checks any result
//! folder from its own files, [`slurm_scripts`] writes a cluster's job array and
//! [`sweep_status`] says what a run holds so far.

mod merge;
mod parse;
mod run;
mod slurm;
mod status;
mod verify;

pub use crate::problem::SweepPatient;
pub use crate::report::records::{JobRecord, JobStatus};
pub use merge::merge;
pub use parse::{Job, Sweep, Variant, parse_sweep};
pub use run::{SweepOptions, SweepReport, run_job, run_sweep, summary_csv};
pub use slurm::{SlurmOptions, SlurmScripts, default_shards, slurm_scripts};
pub use status::{MissingJob, RunStatus, SweepStatus, sweep_status};
pub use verify::{Finding, verify};
