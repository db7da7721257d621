//! Result files (CSV, JSON, TOML) and plots (SVG), rendered in memory as
//! [`ResultFile`]s; [`crate::store`] commits them. The library never prints: the tables a
//! command shows are rendered here too, as text.

mod analysis;
mod compare;
mod device_fit;
mod family;
mod fit_plots;
mod forces;
mod gait;
mod optimise;
mod pareto;
pub mod plots;
pub mod records;
mod schedule;
mod simulate;
pub mod tables;
mod tolerance;
mod topology;

pub use analysis::{analysis_files, analysis_json, analysis_table, curves_csv};
pub use compare::{compare_csv, compare_files, compare_table};
pub use device_fit::{FitManifest, FrameRecord, fit_files};
pub use family::{
    device_record, family_files, family_manifest, frames_files, frames_manifest, plan_files,
    plan_manifest, plan_try_line,
};
pub use forces::{
    HUMAN_HIP_EXCURSION_MM, HUMAN_STANCE_SHARE, NORMATIVE_FOOT_OFF_PCT, NORMATIVE_STEP_MM,
};
pub use gait::gait_average_files;
pub use optimise::{TOPOLOGY_FILE, designs_csv, optimise_files, ranked_json};
pub use pareto::{pareto_files, pareto_table};
pub use schedule::schedule_csv;
pub use simulate::{LegJoints, simulation_files, simulation_json, simulation_table, walk_csv};
pub use tolerance::{tolerance_files, tolerance_table};
pub use topology::topology_files;

pub use crate::store::{ResultFile, sha256_hex};

/// How a result file can be reproduced: written into every result file.
///
/// ```
/// use exosynth::report::Provenance;
/// let p = Provenance::new("exosynth analyse problems/paper-leg.toml", b"DE = 12.5");
/// assert!(p.line().starts_with("exosynth "));
/// assert!(p.line().contains("sha256 "));
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Provenance {
    /// The command that makes the file.
    pub command: String,
    /// sha256 of the problem file, hex.
    pub problem_sha256: String,
}

impl Provenance {
    /// The provenance of a result made by `command` from a problem file holding `problem`.
    ///
    /// ```
    /// use exosynth::report::Provenance;
    /// let p = Provenance::new("cmd", b"");
    /// assert_eq!(p.problem_sha256, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    /// ```
    pub fn new(command: impl Into<String>, problem: &[u8]) -> Self {
        Provenance {
            command: command.into(),
            problem_sha256: sha256_hex(problem),
        }
    }

    /// One line: tool and version, the command, and the problem file's hash.
    ///
    /// ```
    /// use exosynth::report::Provenance;
    /// let line = Provenance::new("exosynth analyse p.toml", b"").line();
    /// assert!(line.contains("reproduce with: exosynth analyse p.toml"));
    /// ```
    pub fn line(&self) -> String {
        format!(
            "exosynth {}; reproduce with: {}; problem sha256 {}",
            env!("CARGO_PKG_VERSION"),
            self.command,
            self.problem_sha256
        )
    }
}

/// The command that reproduces an `optimise` run of `file` (the CLI adds its patient flags):
/// result files carry it, whether the CLI or the Python package made them.
///
/// ```
/// use exosynth::report::optimise_command;
/// let line = optimise_command(std::path::Path::new("problems/leg-synthesis.toml"), Some(2), None, false);
/// assert_eq!(line, "exosynth optimise leg-synthesis.toml --seed 2");
/// ```
pub fn optimise_command(
    file: &std::path::Path,
    seed: Option<u64>,
    evaluations: Option<u64>,
    no_seeds: bool,
) -> String {
    let mut command = format!("exosynth optimise {}", file_name(file));
    if let Some(s) = seed {
        command.push_str(&format!(" --seed {s}"));
    }
    if let Some(e) = evaluations {
        command.push_str(&format!(" --evaluations {e}"));
    }
    if no_seeds {
        command.push_str(" --no-seeds");
    }
    command
}

/// The command that reproduces a `family` run of `file`, `flags` (" --frames", " --plan K")
/// and the budget override included.
///
/// ```
/// use exosynth::report::family_command;
/// let line = family_command(std::path::Path::new("problems/family-1500-1900.toml"), "", Some(5000));
/// assert_eq!(line, "exosynth family family-1500-1900.toml --evaluations 5000");
/// ```
pub fn family_command(file: &std::path::Path, flags: &str, evaluations: Option<u64>) -> String {
    let mut command = format!("exosynth family {}{flags}", file_name(file));
    if let Some(e) = evaluations {
        command.push_str(&format!(" --evaluations {e}"));
    }
    command
}

/// A path's last component, as the reproducing commands name their files.
///
/// ```
/// assert_eq!(exosynth::report::file_name(std::path::Path::new("problems/p.toml")), "p.toml");
/// ```
pub fn file_name(path: &std::path::Path) -> String {
    path.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// A patient's own gait table goes into the result folder as gait.csv, so that the design files
/// that name it can be re-checked there; returns the name design files give it.
fn copy_gait(
    gait: &crate::problem::GaitSource,
    files: &mut Vec<ResultFile>,
) -> Result<Option<&'static str>, crate::Error> {
    Ok(copy_gait_as(gait, "gait.csv", files)?.then_some("gait.csv"))
}

/// [`copy_gait`] under another name (a family patient's own gait beside the family's); false
/// for the built-in table, which is not copied.
fn copy_gait_as(
    gait: &crate::problem::GaitSource,
    name: &str,
    files: &mut Vec<ResultFile>,
) -> Result<bool, crate::Error> {
    match gait {
        crate::problem::GaitSource::Normative => Ok(false),
        crate::problem::GaitSource::File(p) => {
            files.push(ResultFile::new(name, crate::store::read(p)?));
            Ok(true)
        }
        // lab files: the table imported from them, so that the folder re-checks on its own
        lab @ crate::problem::GaitSource::Lab { .. } => {
            let table = lab.load()?;
            let note = format!("imported from {}", lab.describe());
            files.push(ResultFile::new(name, table.to_csv(&[&note])));
            Ok(true)
        }
    }
}
