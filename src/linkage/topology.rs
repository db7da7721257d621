//! A one-crank mechanism as data: named dimensions, roles (which joints are the hip, the knee
//! and the ankle; which lengths are the femur and tibia modules) and the steps that place its
//! joints, each number an expression of the dimensions. `problem::parse_topology` reads one
//! from a TOML file; [`Topology::steps`] turns a design's values into the [`Step`]s that
//! [`super::Program`] solves in any number type.

use super::human::Forward;
use super::{AssemblyMode, JointId, Linkage, LinkageError, Scalar, Step};
use nalgebra::Point2;
use std::sync::Arc;

/// A number of a step, computed from the design's values: sums, differences and products of
/// dimensions and constants (`pi` among them). An angle dimension is given in degrees; the
/// parser multiplies it by pi / 180 where it is used, so an expression works in radians.
///
/// ```
/// use exosynth::linkage::Expr;
/// let e = Expr::Add(Box::new(Expr::Dim(1)), Box::new(Expr::Num(std::f64::consts::PI)));
/// assert_eq!(e.eval(&[10.0, 0.5]), 0.5 + std::f64::consts::PI);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A constant.
    Num(f64),
    /// The value of a dimension (index into the design's values).
    Dim(usize),
    /// Minus an expression.
    Neg(Box<Expr>),
    /// A sum.
    Add(Box<Expr>, Box<Expr>),
    /// A difference.
    Sub(Box<Expr>, Box<Expr>),
    /// A product.
    Mul(Box<Expr>, Box<Expr>),
    /// The cosine of an angle (radians).
    Cos(Box<Expr>),
    /// The sine of an angle (radians).
    Sin(Box<Expr>),
}

impl Expr {
    /// Its value for the design's values `v`, in any number type.
    pub fn eval<S: Scalar>(&self, v: &[S]) -> S {
        match self {
            Expr::Num(x) => S::from(*x),
            Expr::Dim(i) => v[*i],
            Expr::Neg(a) => -a.eval(v),
            Expr::Add(a, b) => a.eval(v) + b.eval(v),
            Expr::Sub(a, b) => a.eval(v) - b.eval(v),
            Expr::Mul(a, b) => a.eval(v) * b.eval(v),
            Expr::Cos(a) => a.eval(v).cos(),
            Expr::Sin(a) => a.eval(v).sin(),
        }
    }

    /// The dimension it is, when it is exactly one.
    pub fn as_dim(&self) -> Option<usize> {
        match self {
            Expr::Dim(i) => Some(*i),
            _ => None,
        }
    }
}

/// The assembly mode of a dyad: one a design chooses (an index into the topology's modes), the
/// opposite of one (a parallelogram's closing dyad follows its partner), or fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeRef {
    /// The design's mode of this index.
    Chosen(usize),
    /// The opposite of the design's mode of this index.
    Opposite(usize),
    /// Always this mode.
    Fixed(AssemblyMode),
}

impl ModeRef {
    fn of(self, modes: &[AssemblyMode]) -> AssemblyMode {
        let flip = |m: AssemblyMode| match m {
            AssemblyMode::Plus => AssemblyMode::Minus,
            AssemblyMode::Minus => AssemblyMode::Plus,
        };
        match self {
            ModeRef::Chosen(i) => modes.get(i).copied().unwrap_or(AssemblyMode::Plus),
            ModeRef::Opposite(i) => flip(modes.get(i).copied().unwrap_or(AssemblyMode::Plus)),
            ModeRef::Fixed(m) => m,
        }
    }
}

/// One step of a topology: as [`Step`], with expressions for its numbers and a [`ModeRef`]
/// for a dyad's assembly mode.
#[derive(Debug, Clone, PartialEq)]
pub enum StepSpec {
    /// A joint on the frame at (x, y).
    Fixed {
        /// x, mm.
        x: Expr,
        /// y, mm.
        y: Expr,
    },
    /// The crank about `pivot`.
    Crank {
        /// The fixed pivot.
        pivot: JointId,
        /// Its length, mm.
        length: Expr,
        /// Its angle at crank angle zero, rad.
        phase: Expr,
    },
    /// An RRR dyad on `p` and `q`.
    Dyad {
        /// First known joint.
        p: JointId,
        /// Second known joint.
        q: JointId,
        /// Link from `p`, mm.
        r_p: Expr,
        /// Link from `q`, mm.
        r_q: Expr,
        /// Its assembly mode.
        mode: ModeRef,
    },
    /// A point on the link of `origin` and `toward`.
    OnLink {
        /// Measured from.
        origin: JointId,
        /// Reference direction.
        toward: JointId,
        /// Distance, mm.
        distance: Expr,
        /// Angle from the ray, rad.
        angle: Expr,
    },
    /// A point on the link of `origin` and `toward`, at local coordinates: `x` along the ray
    /// `origin -> toward`, `y` square to it, counterclockwise (a coupler point given as
    /// (rcx, rcy) in the coupler's frame, as the path-synthesis literature gives it).
    OnLinkAt {
        /// The frame's origin.
        origin: JointId,
        /// Its x axis points here.
        toward: JointId,
        /// Along the ray, mm.
        x: Expr,
        /// Square to the ray, mm.
        y: Expr,
    },
}

