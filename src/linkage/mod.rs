//! Planar kinematics: a linkage as an ordered list of steps, each of which places one joint.
//!
//! A step is a fixed point, a crank, an RRR dyad or a point on an existing link. Solving the
//! steps in order is solving the Assur groups in turn, as the seed paper does for its leg:
//! the crank gives E, the dyad (A, E) gives B, and so on. The linkage knows nothing of gait.

mod cycle;
mod dyad;
mod flexion;
pub mod human;
mod lanes;
mod program;
mod scalar;
mod topology;
mod turn;

pub use cycle::{CrankGrid, Cycle};
use dyad::DyadConstants;
pub use dyad::{AssemblyMode, DyadSolution, solve_dyad, transmission_deg_from_cos};
pub use flexion::{flexion_extremes, turn_flexion_extremes};
pub use lanes::{DyadLanes, JointLanes, LANES, PoseLanes};
use program::Op;
pub use program::Program;
pub use scalar::Scalar;
pub use topology::{
    DimensionKind, DyadLimit, Example, Expr, LinkAngle, Mechanism, ModeRef, Roles, StepSpec,
    Topology,
};
pub use turn::{TurnCheck, TurnExtreme};
pub(crate) use turn::{counted_cos, counted_margin};

use nalgebra::{Point2, Vector2};
use std::collections::HashMap;

/// Index of a joint in a [`Linkage`], in the order its steps were added.
pub type JointId = usize;

/// The most joints a linkage may have. Poses are solved in stack buffers of this size, so the
/// hot path never allocates.
pub const MAX_JOINTS: usize = 32;

/// The joints of a leg mechanism that align with the wearer's hip, knee and ankle, and the
/// dyads whose angle is the knee's own (bit k for dyad k, see [`DyadLimit::KneeBand`]): what
/// the fit needs to know of a topology.
///
/// ```
/// let at = exosynth::problem::paper_leg().topology.aligned().unwrap();
/// assert_eq!((at.hip, at.knee, at.ankle), (0, 5, 7)); // A, F and M of the paper's leg
/// assert!(!at.is_knee_band(0) && !at.is_knee_band(1));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Aligned {
    /// The hip joint (fixed).
    pub hip: JointId,
    /// The knee joint.
    pub knee: JointId,
    /// The ankle point.
    pub ankle: JointId,
    /// Bit k set: dyad k is bounded by the knee band, not by the transmission minimum.
    pub knee_band: u32,
}

impl Aligned {
    /// Whether dyad `k` (in step order) is bounded by the knee band.
    ///
    /// ```
    /// let a = exosynth::linkage::Aligned { knee_band: 0b10, ..exosynth::problem::paper_leg().topology.aligned().unwrap() };
    /// assert!(a.is_knee_band(1) && !a.is_knee_band(0));
    /// ```
    #[inline(always)]
    pub fn is_knee_band(&self, k: usize) -> bool {
        k < 32 && (self.knee_band >> k) & 1 == 1
    }
}

/// One step of a linkage: it places exactly one new joint.
///
/// ```
/// use exosynth::linkage::{Step, AssemblyMode};
/// use nalgebra::Point2;
/// let s = Step::Dyad { p: 0, q: 1, r_p: 100.0, r_q: 180.0, mode: AssemblyMode::Minus };
/// assert!(matches!(s, Step::Dyad { .. }));
/// let f = Step::Fixed { at: Point2::new(0.0, 0.0) };
/// assert!(matches!(f, Step::Fixed { .. }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step<S: Scalar = f64> {
    /// A joint on the frame.
    Fixed {
        /// Its position in mm.
        at: Point2<S>,
    },
    /// The driven crank: the new joint is `pivot + length * (cos, sin)(crank angle + phase)`.
    Crank {
        /// A fixed joint.
        pivot: JointId,
        /// Crank length in mm.
        length: S,
        /// Angle of the crank, in radians, at crank angle zero.
        phase_rad: S,
    },
    /// An RRR dyad: the new joint (the apex) is `r_p` from `p` and `r_q` from `q`.
    Dyad {
        /// First known joint; the base is directed from `p` to `q`.
        p: JointId,
        /// Second known joint.
        q: JointId,
        /// Link length from `p` to the apex, mm.
        r_p: S,
        /// Link length from `q` to the apex, mm.
        r_q: S,
        /// Which side of the directed base the apex lies on.
        mode: AssemblyMode,
    },
    /// A further point of the link that carries `origin` and `toward`: at `distance` from
    /// `origin`, along the ray `origin -> toward` turned counterclockwise by `angle_rad`.
    OnLink {
        /// The joint the point is measured from.
        origin: JointId,
        /// The joint that sets the reference direction.
        toward: JointId,
        /// Distance from `origin`, mm.
        distance: S,
        /// Counterclockwise angle from the ray `origin -> toward`, radians.
        angle_rad: S,
    },
}

