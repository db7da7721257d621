//! Forces and walking, for every topology through the same kinematics: the crank torque at
//! constant crank speed (inverse dynamics of the one-degree-of-freedom chain), and two legs on
//! one shaft walking on the ground.
//!
//! ```
//! use exosynth::dynamics::{bodies, crank_torque, DynamicsSpec};
//! use exosynth::linkage::{Aligned, CrankGrid};
//! let leg = exosynth::problem::paper_leg().linkage().unwrap();
//! let b = bodies(&leg, Some(exosynth::problem::paper_leg().topology.aligned().unwrap()), &DynamicsSpec::default());
//! let t = crank_torque(&leg, &b, &CrankGrid::uniform(360), 3.0, 9.81, None);
//! assert!(t.summary().peak_crank_torque_nm > 1.0);
//! ```

mod forces;
pub mod ground;
mod mass;
mod torque;
mod walking;

pub use forces::{
    Drive, Forces, Limits, NORMATIVE_CADENCE_STRIDES_PER_MIN, SpeedFigures, analyse_forces,
    limit_values, limit_violation,
};
pub use mass::{Body, BodyKind, DynamicsSpec, bodies};
pub use torque::{ScheduledTorque, TorqueCurve, TorqueSummary, crank_torque};
pub use walking::{Walking, walk};