/// Which rule bounds a dyad's angle over the turn.
///
/// ```
/// use exosynth::linkage::DyadLimit;
/// assert_ne!(DyadLimit::Transmission, DyadLimit::KneeBand);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DyadLimit {
    /// Its transmission angle counts against the problem's minimum, and its assembly margin
    /// against the problem's margin.
    Transmission,
    /// Its angle is the knee's own flexion (a pantograph's dyads, a four-bar whose ankle lies
    /// on the line from the knee to the crank pin): it goes to its limit at full extension as
    /// the human knee does. The knee's wearable band bounds it instead; it must still
    /// assemble over the whole turn (a negative margin counts), but neither its transmission
    /// angle nor a margin above zero is required.
    KneeBand,
}

impl StepSpec {
    /// The [`Step`] of a design: `values` in [`Topology::dimensions`] order (angles in
    /// degrees), `modes` one per [`Topology::modes`].
    ///
    /// ```
    /// use exosynth::linkage::{Expr, StepSpec, Step};
    /// let s = StepSpec::Crank { pivot: 0, length: Expr::Dim(0), phase: Expr::Num(0.0) };
    /// assert!(matches!(s.step(&[12.5], &[]), Step::Crank { length, .. } if length == 12.5));
    /// ```
    pub fn step<S: Scalar>(&self, values: &[S], modes: &[AssemblyMode]) -> Step<S> {
        match self {
            StepSpec::Fixed { x, y } => Step::Fixed {
                at: Point2::new(x.eval(values), y.eval(values)),
            },
            StepSpec::Crank {
                pivot,
                length,
                phase,
            } => Step::Crank {
                pivot: *pivot,
                length: length.eval(values),
                phase_rad: phase.eval(values),
            },
            StepSpec::Dyad {
                p,
                q,
                r_p,
                r_q,
                mode,
            } => Step::Dyad {
                p: *p,
                q: *q,
                r_p: r_p.eval(values),
                r_q: r_q.eval(values),
                mode: mode.of(modes),
            },
            StepSpec::OnLink {
                origin,
                toward,
                distance,
                angle,
            } => Step::OnLink {
                origin: *origin,
                toward: *toward,
                distance: distance.eval(values),
                angle_rad: angle.eval(values),
            },
            StepSpec::OnLinkAt {
                origin,
                toward,
                x,
                y,
            } => {
                let (x, y) = (x.eval(values), y.eval(values));
                Step::OnLink {
                    origin: *origin,
                    toward: *toward,
                    distance: (x * x + y * y).sqrt(),
                    angle_rad: y.atan2(x),
                }
            }
        }
    }
}

/// What a dimension is: a length (mm), a fixed point (two values, x and y, mm) or an angle
/// (given in degrees everywhere; an expression sees radians).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DimensionKind {
    /// A length, mm.
    Length,
    /// A point's x, mm.
    PointX,
    /// A point's y, mm.
    PointY,
    /// An angle, given in degrees.
    AngleDeg,
    /// A ratio (no unit), such as a pantograph's scale.
    Ratio,
    /// A signed coordinate, mm: a coupler point's place in its link's frame.
    Coordinate,
}

/// The joints and lengths a leg exoskeleton aligns with the wearer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Roles {
    /// The hip joint (on the frame: the origin of the human frame).
    pub hip: JointId,
    /// The knee joint.
    pub knee: JointId,
    /// The ankle point.
    pub ankle: JointId,
    /// The femur module: the dimension that is the hip-knee distance.
    pub femur: usize,
    /// The tibia module: the dimension that is the knee-ankle distance.
    pub tibia: usize,
}

/// A validated one-crank topology.
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// Its name.
    pub name: String,
    /// Joint names in step order.
    pub joints: Vec<String>,
    /// Dimension names (a point gives `<name>.x` and `<name>.y`) in the order of a design's
    /// values.
    pub dimensions: Vec<(String, DimensionKind)>,
    /// One step per joint.
    pub steps: Vec<StepSpec>,
    /// The names of the assembly modes a design chooses (one per dyad), in order.
    pub modes: Vec<String>,
    /// Hip, knee, ankle, femur and tibia; `None` for a plain mechanism (point targets).
    pub roles: Option<Roles>,
    /// One per dyad, in step order: which rule bounds it.
    pub limits: Vec<DyadLimit>,
    /// The output point: a leg's ankle, or a plain mechanism's `trace`.
    pub trace: JointId,
    /// A design to draw the mechanism with, if the file gives one.
    pub example: Option<Example>,
    /// Link directions that `analyse` tabulates and plots (the paper's phi2..phi5, say).
    pub angles: Vec<LinkAngle>,
}

