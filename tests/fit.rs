//! Gait targets and fit metrics, checked against hand calculations, closed forms and
//! synthetic data whose answer is known.

mod common;
use common::Rng;

use exosynth::fit::{best_phase, evaluate, rms_difference, shape_distance};
use exosynth::gait::recording::{Recording, average};
use exosynth::gait::{GaitTable, Patient, PeriodicSpline, Target, ThighReference, ankle_position};
#[path = "common/leg.rs"]
mod leg;
use exosynth::numeric::minimise_on;
use leg::Leg as LegDesign;
use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;

fn normative() -> GaitTable {
    GaitTable::from_path("problems/gait/normative.csv").unwrap()
}

fn target_1750() -> Target {
    Target::new(
        Patient::from_height("p", 1750.0).unwrap(),
        &normative(),
        ThighReference::Pelvis,
    )
    .unwrap()
}

/// The dense path of a "mechanism" given as a function of crank angle.
fn dense_of(f: &impl Fn(f64) -> Point2<f64>) -> Vec<Point2<f64>> {
    (0..360).map(|j| f(TAU * j as f64 / 360.0)).collect()
}

fn angle_of(d: &Vector2<f64>) -> f64 {
    d.y.atan2(d.x)
}

#[test]
fn a_mechanism_that_traces_the_target_has_zero_error_whatever_its_timing() {
    let t = target_1750();
    for &(offset_deg, direction) in &[(0.0, 1.0), (37.3, 1.0), (123.456, -1.0), (301.0, -1.0)] {
        let psi0 = f64::to_radians(offset_deg);
        // M(theta) = ankle at phase direction * (theta - psi0) / 2 pi
        let m = |theta: f64| t.ankle_at(direction * (theta - psi0) / TAU);
        let fit = best_phase(&t.phase, &t.ankle, &dense_of(&m), 72, |dirs, out| {
            out.clear();
            out.extend(dirs.iter().map(|d| m(angle_of(d))));
        });
        assert!(fit.rms_mm < 1e-6, "offset {offset_deg}: rms {}", fit.rms_mm);
        assert!(fit.max_mm < 1e-6);
        assert_eq!(f64::from(fit.direction), direction);
        let got = fit.offset_rad.to_degrees();
        assert!(
            (got - offset_deg).abs() < 1e-4,
            "offset {offset_deg} found {got}"
        );
    }
}

#[test]
fn a_translated_circle_is_off_by_exactly_the_translation() {
    // Target: 24 samples on a circle of radius 100. Mechanism: the same circle moved by
    // (3, 4). Over uniform samples sum_k u(p_k + d) = 0, so the cost is
    // n (2 R^2 (1 - cos 2 pi d) + 25), smallest at d = 0: RMS and max are both 5 mm.
    let phases: Vec<f64> = (0..24).map(|k| k as f64 / 24.0).collect();
    let circle = |p: f64| Point2::new(100.0 * (TAU * p).cos(), 100.0 * (TAU * p).sin());
    let target: Vec<Point2<f64>> = phases.iter().map(|&p| circle(p)).collect();
    let m = |theta: f64| circle(theta / TAU) + Vector2::new(3.0, 4.0);
    let fit = best_phase(&phases, &target, &dense_of(&m), 72, |dirs, out| {
        out.clear();
        out.extend(dirs.iter().map(|d| m(angle_of(d))));
    });
    assert!((fit.rms_mm - 5.0).abs() < 1e-9, "{}", fit.rms_mm);
    assert!((fit.max_mm - 5.0).abs() < 1e-9);
    assert!(fit.offset_rad.min(TAU - fit.offset_rad) < 1e-6);
}