/// Why a linkage description was refused.
///
/// ```
/// use exosynth::linkage::{LinkageBuilder, LinkageError};
/// let err = LinkageBuilder::new().crank("E", "D", 10.0, 0.0).unwrap_err();
/// assert!(matches!(err, LinkageError::UnknownJoint { .. }));
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkageError {
    /// A step names a joint that no earlier step placed.
    #[error("joint `{name}` is used before any step places it")]
    UnknownJoint {
        /// The joint's name.
        name: String,
    },
    /// Two steps place joints of the same name.
    #[error("joint `{name}` is placed twice")]
    DuplicateJoint {
        /// The joint's name.
        name: String,
    },
    /// A length is zero, negative or not finite (`CE` may be zero: a point on a joint).
    #[error("length `{what}` must be a finite number > 0, got {value}")]
    BadLength {
        /// Which length.
        what: String,
        /// Its value.
        value: f64,
    },
    /// An angle is not finite.
    #[error("angle `{what}` must be finite, got {value}")]
    BadAngle {
        /// Which angle.
        what: String,
        /// Its value.
        value: f64,
    },
    /// A crank's pivot is not on the frame.
    #[error("crank pivot `{name}` must be a fixed joint")]
    PivotNotFixed {
        /// The pivot's name.
        name: String,
    },
    /// A linkage with no crank, or with more than one (the chain must have one input).
    #[error("a linkage needs exactly one crank, found {count}")]
    CrankCount {
        /// How many cranks were given.
        count: usize,
    },
    /// A point-on-link step whose two joints share no link.
    #[error("joints `{origin}` and `{toward}` are not on one link")]
    NotOnOneLink {
        /// The origin joint.
        origin: String,
        /// The direction joint.
        toward: String,
    },
    /// A leg's computation asked of a plain mechanism.
    #[error("topology `{name}` has no [roles]: it is not a leg")]
    NotALeg {
        /// The topology's name.
        name: String,
    },
    /// A step refers to the same joint twice.
    #[error("step placing `{name}` refers to joint `{joint}` twice")]
    SameJointTwice {
        /// The new joint.
        name: String,
        /// The repeated joint.
        joint: String,
    },
    /// More joints than [`MAX_JOINTS`].
    #[error("a linkage may have at most {max} joints")]
    TooManyJoints {
        /// The limit.
        max: usize,
    },
}

/// Builds a [`Linkage`] step by step, naming joints.
///
/// ```
/// use exosynth::linkage::{LinkageBuilder, AssemblyMode};
/// use nalgebra::Point2;
/// // A crank-rocker four-bar with a coupler point P.
/// let four_bar = LinkageBuilder::new()
///     .fixed("A0", Point2::new(0.0, 0.0)).unwrap()
///     .fixed("B0", Point2::new(100.0, 0.0)).unwrap()
///     .crank("A", "A0", 30.0, 0.0).unwrap()
///     .dyad("B", "A", "B0", 110.0, 80.0, AssemblyMode::Plus).unwrap()
///     .on_link("P", "A", "B", 60.0, 0.5).unwrap()
///     .build().unwrap();
/// assert_eq!(four_bar.mobility(), 1);
/// assert_eq!(four_bar.joint("P"), Some(4));
/// ```
#[derive(Debug, Clone, Default)]
pub struct LinkageBuilder {
    names: Vec<String>,
    index: HashMap<String, JointId>,
    steps: Vec<Step>,
}

fn check_length(what: &str, value: f64, allow_zero: bool) -> Result<(), LinkageError> {
    let ok = value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0));
    if ok {
        Ok(())
    } else {
        Err(LinkageError::BadLength {
            what: what.to_string(),
            value,
        })
    }
}

fn check_angle(what: &str, value: f64) -> Result<(), LinkageError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(LinkageError::BadAngle {
            what: what.to_string(),
            value,
        })
    }
}

impl LinkageBuilder {
    /// An empty description.
    ///
    /// ```
    /// let b = exosynth::linkage::LinkageBuilder::new();
    /// assert!(b.build().is_err()); // no crank yet
    /// ```
    pub fn new() -> Self {
        Self::default()
    }

