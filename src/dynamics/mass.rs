//! The mass model (docs/design.md §6): the patient's segments after Winter (from Dempster), and
//! the exoskeleton's links as uniform slender bars.

use crate::linkage::{Aligned, JointId, Linkage};
use std::fmt;

/// Every number of the force and walking analysis, each with its default (docs/design.md §6 and
/// the forces issue).
///
/// ```
/// use exosynth::dynamics::DynamicsSpec;
/// let d = DynamicsSpec::default();
/// assert_eq!((d.mass_kg, d.link_kg_per_m, d.gravity_m_s2), (70.0, 0.6, 9.81));
/// assert_eq!((d.stance_load_share, d.contact_tol_mm), (0.0, 10.0));
/// assert!(d.is_default());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DynamicsSpec {
    /// The patient's body mass, kg (`[patient] mass_kg`).
    pub mass_kg: f64,
    /// Linear density of the exoskeleton's bars, kg/m.
    pub link_kg_per_m: f64,
    /// Gravity along -y of the human frame, m/s^2.
    pub gravity_m_s2: f64,
    /// Share of body weight carried through the stance leg, as an upward force at its ankle
    /// while the ankle is on the ground (walking); 0 on the supporting base.
    pub stance_load_share: f64,
    /// Reducer ratio (motor turns per crank turn), where a reducer is given.
    pub reducer_ratio: Option<f64>,
    /// Reducer efficiency, (0, 1].
    pub reducer_efficiency: f64,
    /// The patient's cadence, strides per minute, where the file gives it (otherwise the
    /// gait table's, where it has one).
    pub cadence_strides_per_min: Option<f64>,
    /// An ankle is on the ground while within this height of the lower ankle, mm.
    pub contact_tol_mm: f64,
}

impl Default for DynamicsSpec {
    fn default() -> Self {
        DynamicsSpec {
            mass_kg: 70.0,
            link_kg_per_m: 0.6,
            gravity_m_s2: 9.81,
            stance_load_share: 0.0,
            reducer_ratio: None,
            reducer_efficiency: 1.0,
            cadence_strides_per_min: None,
            contact_tol_mm: 10.0,
        }
    }
}

impl DynamicsSpec {
    /// True when every number is its default (design files then leave the section out).
    ///
    /// ```
    /// use exosynth::dynamics::DynamicsSpec;
    /// assert!(!DynamicsSpec { mass_kg: 80.0, ..Default::default() }.is_default());
    /// ```
    pub fn is_default(&self) -> bool {
        *self == DynamicsSpec::default()
    }
}

/// What a body is, for tables and plots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyKind {
    /// A bar of the exoskeleton (link `k`, 0 being the frame).
    Bar {
        /// The link it belongs to.
        link: usize,
    },
    /// The patient's thigh, hip to knee.
    Thigh,
    /// The patient's shank, knee to ankle.
    Shank,
    /// The patient's foot, a point at the ankle.
    Foot,
}

impl fmt::Display for BodyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BodyKind::Bar { link } => write!(f, "bar of link {link}"),
            BodyKind::Thigh => f.write_str("thigh"),
            BodyKind::Shank => f.write_str("shank"),
            BodyKind::Foot => f.write_str("foot"),
        }
    }
}

/// One rigid body: its centre of mass at `from + com * (to - from)`, its angle that of
/// `from -> to` (unused where `inertia_kg_m2` is zero, as for a point mass).
///
/// ```
/// use exosynth::dynamics::{Body, BodyKind};
/// let rod = Body::bar(1, 0, 1, 0.5, 0.6); // 500 mm at 0.6 kg/m
/// assert!((rod.mass_kg - 0.3).abs() < 1e-15);
/// assert!((rod.inertia_kg_m2 - 0.3 * 0.25 / 12.0).abs() < 1e-15);
/// assert_eq!(rod.kind, BodyKind::Bar { link: 1 });
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// What it is.
    pub kind: BodyKind,
    /// The joint its centre is measured from.
    pub from: JointId,
    /// The joint that sets its direction.
    pub to: JointId,
    /// Where its centre lies along `from -> to`, 0..1.
    pub com: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Moment of inertia about its centre, kg m^2.
    pub inertia_kg_m2: f64,
}

impl Body {
    /// A uniform slender bar of `length_m` between two joints of link `link`.
    pub fn bar(link: usize, from: JointId, to: JointId, length_m: f64, kg_per_m: f64) -> Body {
        let mass_kg = kg_per_m * length_m;
        Body {
            kind: BodyKind::Bar { link },
            from,
            to,
            com: 0.5,
            mass_kg,
            inertia_kg_m2: mass_kg * length_m * length_m / 12.0,
        }
    }
}