#[test]
fn shifting_the_targets_phase_leaves_the_best_error_unchanged() {
    let table = normative();
    let p = Patient::new("p", None, Some(450.0), Some(440.0)).unwrap();
    let base = Target::new(p, &table, ThighReference::Pelvis).unwrap();
    let design = LegDesign::paper();
    let m0 = evaluate(&design.mechanism(), &base).unwrap().metrics;
    for shift in [7usize, 23, 41] {
        // The same cycle starting `shift` samples later.
        let n = table.len();
        let rot = |v: &[f64]| -> Vec<f64> { (0..n).map(|k| v[(k + shift) % n]).collect() };
        let shifted = GaitTable {
            hip_deg: rot(&table.hip_deg),
            knee_deg: rot(&table.knee_deg),
            ..table.clone()
        };
        let t = Target::new(p, &shifted, ThighReference::Pelvis).unwrap();
        let m = evaluate(&design.mechanism(), &t).unwrap().metrics;
        assert!(
            (m.path_rms_mm - m0.path_rms_mm).abs() < 1e-7,
            "{} vs {}",
            m.path_rms_mm,
            m0.path_rms_mm
        );
        assert!((m.shape_mm - m0.shape_mm).abs() < 1e-9);
        assert_eq!(m.direction, m0.direction);
        // and the offset moves by the shift, in the crank's direction
        let moved = (m.phase_offset_deg
            - m0.phase_offset_deg
            - f64::from(m.direction) * 360.0 * shift as f64 / n as f64)
            .rem_euclid(360.0);
        assert!(moved.min(360.0 - moved) < 1e-4, "offset moved by {moved}");
    }
}

#[test]
fn resampling_round_trips() {
    let table = normative();
    let (hip, knee) = table.splines();
    // through the samples exactly
    for k in 0..table.len() {
        assert!((hip.eval(table.phase[k]) - table.hip_deg[k]).abs() < 1e-12);
        assert!((knee.eval(table.phase[k]) - table.knee_deg[k]).abs() < 1e-12);
    }
    // to a fine grid that does not contain the samples, and back
    let fine: Vec<f64> = (0..997).map(|i| (i as f64 + 0.37) / 997.0).collect();
    let fine_hip = PeriodicSpline::new(&fine, &hip.resample(&fine)).unwrap();
    let back = fine_hip.resample(&table.phase);
    let err = rms_difference(&back, &table.hip_deg);
    assert!(err < 1e-4, "round trip error {err} deg");
    // and the table itself round-trips through its CSV form
    let again = GaitTable::parse("again.csv", &table.to_csv(&[])).unwrap();
    assert_eq!(again.hip_deg, table.hip_deg);
    assert_eq!(again.knee_spread_deg, table.knee_spread_deg);
    assert!(
        again
            .phase
            .iter()
            .zip(&table.phase)
            .all(|(a, b)| (a - b).abs() < 1e-15)
    );
}

#[test]
fn a_table_in_fractions_with_a_repeated_last_row_reads_the_same() {
    let t = GaitTable::parse(
        "f.csv",
        "phase_frac,hip_deg,knee_deg\n0,30,0\n0.25,10,10\n0.5,-10,5\n0.75,20,60\n1.0,30,0\n",
    )
    .unwrap();
    assert_eq!(t.phase, vec![0.0, 0.25, 0.5, 0.75]);
    let pct = GaitTable::parse(
        "p.csv",
        "phase,HIP,Knee\n0,30,0\n25,10,10\n50,-10,5\n75,20,60\n",
    )
    .unwrap();
    assert_eq!(pct.phase, t.phase);
    assert_eq!(pct.hip_deg, t.hip_deg);
}

#[test]
fn target_ankle_path_matches_hand_computed_poses() {
    let t = target_1750();
    let (thigh, shank) = (0.245 * 1750.0, 0.246 * 1750.0);
    // 0 %: hip 33.546, knee 0.384 (table row 1)
    let (h, k) = (33.546f64.to_radians(), (33.546f64 - 0.384).to_radians());
    let want = Point2::new(
        thigh * h.sin() + shank * k.sin(),
        -thigh * h.cos() - shank * k.cos(),
    );
    assert!((t.ankle[0] - want).norm() < 1e-9);
    // straight leg, hand check: ankle directly below at thigh + shank
    assert!((ankle_position(428.75, 430.5, 0.0, 0.0) - Point2::new(0.0, -859.25)).norm() < 1e-12);
    // docs/design.md §3: about 760 mm forward-back and 150 mm up-down for 1750 mm
    let xs: Vec<f64> = t.ankle.iter().map(|p| p.x).collect();
    let ys: Vec<f64> = t.ankle.iter().map(|p| p.y).collect();
    let span = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    assert!((span(&xs) - 760.0).abs() < 15.0, "{}", span(&xs));
    assert!((span(&ys) - 150.0).abs() < 15.0, "{}", span(&ys));
}

