//! The walk on the ground (forward dynamics with contact) against independent results: the
//! inverse dynamics of `src/dynamics`, the energy the motor gives, a tighter tolerance, and the
//! command line's refusals.

use exosynth::dynamics::ground::{GroundSpec, Pitch, held_torque, simulate};
use exosynth::dynamics::{Drive, DynamicsSpec, bodies, crank_torque};
use exosynth::linkage::CrankGrid;
use std::process::Command;

fn paper() -> (
    exosynth::linkage::Linkage,
    exosynth::linkage::Aligned,
    Drive,
) {
    let d = exosynth::problem::paper_leg();
    let drive = Drive {
        forward: d.forward,
        omega_rad_s: 3.0,
        direction: 1,
    };
    (d.linkage().unwrap(), d.topology.aligned().unwrap(), drive)
}

#[test]
fn with_the_frame_held_off_the_ground_the_motor_torque_is_the_inverse_dynamics() {
    let (leg, at, drive) = paper();
    // no foot of its own: the inverse dynamics carries the bars and the wearer's segments
    let spec = GroundSpec {
        foot_mass_kg: Some(0.0),
        wearer: true,
        ..GroundSpec::default()
    };
    let dynamics = DynamicsSpec {
        link_kg_per_m: spec.bar_kg_per_m,
        ..DynamicsSpec::default()
    };
    for (direction, omega) in [(1, 3.0), (-1, 5.0)] {
        let drive = Drive {
            direction,
            omega_rad_s: omega,
            ..drive
        };
        let n = 360;
        let held = held_torque(&leg, at, drive, &dynamics, &spec, n).unwrap();
        let one = crank_torque(
            &leg,
            &bodies(&leg, Some(at), &dynamics),
            &CrankGrid::uniform(n),
            omega,
            dynamics.gravity_m_s2,
            None,
        );
        let shaft = one.shaft(&one).unwrap();
        let peak = shaft.summary().peak_crank_torque_nm;
        assert!(peak > 0.3, "{peak}");
        for (i, t) in held.iter().enumerate() {
            // the crank angle of sample i, in the turning direction
            let expected = f64::from(direction) * shaft.total(i);
            assert!(
                (t - expected).abs() <= 0.01 * peak,
                "sample {i}: {t} N m on the frame, {expected} N m by src/dynamics"
            );
        }
    }
}

#[test]
fn the_motor_work_is_the_motion_height_and_ground_losses_to_one_percent() {
    let (leg, at, drive) = paper();
    for pitch in [Pitch::Free, Pitch::Held] {
        let spec = GroundSpec {
            turns: 1,
            settle_turns: 0,
            pitch,
            ..GroundSpec::default()
        };
        let sim = simulate(
            &leg,
            at,
            drive,
            &DynamicsSpec::default(),
            &spec,
            &mut |_| {},
        )
        .unwrap();
        let e = sim.energy;
        // the ground took work: the balance is not trivially 0 = 0
        assert!(e.damping_j + e.friction_j > 0.1, "{e:?}");
        assert!(e.relative_residual() < 0.01, "{pitch:?}: {e:?}");
    }
}

#[test]
fn a_tenth_of_the_tolerance_moves_the_advance_by_less_than_half_a_percent() {
    let (leg, at, drive) = paper();
    let advance = |tolerance: f64| {
        let spec = GroundSpec {
            turns: 1,
            settle_turns: 1,
            pitch: Pitch::Held,
            tolerance,
            ..GroundSpec::default()
        };
        let sim = simulate(
            &leg,
            at,
            drive,
            &DynamicsSpec::default(),
            &spec,
            &mut |_| {},
        )
        .unwrap();
        assert!(sim.figures.walks, "{:?}", sim.fell);
        sim.figures.mean_advance_per_turn_mm
    };
    let (coarse, fine) = (advance(GroundSpec::default().tolerance), advance(1e-10));
    assert!(fine > 100.0, "{fine}");
    assert!(
        (coarse - fine).abs() < 0.005 * fine,
        "{coarse} mm at the default tolerance, {fine} mm at 1e-10"
    );
}

#[test]
fn with_the_pitch_free_the_paper_design_falls_in_its_first_turn_and_says_why() {
    let (leg, at, drive) = paper();
    let spec = GroundSpec::default();
    let sim = simulate(
        &leg,
        at,
        drive,
        &DynamicsSpec::default(),
        &spec,
        &mut |_| {},
    )
    .unwrap();
    let (t, why) = sim.fell.clone().unwrap();
    assert!(t < sim.turn_s, "{t}");
    assert!(why.contains("pitched"), "{why}");
    assert!(!sim.figures.walks);
    // the fall is the pitch limit, reached at the last sample
    let last = sim.samples.last().unwrap();
    assert!(last.pitch_deg.abs() > 45.0, "{}", last.pitch_deg);
}

