//! The human side: gait tables, averaged recordings, patient sizes and the target path. The
//! gait module knows nothing of linkages.

pub mod c3d;
pub mod lab;
pub mod opensim;
mod patient;
pub mod recording;
pub mod schedule;
mod spline;
mod table;
mod target;

pub use patient::{Patient, SHANK_PER_HEIGHT, THIGH_PER_HEIGHT, limits};
pub use schedule::{CrankSchedule, CrankScheduleSpec, ScheduleDrive};
pub use spline::PeriodicSpline;
pub use table::GaitTable;
pub use target::{Target, ThighReference, ankle_position};

/// The normative gait table (problems/gait/normative.csv, provenance in
/// problems/gait/README.md), built into the binary so that a machine without the repository's
/// problems/ folder still has a default gait.
pub const NORMATIVE_CSV: &str = include_str!("../../problems/gait/normative.csv");

/// A CSV reader over `text` (cells trimmed, `#` lines skipped) and its header names in lower
/// case, so columns are found by name whatever their case. `flexible` allows short rows (a
/// recording's missing trailing cells).
pub(crate) fn csv_with_headers<'a>(
    source: &std::path::Path,
    text: &'a str,
    flexible: bool,
) -> Result<(csv::Reader<&'a [u8]>, Vec<String>), crate::input::ProblemError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(flexible)
        .from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| {
            crate::input::ProblemError::new(
                source,
                Some(1),
                None,
                format!("cannot read the header: {e}"),
            )
        })?
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    Ok((reader, headers))
}
