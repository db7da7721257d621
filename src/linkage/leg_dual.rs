//! The leg's chain written once more, generic over the number type, so that forward-mode
//! automatic differentiation (num-dual) gives exact derivatives of every joint with respect to
//! every dimension and to the crank angle.
//!
//! The general [`super::Linkage`] interpreter stays the fast path for plain `f64`; this is the
//! path for derivatives. The two are checked against each other (to 1e-9 mm over a turn) and
//! the derivatives against finite differences, in tests.

use num_dual::{DualNum, DualStruct};

/// A number the leg's chain can be computed in: `f64` itself, or a num-dual number over `f64`.
pub trait Scalar: DualNum<Primitive = f64> + DualStruct<Real = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + DualStruct<Real = f64> + Copy> Scalar for T {}

/// The leg's dimensions as numbers of type `D` (angles in radians).
///
/// ```
/// use exosynth::linkage::leg_dual::LegNumbers;
/// use exosynth::linkage::leg::LegDesign;
/// let n = LegNumbers::<f64>::from_design(&LegDesign::paper());
/// assert_eq!(n.ab, 100.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegNumbers<D> {
    /// Crank D-E.
    pub de: D,
    /// A-B.
    pub ab: D,
    /// A-F (femur module).
    pub af: D,
    /// B-E.
    pub be: D,
    /// C-E.
    pub ce: D,
    /// F-G.
    pub fg: D,
    /// C-G.
    pub cg: D,
    /// F-M (tibia module).
    pub fm: D,
    /// Crank pivot x.
    pub dx: D,
    /// Crank pivot y.
    pub dy: D,
    /// Offset of B on the femur, rad.
    pub offset_b: D,
    /// Offset of C on link 3, rad.
    pub offset_c: D,
    /// Offset of G on the tibia, rad.
    pub offset_g: D,
}