#[test]
fn thigh_angles_relative_to_the_vertical_subtract_pelvic_tilt() {
    let table = normative();
    let p = Patient::from_height("p", 1750.0).unwrap();
    let pelvis = Target::new(p, &table, ThighReference::Pelvis).unwrap();
    let vertical = Target::new(p, &table, ThighReference::Vertical).unwrap();
    // row 1: hip 33.546, tilt 10.891
    assert!((vertical.hip_deg[0] - (33.546 - 10.891)).abs() < 1e-12);
    assert_eq!(vertical.knee_deg, pelvis.knee_deg);
}

#[test]
fn metrics_of_the_paper_design_against_closed_forms_and_dense_sampling() {
    let table = normative();
    let p = Patient::new("p", None, Some(450.0), Some(440.0)).unwrap();
    let t = Target::new(p, &table, ThighReference::Pelvis).unwrap();
    let design = LegDesign::paper();
    let fit = evaluate(&design.mechanism(), &t).unwrap();
    let m = fit.metrics;
    // The smallest margin is the first dyad's, in closed form AB + BE - (|AD| + DE).
    let closed = 100.0 + 180.0 - (71f64.hypot(252.0) + 12.5);
    assert!(
        (m.assembly_margin_mm - closed).abs() < 1e-9,
        "{} vs {closed}",
        m.assembly_margin_mm
    );
    // Flexion extremes and transmission agree with 200,000 samples of the turn.
    let linkage = design.linkage().unwrap();
    let grid = exosynth::linkage::CrankGrid::uniform(200_000);
    let cycle = linkage.simulate(&grid);
    let at = design.mechanism().topology.aligned().unwrap();
    let (hip_curve, knee_curve) =
        exosynth::linkage::human::flexion_curves(&cycle, at, design.forward);
    let (lo, hi) = exosynth::linkage::human::extent(&hip_curve);
    assert!((m.hip_flexion_min_deg - lo).abs() < 1e-7 && (m.hip_flexion_max_deg - hi).abs() < 1e-7);
    let (lo, hi) = exosynth::linkage::human::extent(&knee_curve);
    assert!(
        (m.knee_flexion_min_deg - lo).abs() < 1e-7 && (m.knee_flexion_max_deg - hi).abs() < 1e-7
    );
    let min_tr = (0..cycle.len())
        .flat_map(|i| cycle.dyads(i).iter().map(|d| d.transmission_deg()))
        .fold(f64::INFINITY, f64::min);
    assert!((m.min_transmission_deg - min_tr).abs() < 1e-6);
    // The errors are plain differences of the curves behind them.
    assert!((m.hip_rms_deg - rms_difference(&fit.hip_deg, &t.hip_deg)).abs() < 1e-12);
    let d: Vec<f64> = fit
        .ankle
        .iter()
        .zip(&t.ankle)
        .map(|(a, b)| (a - b).norm())
        .collect();
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    assert!((m.path_rms_mm - rms).abs() < 1e-9);
    assert!((m.hip_rom_error_deg - (m.hip_rom_deg - t.hip_rom_deg())).abs() < 1e-12);
    // The continuous offset is no worse than every one of 3600 offsets tried by brute force.
    let units = exosynth::fit::phase_units(&t.phase);
    let mut dirs = Vec::new();
    let mut best = f64::INFINITY;
    for direction in [1i8, -1] {
        for k in 0..3600 {
            exosynth::fit::crank_dirs(&units, TAU * k as f64 / 3600.0, direction, &mut dirs);
            let mut s = 0.0;
            for (dir, a) in dirs.iter().zip(&t.ankle) {
                let c = linkage.simulate(&exosynth::linkage::CrankGrid::from_angles(vec![
                    dir.y.atan2(dir.x),
                ]));
                let mpt = design.forward.to_human(c.joint(0, 7));
                s += (mpt - a).norm_squared();
            }
            best = best.min((s / t.len() as f64).sqrt());
        }
    }
    assert!(
        m.path_rms_mm <= best + 1e-9,
        "{} vs brute force {best}",
        m.path_rms_mm
    );
    assert!(
        m.path_rms_mm > best - 0.05,
        "{} vs brute force {best}",
        m.path_rms_mm
    );
}

