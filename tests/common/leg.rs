//! The paper's leg written out by hand, for the tests: its dimensions under the paper's names
//! and its chain as steps (crank, the dyad (A, E), C on link 3, F on the femur, the dyad (F, C),
//! M on the tibia), independent of the topology file and its interpreter, which the tests check
//! against it. A copy of the coded leg exosynth had before the one stack.
#![allow(dead_code)]

use exosynth::linkage::human::Forward;
use exosynth::linkage::{AssemblyMode, Linkage, LinkageError, Mechanism, Scalar, Step};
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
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

impl Leg {
    /// The second solution exactly as the paper publishes it, in the wearable assembly mode
    /// and the paper's frame (forward is -x; see problems/paper-leg.toml for the evidence).
    ///
    pub fn paper() -> Self {
        Leg {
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
    pub fn with_modes(self, mode_b: AssemblyMode, mode_g: AssemblyMode) -> Self {
        Leg {
            mode_b,
            mode_g,
            ..self
        }
    }

    /// The leg as a linkage with joints A, D, E, B, C, F, G, M (see [`joints`]).
    ///
    pub fn linkage(&self) -> Result<Linkage, LinkageError> {
        Linkage::from_steps(&joints::NAMES, &self.steps())
    }

    /// The design's chain as steps ([`leg_steps`] of its numbers).
    ///
    pub fn steps(&self) -> [Step; 8] {
        leg_steps(&LegNumbers::from_design(self), self.mode_b, self.mode_g)
    }

    /// Every dimension under its problem-file name (the paper's joint pairs, D.x, D.y and the
    /// offsets), in the order of designs.csv.
    ///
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
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.omega_rad_s
    }
}

impl Leg {
    /// The same design as exosynth's one form: the built-in paper-second topology with these
    /// values under its names, in these modes.
    pub fn mechanism(&self) -> Mechanism {
        let topology = exosynth::problem::built_in_leg();
        let named = self.named_parameters();
        let values = topology
            .dimensions
            .iter()
            .map(|(n, _)| named.iter().find(|(k, _)| k == n).map_or(0.0, |(_, v)| *v))
            .collect();
        Mechanism {
            topology,
            values,
            modes: vec![self.mode_b, self.mode_g],
            forward: self.forward,
            omega_rad_s: self.omega_rad_s,
            schedule: Default::default(),
        }
    }
}

/// The leg's dimensions as numbers of type `S` (angles in radians): `f64` for a design, dual
/// numbers where the refinement differentiates with respect to them.
///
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
    pub fn from_design(d: &Leg) -> Self {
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
