//! The seed paper's leg (its second solution) as a [`Linkage`]: 5 moving links, 7 revolute
//! joints, one crank.
//!
//! Solve order, as Assur groups: the crank D-E gives E; the RRR dyad (A, E) with links
//! (AB, BE) gives B; C follows on link 3 (E lies on the bar BC) and the knee F on the femur;
//! the RRR dyad (F, C) with links (FG, CG) gives G; the ankle M follows on the tibia.

use super::human::{
    Forward, WEARABLE_HIP_DEG, WEARABLE_KNEE_DEG, extent, flexion_curves, unwrap_deg,
};
use super::{AssemblyMode, CrankGrid, Cycle, Linkage, LinkageError, Scalar, Step, TurnCheck};
use nalgebra::Point2;
use std::f64::consts::PI;

/// Joint indices of the leg, in solve order.
pub mod joints {
    /// Hip (on the frame, the origin).
    pub const A: usize = 0;
    /// Crank pivot (on the frame).
    pub const D: usize = 1;
    /// Crank pin.
    pub const E: usize = 2;
    /// Apex of the first dyad: femur and link 3.
    pub const B: usize = 3;
    /// End of link 3, beyond E.
    pub const C: usize = 4;
    /// Knee.
    pub const F: usize = 5;
    /// Apex of the second dyad: tibia and link 4.
    pub const G: usize = 6;
    /// Ankle.
    pub const M: usize = 7;
    /// Names in index order.
    pub const NAMES: [&str; 8] = ["A", "D", "E", "B", "C", "F", "G", "M"];
}

/// The dimensions of one leg, with the paper's joint-pair names.
///
/// ```
/// use exosynth::linkage::leg::LegDesign;
/// let paper = LegDesign::paper();
/// assert_eq!((paper.ab, paper.af, paper.fm), (100.0, 450.0, 440.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegDesign {
    /// Crank D-E, mm.
    pub de: f64,
    /// Femur A-B, mm.
    pub ab: f64,
    /// Femur module A-F (hip to knee), mm.
    pub af: f64,
    /// Link 3, B-E, mm.
    pub be: f64,
    /// Link 3, C-E (beyond E), mm; zero puts C on E.
    pub ce: f64,
    /// Tibia F-G, mm.
    pub fg: f64,
    /// Link 4, C-G, mm.
    pub cg: f64,
    /// Tibia module F-M (knee to ankle), mm.
    pub fm: f64,
    /// Crank pivot D, mm, in the problem's frame (A is the origin).
    pub d: Point2<f64>,
    /// Angle from ray A->F to ray A->B, degrees, counterclockwise.
    pub offset_b_deg: f64,
    /// Angle from ray B->E (continued beyond E) to ray E->C, degrees.
    pub offset_c_deg: f64,
    /// Angle from ray F->M to ray F->G, degrees.
    pub offset_g_deg: f64,
    /// Assembly mode of the dyad that gives B (base A->E).
    pub mode_b: AssemblyMode,
    /// Assembly mode of the dyad that gives G (base F->C).
    pub mode_g: AssemblyMode,
    /// Which way the wearer walks in the problem's frame.
    pub forward: Forward,
    /// Crank speed, rad/s; one turn is one gait cycle.
    pub omega_rad_s: f64,
}

impl LegDesign {
    /// The second solution exactly as the paper publishes it, in the wearable assembly mode
    /// and the paper's frame (forward is -x; see problems/paper-leg.toml for the evidence).
    ///
    /// ```
    /// use exosynth::linkage::{leg::LegDesign, human::Forward};
    /// let p = LegDesign::paper();
    /// assert_eq!(p.forward, Forward::MinusX);
    /// assert_eq!((p.d.x, p.d.y), (71.0, -252.0));
    /// ```
    pub fn paper() -> Self {
        LegDesign {
            de: 12.5,
            ab: 100.0,
            af: 450.0,
            be: 180.0,
            ce: 120.0,
            fg: 190.0,
            cg: 290.0,
            fm: 440.0,
            d: Point2::new(71.0, -252.0),
            offset_b_deg: 0.0,
            offset_c_deg: 0.0,
            offset_g_deg: 0.0,
            mode_b: AssemblyMode::Minus,
            mode_g: AssemblyMode::Minus,
            forward: Forward::MinusX,
            omega_rad_s: 3.0,
        }
    }

    /// The same design in other assembly modes.
    ///
    /// ```
    /// use exosynth::linkage::{leg::LegDesign, AssemblyMode};
    /// let d = LegDesign::paper().with_modes(AssemblyMode::Plus, AssemblyMode::Minus);
    /// assert_eq!(d.mode_b, AssemblyMode::Plus);
    /// ```
    pub fn with_modes(self, mode_b: AssemblyMode, mode_g: AssemblyMode) -> Self {
        LegDesign {
            mode_b,
            mode_g,
            ..self
        }
    }