#[test]
fn shape_of_concentric_circles_is_their_gap() {
    let circle = |r: f64, n: usize| -> Vec<Point2<f64>> {
        (0..n)
            .map(|i| {
                Point2::new(
                    r * (TAU * i as f64 / n as f64).cos(),
                    r * (TAU * i as f64 / n as f64).sin(),
                )
            })
            .collect()
    };
    // Each vertex of one lies 10 mm from the other circle; the other's polygon cuts chords at
    // most r (1 - cos(pi / n)) inside it (0.0042 mm for r = 110, n = 360).
    let s = shape_distance(&circle(100.0, 360), &circle(110.0, 360));
    assert!((s - 10.0).abs() < 0.005, "{s}");
}

/// A small deterministic generator (SplitMix64), so the synthetic recording is the same on
/// every machine.

#[test]
fn a_noisy_recording_averages_back_to_its_generating_cycle() {
    // 12 strides of the normative cycle, stride times 1.1 s +- 10 %, 1 deg noise at 100 Hz,
    // a few missing cells and a NaN.
    let (hip, knee) = normative().splines();
    let mut rng = Rng(7);
    let durations: Vec<f64> = (0..12)
        .map(|_| 1.1 * (1.0 + 0.1 * (2.0 * rng.next() - 1.0)))
        .collect();
    let mut csv = String::from("time_s,hip_deg,knee_deg\n");
    let (mut t, mut start, mut stride) = (0.0, 0.0, 0);
    let mut row = 0;
    while stride < durations.len() {
        let phase = (t - start) / durations[stride];
        let h = hip.eval(phase) + rng.normal();
        let k = knee.eval(phase) + rng.normal();
        let hip_cell = if row % 173 == 50 {
            String::new()
        } else {
            format!("{h:.4}")
        };
        let knee_cell = if row % 211 == 90 {
            "NaN".to_string()
        } else {
            format!("{k:.4}")
        };
        csv += &format!("{t:.4},{hip_cell},{knee_cell}\n");
        row += 1;
        t += 0.01;
        if t - start >= durations[stride] {
            start += durations[stride];
            stride += 1;
        }
    }
    assert!(csv.contains(",,") && csv.contains("NaN"));
    let rec = Recording::parse("synthetic.csv", &csv).unwrap();
    let avg = average(&rec, 50).unwrap();
    assert!(avg.strides.len() >= 10, "{} strides", avg.strides.len());
    // The averaged cycle starts at mid-swing, not heel strike: align it to the generator by
    // the best continuous phase shift, then compare.
    let mean = &avg.table;
    let misfit = |shift: f64| -> f64 {
        let e: f64 = (0..mean.len())
            .map(|k| {
                let p = mean.phase[k] + shift;
                (hip.eval(p) - mean.hip_deg[k]).powi(2) + (knee.eval(p) - mean.knee_deg[k]).powi(2)
            })
            .sum();
        (e / (2.0 * mean.len() as f64)).sqrt()
    };
    let coarse = (0..1000)
        .map(|i| i as f64 / 1000.0)
        .min_by(|a, b| misfit(*a).total_cmp(&misfit(*b)))
        .unwrap();
    let best = minimise_on(coarse - 0.001, coarse + 0.001, 1e-9, misfit);
    assert!(
        best.value < 1.0,
        "averaged cycle is {} deg RMS from the generator",
        best.value
    );
    // and the SD band reflects the 1 deg noise
    let sd = mean.hip_spread_deg.as_ref().unwrap();
    let mean_sd = sd.iter().sum::<f64>() / sd.len() as f64;
    assert!(mean_sd > 0.7 && mean_sd < 3.0, "{mean_sd}");
    // stride times come out as generated
    let gen_mean = durations.iter().sum::<f64>() / 12.0;
    let got = avg.strides.iter().map(|s| s.duration_s).sum::<f64>() / avg.strides.len() as f64;
    assert!((got - gen_mean).abs() < 0.03, "{got} vs {gen_mean}");
}

