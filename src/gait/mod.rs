//! The human side: gait tables, averaged recordings, patient sizes and the target path. The
//! gait module knows nothing of linkages.

mod patient;
pub mod recording;
mod spline;
mod table;
mod target;

pub use patient::{Patient, SHANK_PER_HEIGHT, THIGH_PER_HEIGHT, limits};
pub use spline::PeriodicSpline;
pub use table::GaitTable;
pub use target::{Target, ThighReference, ankle_position};

/// The normative gait table (problems/gait/normative.csv, provenance in
/// problems/gait/README.md), built into the binary so that a machine without the repository's
/// problems/ folder still has a default gait.
pub const NORMATIVE_CSV: &str = include_str!("../../problems/gait/normative.csv");