    /// The leg as a linkage with joints A, D, E, B, C, F, G, M (see [`joints`]).
    ///
    /// ```
    /// use exosynth::linkage::leg::LegDesign;
    /// let mut bad = LegDesign::paper();
    /// bad.fg = -1.0;
    /// assert!(bad.linkage().is_err());
    /// ```
    pub fn linkage(&self) -> Result<Linkage, LinkageError> {
        Linkage::from_steps(&joints::NAMES, &self.steps())
    }

    /// The design's chain as steps ([`leg_steps`] of its numbers).
    ///
    /// ```
    /// use exosynth::linkage::{leg::LegDesign, Step};
    /// assert!(matches!(LegDesign::paper().steps()[2], Step::Crank { length, .. } if length == 12.5));
    /// ```
    pub fn steps(&self) -> [Step; 8] {
        leg_steps(&LegNumbers::from_design(self), self.mode_b, self.mode_g)
    }

    /// Writes this design's dimensions into `linkage`, which must be a leg built by
    /// [`LegDesign::linkage`] (any dimensions): the same steps with new numbers, and no
    /// allocation. Lengths must be positive (CE may be zero) and finite; an optimiser's
    /// bounds guarantee it.
    ///
    /// ```
    /// use exosynth::linkage::{leg::LegDesign, CrankGrid};
    /// let mut l = LegDesign::paper().linkage().unwrap();
    /// let mut other = LegDesign::paper();
    /// other.de = 20.0;
    /// other.retune(&mut l);
    /// let fresh = other.linkage().unwrap();
    /// let g = CrankGrid::uniform(8);
    /// assert_eq!(l.simulate(&g).joint(3, 7), fresh.simulate(&g).joint(3, 7));
    /// ```
    pub fn retune(&self, linkage: &mut Linkage) {
        let steps = linkage.steps_mut();
        if steps.len() != 8 {
            return;
        }
        steps.copy_from_slice(&self.steps());
        linkage.recompile();
    }

    /// Every dimension under its problem-file name (the paper's joint pairs, D.x, D.y and the
    /// offsets), in the order of designs.csv.
    ///
    /// ```
    /// use exosynth::linkage::leg::LegDesign;
    /// let p = LegDesign::paper().named_parameters();
    /// assert_eq!(p[1], ("AB", 100.0));
    /// assert_eq!(p.len(), 13);
    /// ```
    pub fn named_parameters(&self) -> [(&'static str, f64); 13] {
        [
            ("DE", self.de),
            ("AB", self.ab),
            ("AF", self.af),
            ("BE", self.be),
            ("CE", self.ce),
            ("FG", self.fg),
            ("CG", self.cg),
            ("FM", self.fm),
            ("D.x", self.d.x),
            ("D.y", self.d.y),
            ("offset_B_deg", self.offset_b_deg),
            ("offset_C_deg", self.offset_c_deg),
            ("offset_G_deg", self.offset_g_deg),
        ]
    }

    /// Seconds per crank turn (per gait cycle).
    ///
    /// ```
    /// let t = exosynth::linkage::leg::LegDesign::paper().period_s();
    /// assert!((t - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-15);
    /// ```
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.omega_rad_s
    }
}

/// Angle of the ray `from -> to`, radians, counterclockwise from +x.
fn heading(from: Point2<f64>, to: Point2<f64>) -> f64 {
    let v = to - from;
    v.y.atan2(v.x)
}

/// The leg's angle curves over a simulated cycle, all in degrees and continuous.
///
/// phi1 to phi5 are the directions of links 1 to 5 as we read the paper: counterclockwise
/// from the problem's +x axis, of the crank D->E, the femur A->B, link 3 B->C, link 4 C->G
/// and the tibia F->G.
///
/// ```
/// use exosynth::linkage::leg::{LegDesign, LegCurves};
/// use exosynth::linkage::CrankGrid;
/// let design = LegDesign::paper();
/// let grid = CrankGrid::uniform(360);
/// let cycle = design.linkage().unwrap().simulate(&grid);
/// let curves = LegCurves::new(&design, &cycle);
/// assert_eq!(curves.hip_flexion_deg.len(), 360);
/// assert!((curves.phi[0][90] - curves.phi[0][0] - 90.0).abs() < 1e-9); // the crank turns
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LegCurves {
    /// phi1 to phi5, each over the cycle.
    pub phi: [Vec<f64>; 5],
    /// Hip flexion over the cycle.
    pub hip_flexion_deg: Vec<f64>,
    /// Knee flexion over the cycle.
    pub knee_flexion_deg: Vec<f64>,
}