/// Winter's segment table (after Dempster): mass share of the body, centre from the proximal
/// end, radius of gyration about the centre, each as a share of the segment length.
const THIGH: (f64, f64, f64) = (0.100, 0.433, 0.323);
const SHANK: (f64, f64, f64) = (0.0465, 0.433, 0.302);
const FOOT_SHARE: f64 = 0.0145;

/// The bodies of a linkage: each moving link as the bars of the minimum spanning tree of its
/// joints and points (lengths from the pose at crank angle 0), and, for a leg (`aligned`),
/// the patient's thigh, shank and foot. Zero-length bars (coincident joints) carry nothing and
/// are left out.
///
/// ```
/// use exosynth::dynamics::{bodies, BodyKind, DynamicsSpec};
/// use exosynth::linkage::{Aligned};
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// let b = bodies(&leg, Some(exosynth::problem::paper_leg().topology.aligned().unwrap()), &DynamicsSpec::default());
/// // crank 1 bar; femur A-B-F and link B-E-C and tibia F-G-M two each; link C-G one
/// assert_eq!(b.iter().filter(|b| matches!(b.kind, BodyKind::Bar { .. })).count(), 8);
/// let thigh = b.iter().find(|b| b.kind == BodyKind::Thigh).unwrap();
/// assert!((thigh.mass_kg - 7.0).abs() < 1e-12);
/// ```
pub fn bodies(linkage: &Linkage, aligned: Option<Aligned>, spec: &DynamicsSpec) -> Vec<Body> {
    let pose = linkage.pose_at_angle(0.0);
    let dist_m = |a: JointId, b: JointId| (pose.joints[a] - pose.joints[b]).norm() * 1e-3;
    let mut out = Vec::new();
    for (k, link) in linkage.links().iter().enumerate().skip(1) {
        for (a, b) in spanning_tree(link, &dist_m) {
            let length = dist_m(a, b);
            if length > 1e-9 {
                out.push(Body::bar(k, a, b, length, spec.link_kg_per_m));
            }
        }
    }
    if let Some(at) = aligned {
        let m = spec.mass_kg;
        for ((share, com, gyration), kind, (from, to)) in [
            (THIGH, BodyKind::Thigh, (at.hip, at.knee)),
            (SHANK, BodyKind::Shank, (at.knee, at.ankle)),
        ] {
            let l = dist_m(from, to);
            let mass_kg = share * m;
            out.push(Body {
                kind,
                from,
                to,
                com,
                mass_kg,
                inertia_kg_m2: mass_kg * (gyration * l).powi(2),
            });
        }
        out.push(Body {
            kind: BodyKind::Foot,
            from: at.ankle,
            to: at.ankle,
            com: 0.0,
            mass_kg: FOOT_SHARE * m,
            inertia_kg_m2: 0.0,
        });
    }
    out
}

/// Prim's minimum spanning tree over a link's joints: its edges in the order added. For three
/// joints, the two shorter sides; ties go to the earlier joint, so the tree is reproducible.
pub(crate) fn spanning_tree(
    joints: &[JointId],
    dist: &impl Fn(JointId, JointId) -> f64,
) -> Vec<(JointId, JointId)> {
    let n = joints.len();
    let mut inside = vec![false; n];
    let mut edges = Vec::with_capacity(n.saturating_sub(1));
    if n == 0 {
        return edges;
    }
    inside[0] = true;
    for _ in 1..n {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in (0..n).filter(|&i| inside[i]) {
            for j in (0..n).filter(|&j| !inside[j]) {
                let d = dist(joints[i], joints[j]);
                if best.is_none_or(|(b, _, _)| d < b) {
                    best = Some((d, i, j));
                }
            }
        }
        let Some((_, i, j)) = best else { break };
        inside[j] = true;
        edges.push((joints[i], joints[j]));
    }
    edges
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_collinear_joints_give_the_two_short_sides_which_span_end_to_end() {
        // joints 0, 1, 2 on a line at 0, 100, 250 mm
        let x = [0.0, 100.0, 250.0];
        let d = |a: usize, b: usize| f64::abs(x[a] - x[b]);
        let tree = spanning_tree(&[0, 1, 2], &d);
        assert_eq!(tree, vec![(0, 1), (1, 2)]);
        let total: f64 = tree.iter().map(|&(a, b)| d(a, b)).sum();
        assert_eq!(total, 250.0);
    }

    #[test]
    fn a_triangle_drops_its_longest_side() {
        // a 3-4-5 triangle: the tree keeps 3 and 4
        let p = [(0.0, 0.0), (3.0, 0.0), (0.0, 4.0)];
        let d = |a: usize, b: usize| f64::hypot(p[a].0 - p[b].0, p[a].1 - p[b].1);
        let total: f64 = spanning_tree(&[0, 1, 2], &d)
            .iter()
            .map(|&(a, b)| d(a, b))
            .sum();
        assert_eq!(total, 7.0);
    }
}
