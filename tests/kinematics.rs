//! Kinematics checked against things other than itself: the paper's closed forms, the
//! Freudenstein equation, rigid-body distances, a closed-form lock-up and dense sampling.

#[path = "common/leg.rs"]
mod leg;
use exosynth::linkage::{AssemblyMode, CrankGrid, LinkageBuilder};
use leg::{Leg as LegDesign, joints::*};
use nalgebra::Point2;
use proptest::prelude::*;
use std::f64::consts::{PI, TAU};

fn dist(a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a - b).norm()
}

// ---------------------------------------------------------------------------------------
// The paper's own closed forms.
//
// Each dyad is the loop equation A cos(phi) + B sin(phi) = C of one link angle, solved with the
// half-angle substitution t = tan(phi / 2): (A + C) t^2 - 2 B t + (C - A) = 0, so
// phi = 2 atan((B +- sqrt(A^2 + B^2 - C^2)) / (A + C)); the +- is the assembly mode (Eq. 6).
// For the first dyad, with (a1, b1) = E - A:
//   femur angle phi2:  A = 2 l_AB a1, B = 2 l_AB b1, C = a1^2 + b1^2 + l_AB^2 - l_BE^2
//   link-3 angle phi3 (direction B->E), eliminating phi2 instead:
//                      A = -2 a1 l_BE, B = -2 b1 l_BE, C = l_AB^2 - a1^2 - b1^2 - l_BE^2
// (Eq. 7; the paper prints l_BC in B3, a typo: the link from B to E is l_BE.) C and F follow
// on their links (Eq. 10), the second dyad F-G-C gives phi5 and phi4 the same way (Eq. 14) and
// M follows on the tibia (Eq. 16). These are written here from the loop equations, with no
// code shared with the library's circle-circle solver.
// ---------------------------------------------------------------------------------------

/// Both half-angle roots of A cos(phi) + B sin(phi) = C.
fn half_angle_roots(a: f64, b: f64, c: f64) -> [f64; 2] {
    let disc = (a * a + b * b - c * c).sqrt();
    assert!(disc.is_finite(), "the paper's design assembles everywhere");
    let den = a + c;
    // The paper's form divides by (A + C); it is never near zero on the paper's design
    // (checked below), so the plain quotient is what the paper computes.
    assert!(den.abs() > 1e-6, "half-angle form singular");
    [
        2.0 * ((b + disc) / den).atan(),
        2.0 * ((b - disc) / den).atan(),
    ]
}

fn unit(phi: f64) -> nalgebra::Vector2<f64> {
    nalgebra::Vector2::new(phi.cos(), phi.sin())
}

/// The leg by the paper's closed forms, choosing the root of each dyad by `root_b`/`root_g`.
fn paper_closed_form(d: &LegDesign, theta: f64, root_b: usize, root_g: usize) -> [Point2<f64>; 8] {
    let a = Point2::origin();
    let e = d.d + unit(theta) * d.de;
    let (a1, b1) = (e.x - a.x, e.y - a.y);
    // Eq. 6: femur angle
    let phi2 = half_angle_roots(
        2.0 * d.ab * a1,
        2.0 * d.ab * b1,
        a1 * a1 + b1 * b1 + d.ab * d.ab - d.be * d.be,
    )[root_b];
    let b = a + unit(phi2) * d.ab;
    // Eq. 7: link-3 angle (direction B->E); its root is the one that closes the loop with phi2.
    let phi3_roots = half_angle_roots(
        -2.0 * a1 * d.be,
        -2.0 * b1 * d.be,
        d.ab * d.ab - a1 * a1 - b1 * b1 - d.be * d.be,
    );
    let phi3 = *phi3_roots
        .iter()
        .min_by(|x, y| {
            let ex = dist(b + unit(**x) * d.be, e);
            let ey = dist(b + unit(**y) * d.be, e);
            ex.total_cmp(&ey)
        })
        .unwrap();
    // Eq. 10: C beyond E on link 3, F on the femur
    let c = b + unit(phi3) * (d.be + d.ce);
    let f = a + unit(phi2) * d.af;
    // Eq. 14: tibia angle phi5 from the loop F + l_FG u(phi5) = C + l_CG u(phi4)
    let (a2, b2) = (c.x - f.x, c.y - f.y);
    let phi5 = half_angle_roots(
        2.0 * d.fg * a2,
        2.0 * d.fg * b2,
        a2 * a2 + b2 * b2 + d.fg * d.fg - d.cg * d.cg,
    )[root_g];
    let g = f + unit(phi5) * d.fg;
    // Eq. 16: the ankle on the tibia
    let m = f + unit(phi5) * d.fm;
    let dd = d.d;
    [a, dd, e, b, c, f, g, m]
}