impl LegCurves {
    /// Computes the curves of `cycle`, a simulation of `design`'s linkage.
    ///
    /// ```
    /// use exosynth::linkage::{leg::{LegDesign, LegCurves}, CrankGrid};
    /// let d = LegDesign::paper();
    /// let c = LegCurves::new(&d, &d.linkage().unwrap().simulate(&CrankGrid::uniform(36)));
    /// assert!(c.knee_flexion_deg.iter().all(|k| *k > 0.0));
    /// ```
    pub fn new(design: &LegDesign, cycle: &Cycle) -> Self {
        use joints::*;
        let n = cycle.len();
        let link = |from: usize, to: usize| {
            unwrap_deg((0..n).map(|i| heading(cycle.joint(i, from), cycle.joint(i, to))))
        };
        let phi = [link(D, E), link(A, B), link(B, C), link(C, G), link(F, G)];
        let (hip, knee) = flexion_curves(cycle, super::Aligned::LEG, design.forward);
        LegCurves {
            phi,
            hip_flexion_deg: hip,
            knee_flexion_deg: knee,
        }
    }
}

/// One assembly mode of a design, analysed over a full turn.
///
/// ```
/// use exosynth::linkage::leg::{LegDesign, analyse_modes};
/// let modes = analyse_modes(&LegDesign::paper(), 360).unwrap();
/// assert_eq!(modes.len(), 4);
/// assert_eq!(modes.iter().filter(|m| m.wearable).count(), 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSummary {
    /// The mode of the dyad that gives B.
    pub mode_b: AssemblyMode,
    /// The mode of the dyad that gives G.
    pub mode_g: AssemblyMode,
    /// Full-turn assembly margin and transmission angle.
    pub turn: TurnCheck,
    /// Hip flexion (min, max) over the sampled turn, degrees.
    pub hip_deg: (f64, f64),
    /// Knee flexion (min, max) over the sampled turn, degrees.
    pub knee_deg: (f64, f64),
    /// M's x (min, max) in the problem's frame, mm.
    pub m_x_mm: (f64, f64),
    /// M's y (min, max), mm.
    pub m_y_mm: (f64, f64),
    /// Assembles over the whole turn with the femur and knee in the wearable bands.
    pub wearable: bool,
}

impl ModeSummary {
    /// Analyses `design` (in its own modes) on `samples` crank angles.
    ///
    /// ```
    /// use exosynth::linkage::leg::{LegDesign, ModeSummary};
    /// let m = ModeSummary::new(&LegDesign::paper(), 360).unwrap();
    /// assert!(m.wearable && m.turn.assembles());
    /// ```
    pub fn new(design: &LegDesign, samples: usize) -> Result<Self, LinkageError> {
        use joints::M;
        let linkage = design.linkage()?;
        let grid = CrankGrid::uniform(samples);
        let cycle = linkage.simulate(&grid);
        let turn = linkage.check_turn(&grid, &cycle);
        // refined between samples, as the fit finds them
        let [hip_deg, knee_deg] = super::turn_flexion_extremes(
            &linkage,
            super::Aligned::LEG,
            design.forward,
            &grid,
            &cycle,
        );
        let mx: Vec<f64> = (0..cycle.len()).map(|i| cycle.joint(i, M).x).collect();
        let my: Vec<f64> = (0..cycle.len()).map(|i| cycle.joint(i, M).y).collect();
        let within = |(lo, hi): (f64, f64), (blo, bhi): (f64, f64)| lo >= blo && hi <= bhi;
        let wearable = turn.assembles()
            && within(hip_deg, WEARABLE_HIP_DEG)
            && within(knee_deg, WEARABLE_KNEE_DEG);
        Ok(ModeSummary {
            mode_b: design.mode_b,
            mode_g: design.mode_g,
            turn,
            hip_deg,
            knee_deg,
            m_x_mm: extent(&mx),
            m_y_mm: extent(&my),
            wearable,
        })
    }

    /// Hip range of motion, degrees.
    ///
    /// ```
    /// use exosynth::linkage::leg::{LegDesign, ModeSummary};
    /// assert!(ModeSummary::new(&LegDesign::paper(), 360).unwrap().hip_rom_deg() > 0.0);
    /// ```
    pub fn hip_rom_deg(&self) -> f64 {
        self.hip_deg.1 - self.hip_deg.0
    }

    /// Knee range of motion, degrees.
    ///
    /// ```
    /// use exosynth::linkage::leg::{LegDesign, ModeSummary};
    /// assert!(ModeSummary::new(&LegDesign::paper(), 360).unwrap().knee_rom_deg() > 0.0);
    /// ```
    pub fn knee_rom_deg(&self) -> f64 {
        self.knee_deg.1 - self.knee_deg.0
    }
}