    fn id(&self, name: &str) -> Result<JointId, LinkageError> {
        self.index
            .get(name)
            .copied()
            .ok_or_else(|| LinkageError::UnknownJoint {
                name: name.to_string(),
            })
    }

    fn push(mut self, name: &str, step: Step) -> Result<Self, LinkageError> {
        if self.index.contains_key(name) {
            return Err(LinkageError::DuplicateJoint {
                name: name.to_string(),
            });
        }
        if self.names.len() == MAX_JOINTS {
            return Err(LinkageError::TooManyJoints { max: MAX_JOINTS });
        }
        self.index.insert(name.to_string(), self.names.len());
        self.names.push(name.to_string());
        self.steps.push(step);
        Ok(self)
    }

    fn distinct(&self, name: &str, a: &str, b: &str) -> Result<(), LinkageError> {
        if a == b {
            Err(LinkageError::SameJointTwice {
                name: name.to_string(),
                joint: a.to_string(),
            })
        } else {
            Ok(())
        }
    }

    /// Adds a joint on the frame.
    ///
    /// ```
    /// use exosynth::linkage::LinkageBuilder;
    /// use nalgebra::Point2;
    /// let b = LinkageBuilder::new().fixed("A", Point2::new(0.0, 0.0)).unwrap();
    /// assert!(b.fixed("A", Point2::new(1.0, 0.0)).is_err()); // duplicate name
    /// ```
    pub fn fixed(self, name: &str, at: Point2<f64>) -> Result<Self, LinkageError> {
        check_angle(&format!("{name}.x"), at.x)?;
        check_angle(&format!("{name}.y"), at.y)?;
        self.push(name, Step::Fixed { at })
    }

    /// Adds the crank joint `name`, driven about the fixed joint `pivot`.
    ///
    /// ```
    /// use exosynth::linkage::LinkageBuilder;
    /// use nalgebra::Point2;
    /// let b = LinkageBuilder::new().fixed("D", Point2::new(71.0, -252.0)).unwrap();
    /// assert!(b.clone().crank("E", "D", -1.0, 0.0).is_err());
    /// assert!(b.crank("E", "D", 12.5, 0.0).is_ok());
    /// ```
    pub fn crank(
        self,
        name: &str,
        pivot: &str,
        length: f64,
        phase_rad: f64,
    ) -> Result<Self, LinkageError> {
        let pivot_id = self.id(pivot)?;
        if !matches!(self.steps[pivot_id], Step::Fixed { .. }) {
            return Err(LinkageError::PivotNotFixed {
                name: pivot.to_string(),
            });
        }
        check_length(&format!("{pivot}{name}"), length, false)?;
        check_angle(&format!("{name} phase"), phase_rad)?;
        self.push(
            name,
            Step::Crank {
                pivot: pivot_id,
                length,
                phase_rad,
            },
        )
    }

    /// Adds the apex `name` of an RRR dyad on the known joints `p` and `q`.
    ///
    /// ```
    /// use exosynth::linkage::{LinkageBuilder, AssemblyMode};
    /// use nalgebra::Point2;
    /// let b = LinkageBuilder::new()
    ///     .fixed("A", Point2::new(0.0, 0.0)).unwrap()
    ///     .fixed("Q", Point2::new(5.0, 0.0)).unwrap();
    /// assert!(b.clone().dyad("B", "A", "Q", 0.0, 4.0, AssemblyMode::Plus).is_err());
    /// assert!(b.dyad("B", "A", "Q", 3.0, 4.0, AssemblyMode::Plus).is_ok());
    /// ```
    pub fn dyad(
        self,
        name: &str,
        p: &str,
        q: &str,
        r_p: f64,
        r_q: f64,
        mode: AssemblyMode,
    ) -> Result<Self, LinkageError> {
        self.distinct(name, p, q)?;
        let (p_id, q_id) = (self.id(p)?, self.id(q)?);
        check_length(&format!("{p}{name}"), r_p, false)?;
        check_length(&format!("{q}{name}"), r_q, false)?;
        self.push(
            name,
            Step::Dyad {
                p: p_id,
                q: q_id,
                r_p,
                r_q,
                mode,
            },
        )
    }