#[test]
fn local_refinement_improves_a_rough_global_design_and_reports_its_kkt_residual() {
    use exosynth::optimise::optimise;
    use exosynth::problem::parse_problem;
    let text = std::fs::read_to_string("problems/leg-synthesis-offsets.toml").unwrap();
    let mut p = parse_problem("problems/leg-synthesis-offsets.toml", &text).unwrap();
    p.budget.evaluations = 60_000; // a rough global stage, so refinement has work to do
    p.seed_designs = None; // the shipped seed is this problem's optimum: nothing left to do
    let target = p.patient_spec().unwrap().target().unwrap();
    let out = optimise(&p, Some(&target), &Default::default()).unwrap();
    let best = out.refinements.iter().min_by_key(|r| r.key_after).unwrap();
    assert!(best.accepted > 0, "{best:?}");
    let (before, after) = (best.key_before.key(), best.key_after.key());
    assert!(after < before - 0.1, "{before} -> {after}");
    assert!(best.kkt_residual.is_finite());
    // the refined design is in the ranking (polished after): the winner is at least as good
    assert!(out.designs[0].rank().key() <= after + 1e-9);
    // and every refinement's reported key is what the full metrics say of its design
    let constraints = p.constraints();
    for r in &out.refinements {
        let m = evaluate(&r.design, &target).unwrap().metrics;
        let v = constraints.violation(&m.constraint_values());
        // the rank's rule, written out independently: path RMS when feasible, else the miss
        assert_eq!(r.key_after.feasible(), v <= 0.0);
        if v <= 0.0 {
            assert!((m.path_rms_mm - r.key_after.objective).abs() < 1e-9);
        } else {
            assert!((v - r.key_after.violation).abs() < 1e-9);
        }
    }
}