/// A link's direction a topology names for its reports: the ray `from -> to`,
/// counterclockwise from the problem frame's +x axis.
///
/// ```
/// # let text = std::fs::read_to_string("problems/topologies/paper-second.toml").unwrap();
/// let t = exosynth::problem::parse_topology("paper-second.toml", &text).unwrap();
/// let phi2 = &t.angles[0];
/// assert_eq!((phi2.name.as_str(), t.joints[phi2.from].as_str(), t.joints[phi2.to].as_str()), ("phi2", "A", "B"));
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkAngle {
    /// Its name: a curves.csv column `<name>_deg`.
    pub name: String,
    /// The joint the ray starts at.
    pub from: JointId,
    /// The joint it points to.
    pub to: JointId,
    /// What it is, for legends.
    pub about: String,
    /// The panel of angles.svg it is drawn in (angles with the same panel share one).
    pub panel: String,
}

/// A design of a topology: its values (in [`Topology::dimensions`] order, angles in degrees)
/// and one mode per dyad.
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// The values.
    pub values: Vec<f64>,
    /// The modes, in [`Topology::modes`] order.
    pub modes: Vec<AssemblyMode>,
}

impl Topology {
    /// The steps of a design: `values` in [`Topology::dimensions`] order (angles in degrees),
    /// `modes` one per [`Topology::modes`].
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/paper-second.toml").unwrap();
    /// let t = exosynth::problem::parse_topology("paper-second.toml", &text).unwrap();
    /// let d = exosynth::problem::paper_leg();
    /// let steps = t.steps(&d.values, &d.modes);
    /// assert_eq!(steps.len(), 8); // A, D, E, B, C, F, G, M
    /// assert!(matches!(steps[2], exosynth::linkage::Step::Crank { length, .. } if length == 12.5));
    /// ```
    pub fn steps<S: Scalar>(&self, values: &[S], modes: &[AssemblyMode]) -> Vec<Step<S>> {
        self.steps.iter().map(|s| s.step(values, modes)).collect()
    }

    /// The dyads a rule of [`DyadLimit::KneeBand`] bounds, as a bit set over the dyads in step
    /// order (bit k for dyad k): what [`crate::linkage::Aligned`] carries.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/paper-first.toml").unwrap();
    /// let t = exosynth::problem::parse_topology("paper-first.toml", &text).unwrap();
    /// assert_eq!(t.knee_band_dyads(), 0b110); // the pantograph's two dyads, not the lambda's
    /// ```
    pub fn knee_band_dyads(&self) -> u32 {
        self.limits
            .iter()
            .enumerate()
            .filter(|(_, l)| **l == DyadLimit::KneeBand)
            .fold(0, |m, (k, _)| m | (1 << k))
    }

    /// The human-aligned joints of a leg topology and its dyads' rules, for the fit; `None`
    /// for a plain mechanism.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/paper-second.toml").unwrap();
    /// let t = exosynth::problem::parse_topology("paper-second.toml", &text).unwrap();
    /// let at = t.aligned().unwrap();
    /// assert_eq!((at.hip, at.knee, at.ankle, at.knee_band), (0, 5, 7, 0)); // A, F, M; no knee band
    /// ```
    pub fn aligned(&self) -> Option<super::Aligned> {
        self.roles.map(|r| super::Aligned {
            hip: r.hip,
            knee: r.knee,
            ankle: r.ankle,
            knee_band: self.knee_band_dyads(),
        })
    }

    /// Mobility by the planar Chebychev-Grubler-Kutzbach count over the steps' links (see
    /// [`super::Linkage::mobility`]); `None` where an on-link step names two joints on no one
    /// link.
    pub fn mobility(&self) -> Option<i64> {
        let zeros = vec![0.0; self.dimensions.len()];
        let modes = vec![AssemblyMode::Plus; self.modes.len()];
        let steps = self.steps(&zeros, &modes);
        let links = super::links_of(&steps).ok()?;
        Some(super::grubler(&links, self.joints.len()))
    }

    /// Its moving links and revolute joints (a pin joining k links counts k - 1), as the
    /// seed paper counts its leg: 5 links, 7 joints.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/paper-second.toml").unwrap();
    /// let t = exosynth::problem::parse_topology("paper-second.toml", &text).unwrap();
    /// assert_eq!(t.counts(), Some((5, 7)));
    /// ```
    pub fn counts(&self) -> Option<(usize, usize)> {
        let zeros = vec![0.0; self.dimensions.len()];
        let modes = vec![AssemblyMode::Plus; self.modes.len()];
        let links = super::links_of(&self.steps(&zeros, &modes)).ok()?;
        let pins: usize = (0..self.joints.len())
            .map(|j| {
                links
                    .iter()
                    .filter(|l| l.contains(&j))
                    .count()
                    .saturating_sub(1)
            })
            .sum();
        Some((links.len() - 1, pins))
    }