    /// Adds the point `name` on the link that carries `origin` and `toward`. A zero distance
    /// is allowed: it puts the point on `origin`.
    ///
    /// ```
    /// use exosynth::linkage::LinkageBuilder;
    /// use nalgebra::Point2;
    /// let b = LinkageBuilder::new()
    ///     .fixed("A", Point2::new(0.0, 0.0)).unwrap()
    ///     .fixed("B", Point2::new(1.0, 0.0)).unwrap();
    /// assert!(b.on_link("P", "A", "B", 2.0, 0.0).is_ok());
    /// ```
    pub fn on_link(
        self,
        name: &str,
        origin: &str,
        toward: &str,
        distance: f64,
        angle_rad: f64,
    ) -> Result<Self, LinkageError> {
        self.distinct(name, origin, toward)?;
        let (o, t) = (self.id(origin)?, self.id(toward)?);
        check_length(&format!("{origin}{name}"), distance, true)?;
        check_angle(&format!("{name} angle"), angle_rad)?;
        self.push(
            name,
            Step::OnLink {
                origin: o,
                toward: t,
                distance,
                angle_rad,
            },
        )
    }

    /// Checks the description as a whole and compiles it for fast solving.
    ///
    /// ```
    /// use exosynth::linkage::{LinkageBuilder, LinkageError};
    /// use nalgebra::Point2;
    /// let err = LinkageBuilder::new().fixed("A", Point2::origin()).unwrap().build().unwrap_err();
    /// assert_eq!(err, LinkageError::CrankCount { count: 0 });
    /// ```
    pub fn build(self) -> Result<Linkage, LinkageError> {
        let cranks = self
            .steps
            .iter()
            .filter(|s| matches!(s, Step::Crank { .. }))
            .count();
        if cranks != 1 {
            return Err(LinkageError::CrankCount { count: cranks });
        }
        let links = links_of(&self.steps).map_err(|(o, t)| LinkageError::NotOnOneLink {
            origin: self.names[o].clone(),
            toward: self.names[t].clone(),
        })?;
        let program = Program::compile(&self.steps);
        let dyads = self
            .steps
            .iter()
            .enumerate()
            .filter(|(_, s)| matches!(s, Step::Dyad { .. }))
            .map(|(i, _)| i)
            .collect();
        Ok(Linkage {
            names: self.names,
            steps: self.steps,
            program,
            dyads,
            links,
        })
    }
}

/// M = 3n - 2 c5 over `links` (the first is the frame) and `joints` joints, a joint that pins
/// k links together counting k - 1.
pub(crate) fn grubler(links: &[Vec<JointId>], joints: usize) -> i64 {
    let moving = links.len() as i64 - 1;
    let pins: i64 = (0..joints)
        .map(|j| {
            let k = links.iter().filter(|l| l.contains(&j)).count() as i64;
            (k - 1).max(0)
        })
        .sum();
    3 * moving - 2 * pins
}

/// The links of a description, as sets of joints; link 0 is the frame. Errors with the
/// offending pair where a point-on-link step names two joints that share no link.
pub(crate) fn links_of<S: Scalar>(
    steps: &[Step<S>],
) -> Result<Vec<Vec<JointId>>, (JointId, JointId)> {
    let mut links: Vec<Vec<JointId>> = vec![Vec::new()];
    for (j, step) in steps.iter().enumerate() {
        match *step {
            Step::Fixed { .. } => links[0].push(j),
            Step::Crank { pivot, .. } => links.push(vec![pivot, j]),
            Step::Dyad { p, q, .. } => {
                links.push(vec![p, j]);
                links.push(vec![q, j]);
            }
            Step::OnLink { origin, toward, .. } => {
                let link = links
                    .iter_mut()
                    .find(|l| l.contains(&origin) && l.contains(&toward))
                    .ok_or((origin, toward))?;
                link.push(j);
            }
        }
    }
    Ok(links)
}

/// One solved pose in stack buffers: every joint in step order, every dyad in solve order
/// (the entries past the linkage's own are unused).
///
/// ```
/// use exosynth::linkage::{Pose};
/// let p: Pose = exosynth::problem::paper_leg().linkage().unwrap().pose_at_angle(1.0);
/// assert_eq!(p.joints[0], nalgebra::Point2::origin());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Joints.
    pub joints: [Point2<f64>; MAX_JOINTS],
    /// Dyad solutions.
    pub dyads: [DyadSolution; MAX_JOINTS],
}