#[test]
fn a_family_of_one_patient_equals_the_single_patient_optimiser() {
    use exosynth::optimise::{FamilyStages, optimise_family, optimise_family_with};
    use exosynth::optimise::{Stages, optimise_with};
    use exosynth::problem::{parse_family, parse_problem};
    let dir = tempfile::tempdir().unwrap();
    for f in [
        "leg-synthesis.toml",
        "gait/normative.csv",
        "seeds/leg-designs.csv",
    ] {
        std::fs::create_dir_all(dir.path().join("gait")).unwrap();
        std::fs::create_dir_all(dir.path().join("seeds")).unwrap();
        std::fs::copy(format!("problems/{f}"), dir.path().join(f)).unwrap();
    }
    let file = dir.path().join("one.toml");
    let text = "problem = \"leg-synthesis.toml\"\naggregate = \"mean\"\nevaluations = 40000\n[patients]\nheights_mm = { from = 1750.0, to = 1750.0, step = 50.0 }\n";
    std::fs::write(&file, text).unwrap();
    let family = parse_family(&file, text).unwrap();
    // Without the device refinement (the single-patient optimiser's refinement is another
    // algorithm), the family search is the optimiser's global stage and ranking bit for bit.
    let fam =
        optimise_family_with(&family, &Default::default(), FamilyStages { refine: false }).unwrap();
    let refined = optimise_family(&family, &Default::default()).unwrap();
    assert!(refined.key <= fam.key);
    let ptext = std::fs::read_to_string(dir.path().join("leg-synthesis.toml")).unwrap();
    let mut p = parse_problem(dir.path().join("leg-synthesis.toml"), &ptext).unwrap();
    p.budget.evaluations = 40000;
    let target = p.patient_spec().unwrap().target().unwrap();
    let single = optimise_with(
        &p,
        Some(&target),
        &Default::default(),
        Stages { refine: false },
    )
    .unwrap();
    assert_eq!(fam.settings.len(), 1);
    assert_eq!(fam.settings[0].mechanism, single.designs[0].mechanism);
    assert_eq!(
        fam.settings[0].metrics.path_rms_mm.to_bits(),
        single.designs[0].objective().to_bits()
    );
    assert_eq!(fam.evaluations, single.evaluations);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(5),
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]
    #[test]
    fn worst_case_is_never_below_the_mean_or_a_percentile(v in proptest::collection::vec(0.0..500.0f64, 1..30), p in 1.0..100.0f64) {
        use exosynth::optimise::Aggregate;
        let worst = Aggregate::Worst.of(&v);
        proptest::prop_assert!(worst >= Aggregate::Mean.of(&v) - 1e-9);
        proptest::prop_assert!(worst >= Aggregate::Percentile(p).of(&v));
        proptest::prop_assert!(v.contains(&Aggregate::Percentile(p).of(&v)));
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(6),
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]
    /// Whole-number weights are repetitions: the weighted mean and percentile equal the plain
    /// ones of the list with each value repeated as often as its weight says.
    #[test]
    fn weights_act_as_repetitions(
        vw in proptest::collection::vec((0.0..500.0f64, 1u32..6), 1..20),
        p in 1.0..100.0f64,
    ) {
        use exosynth::optimise::Aggregate;
        let v: Vec<f64> = vw.iter().map(|x| x.0).collect();
        let w: Vec<f64> = vw.iter().map(|x| f64::from(x.1)).collect();
        let repeated: Vec<f64> = vw
            .iter()
            .flat_map(|&(x, k)| std::iter::repeat_n(x, k as usize))
            .collect();
        let mean = Aggregate::Mean.of_weighted(&v, &w);
        proptest::prop_assert!((mean - Aggregate::Mean.of(&repeated)).abs() < 1e-9);
        proptest::prop_assert_eq!(
            Aggregate::Percentile(p).of_weighted(&v, &w),
            Aggregate::Percentile(p).of(&repeated)
        );
        let worst = Aggregate::Worst.of_weighted(&v, &w);
        proptest::prop_assert!(worst >= mean - 1e-9);
        proptest::prop_assert!(worst >= Aggregate::Percentile(p).of_weighted(&v, &w));
    }

    /// The weighted percentile r splits the weight: less than the goal lies below r, at least
    /// the goal at or below it.
    #[test]
    fn a_weighted_percentile_splits_the_weight(
        vw in proptest::collection::vec((0.0..500.0f64, 0.01..10.0f64), 1..20),
        p in 1.0..100.0f64,
    ) {
        use exosynth::optimise::Aggregate;
        let v: Vec<f64> = vw.iter().map(|x| x.0).collect();
        let w: Vec<f64> = vw.iter().map(|x| x.1).collect();
        let r = Aggregate::Percentile(p).of_weighted(&v, &w);
        let goal = p / 100.0 * w.iter().sum::<f64>();
        let below: f64 = vw.iter().filter(|x| x.0 < r).map(|x| x.1).sum();
        let through: f64 = vw.iter().filter(|x| x.0 <= r).map(|x| x.1).sum();
        proptest::prop_assert!(v.contains(&r));
        proptest::prop_assert!(below < goal + 1e-9 && through >= goal - 1e-9);
    }
}

#[test]
fn more_freedom_never_gives_a_worse_family() {
    // Adjustments against none (same problem), and free angle offsets against fixed ones
    // (same adjustments): each larger design space must end at or below the smaller one.
    use exosynth::{optimise::optimise_family, problem::parse_family};
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("gait")).unwrap();
    std::fs::create_dir_all(dir.path().join("seeds")).unwrap();
    for f in [
        "leg-synthesis.toml",
        "leg-synthesis-offsets.toml",
        "gait/normative.csv",
        "seeds/leg-designs.csv",
    ] {
        std::fs::copy(format!("problems/{f}"), dir.path().join(f)).unwrap();
    }
    let family = |problem: &str, adjustments: bool| {
        let mut text = format!(
            "problem = \"{problem}\"\naggregate = \"worst\"\nevaluations = 60000\n[patients]\nheights_mm = {{ from = 1600.0, to = 1800.0, step = 100.0 }}\n"
        );
        if adjustments {
            text += "[adjustments]\nAB = { travel_mm = 40.0 }\nFG = { travel_mm = 40.0 }\nD = { slot_deg = 90.0, travel_mm = 40.0 }\n";
        }
        let file = dir.path().join("f.toml");
        std::fs::write(&file, &text).unwrap();
        let f = parse_family(&file, &text).unwrap();
        optimise_family(&f, &Default::default()).unwrap()
    };
    let none = family("leg-synthesis.toml", false);
    let adjustable = family("leg-synthesis.toml", true);
    let offsets = family("leg-synthesis-offsets.toml", true);
    assert!(
        none.key.feasible(),
        "the smallest space finds a feasible device"
    );
    assert!(
        adjustable.key <= none.key,
        "{:?} > {:?}",
        adjustable.key,
        none.key
    );
    assert!(
        offsets.key <= adjustable.key,
        "{:?} > {:?}",
        offsets.key,
        adjustable.key
    );
    // The key is what the patients' own metrics say.
    let worst = offsets.worst_mm(); // the largest of the patients' own path RMS
    assert_eq!(worst.to_bits(), offsets.key.objective.to_bits());
}