/// All four assembly modes of a design, in the order (+,+), (+,-), (-,+), (-,-).
///
/// ```
/// use exosynth::linkage::leg::{LegDesign, analyse_modes};
/// use exosynth::linkage::AssemblyMode::Minus;
/// let modes = analyse_modes(&LegDesign::paper(), 360).unwrap();
/// let wearable: Vec<_> = modes.iter().filter(|m| m.wearable).collect();
/// assert_eq!((wearable[0].mode_b, wearable[0].mode_g), (Minus, Minus));
/// ```
pub fn analyse_modes(design: &LegDesign, samples: usize) -> Result<Vec<ModeSummary>, LinkageError> {
    let mut out = Vec::with_capacity(4);
    for mode_b in AssemblyMode::BOTH {
        for mode_g in AssemblyMode::BOTH {
            out.push(ModeSummary::new(
                &design.with_modes(mode_b, mode_g),
                samples,
            )?);
        }
    }
    Ok(out)
}

/// The leg's dimensions as numbers of type `S` (angles in radians): `f64` for a design, dual
/// numbers where the refinement differentiates with respect to them.
///
/// ```
/// use exosynth::linkage::leg::{LegDesign, LegNumbers};
/// let n = LegNumbers::from_design(&LegDesign::paper());
/// assert_eq!((n.ab, n.dx), (100.0, 71.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegNumbers<S> {
    /// Crank D-E.
    pub de: S,
    /// A-B.
    pub ab: S,
    /// A-F (femur module).
    pub af: S,
    /// B-E.
    pub be: S,
    /// C-E.
    pub ce: S,
    /// F-G.
    pub fg: S,
    /// C-G.
    pub cg: S,
    /// F-M (tibia module).
    pub fm: S,
    /// Crank pivot x.
    pub dx: S,
    /// Crank pivot y.
    pub dy: S,
    /// Offset of B on the femur, rad.
    pub offset_b: S,
    /// Offset of C on link 3, rad.
    pub offset_c: S,
    /// Offset of G on the tibia, rad.
    pub offset_g: S,
}

impl LegNumbers<f64> {
    /// The numbers of a design.
    pub fn from_design(d: &LegDesign) -> Self {
        LegNumbers {
            de: d.de,
            ab: d.ab,
            af: d.af,
            be: d.be,
            ce: d.ce,
            fg: d.fg,
            cg: d.cg,
            fm: d.fm,
            dx: d.d.x,
            dy: d.d.y,
            offset_b: d.offset_b_deg.to_radians(),
            offset_c: d.offset_c_deg.to_radians(),
            offset_g: d.offset_g_deg.to_radians(),
        }
    }
}

/// The paper's leg as steps, in the joint order of [`joints`]: the crank gives E, the dyad
/// (A, E) gives B, C lies on link 3 beyond E, the knee F on the femur A->B, the dyad (F, C)
/// gives G, and the ankle M lies on the tibia F->G. The one description of the chain: the
/// search solves it in `f64`, the refinement in dual numbers.
///
/// ```
/// use exosynth::linkage::{leg::{leg_steps, LegDesign, LegNumbers}, Program, DyadSolution};
/// use nalgebra::{Point2, Vector2};
/// let d = LegDesign::paper();
/// let program = Program::compile(&leg_steps(&LegNumbers::from_design(&d), d.mode_b, d.mode_g));
/// let (mut j, mut s) = ([Point2::origin(); 8], [DyadSolution::UNSOLVED; 2]);
/// program.pose(Vector2::new(0.7f64.cos(), 0.7f64.sin()), &mut j, &mut s);
/// assert_eq!(j[7], d.linkage().unwrap().pose_at_angle(0.7).joints[7]);
/// ```
pub fn leg_steps<S: Scalar>(
    n: &LegNumbers<S>,
    mode_b: AssemblyMode,
    mode_g: AssemblyMode,
) -> [Step<S>; 8] {
    use joints::*;
    let zero = S::from(0.0);
    [
        Step::Fixed {
            at: Point2::new(zero, zero),
        },
        Step::Fixed {
            at: Point2::new(n.dx, n.dy),
        },
        Step::Crank {
            pivot: D,
            length: n.de,
            phase_rad: zero,
        },
        Step::Dyad {
            p: A,
            q: E,
            r_p: n.ab,
            r_q: n.be,
            mode: mode_b,
        },
        Step::OnLink {
            origin: E,
            toward: B,
            distance: n.ce,
            angle_rad: n.offset_c + PI,
        },
        Step::OnLink {
            origin: A,
            toward: B,
            distance: n.af,
            angle_rad: -n.offset_b,
        },
        Step::Dyad {
            p: F,
            q: C,
            r_p: n.fg,
            r_q: n.cg,
            mode: mode_g,
        },
        Step::OnLink {
            origin: F,
            toward: G,
            distance: n.fm,
            angle_rad: -n.offset_g,
        },
    ]
}