/// A validated planar linkage with one crank.
///
/// ```
/// let leg = exosynth::problem::paper_leg().linkage().unwrap();
/// assert_eq!(leg.mobility(), 1);
/// assert_eq!(leg.joint_names(), ["A", "D", "E", "B", "C", "F", "G", "M"]);
/// ```
#[derive(Debug, Clone)]
pub struct Linkage {
    names: Vec<String>,
    steps: Vec<Step>,
    program: Program<f64>,
    dyads: Vec<JointId>,
    links: Vec<Vec<JointId>>,
}

impl Linkage {
    /// A linkage from steps and their joints' names, validated as [`LinkageBuilder`]
    /// validates each step.
    ///
    /// ```
    /// use exosynth::linkage::{Linkage, Step, LinkageError};
    /// use nalgebra::Point2;
    /// let steps = [Step::Fixed { at: Point2::origin() }, Step::Crank { pivot: 0, length: -1.0, phase_rad: 0.0 }];
    /// let e = Linkage::from_steps(&["D", "E"], &steps).unwrap_err();
    /// assert!(matches!(e, LinkageError::BadLength { .. }));
    /// ```
    pub fn from_steps(names: &[&str], steps: &[Step]) -> Result<Linkage, LinkageError> {
        let name = |j: JointId| names.get(j).copied().unwrap_or("?");
        let mut b = LinkageBuilder::new();
        for (i, step) in steps.iter().enumerate() {
            let n = name(i);
            b = match *step {
                Step::Fixed { at } => b.fixed(n, at)?,
                Step::Crank {
                    pivot,
                    length,
                    phase_rad,
                } => b.crank(n, name(pivot), length, phase_rad)?,
                Step::Dyad {
                    p,
                    q,
                    r_p,
                    r_q,
                    mode,
                } => b.dyad(n, name(p), name(q), r_p, r_q, mode)?,
                Step::OnLink {
                    origin,
                    toward,
                    distance,
                    angle_rad,
                } => b.on_link(n, name(origin), name(toward), distance, angle_rad)?,
            };
        }
        b.build()
    }

    /// Joint names in step order.
    ///
    /// ```
    /// assert_eq!(exosynth::problem::paper_leg().linkage().unwrap().joint_names().len(), 8);
    /// ```
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// The joint of that name.
    ///
    /// ```
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert_eq!(l.joint("M"), Some(7));
    /// assert_eq!(l.joint("Z"), None);
    /// ```
    pub fn joint(&self, name: &str) -> Option<JointId> {
        self.names.iter().position(|n| n == name)
    }

    /// The steps as described.
    ///
    /// ```
    /// use exosynth::linkage::{Step};
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert!(matches!(l.steps()[0], Step::Fixed { .. }));
    /// ```
    pub fn steps(&self) -> &[Step] {
        &self.steps
    }

    /// Number of joints.
    ///
    /// ```
    /// assert_eq!(exosynth::problem::paper_leg().linkage().unwrap().joint_count(), 8);
    /// ```
    pub fn joint_count(&self) -> usize {
        self.names.len()
    }

    /// The apex joint of each dyad, in solve order.
    ///
    /// ```
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// let apexes: Vec<&str> = l.dyad_apexes().iter().map(|&j| l.joint_names()[j].as_str()).collect();
    /// assert_eq!(apexes, ["B", "G"]);
    /// ```
    pub fn dyad_apexes(&self) -> &[JointId] {
        &self.dyads
    }

    /// The links as sets of joints; the first is the frame.
    ///
    /// ```
    /// // frame, crank, femur, link 3, link 4 and tibia
    /// assert_eq!(exosynth::problem::paper_leg().linkage().unwrap().links().len(), 6);
    /// ```
    pub fn links(&self) -> &[Vec<JointId>] {
        &self.links
    }

    /// The steps, for changing their numbers (not their structure) in place; call
    /// [`Linkage::recompile`] afterwards. Lets an optimiser try a design without building a
    /// linkage anew.
    pub(crate) fn steps_mut(&mut self) -> &mut [Step] {
        &mut self.steps
    }

    /// Redoes the precomputation of every step after [`Linkage::steps_mut`]; no allocation.
    pub(crate) fn recompile(&mut self) {
        for i in 0..self.steps.len() {
            self.program.ops[i] = Op::compile(&self.steps, &self.steps[i]);
        }
    }

    /// Mobility by the planar Chebychev-Grubler-Kutzbach count, M = 3n - 2 c5, with n the
    /// moving links and c5 the revolute joints (a joint that pins k links together counts k-1).
    ///
    /// ```
    /// assert_eq!(exosynth::problem::paper_leg().linkage().unwrap().mobility(), 1);
    /// ```
    pub fn mobility(&self) -> i64 {
        grubler(&self.links, self.names.len())
    }

