//! `analyse --tolerance-mm`: a design built with a workshop's errors. Checked against first-
//! order error propagation computed here from the analysis alone (finite differences of the
//! path RMS in each dimension, each error uniform so of variance T^2/3), against the design
//! itself at zero tolerance, on one and two threads, and on bad input.

use exosynth::analysis::{PatientOverrides, analyse};
use exosynth::fit::{Constraints, tolerance_study};
use exosynth::linkage::DimensionKind;
use exosynth::problem::parse_design;
use std::path::Path;
use std::process::{Command, Output};

fn exosynth(args: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run exosynth")
}

const PAPER: &str = "problems/paper-leg.toml";

fn design() -> exosynth::problem::Design {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join(PAPER)).unwrap();
    parse_design(root.join(PAPER), &text).unwrap()
}

/// The spread of the built path RMS is what first-order propagation of the errors predicts:
/// the paper's own design (not an optimum, so every derivative counts) with errors of
/// +-0.01 mm and +-0.01 deg. The prediction uses only `analyse` of perturbed designs.
#[test]
fn the_spread_matches_first_order_error_propagation() {
    let a = analyse(design(), 360, &PatientOverrides::default()).unwrap();
    let mechanism = &a.design.mechanism;
    let target = &a.patient.as_ref().unwrap().target;
    let at = mechanism.topology.aligned().unwrap();
    let (t_mm, t_deg) = (0.01, 0.01);
    // the derivative of the path RMS in each dimension, by central differences
    let rms = |values: &[f64]| -> f64 {
        let mut d = design();
        d.mechanism.values = values.to_vec();
        // the patient's modules as the analysis set them
        d.modules_set = true;
        analyse(d, 360, &PatientOverrides::default())
            .unwrap()
            .patient
            .unwrap()
            .fit
            .metrics
            .path_rms_mm
    };
    let mut variance = 0.0;
    for (i, (_, kind)) in mechanism.topology.dimensions.iter().enumerate() {
        let t = if *kind == DimensionKind::AngleDeg {
            t_deg
        } else {
            t_mm
        };
        let h = 1e-4;
        let (mut up, mut down) = (mechanism.values.clone(), mechanism.values.clone());
        up[i] += h;
        down[i] -= h;
        let g = (rms(&up) - rms(&down)) / (2.0 * h);
        variance += g * g * t * t / 3.0;
    }
    let predicted = variance.sqrt();
    let study = tolerance_study(
        mechanism,
        target,
        at,
        &Constraints::default(),
        t_mm,
        t_deg,
        2000,
        7,
    )
    .unwrap();
    assert!(study.samples.iter().all(|s| s.assembles));
    let v: Vec<f64> = study.samples.iter().map(|s| s.path_rms_mm).collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
    assert!(
        predicted > 1e-4,
        "a design whose path RMS does not move: {predicted}"
    );
    assert!(
        (sd / predicted - 1.0).abs() < 0.1,
        "sampled sd {sd} mm against predicted {predicted} mm"
    );
    // and centred on the design as drawn
    assert!((mean - study.nominal.path_rms_mm).abs() < 3.0 * sd / (v.len() as f64).sqrt() + 1e-3);
}

/// The CLI writes the same tolerance.csv on one thread and on two, says what it found, and
/// the share that meets the constraints is the rows' own.
#[test]
fn the_study_is_the_same_on_one_and_two_threads() {
    let mut csv = Vec::new();
    for threads in ["1", "2"] {
        let out = tempfile::tempdir().unwrap();
        let o = exosynth(
            &[
                "analyse",
                PAPER,
                "--out",
                out.path().to_str().unwrap(),
                "--tolerance-mm",
                "0.5",
                "--tolerance-deg",
                "0.2",
                "--tolerance-samples",
                "200",
            ],
            threads,
        );
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let printed = String::from_utf8_lossy(&o.stdout).into_owned();
        let text = std::fs::read_to_string(out.path().join("paper-leg/tolerance.csv")).unwrap();
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .collect();
        assert_eq!(rows.len(), 200);
        let feasible = rows.iter().filter(|r| r.ends_with(",true")).count();
        let want = format!(
            "{:.1} % meet the constraints",
            100.0 * feasible as f64 / 200.0
        );
        assert!(printed.contains(&want), "{want} in {printed}");
        assert!(out.path().join("paper-leg/tolerance.svg").is_file());
        csv.push(text);
    }
    assert_eq!(csv[0], csv[1]);
}

/// Bad input: exit 2 naming the flag, nothing written.
#[test]
fn bad_tolerances_are_refused() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("never");
    for (flag, value) in [("--tolerance-mm", "-1"), ("--tolerance-mm", "nan")] {
        let arg = format!("{flag}={value}");
        let o = exosynth(
            &["analyse", PAPER, "--out", dir.to_str().unwrap(), &arg],
            "2",
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(flag));
        assert!(!dir.exists());
    }
    // an angle bound without a length bound
    let o = exosynth(&["analyse", PAPER, "--tolerance-deg", "1"], "2");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tolerance-mm"));
}
