//! The crank schedule checked against what does not share its code: the crank angles written
//! out from the series by hand, the power balance of a one-degree-of-freedom chain, and a
//! dense sampling of the speed ratio.

use exosynth::dynamics::{DynamicsSpec, bodies, crank_torque};
use exosynth::gait::{CrankSchedule, CrankScheduleSpec, ScheduleDrive, Target};
use exosynth::linkage::CrankGrid;
use exosynth::problem::{Design, DesignGoal, parse_design};
use std::f64::consts::TAU;

fn design(path: &str) -> (Design, Target) {
    let d = parse_design(path, &std::fs::read_to_string(path).unwrap()).unwrap();
    let target = match &d.goal {
        DesignGoal::Patient(p) => p.target().unwrap(),
        _ => panic!("{path} has no patient"),
    };
    (d, target)
}

/// u(p) = p + sum a_k cos(2 pi k p) + b_k sin(2 pi k p), written out again.
fn by_hand(s: &CrankSchedule, p: f64) -> f64 {
    let mut u = p;
    for k in 0..s.cos.len() {
        let w = TAU * (k + 1) as f64 * p;
        u += s.cos[k] * w.cos() + s.sin[k] * w.sin();
    }
    u
}

#[test]
fn a_fitted_schedule_lowers_the_path_rms_the_metrics_report_and_stays_in_its_range() {
    let (mut d, target) = design("results/stephenson-leg-synthesis/design-1.toml");
    let spec = CrankScheduleSpec {
        terms: 3,
        speed_ratio: (0.7, 1.3),
        drive: ScheduleDrive::PerLeg,
    };
    let fit =
        exosynth::optimise::fit_schedule(&d.mechanism, &target, &Default::default(), spec).unwrap();
    assert_eq!(fit.schedule.terms(), 3);
    assert!(fit.after.feasible() && fit.before.feasible());
    assert!(
        fit.after.objective < fit.before.objective - 0.05,
        "{:?} -> {:?}",
        fit.before,
        fit.after
    );
    // the speed ratio by its own finite differences of u, densely
    let h = 1e-6;
    for i in 0..5000 {
        let p = i as f64 / 5000.0;
        let ratio = (by_hand(&fit.schedule, p + h) - by_hand(&fit.schedule, p - h)) / (2.0 * h);
        assert!(
            ratio > 0.7 - 2e-3 && ratio < 1.3 + 2e-3,
            "speed ratio {ratio} at {p}"
        );
    }
    // the reported path RMS, from the crank angles written out by hand
    d.mechanism.schedule = fit.schedule.clone();
    let m = exosynth::fit::evaluate(&d.mechanism, &target)
        .unwrap()
        .metrics;
    assert!((m.path_rms_mm - fit.after.objective).abs() < 1e-9);
    let linkage = d.mechanism.linkage().unwrap();
    let at = d.mechanism.topology.aligned().unwrap();
    let offset = m.phase_offset_deg.to_radians();
    let sum_sq: f64 = target
        .phase
        .iter()
        .zip(&target.ankle)
        .map(|(&p, a)| {
            let theta = offset + f64::from(m.direction) * TAU * by_hand(&fit.schedule, p);
            let j = linkage.pose_at_angle(theta).joints;
            let ankle = d.mechanism.forward.to_human(j[at.ankle]);
            (ankle - a).norm_squared()
        })
        .sum();
    let rms = (sum_sq / target.len() as f64).sqrt();
    assert!(
        (rms - m.path_rms_mm).abs() < 1e-6,
        "{rms} vs {}",
        m.path_rms_mm
    );
}

#[test]
fn no_terms_is_constant_speed_to_the_bit() {
    let (mut d, target) = design("results/stephenson-leg-synthesis/design-1.toml");
    let before = exosynth::fit::evaluate(&d.mechanism, &target)
        .unwrap()
        .metrics;
    d.mechanism.schedule = CrankSchedule::zeros(4);
    let after = exosynth::fit::evaluate(&d.mechanism, &target)
        .unwrap()
        .metrics;
    assert_eq!(before, after);
    let spec = CrankScheduleSpec::default();
    let fit =
        exosynth::optimise::fit_schedule(&d.mechanism, &target, &Default::default(), spec).unwrap();
    assert_eq!((fit.schedule.terms(), fit.before), (0, fit.after));
}