    /// One pose at `(cos, sin)` of a crank angle, in stack buffers.
    ///
    /// ```
    /// use nalgebra::Vector2;
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// let p = l.pose_at(Vector2::new(1.0, 0.0));
    /// assert!((p.joints[2].x - 83.5).abs() < 1e-12 && p.dyads[0].margin > 0.0);
    /// ```
    pub fn pose_at(&self, crank_dir: Vector2<f64>) -> Pose {
        let mut pose = Pose {
            joints: [Point2::origin(); MAX_JOINTS],
            dyads: [DyadSolution::UNSOLVED; MAX_JOINTS],
        };
        self.pose(crank_dir, &mut pose.joints, &mut pose.dyads);
        pose
    }

    /// One pose at a crank angle in radians.
    ///
    /// ```
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// assert_eq!(l.pose_at_angle(0.0).joints[7], l.pose_at(nalgebra::Vector2::new(1.0, 0.0)).joints[7]);
    /// ```
    pub fn pose_at_angle(&self, theta: f64) -> Pose {
        let (s, c) = theta.sin_cos();
        self.pose_at(Vector2::new(c, s))
    }

    /// Solves one pose. `crank_dir` is `(cos, sin)` of the crank angle; `joints` receives every
    /// joint (at least [`Linkage::joint_count`] long) and `dyads` each dyad's solution (at
    /// least as long as [`Linkage::dyad_apexes`]). No allocation, no failure: a dyad that
    /// cannot assemble reports a negative margin.
    ///
    /// ```
    /// use exosynth::linkage::{DyadSolution, MAX_JOINTS};
    /// use nalgebra::{Point2, Vector2};
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// let mut joints = [Point2::origin(); MAX_JOINTS];
    /// let mut dyads = [DyadSolution::UNSOLVED; 2];
    /// l.pose(Vector2::new(1.0, 0.0), &mut joints, &mut dyads);
    /// assert!((joints[2] - Point2::new(83.5, -252.0)).norm() < 1e-12); // E = D + (12.5, 0)
    /// assert!(dyads.iter().all(|d| d.margin > 0.0));
    /// ```
    #[inline]
    pub fn pose(
        &self,
        crank_dir: Vector2<f64>,
        joints: &mut [Point2<f64>],
        dyads: &mut [DyadSolution],
    ) {
        self.program.pose(crank_dir, joints, dyads);
    }

    /// Where `joint` is at each crank direction of `dirs` (`(cos, sin)`), into `out` (cleared
    /// first): [`LANES`] poses at a time, each the one [`Linkage::pose`] gives bit for bit.
    ///
    /// ```
    /// use nalgebra::Vector2;
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// let dirs: Vec<Vector2<f64>> = (0..11).map(|i| Vector2::new((i as f64).cos(), (i as f64).sin())).collect();
    /// let (mut m, ankle) = (Vec::new(), 7);
    /// l.trace(&dirs, ankle, &mut m);
    /// assert_eq!(m[10], l.pose_at(dirs[10]).joints[ankle]);
    /// ```
    pub fn trace(&self, dirs: &[Vector2<f64>], joint: JointId, out: &mut Vec<Point2<f64>>) {
        out.clear();
        let mut poses = PoseLanes::new();
        for block in dirs.chunks(LANES) {
            self.pose_lanes(&JointLanes::from_fn(block.len(), |l| block[l]), &mut poses);
            out.extend((0..block.len()).map(|l| poses.joints[joint].at(l)));
        }
    }

    /// Solves [`LANES`] poses at once ([`Program::pose_lanes`]): lane `l` at crank direction
    /// `(dirs.x[l], dirs.y[l])`, each lane equal to [`Linkage::pose`] there bit for bit.
    ///
    /// ```
    /// use exosynth::linkage::{JointLanes, PoseLanes};
    /// let l = exosynth::problem::paper_leg().linkage().unwrap();
    /// let mut out = PoseLanes::new();
    /// l.pose_lanes(&JointLanes::splat(nalgebra::Point2::new(0.0, 1.0)), &mut out);
    /// assert_eq!(out.joints[6].at(2), l.pose_at(nalgebra::Vector2::new(0.0, 1.0)).joints[6]);
    /// ```
    #[inline]
    pub fn pose_lanes(&self, dirs: &JointLanes, out: &mut PoseLanes) {
        self.program.pose_lanes(dirs, out);
    }
}