#[test]
fn paper_closed_forms_agree_with_circle_intersection() {
    let design = LegDesign::paper();
    let grid = CrankGrid::uniform(360);
    for mode_b in AssemblyMode::BOTH {
        for mode_g in AssemblyMode::BOTH {
            let d = design.with_modes(mode_b, mode_g);
            let cycle = d.linkage().unwrap().simulate(&grid);
            // Which half-angle root is which mode is found once, at the first angle, then must
            // hold over the whole turn.
            let mut roots = None;
            'pick: for rb in 0..2 {
                for rg in 0..2 {
                    let cf = paper_closed_form(&d, 0.0, rb, rg);
                    if (0..8).all(|j| dist(cf[j], cycle.joint(0, j)) < 1e-9) {
                        roots = Some((rb, rg));
                        break 'pick;
                    }
                }
            }
            let (rb, rg) = roots.expect("a root pair matches the circle intersection");
            for (i, &theta) in grid.angles().iter().enumerate() {
                let cf = paper_closed_form(&d, theta, rb, rg);
                for (j, &p) in cf.iter().enumerate() {
                    let err = dist(p, cycle.joint(i, j));
                    assert!(
                        err < 1e-9,
                        "mode {mode_b:?}/{mode_g:?} joint {j} at {i} deg: {err}"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Rigid links: every distance within a link holds over the turn.
// ---------------------------------------------------------------------------------------

/// Largest change, over every pose that assembles, of any distance between two joints of one
/// link, against its value in the first pose.
fn rigidity_error(linkage: &exosynth::linkage::Linkage, grid: &CrankGrid) -> (f64, usize) {
    let cycle = linkage.simulate(grid);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for i in 0..cycle.len() {
        if cycle.margin(i) <= 1e-6 {
            continue;
        }
        checked += 1;
        for link in linkage.links() {
            for (x, &p) in link.iter().enumerate() {
                for &q in &link[x + 1..] {
                    let d0 = dist(cycle.joint(0, p), cycle.joint(0, q));
                    let di = dist(cycle.joint(i, p), cycle.joint(i, q));
                    worst = worst.max((di - d0).abs());
                }
            }
        }
    }
    (worst, checked)
}

#[test]
fn paper_leg_links_are_rigid_and_lengths_hold() {
    let d = LegDesign::paper();
    let grid = CrankGrid::uniform(360);
    let linkage = d.linkage().unwrap();
    let (err, checked) = rigidity_error(&linkage, &grid);
    assert_eq!(checked, 360);
    assert!(err < 1e-9, "{err}");
    // and the distances are the published ones
    let c = linkage.simulate(&grid);
    for i in [0, 90, 200, 359] {
        let j = |k| c.joint(i, k);
        for (got, want) in [
            (dist(j(D), j(E)), d.de),
            (dist(j(A), j(B)), d.ab),
            (dist(j(A), j(F)), d.af),
            (dist(j(B), j(E)), d.be),
            (dist(j(C), j(E)), d.ce),
            (dist(j(B), j(C)), d.be + d.ce),
            (dist(j(F), j(G)), d.fg),
            (dist(j(C), j(G)), d.cg),
            (dist(j(F), j(M)), d.fm),
        ] {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }
}

/// Random legs built from random joint positions at crank angle zero: they assemble there by
/// construction, and usually over part of the turn.
fn random_leg() -> impl Strategy<Value = LegDesign> {
    (
        (-150.0..150.0f64, -350.0..-150.0f64, 5.0..40.0f64, 0.0..TAU),
        (-200.0..200.0f64, -150.0..0.0f64),
        (
            0.0..150.0f64,
            -60.0..60.0f64,
            -60.0..60.0f64,
            -60.0..60.0f64,
        ),
        (
            300.0..500.0f64,
            300.0..500.0f64,
            -300.0..300.0f64,
            -700.0..-400.0f64,
        ),
        (any::<bool>(), any::<bool>()),
    )
        .prop_map(
            |((dx, dy, de, _), (bx, by), (ce, ob, oc, og), (af, fm, gx, gy), (mb, mg))| {
                let dpt = Point2::new(dx, dy);
                let e = dpt + nalgebra::Vector2::new(de, 0.0);
                let b = Point2::new(bx, by);
                let g = Point2::new(gx, gy);
                let mode = |m: bool| {
                    if m {
                        AssemblyMode::Plus
                    } else {
                        AssemblyMode::Minus
                    }
                };
                LegDesign {
                    de,
                    ab: dist(Point2::origin(), b).max(1.0),
                    af,
                    be: dist(b, e).max(1.0),
                    ce,
                    fg: 0.0,
                    cg: 0.0,
                    fm,
                    d: dpt,
                    offset_b_deg: ob,
                    offset_c_deg: oc,
                    offset_g_deg: og,
                    mode_b: mode(mb),
                    mode_g: mode(mg),
                    forward: exosynth::linkage::human::Forward::PlusX,
                    omega_rad_s: 3.0,
                }
                .with_g_at(g)
            },
        )
}

trait WithG {
    fn with_g_at(self, g: Point2<f64>) -> LegDesign;
}

impl WithG for LegDesign {
    /// Sets FG and CG so that G can sit at `g` in the pose at crank angle zero.
    fn with_g_at(mut self, g: Point2<f64>) -> LegDesign {
        self.fg = 1.0;
        self.cg = 1.0;
        let c = self.linkage().unwrap().simulate(&CrankGrid::uniform(1));
        self.fg = dist(c.joint(0, F), g).max(1.0);
        self.cg = dist(c.joint(0, C), g).max(1.0);
        self
    }
}

proptest! {
    // A fixed seed: the same 200 random legs on every run and machine.
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261214),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn loop_closure_holds_on_random_legs(d in random_leg()) {
        let linkage = d.linkage().unwrap();
        let (err, checked) = rigidity_error(&linkage, &CrankGrid::uniform(360));
        prop_assume!(checked > 0);
        prop_assert!(err < 1e-9, "rigidity error {err} mm over {checked} poses");
    }

    #[test]
    fn refined_turn_minimum_matches_dense_sampling(d in random_leg()) {
        let linkage = d.linkage().unwrap();
        let coarse = CrankGrid::uniform(36);
        let check = linkage.check_turn(&coarse, &linkage.simulate(&coarse));
        let dense = CrankGrid::uniform(200_000);
        let cycle = linkage.simulate(&dense);
        let dense_min = (0..cycle.len()).map(|i| cycle.margin(i)).fold(f64::INFINITY, f64::min);
        // Refinement finds the continuous minimum, so it is never above dense sampling, and it
        // agrees on whether the chain locks.
        prop_assert!(check.margin.value <= dense_min + 1e-9,
            "refined {} vs dense {dense_min}", check.margin.value);
        prop_assert_eq!(check.margin.value < 0.0, dense_min < 0.0);
        // Where the chain assembles the margin is smooth, and dense sampling (3e-5 rad apart)
        // is itself within ~1e-7 mm of the minimum: the two must then agree closely. (Where it
        // locks, downstream joints of a failed dyad have cusps and only the sign is meaningful.)
        if dense_min > 0.0 {
            prop_assert!(check.margin.value >= dense_min - 1e-6,
                "refined {} vs dense {dense_min}", check.margin.value);
        }
    }
}

// ---------------------------------------------------------------------------------------
// A four-bar with a coupler point, against Freudenstein's equation.
// ---------------------------------------------------------------------------------------

#[test]
fn four_bar_with_coupler_point_obeys_freudenstein() {
    // ground d = 100, crank a = 30, coupler b = 110, rocker c = 80: Grashof crank-rocker.
    let (a, b, c, d) = (30.0, 110.0, 80.0, 100.0);
    let four_bar = LinkageBuilder::new()
        .fixed("A0", Point2::new(0.0, 0.0))
        .unwrap()
        .fixed("B0", Point2::new(d, 0.0))
        .unwrap()
        .crank("A", "A0", a, 0.0)
        .unwrap()
        .dyad("B", "A", "B0", b, c, AssemblyMode::Plus)
        .unwrap()
        .on_link("P", "A", "B", 60.0, 0.5)
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(four_bar.mobility(), 1);
    let grid = CrankGrid::uniform(720);
    let cycle = four_bar.simulate(&grid);
    let (k1, k2, k3) = (
        d / a,
        d / c,
        (a * a - b * b + c * c + d * d) / (2.0 * a * c),
    );
    for (i, &t2) in grid.angles().iter().enumerate() {
        let bp = cycle.joint(i, 3);
        let t4 = (bp.y).atan2(bp.x - d);
        let residual = k1 * t4.cos() - k2 * t2.cos() + k3 - (t2 - t4).cos();
        assert!(
            residual.abs() < 1e-12,
            "Freudenstein residual {residual} at {i}"
        );
        // The coupler point is 60 mm from A at 0.5 rad from A->B.
        let ap = cycle.joint(i, 2);
        let p = cycle.joint(i, 4);
        assert!((dist(ap, p) - 60.0).abs() < 1e-9);
        let ang = ((p - ap).y.atan2((p - ap).x) - (bp - ap).y.atan2((bp - ap).x)).rem_euclid(TAU);
        assert!((ang - 0.5).abs() < 1e-9);
    }
    // Transmission angle of a four-bar, textbook form: cos mu = (b^2 + c^2 - d^2 - a^2 +
    // 2 a d cos t2) / (2 b c); its folded minimum is at t2 = 0 or pi.
    let fold = |t2: f64| {
        let cos_mu = (b * b + c * c - d * d - a * a + 2.0 * a * d * f64::cos(t2)) / (2.0 * b * c);
        cos_mu.abs().acos().to_degrees()
    };
    let expected = fold(0.0).min(fold(PI));
    let check = four_bar.check_turn(
        &CrankGrid::uniform(7),
        &four_bar.simulate(&CrankGrid::uniform(7)),
    );
    assert!(
        (check.transmission.value - expected).abs() < 1e-6,
        "{} vs {expected}",
        check.transmission.value
    );
}

// ---------------------------------------------------------------------------------------
// Mobility.
// ---------------------------------------------------------------------------------------

#[test]
fn mobility_counts() {
    // The leg: 5 moving links, 7 revolute joints: 3*5 - 2*7 = 1.
    let leg = LegDesign::paper().linkage().unwrap();
    assert_eq!(leg.links().len() - 1, 5);
    assert_eq!(leg.mobility(), 1);
    // A bare crank: 1 link, 1 joint: 3 - 2 = 1.
    let crank = LinkageBuilder::new()
        .fixed("O", Point2::origin())
        .unwrap()
        .crank("P", "O", 1.0, 0.0)
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(crank.mobility(), 1);
    // A point on an existing link adds no link and no joint.
    let leg_links: usize = leg.links().iter().map(Vec::len).sum();
    assert_eq!(leg_links, 2 + 2 + 3 + 3 + 2 + 3);
}

// ---------------------------------------------------------------------------------------
// Lock-up between two samples.
// ---------------------------------------------------------------------------------------

/// The crank and the first dyad of a leg alone: A, D, E, B.
fn first_dyad_only(d: &LegDesign) -> exosynth::linkage::Linkage {
    LinkageBuilder::new()
        .fixed("A", Point2::origin())
        .unwrap()
        .fixed("D", d.d)
        .unwrap()
        .crank("E", "D", d.de, 0.0)
        .unwrap()
        .dyad("B", "A", "E", d.ab, d.be, d.mode_b)
        .unwrap()
        .build()
        .unwrap()
}

#[test]
fn lock_up_between_two_samples_is_found() {
    // The first dyad's base |AE| peaks at |AD| + DE when the crank points along A->D. Put D
    // at -82.5 deg, midway between the samples at 270 and 285 deg of a 24-sample grid, and
    // make AB + BE fall 0.01 mm short of that peak: the chain locks only within about 2.3 deg
    // of the peak, where no sample looks.
    let mut d = LegDesign::paper();
    let ad = 261.8;
    let at = (-82.5f64).to_radians();
    d.d = Point2::new(ad * at.cos(), ad * at.sin());
    let shortfall = 0.01;
    d.be = ad + d.de - d.ab - shortfall;
    let linkage = first_dyad_only(&d);
    let grid = CrankGrid::uniform(24);
    let cycle = linkage.simulate(&grid);
    let sampled_min = (0..24)
        .map(|i| cycle.margin(i))
        .fold(f64::INFINITY, f64::min);
    assert!(
        sampled_min > 0.0,
        "the samples alone must miss it: {sampled_min}"
    );
    let check = linkage.check_turn(&grid, &cycle);
    assert!(!check.assembles());
    assert_eq!(check.margin.dyad, 0);
    // Closed form: the smallest margin is AB + BE - (|AD| + DE) = -shortfall, at the crank
    // angle of D.
    assert!(
        (check.margin.value + shortfall).abs() < 1e-9,
        "{}",
        check.margin.value
    );
    let want = at.rem_euclid(TAU);
    assert!(
        (check.margin.crank_rad - want).abs() < 1e-4,
        "{} vs {want}",
        check.margin.crank_rad
    );
}

#[test]
fn first_dyad_full_turn_margin_matches_its_closed_form() {
    // |AE| ranges over [|AD| - DE, |AD| + DE]; the first dyad's smallest margin over a turn is
    // min(AB + BE - (|AD| + DE), |AD| - DE - |AB - BE|).
    let d = LegDesign::paper();
    let ad = d.d.coords.norm();
    let expected = (d.ab + d.be - (ad + d.de)).min(ad - d.de - (d.ab - d.be).abs());
    let linkage = d.linkage().unwrap();
    let grid = CrankGrid::uniform(12);
    let cycle = linkage.simulate(&grid);
    let only_b = first_dyad_only(&d);
    let check_b = only_b.check_turn(&grid, &only_b.simulate(&grid));
    assert!(
        (check_b.margin.value - expected).abs() < 1e-9,
        "{} vs {expected}",
        check_b.margin.value
    );
    // and the whole leg's margin is no larger
    assert!(linkage.check_turn(&grid, &cycle).margin.value <= expected + 1e-12);
}

// ---------------------------------------------------------------------------------------
// The paper's frame and wearable mode.
// ---------------------------------------------------------------------------------------

#[test]
fn only_one_mode_of_the_paper_leg_is_wearable_and_it_is_minus_minus() {
    let modes = exosynth::analysis::analyse_modes(&LegDesign::paper().mechanism(), 360).unwrap();
    let wearable: Vec<_> = modes.iter().filter(|m| m.wearable).collect();
    assert_eq!(wearable.len(), 1);
    assert_eq!(
        wearable[0].modes,
        [AssemblyMode::Minus, AssemblyMode::Minus]
    );
    // The femur hangs near the vertical: the hip rests near 0 deg.
    assert!(wearable[0].hip_deg.unwrap().0.abs() < 2.0);
}

#[test]
fn flexion_matches_a_hand_computed_pose() {
    // Crank angle 0 of the paper leg, hand-checked joint positions from the solved pose:
    // hip = atan2(-F.x, -F.y) with -x forward; knee = hip - atan2(-(M-F).x, -(M-F).y).
    let d = LegDesign::paper();
    let cycle = d.linkage().unwrap().simulate(&CrankGrid::uniform(4));
    let at = d.mechanism().topology.aligned().unwrap();
    let (hip_curve, knee_curve) = exosynth::linkage::human::flexion_curves(&cycle, at, d.forward);
    let (f, m) = (cycle.joint(0, F), cycle.joint(0, M));
    let hip = (-f.x).atan2(-f.y).to_degrees();
    let knee = hip - (-(m.x - f.x)).atan2(-(m.y - f.y)).to_degrees();
    assert!((hip_curve[0] - hip).abs() < 1e-12);
    assert!((knee_curve[0] - knee).abs() < 1e-12);
    // With the femur along A->B: F = (450/100) * B.
    let b = cycle.joint(0, B);
    assert!(dist(f, Point2::from(b.coords * 4.5)) < 1e-9);
}

// ---------------------------------------------------------------------------------------
// One kinematics in two number types: the dual numbers the refinement differentiates carry
// exactly the values the f64 search computes, and derivatives equal to finite differences.
// ---------------------------------------------------------------------------------------

use exosynth::linkage::human::flexion_deg;
use exosynth::linkage::{DyadSolution, Program, Scalar};
use leg::{LegNumbers, leg_steps};
use num_dual::DualSVec64;

/// The leg's pose in any number type: the one program, compiled over `S`.
fn pose_in<S: Scalar>(
    n: &LegNumbers<S>,
    modes: (AssemblyMode, AssemblyMode),
    theta: S,
) -> ([Point2<S>; 8], [DyadSolution<S>; 2]) {
    let zero = S::from(0.0);
    let o = Point2::new(zero, zero);
    let mut joints = [o; 8];
    let mut dyads = [DyadSolution {
        apex: o,
        margin: zero,
        cos_apex: zero,
    }; 2];
    let (s, c) = theta.sin_cos();
    Program::compile(&leg_steps(n, modes.0, modes.1)).pose(
        nalgebra::Vector2::new(c, s),
        &mut joints,
        &mut dyads,
    );
    (joints, dyads)
}

type D14 = DualSVec64<14>;

/// A design's numbers as dual numbers with no derivatives.
fn constant_duals(n: &LegNumbers<f64>) -> LegNumbers<D14> {
    let c = D14::from_re;
    LegNumbers {
        de: c(n.de),
        ab: c(n.ab),
        af: c(n.af),
        be: c(n.be),
        ce: c(n.ce),
        fg: c(n.fg),
        cg: c(n.cg),
        fm: c(n.fm),
        dx: c(n.dx),
        dy: c(n.dy),
        offset_b: c(n.offset_b),
        offset_c: c(n.offset_c),
        offset_g: c(n.offset_g),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 100,
        rng_seed: proptest::test_runner::RngSeed::Fixed(77),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// The dual instantiation branches on real parts only, so its values are the f64 ones at
    /// every angle (where the chain cannot assemble too): the search and the refinement see
    /// one leg. Equal to rounding: num-dual divides as a * (1 / b), one rounding more than
    /// f64's a / b.
    #[test]
    fn dual_values_are_the_f64_values(d in random_leg()) {
        let grid = CrankGrid::uniform(72);
        let cycle = d.linkage().unwrap().simulate(&grid);
        let nums = LegNumbers::from_design(&d);
        let duals = constant_duals(&nums);
        let modes = (d.mode_b, d.mode_g);
        let fwd = d.forward.sign();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        for (i, &t) in grid.angles().iter().enumerate() {
            let (j, s) = pose_in(&duals, modes, D14::from_re(t));
            for (k, p) in j.iter().enumerate() {
                let q = cycle.joint(i, k);
                prop_assert!(close(p.x.re, q.x) && close(p.y.re, q.y),
                    "joint {} at {}: {:?} vs {:?}", k, i, (p.x.re, p.y.re), q);
            }
            for (k, dy) in s.iter().enumerate() {
                prop_assert!(close(dy.margin.re, cycle.dyad(i, k).margin));
                prop_assert!(close(dy.cos_apex.re, cycle.dyad(i, k).cos_apex));
            }
            // flexion is compared where the chain assembles: elsewhere M may sit on F
            if cycle.margin(i) > 0.0 {
                let (h, kn) = flexion_deg(j[0], j[5], j[7], fwd);
                let (hf, kf) = flexion_deg(cycle.joint(i, 0), cycle.joint(i, 5), cycle.joint(i, 7), fwd);
                prop_assert!(close(h.re, hf) && close(kn.re, kf), "{} {} vs {} {}", h.re, kn.re, hf, kf);
            }
        }
    }
}

/// Every output the refinement differentiates: M, both dyads' margins and apex cosines, hip
/// and knee flexion.
fn outputs<S: Scalar>(
    n: &LegNumbers<S>,
    modes: (AssemblyMode, AssemblyMode),
    t: S,
    forward: f64,
) -> [S; 8] {
    let (j, s) = pose_in(n, modes, t);
    let (h, k) = flexion_deg(j[0], j[5], j[7], forward);
    [
        j[7].x,
        j[7].y,
        s[0].margin,
        s[1].margin,
        s[0].cos_apex,
        s[1].cos_apex,
        h,
        k,
    ]
}

#[test]
fn forward_mode_derivatives_match_central_differences() {
    type D = D14;
    let designs = [LegDesign::paper(), {
        let mut d = LegDesign::paper();
        d.offset_b_deg = 12.0;
        d.offset_g_deg = -9.0;
        d.offset_c_deg = 5.0;
        d
    }];
    for design in designs {
        let base = LegNumbers::from_design(&design);
        let modes = (design.mode_b, design.mode_g);
        let fwd = design.forward.sign();
        let fields = |n: &LegNumbers<f64>| -> [f64; 13] {
            [
                n.de, n.ab, n.af, n.be, n.ce, n.fg, n.cg, n.fm, n.dx, n.dy, n.offset_b, n.offset_c,
                n.offset_g,
            ]
        };
        let with = |v: [f64; 13]| LegNumbers {
            de: v[0],
            ab: v[1],
            af: v[2],
            be: v[3],
            ce: v[4],
            fg: v[5],
            cg: v[6],
            fm: v[7],
            dx: v[8],
            dy: v[9],
            offset_b: v[10],
            offset_c: v[11],
            offset_g: v[12],
        };
        for &theta in &[0.3, 1.9, 4.4] {
            // 13 dimensions and the crank angle as variables
            let v = fields(&base);
            let dn: LegNumbers<D> = {
                let x: Vec<D> = (0..13).map(|i| D::from_re(v[i]).derivative(i)).collect();
                LegNumbers {
                    de: x[0],
                    ab: x[1],
                    af: x[2],
                    be: x[3],
                    ce: x[4],
                    fg: x[5],
                    cg: x[6],
                    fm: x[7],
                    dx: x[8],
                    dy: x[9],
                    offset_b: x[10],
                    offset_c: x[11],
                    offset_g: x[12],
                }
            };
            let duals = outputs(&dn, modes, D::from_re(theta).derivative(13), fwd);
            for var in 0..14 {
                let step = 1e-6;
                let (plus, minus) = if var < 13 {
                    let (mut a, mut b) = (v, v);
                    a[var] += step;
                    b[var] -= step;
                    (
                        outputs(&with(a), modes, theta, fwd),
                        outputs(&with(b), modes, theta, fwd),
                    )
                } else {
                    (
                        outputs(&base, modes, theta + step, fwd),
                        outputs(&base, modes, theta - step, fwd),
                    )
                };
                for (o, d) in duals.iter().enumerate() {
                    let fd = (plus[o] - minus[o]) / (2.0 * step);
                    let ad = d.eps.unwrap_generic(nalgebra::Const::<14>, nalgebra::U1)[var];
                    assert!(
                        (fd - ad).abs() < 1e-5 * (1.0 + ad.abs()),
                        "output {o}, variable {var}, theta {theta}: AD {ad} vs FD {fd}"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// The paper's leg as data: problems/topologies/paper-second.toml.
// ---------------------------------------------------------------------------------------

fn paper_second() -> exosynth::linkage::Topology {
    let text = include_str!("../problems/topologies/paper-second.toml");
    exosynth::problem::parse_topology("paper-second.toml", text).unwrap()
}

/// A design's values in the topology's order (angles in degrees, as the file gives them).
fn values_of(d: &LegDesign) -> Vec<f64> {
    d.named_parameters().iter().map(|(_, v)| *v).collect()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 100,
        rng_seed: proptest::test_runner::RngSeed::Fixed(78),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// The file describes exactly the leg written out by hand in tests/common/leg.rs: the same
    /// steps, number for number, for any design; its mobility is 1.
    #[test]
    fn the_paper_second_file_is_the_coded_leg(d in random_leg()) {
        let t = paper_second();
        prop_assert_eq!(t.mobility(), Some(1));
        let steps = t.steps(&values_of(&d), &[d.mode_b, d.mode_g]);
        let coded = d.steps();
        prop_assert_eq!(steps.as_slice(), coded.as_slice());
    }

    /// Loop closure of the file's chain: wherever both dyads assemble, every link keeps its
    /// length (checked on the solved joints, not on the solver's own numbers).
    #[test]
    fn the_paper_second_chain_closes(d in random_leg()) {
        let t = paper_second();
        let steps = t.steps(&values_of(&d), &[d.mode_b, d.mode_g]);
        let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
        let linkage = exosynth::linkage::Linkage::from_steps(&names, &steps).unwrap();
        let grid = CrankGrid::uniform(72);
        let cycle = linkage.simulate(&grid);
        let j = |i: usize, n: &str| cycle.joint(i, t.joints.iter().position(|x| x == n).unwrap());
        for i in 0..cycle.len() {
            if cycle.margin(i) <= 0.0 {
                continue;
            }
            for (a, b, len) in [("A", "B", d.ab), ("E", "B", d.be), ("D", "E", d.de),
                                ("A", "F", d.af), ("F", "G", d.fg), ("C", "G", d.cg),
                                ("F", "M", d.fm), ("E", "C", d.ce)] {
                let got = dist(j(i, a), j(i, b));
                prop_assert!((got - len).abs() < 1e-7 * (1.0 + len), "{a}{b}: {got} vs {len}");
            }
        }
    }
}

/// problems/topologies/four-bar-leg.toml: mobility 1, and its femur (the rocker A-F) obeys
/// Freudenstein's equation for the four-bar D-E-F-A (frame D-A); the ankle keeps its place on
/// the coupler.
#[test]
fn the_four_bar_leg_file_obeys_freudenstein() {
    let text = include_str!("../problems/topologies/four-bar-leg.toml");
    let t = exosynth::problem::parse_topology("four-bar-leg.toml", text).unwrap();
    assert_eq!(t.mobility(), Some(1));
    assert_eq!(
        t.dimension_names(),
        ["DE", "AF", "FE", "FM", "D.x", "D.y", "offset_M_deg"]
    );
    // crank 60, femur 420, coupler 400, frame |DA| = 300 (D straight ahead of the hip): a
    // Grashof crank-rocker (60 + 420 <= 400 + 300)
    let (crank, femur, coupler, frame) = (60.0, 420.0, 400.0, 300.0);
    let values = [
        crank,
        femur,
        coupler,
        380.0,
        frame,
        0.0,
        0.3f64.to_degrees(),
    ]; // angles in degrees
    let steps = t.steps(&values, &[AssemblyMode::Minus]);
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    let linkage = exosynth::linkage::Linkage::from_steps(&names, &steps).unwrap();
    let grid = CrankGrid::uniform(360);
    let cycle = linkage.simulate(&grid);
    assert!(
        (0..cycle.len()).all(|i| cycle.margin(i) > 0.0),
        "assembles all turn"
    );
    // Freudenstein's standard form has the input pivot at the origin and the output pivot at
    // (d, 0); mirroring x about x = d/2 maps D to the origin and A to (d, 0), so both angles are
    // measured with x mirrored.
    let (a, b, c, d) = (crank, coupler, femur, frame);
    let (k1, k2, k3) = (
        d / a,
        d / c,
        (a * a - b * b + c * c + d * d) / (2.0 * a * c),
    );
    for i in 0..cycle.len() {
        let (e, f, m) = (cycle.joint(i, 2), cycle.joint(i, 3), cycle.joint(i, 4));
        let t2 = (e.y).atan2(-(e.x - d));
        let t4 = (f.y).atan2(-f.x);
        let residual = k1 * t4.cos() - k2 * t2.cos() + k3 - (t2 - t4).cos();
        assert!(
            residual.abs() < 1e-9,
            "Freudenstein residual {residual} at {i}"
        );
        assert!((dist(f, m) - 380.0).abs() < 1e-9);
        let turn = ((m - f).y.atan2((m - f).x) - (e - f).y.atan2((e - f).x)).rem_euclid(TAU);
        assert!((turn - 0.3).abs() < 1e-9, "{turn}");
    }
}

/// The paper-second file's example is the paper's design as the code has it.
#[test]
fn the_paper_second_example_is_the_papers_design() {
    let t = paper_second();
    let ex = t.example.as_ref().unwrap();
    let d = LegDesign::paper();
    assert_eq!(ex.values, values_of(&d));
    assert_eq!(ex.modes, [d.mode_b, d.mode_g]);
}

/// problems/topologies/paper-first.toml, the pantograph reading: with its example, the chain
/// assembles over the whole turn and the ankle is exactly the Chebyshev coupler point scaled
/// about the hip by 1/k (the pantograph's closed form), with F-Q-P-R a parallelogram.
#[test]
fn the_paper_first_pantograph_scales_the_chebyshev_path_onto_the_ankle() {
    let text = include_str!("../problems/topologies/paper-first.toml");
    let t = exosynth::problem::parse_topology("paper-first.toml", text).unwrap();
    assert_eq!(t.mobility(), Some(1));
    let ex = t.example.as_ref().unwrap();
    let k = ex.values[t.dimension_names().iter().position(|n| *n == "k").unwrap()];
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    let linkage =
        exosynth::linkage::Linkage::from_steps(&names, &t.steps(&ex.values, &ex.modes)).unwrap();
    let cycle = linkage.simulate(&CrankGrid::uniform(360));
    let at = |n: &str| names.iter().position(|x| *x == n).unwrap();
    let (a, p, q, f, r, m) = (at("A"), at("P"), at("Q"), at("F"), at("R"), at("M"));
    for i in 0..cycle.len() {
        assert!(cycle.margin(i) > 0.0, "assembles at {i}");
        let pp = cycle.joint(i, p);
        let mm = cycle.joint(i, m);
        assert_eq!(cycle.joint(i, a), Point2::origin());
        assert!(
            (mm - Point2::from(pp.coords / k)).norm() < 1e-9,
            "M = P/k at {i}"
        );
        // F-Q-P-R is a parallelogram: F + P = Q + R
        let (fq, pr) = (
            cycle.joint(i, q) - cycle.joint(i, f),
            cycle.joint(i, r) - pp,
        );
        assert!((fq + pr).norm() < 1e-9, "parallelogram at {i}");
    }
}

/// problems/topologies/stephenson-leg.toml: six links, seven joints, mobility 1; its two
/// ternary links share no joint (Stephenson, not Watt); with its example the chain assembles
/// over the whole turn and every link keeps its length.
#[test]
fn the_stephenson_leg_file_is_a_stephenson_six_bar() {
    let text = include_str!("../problems/topologies/stephenson-leg.toml");
    let t = exosynth::problem::parse_topology("stephenson-leg.toml", text).unwrap();
    assert_eq!(t.mobility(), Some(1));
    let ex = t.example.as_ref().unwrap();
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    let linkage =
        exosynth::linkage::Linkage::from_steps(&names, &t.steps(&ex.values, &ex.modes)).unwrap();
    let at = |n: &str| names.iter().position(|x| *x == n).unwrap();
    // links by their joints (points on a link, here M, are not joints)
    let joints_of = |l: &Vec<usize>| l.iter().filter(|&&j| j != at("M")).count();
    let links = linkage.links();
    assert_eq!(links.len(), 6, "{links:?}");
    let ternary: Vec<&Vec<usize>> = links.iter().filter(|l| joints_of(l) == 3).collect();
    assert_eq!(ternary.len(), 2, "{links:?}");
    assert!(
        !ternary[0].iter().any(|j| ternary[1].contains(j)),
        "the ternary links share no joint: {ternary:?}"
    );
    let cycle = linkage.simulate(&CrankGrid::uniform(360));
    let value = |n: &str| ex.values[t.dimension_names().iter().position(|x| *x == n).unwrap()];
    for i in 0..cycle.len() {
        assert!(cycle.margin(i) > 0.0, "assembles at {i}");
        let j = |n: &str| cycle.joint(i, at(n));
        for (a, b, len) in [
            ("D", "E", "DE"),
            ("E", "B", "EB"),
            ("H", "B", "HB"),
            ("E", "C", "EC"),
            ("A", "F", "AF"),
            ("C", "F", "CF"),
            ("F", "M", "FM"),
        ] {
            assert!(
                (dist(j(a), j(b)) - value(len)).abs() < 1e-9,
                "{a}{b} at {i}"
            );
        }
    }
}