impl LegNumbers<f64> {
    /// The numbers of a design.
    ///
    /// ```
    /// use exosynth::linkage::leg_dual::LegNumbers;
    /// use exosynth::linkage::leg::LegDesign;
    /// assert_eq!(LegNumbers::from_design(&LegDesign::paper()).dx, 71.0);
    /// ```
    pub fn from_design(d: &super::leg::LegDesign) -> Self {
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

/// One pose: every joint (A, D, E, B, C, F, G, M as in [`super::leg::joints`]), and each
/// dyad's margin and apex cosine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenericPose<D> {
    /// Joints as (x, y), in the problem's frame.
    pub joints: [(D, D); 8],
    /// Margins of the dyads that give B and G.
    pub margin: [D; 2],
    /// Cosines of their apex angles.
    pub cos_apex: [D; 2],
}

fn dyad<D: Scalar>(p: (D, D), q: (D, D), rp: D, rq: D, sign: f64) -> ((D, D), D, D) {
    let (bx, by) = (q.0 - p.0, q.1 - p.1);
    let d2 = bx * bx + by * by;
    let inv_d2 = d2.recip();
    let (rp2, rq2) = (rp * rp, rq * rq);
    let along = (rp2 - rq2 + d2) * inv_d2 * 0.5;
    let h2 = rp2 * inv_d2 - along * along;
    // where the circles do not meet the apex sits on the base, as in the f64 solver
    let across = if h2.re() > 0.0 {
        h2.sqrt()
    } else {
        D::from(0.0)
    };
    let apex = (
        p.0 + bx * along - by * across * sign,
        p.1 + by * along + bx * across * sign,
    );
    let d = d2.sqrt();
    let outer = rp + rq - d;
    let diff = rp - rq;
    let inner = d - if diff.re() >= 0.0 { diff } else { -diff };
    let margin = if outer.re() <= inner.re() {
        outer
    } else {
        inner
    };
    let cos_apex = (rp2 + rq2 - d2) / (rp * rq * 2.0);
    (apex, margin, cos_apex)
}

/// The point at `dist` from `o` along the ray `o -> t` turned by `angle`.
fn on_link<D: Scalar>(o: (D, D), t: (D, D), dist: D, angle: D) -> (D, D) {
    let (rx, ry) = (t.0 - o.0, t.1 - o.1);
    let scale = dist / (rx * rx + ry * ry).sqrt();
    let (s, c) = angle.sin_cos();
    (
        o.0 + (rx * c - ry * s) * scale,
        o.1 + (rx * s + ry * c) * scale,
    )
}

/// The leg at crank angle `theta` (radians), with the dyads in modes `mode_b`, `mode_g`
/// (+1 or -1).
///
/// ```
/// use exosynth::linkage::leg_dual::{leg_pose, LegNumbers};
/// use exosynth::linkage::leg::LegDesign;
/// use exosynth::linkage::CrankGrid;
/// let d = LegDesign::paper();
/// let p = leg_pose(&LegNumbers::from_design(&d), d.mode_b.sign(), d.mode_g.sign(), 0.7f64);
/// let c = d.linkage().unwrap().simulate(&CrankGrid::from_angles(vec![0.7]));
/// let m = c.joint(0, 7);
/// assert!((p.joints[7].0 - m.x).abs() < 1e-9 && (p.joints[7].1 - m.y).abs() < 1e-9);
/// ```
pub fn leg_pose<D: Scalar>(
    n: &LegNumbers<D>,
    mode_b: f64,
    mode_g: f64,
    theta: D,
) -> GenericPose<D> {
    let zero = D::from(0.0);
    let a = (zero, zero);
    let d = (n.dx, n.dy);
    let (s, c) = theta.sin_cos();
    let e = (n.dx + n.de * c, n.dy + n.de * s);
    let (b, margin_b, cos_b) = dyad(a, e, n.ab, n.be, mode_b);
    let cc = on_link(e, b, n.ce, n.offset_c + std::f64::consts::PI);
    let f = on_link(a, b, n.af, -n.offset_b);
    let (g, margin_g, cos_g) = dyad(f, cc, n.fg, n.cg, mode_g);
    let m = on_link(f, g, n.fm, -n.offset_g);
    GenericPose {
        joints: [a, d, e, b, cc, f, g, m],
        margin: [margin_b, margin_g],
        cos_apex: [cos_b, cos_g],
    }
}

/// Hip and knee flexion (degrees) of a pose, for walking towards `forward` (+1 or -1 times
/// x), as [`super::leg::hip_flexion_deg`] and [`super::leg::knee_flexion_deg`] define them.
///
/// ```
/// use exosynth::linkage::leg_dual::{leg_pose, flexion_deg, LegNumbers};
/// use exosynth::linkage::leg::{LegDesign, hip_flexion_deg};
/// let d = LegDesign::paper();
/// let p = leg_pose(&LegNumbers::from_design(&d), -1.0, -1.0, 0.0f64);
/// let (hip, _) = flexion_deg(&p, d.forward.sign());
/// let f = nalgebra::Point2::new(p.joints[5].0, p.joints[5].1);
/// assert!((hip - hip_flexion_deg(nalgebra::Point2::origin(), f, d.forward)).abs() < 1e-12);
/// ```
pub fn flexion_deg<D: Scalar>(p: &GenericPose<D>, forward: f64) -> (D, D) {
    let [a, _, _, _, _, f, _, m] = p.joints;
    let h = ((f.0 - a.0) * forward).atan2(-(f.1 - a.1));
    let t = ((m.0 - f.0) * forward).atan2(-(m.1 - f.1));
    let to_deg = 180.0 / std::f64::consts::PI;
    let mut k = h - t;
    // wrap into (-pi, pi] on the real part, as the f64 version does
    let pi = std::f64::consts::PI;
    if k.re() > pi {
        k -= 2.0 * pi;
    } else if k.re() <= -pi {
        k += 2.0 * pi;
    }
    (h * to_deg, k * to_deg)
}