#[test]
fn the_device_refinement_improves_a_rough_family_device() {
    // A small global stage leaves the worst case well above its local optimum; the conic
    // refinement of all patients at once must bring it down, and what it reports is what the
    // patients' own metrics say.
    use exosynth::{
        optimise::{FamilyStages, optimise_family_with},
        problem::parse_family,
    };
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("gait")).unwrap();
    std::fs::copy(
        "problems/gait/normative.csv",
        dir.path().join("gait/normative.csv"),
    )
    .unwrap();
    // No seed designs: the rough device must come from the search alone.
    let problem = std::fs::read_to_string("problems/leg-synthesis.toml")
        .unwrap()
        .replace("seed_designs = \"seeds/leg-designs.csv\"\n", "");
    std::fs::write(dir.path().join("leg-synthesis.toml"), problem).unwrap();
    let text = "problem = \"leg-synthesis.toml\"\naggregate = \"worst\"\nevaluations = 30000\n[patients]\nheights_mm = { from = 1600.0, to = 1800.0, step = 100.0 }\n";
    let file = dir.path().join("f.toml");
    std::fs::write(&file, text).unwrap();
    let family = parse_family(&file, text).unwrap();
    let rough =
        optimise_family_with(&family, &Default::default(), FamilyStages { refine: false }).unwrap();
    let refined =
        optimise_family_with(&family, &Default::default(), FamilyStages { refine: true }).unwrap();
    assert!(
        rough.key.feasible(),
        "the rough device is feasible: {:?}",
        rough.key
    );
    assert!(
        refined.key.objective < rough.key.objective - 0.5,
        "{:?} -> {:?}",
        rough.key,
        refined.key
    );
    let worst = refined.worst_mm(); // the largest of the patients' own path RMS
    assert_eq!(worst.to_bits(), refined.key.objective.to_bits());
    assert!(refined.settings.iter().all(|s| s.violation <= 0.0));
}

