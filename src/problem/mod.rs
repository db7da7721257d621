//! Problem files: TOML in, validated problems out. Every refusal names the file, the key, the
//! line where it can, and the reason.

mod adjustment;
mod built_in;
pub mod cohort;
mod compare;
mod compat;
mod design;
mod device;
pub mod family;
mod ground;
mod patient;
mod point_goal;
mod sections;
mod seeds;
mod settings;
mod synthesis;
mod topology_expr;
mod topology_file;

pub use adjustment::{Adjustment, AdjustmentKind, bracket, position_index, positions_from};
pub use built_in::{BUILT_IN_TOPOLOGIES, built_in_leg, built_in_topology, paper_leg};
pub use cohort::SweepPatient;
pub use compare::{Compare, parse_compare};
pub use design::{Design, DesignGoal, parse_design};
pub use device::{
    AdjustmentRecord, Device, DeviceConstraints, DeviceFrame, DeviceRecord, ModuleRange,
    parse_device, read_device_record, read_devices,
};
pub use family::{Aggregate, Family, MAX_PATIENTS, WorkshopTolerance, parse_family};
pub use ground::{check_ground, parse_ground};
pub use patient::{GaitSource, LAB_SAMPLES, PatientSpec, modules_hold};
pub use seeds::{Seed, Seeds};
pub use settings::SearchSettings;
pub use synthesis::{
    BUILT_IN_LEG, Budget, Dimension, Goal, ModeChoice, Problem, Timing, parse_problem,
};
pub use topology_file::parse_topology;

pub use crate::input::{ProblemError, line_of, read_text};
use std::path::Path;

/// A TOML parse error as a [`ProblemError`] naming the file and the line; a missing key has no
/// line of its own (its span is the whole table), so none is given for it.
pub(crate) fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> ProblemError {
    let line = e
        .span()
        .filter(|_| !e.message().starts_with("missing field"))
        .map(|s| line_of(text, s.start));
    ProblemError::new(file, line, None, e.message().trim().to_string())
}

/// A result folder's name: the file's `name` key, else its stem, else `fallback`. A name is
/// letters, digits, '-', '_' and '.', and does not start with '.'.
pub(crate) fn folder_name(
    file: &Path,
    text: &str,
    name: Option<toml::Spanned<String>>,
    fallback: &str,
) -> Result<String, ProblemError> {
    let valid = |s: &str| {
        !s.is_empty()
            && !s.starts_with('.')
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
    };
    match name {
        Some(n) if valid(n.get_ref()) => Ok(n.into_inner()),
        Some(n) => Err(ProblemError::new(
            file,
            Some(line_of(text, n.span().start)),
            Some("name"),
            "a name is letters, digits, '-', '_' and '.', and does not start with '.'",
        )),
        None => Ok(file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| valid(s))
            .unwrap_or_else(|| fallback.to_string())),
    }
}

/// True for a name that is safe as a folder: letters, digits, '-', '_' and '.', not starting
/// with '.'.
///
/// ```
/// assert!(exosynth::problem::valid_folder_name("h1725"));
/// assert!(!exosynth::problem::valid_folder_name("../x"));
/// ```
pub fn valid_folder_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}
