//! exosynth: dimensional synthesis of a single-actuator leg exoskeleton.
//!
//! Data flows one way: problem file -> validated problem -> (target -> optimiser -> fit) ->
//! linkage -> report. Each module knows only what it needs; the library never prints.
//!
//! ```
//! // the paper's leg, in each of its four assembly modes
//! let modes = exosynth::analysis::analyse_modes(&exosynth::problem::paper_leg(), 360).unwrap();
//! assert!(modes.iter().any(|m| m.wearable));
//! ```
#![warn(missing_docs)]

pub mod analysis;
pub mod dynamics;
mod error;
pub mod fit;
pub mod gait;
pub mod input;
pub mod linkage;
pub mod numeric;
pub mod optimise;
pub mod problem;
pub mod report;
pub mod store;
pub mod sweep;

pub use error::Error;