/// Power balance: without gravity or load, the crank's power on a schedule is the rate of
/// change of the chain's kinetic energy, `tau phi' = d/dt (J phi'^2 / 2)`. The torque's
/// inertia part comes from the second derivatives of the positions, `J` from the first, so
/// the two sides are computed apart.
#[test]
fn a_scheduled_crank_torque_balances_the_kinetic_energy() {
    let (d, _) = design("results/paper-second-synthesis/design-1.toml");
    let linkage = d.mechanism.linkage().unwrap();
    let at = d.mechanism.topology.aligned();
    let spec = DynamicsSpec::default();
    let curve = crank_torque(
        &linkage,
        &bodies(&linkage, at, &spec),
        &CrankGrid::uniform(7200),
        3.0,
        0.0,
        None,
    );
    let s = CrankSchedule {
        cos: vec![0.02, -0.01],
        sin: vec![0.03, 0.005],
    };
    let n = 4000;
    let on = curve.on_schedule(&s, 0.7, 1, n).unwrap();
    let dt = on.time_s[1] - on.time_s[0];
    let j_at = |phi: f64| {
        let m = curve.inertia_kg_m2.len();
        let x = phi.rem_euclid(TAU) / TAU * m as f64;
        let i = (x.floor() as usize).min(m - 1);
        let f = x - i as f64;
        curve.inertia_kg_m2[i] * (1.0 - f) + curve.inertia_kg_m2[(i + 1) % m] * f
    };
    let energy = |k: usize| 0.5 * j_at(on.crank_rad[k]) * on.crank_speed_rad_s[k].powi(2);
    let peak = on
        .torque_nm
        .iter()
        .zip(&on.crank_speed_rad_s)
        .map(|(t, w)| (t * w).abs())
        .fold(0.0, f64::max);
    assert!(peak > 0.1, "a schedule this strong needs power: {peak}");
    for k in (1..n - 1).step_by(37) {
        let power = on.torque_nm[k] * on.crank_speed_rad_s[k];
        let rate = (energy(k + 1) - energy(k - 1)) / (2.0 * dt);
        assert!(
            (power - rate).abs() < 0.01 * peak,
            "at {k}: power {power} W, dE/dt {rate} W (peak {peak})"
        );
    }
}

#[test]
fn on_a_shaft_the_other_leg_follows_the_same_schedule_half_a_cycle_later() {
    let (d, target) = design("results/paper-second-synthesis/design-1.toml");
    let spec = CrankScheduleSpec {
        terms: 2,
        ..Default::default()
    };
    let fit =
        exosynth::optimise::fit_schedule(&d.mechanism, &target, &Default::default(), spec).unwrap();
    let s = &fit.schedule;
    assert!(fit.after < fit.before && s.shaft_compatible());
    assert!(s.cos.iter().chain(&s.sin).any(|c| *c != 0.0));
    // the left crank is half a turn from the right at every instant; at its own gait phase
    // p + 1/2 its schedule must put it there
    for i in 0..200 {
        let p = i as f64 / 200.0;
        let left = by_hand(s, p) + 0.5;
        assert!((by_hand(s, p + 0.5) - left).abs() < 1e-12, "at {p}");
    }
    // one motor per leg may use the odd harmonics, and gains from them here
    let per_leg = CrankScheduleSpec {
        drive: ScheduleDrive::PerLeg,
        terms: 4,
        ..spec
    };
    let free =
        exosynth::optimise::fit_schedule(&d.mechanism, &target, &Default::default(), per_leg)
            .unwrap();
    assert!(!free.schedule.shaft_compatible());
    assert!(
        free.after < fit.after,
        "{:?} vs {:?}",
        free.after,
        fit.after
    );
}