fn exosynth(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn bad_ground_numbers_exit_2_naming_the_key_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/paper-leg.toml");
    for (text, key) in [
        ("stiffness_n_per_mm = 0.0", "ground.stiffness_n_per_mm"),
        ("stiffness_n_per_mm = -5.0", "ground.stiffness_n_per_mm"),
        ("exponent = 0.8", "ground.exponent"),
        ("damping_n_s_per_mm = -1.0", "ground.damping_n_s_per_mm"),
        ("friction = -0.1", "ground.friction"),
        ("output_step_s = 0.0", "ground.output_step_s"),
        ("turns = 0", "ground.turns"),
        ("heel_mm = 0.0\ntoe_mm = 0.0", "ground.toe_mm"),
        ("toe_mm = -10.0", "ground.toe_mm"),
        ("tolerance = 0.0", "ground.tolerance"),
        ("stifness_n_per_mm = 10.0", "stifness_n_per_mm"),
    ] {
        let g = dir.path().join("g.toml");
        std::fs::write(&g, format!("[ground]\n{text}\n")).unwrap();
        let out = dir.path().join("out");
        let o = exosynth(
            dir.path(),
            &[
                "simulate",
                paper,
                "--ground",
                g.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(key) && err.contains("g.toml"), "{text}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!out.exists(), "{text}: wrote results");
    }
    // a design that does not assemble, and a zero crank speed on the command line
    std::fs::create_dir_all(dir.path().join("gait")).unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/problems/gait/normative.csv"),
        dir.path().join("gait/normative.csv"),
    )
    .unwrap();
    let broken = dir.path().join("broken.toml");
    let text = std::fs::read_to_string(paper).unwrap();
    assert!(text.contains("CE = 120.0"));
    std::fs::write(&broken, text.replace("CE = 120.0", "CE = 2000.0")).unwrap();
    let o = exosynth(dir.path(), &["simulate", broken.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("assembl"), "{err}");
    let o = exosynth(dir.path(), &["simulate", paper, "--omega-rad-s", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--omega-rad-s"), "{err}");
}

#[test]
fn the_shipped_walk_of_the_paper_design_is_regenerated_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let o = exosynth(
        std::path::Path::new(root),
        &[
            "simulate",
            "problems/paper-leg.toml",
            "--quiet",
            "--out",
            dir.path().to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let shipped = std::path::Path::new(root).join("results/paper-leg-walk");
    let mut names: Vec<_> = std::fs::read_dir(&shipped)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert!(names.len() >= 7, "{names:?}");
    for name in names {
        let a = std::fs::read(shipped.join(&name)).unwrap();
        let b = std::fs::read(dir.path().join("paper-leg-walk").join(&name)).unwrap();
        assert!(a == b, "{name:?} differs from the shipped file");
    }
}

#[test]
fn the_shipped_ground_file_holds_every_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/ground-paper.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let spec = exosynth::problem::parse_ground(path, &text).unwrap();
    assert_eq!(spec, GroundSpec::default());
    // and it sets every key (the file documents them all)
    let json = serde_json::to_value(GroundSpec::default()).unwrap();
    for key in json.as_object().unwrap().keys() {
        assert!(
            text.contains(&format!("\n{key} = ")),
            "{key} is not in the file"
        );
    }
}

/// Copies the folders a problem in problems/ names into `dir`.
fn problems_like(dir: &std::path::Path) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    for sub in ["topologies", "seeds", "gait"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        for e in std::fs::read_dir(root.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, dir.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
}

#[test]
fn a_slip_limit_is_checked_by_walking_the_kept_designs_as_simulate_walks_them() {
    let dir = tempfile::tempdir().unwrap();
    problems_like(dir.path());
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/paper-second-synthesis.toml"
    ))
    .unwrap();
    let anchor = "hip_flexion_deg = [-30.0, 90.0]\n";
    assert!(text.contains(anchor));
    // 1 mm a step, with the pitch held: only a design that walks and barely slips meets it
    let limit = 1.0;
    let ground = "[ground]\npitch = \"held\"\nturns = 1\n";
    let problem =
        text.replace(anchor, &format!("{anchor}max_slip_mm = {limit:?}\n")) + "\n" + ground;
    std::fs::write(dir.path().join("walk.toml"), &problem).unwrap();
    std::fs::write(dir.path().join("g.toml"), ground).unwrap();
    let o = exosynth(
        dir.path(),
        &[
            "optimise",
            "walk.toml",
            "--evaluations",
            "20000",
            "--quiet",
            "--out",
            "out",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let folder = dir.path().join("out/paper-second-synthesis");
    let csv = std::fs::read_to_string(folder.join("designs.csv")).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let mut infeasible_by_the_walk = 0;
    for (k, row) in rows.iter().enumerate().take(3) {
        let feasible = row[col("feasible")] == "true";
        let violation: f64 = row[col("violation")].parse().unwrap();
        // the design file walked by the command line, on the same ground
        let design = folder.join(format!("design-{}.toml", k + 1));
        let o = exosynth(
            dir.path(),
            &[
                "simulate",
                design.to_str().unwrap(),
                "--ground",
                "g.toml",
                "--json",
                "--quiet",
                "--out",
                "sim",
            ],
        );
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let walks = json["figures"]["walks"].as_bool().unwrap();
        let slip = json["figures"]["max_slip_per_step_mm"].as_f64().unwrap();
        // a walk that falls misses the limit by the limit itself besides its excess
        let shortfall = (slip - limit).max(0.0) + if walks { 0.0 } else { limit };
        if feasible {
            assert!(walks && slip <= limit, "design {}: {json}", k + 1);
        } else {
            assert!(
                violation >= shortfall - 1e-9,
                "design {}: violation {violation}, walk shortfall {shortfall}",
                k + 1
            );
            infeasible_by_the_walk += usize::from(shortfall > 0.0);
        }
    }
    // the limit bit: some kept design misses it by its walk
    assert!(infeasible_by_the_walk > 0, "{csv}");
}

#[test]
fn a_torque_limited_motor_never_exceeds_its_limit_and_lets_the_crank_lag() {
    let (leg, at, drive) = paper();
    let limit = 1.0;
    let spec = GroundSpec {
        turns: 1,
        settle_turns: 0,
        pitch: Pitch::Held,
        motor_max_torque_nm: Some(limit),
        ..GroundSpec::default()
    };
    let sim = simulate(
        &leg,
        at,
        drive,
        &DynamicsSpec::default(),
        &spec,
        &mut |_| {},
    )
    .unwrap();
    // the held-speed walk needs 2.2 N m at its peak: this motor saturates and the crank slows
    let peak = sim
        .samples
        .iter()
        .fold(0.0f64, |m, s| m.max(s.motor_torque_nm.abs()));
    assert!(peak <= limit + 1e-12, "{peak}");
    assert!((peak - limit).abs() < 1e-9, "it never saturated: {peak}");
    let slowest = sim
        .samples
        .iter()
        .fold(f64::INFINITY, |m, s| m.min(s.crank_speed_rad_s));
    assert!(slowest < 0.99 * 3.0, "{slowest}");
    // the free crank's energy still balances
    assert!(sim.energy.relative_residual() < 0.01, "{:?}", sim.energy);
}

#[test]
fn bad_walking_limits_and_a_bad_ground_in_a_problem_are_refused_naming_the_key() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/paper-second-synthesis.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let anchor = "hip_flexion_deg = [-30.0, 90.0]\n";
    assert!(text.contains(anchor));
    for (extra, ground, key) in [
        ("max_slip_mm = -1.0\n", "", "constraints.max_slip_mm"),
        (
            "min_advance_per_turn_mm = 0.0\n",
            "",
            "constraints.min_advance_per_turn_mm",
        ),
        (
            "max_slip_mm = 10.0\n",
            "[ground]\nfriction = -0.5\n",
            "ground.friction",
        ),
        ("", "[ground]\nturns = 0\n", "ground.turns"),
    ] {
        let t = text.replace(anchor, &format!("{anchor}{extra}")) + "\n" + ground;
        let e = exosynth::problem::parse_problem(path, &t).unwrap_err();
        assert!(
            e.to_string().contains(&format!("`{key}`")),
            "{extra}{ground}: {e}"
        );
    }
    // and a good one carries its limits and ground
    let t = text.replace(anchor, &format!("{anchor}max_slip_mm = 10.0\n"))
        + "\n[ground]\npitch = \"held\"\n";
    let p = exosynth::problem::parse_problem(path, &t).unwrap();
    assert_eq!(p.walk_limits.max_slip_mm, Some(10.0));
    assert_eq!(p.ground.pitch, Pitch::Held);
}