/// The quick score finds the flexion extremes by a pseudo-angle and takes atan2 only at them:
/// on random legs (feasible or not, folded knees included) it must equal, bit for bit, the
/// same score with atan2 at every sample, written here as the reference.
#[test]
fn the_quick_score_equals_atan2_at_every_sample() {
    use exosynth::fit::{ConstraintValues, Constraints, QuickFit, crank_dirs, phase_units};
    use exosynth::linkage::human::{hip_flexion_deg, knee_flexion_deg};
    use exosynth::linkage::{DyadSolution, MAX_JOINTS};
    use leg::joints;
    let target = target_1750();
    let constraints = Constraints::default();
    let quick = QuickFit::new(&target, constraints);
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut folded = 0;
    for case in 0..20_000 {
        let mut d = LegDesign::paper();
        d.de = 5.0 + 145.0 * rnd();
        d.ab = 30.0 + 270.0 * rnd();
        d.be = 50.0 + 450.0 * rnd();
        d.ce = 300.0 * rnd();
        d.fg = 50.0 + 350.0 * rnd();
        d.cg = 50.0 + 450.0 * rnd();
        d.d = Point2::new(-300.0 + 600.0 * rnd(), -400.0 + 500.0 * rnd());
        // half with the offsets at zero: locked dyads there fold the knee onto +-180 deg
        if case % 2 == 1 {
            d.offset_b_deg = -60.0 + 120.0 * rnd();
            d.offset_g_deg = -60.0 + 120.0 * rnd();
        }
        let linkage = d.linkage().unwrap();
        let (offset, direction) = (TAU * rnd(), if rnd() < 0.5 { 1i8 } else { -1 });
        let at = d.mechanism().topology.aligned().unwrap();
        let got = quick.score_aligned(&linkage, at, d.forward, offset, direction);
        folded += usize::from(got.violation > 100.0);
        // the reference: atan2 at every sample
        let mut dirs = Vec::new();
        crank_dirs(&phase_units(&target.phase), offset, direction, &mut dirs);
        let (mut j, mut s) = (
            [Point2::origin(); MAX_JOINTS],
            [DyadSolution::UNSOLVED; MAX_JOINTS],
        );
        let (mut sum2, mut margin, mut max_cos) = (0.0, f64::INFINITY, 0.0f64);
        let (mut hip, mut knee) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        for (dir, a) in dirs.iter().zip(&target.ankle) {
            linkage.pose(*dir, &mut j, &mut s);
            sum2 += (d.forward.to_human(j[joints::M]) - a).norm_squared();
            let h = hip_flexion_deg(j[joints::A], j[joints::F], d.forward);
            let k = knee_flexion_deg(j[joints::A], j[joints::F], j[joints::M], d.forward);
            hip = (hip.0.min(h), hip.1.max(h));
            knee = (knee.0.min(k), knee.1.max(k));
            for x in &s[..2] {
                margin = margin.min(x.margin);
                max_cos = max_cos.max(x.cos_apex.abs());
            }
        }
        let values = ConstraintValues {
            hip_rom_error_deg: (hip.1 - hip.0) - target.hip_rom_deg(),
            knee_rom_error_deg: (knee.1 - knee.0) - target.knee_rom_deg(),
            min_transmission_deg: max_cos.min(1.0).acos().to_degrees(),
            assembly_margin_mm: margin,
            hip_flexion_deg: hip,
            knee_flexion_deg: knee,
        };
        let rms = (sum2 / dirs.len() as f64).sqrt();
        assert_eq!(
            got.path_rms_mm,
            if rms.is_finite() { rms } else { 1e6 },
            "case {case}"
        );
        assert_eq!(
            got.violation,
            constraints.violation(&values),
            "case {case}: {d:?}"
        );
    }
    // the sample reaches the hard cases: legs far outside the wearable bands
    assert!(folded > 100, "{folded}");
}

/// The device refinement is block-sparse per patient and linearises in passes of its dual
/// width, so no variable count caps it: a 9-patient family of the 11-dimension Stephenson leg
/// (11 shared values and 9 phase offsets, more than one pass) is refined, and gains.
#[test]
fn a_nine_patient_family_of_an_eleven_dimension_topology_is_refined() {
    use exosynth::{
        optimise::{FamilyStages, optimise_family_with},
        problem::parse_family,
    };
    let text = "problem = \"stephenson-leg-synthesis.toml\"\naggregate = \"worst\"\nevaluations = 20000\n[patients]\nheights_mm = { from = 1700.0, to = 1800.0, step = 12.5 }\n";
    let file = std::path::Path::new("problems/f-nine.toml");
    let mut family = parse_family(file, text).unwrap();
    assert_eq!(family.patients.len(), 9);
    // a short Nelder-Mead polish (400 by default): most of the run's time at this budget, and
    // the claim is the SQP's
    family.problem.settings.polish_iterations = 50;
    let free = family.problem.dimensions.iter();
    let free = free.filter(|d| matches!(d, exosynth::problem::Dimension::Free { .. }));
    assert_eq!(free.count(), 11);
    let rough =
        optimise_family_with(&family, &Default::default(), FamilyStages { refine: false }).unwrap();
    let refined =
        optimise_family_with(&family, &Default::default(), FamilyStages { refine: true }).unwrap();
    assert!(
        refined.key < rough.key,
        "{:?} -> {:?}",
        rough.key,
        refined.key
    );
    // the key is what the patients' own metrics say: the worst path RMS when all are served,
    // else the patients' total shortfall
    let shortfall: f64 = refined.settings.iter().map(|s| s.violation).sum();
    assert_eq!(shortfall.to_bits(), refined.key.violation.to_bits());
    if refined.key.feasible() {
        let worst = refined.worst_mm(); // the largest of the patients' own path RMS
        assert_eq!(worst.to_bits(), refined.key.objective.to_bits());
    }
}