    /// The dimensions' names, in value order.
    pub fn dimension_names(&self) -> Vec<&str> {
        self.dimensions.iter().map(|(n, _)| n.as_str()).collect()
    }
}

/// A design of a topology: the topology, its values (in [`Topology::dimensions`] order, angles
/// in degrees), one mode per [`Topology::modes`], the walking direction and the crank speed.
/// Its names, CSV columns and TOML keys all come from the topology.
///
/// ```
/// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
/// let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
/// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
/// assert_eq!(m.linkage().unwrap().mobility(), 1);
/// assert_eq!(m.named_values()[0], ("DE".to_string(), 60.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Mechanism {
    /// Its topology.
    pub topology: Arc<Topology>,
    /// Its values, angles in degrees (as a design file gives them).
    pub values: Vec<f64>,
    /// Its dyads' modes, in [`Topology::modes`] order.
    pub modes: Vec<AssemblyMode>,
    /// Which way the wearer walks in the problem's frame.
    pub forward: Forward,
    /// Crank speed, rad/s: the mean speed under a schedule.
    pub omega_rad_s: f64,
    /// The drive's crank schedule over the gait cycle (constant speed by default).
    pub schedule: crate::gait::CrankSchedule,
}

impl Mechanism {
    /// The topology's `[example]` design, walking towards +x at 3 rad/s.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// assert_eq!(m.modes.len(), m.topology.modes.len());
    /// ```
    pub fn example(topology: Arc<Topology>) -> Option<Mechanism> {
        let e = topology.example.clone()?;
        Some(Mechanism {
            topology,
            values: e.values,
            modes: e.modes,
            forward: Forward::PlusX,
            omega_rad_s: 3.0,
            schedule: Default::default(),
        })
    }

    /// Its steps.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// assert_eq!(m.steps().len(), m.topology.joints.len());
    /// ```
    pub fn steps(&self) -> Vec<Step> {
        self.topology.steps(&self.values, &self.modes)
    }

    /// Its linkage, validated.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// assert_eq!(m.linkage().unwrap().joint_names(), ["A", "D", "E", "F", "M"]);
    /// ```
    pub fn linkage(&self) -> Result<Linkage, LinkageError> {
        let names: Vec<&str> = self.topology.joints.iter().map(String::as_str).collect();
        Linkage::from_steps(&names, &self.steps())
    }

    /// Writes this design's numbers into `linkage`, built by [`Mechanism::linkage`] for the
    /// same topology and modes: the search's way to try a design without building anew.
    /// No allocation.
    ///
    /// ```
    /// # use exosynth::linkage::CrankGrid;
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// let mut l = m.linkage().unwrap();
    /// let mut other = m.clone();
    /// other.values[0] = 70.0; // the crank DE
    /// other.retune(&mut l);
    /// let g = CrankGrid::uniform(8);
    /// assert_eq!(l.simulate(&g).joint(3, 4), other.linkage().unwrap().simulate(&g).joint(3, 4));
    /// ```
    pub fn retune(&self, linkage: &mut Linkage) {
        let steps = linkage.steps_mut();
        if steps.len() != self.topology.steps.len() {
            return;
        }
        for (out, spec) in steps.iter_mut().zip(&self.topology.steps) {
            *out = spec.step(&self.values, &self.modes);
        }
        linkage.recompile();
    }

    /// Each dyad's mode (+1 or -1) under its topology's name: the mode columns and keys.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// assert_eq!(m.named_modes(), [("mode_F".to_string(), -1)]);
    /// ```
    pub fn named_modes(&self) -> Vec<(String, i8)> {
        self.topology
            .modes
            .iter()
            .cloned()
            .zip(self.modes.iter().map(|m| m.as_int()))
            .collect()
    }

    /// Every value under its topology's name, angles in degrees: the columns of a design
    /// table and the keys of a design file.
    ///
    /// ```
    /// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
    /// # let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
    /// let m = exosynth::linkage::Mechanism::example(std::sync::Arc::new(t)).unwrap();
    /// assert_eq!(m.named_values().last().unwrap(), &("offset_M_deg".to_string(), 20.0));
    /// ```
    pub fn named_values(&self) -> Vec<(String, f64)> {
        self.topology
            .dimensions
            .iter()
            .zip(&self.values)
            .map(|((n, _), v)| (n.clone(), *v))
            .collect()
    }
}
