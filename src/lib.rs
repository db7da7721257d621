//! exosynth: dimensional synthesis of a single-actuator leg exoskeleton.
//!
//! Data flows one way: problem file -> validated problem -> (target -> optimiser -> fit) ->
//! linkage -> report. Each module knows only what it needs; the library never prints.
//!
//! ```
//! use exosynth::linkage::leg::{LegDesign, analyse_modes};
//! let modes = analyse_modes(&LegDesign::paper(), 360).unwrap();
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
