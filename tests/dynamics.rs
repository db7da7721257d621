//! The crank torque checked against independent methods: closed forms (a pendulum, a
//! parallelogram four-bar), the potential energy differentiated numerically from plain `f64`
//! poses, zero net work of gravity and of inertia over a turn, and the power balance
//! `tau * omega = dE/dt` with every velocity taken by finite differences -- for every shipped
//! topology. And the walking figures on a path whose answers are known by hand.

use exosynth::dynamics::{Body, BodyKind, DynamicsSpec, bodies, crank_torque, walk};
use exosynth::linkage::{CrankGrid, Linkage, LinkageBuilder, Topology};
use exosynth::problem::parse_topology;
use nalgebra::Point2;
use std::f64::consts::{PI, TAU};
use std::path::PathBuf;
#[path = "common/leg.rs"]
mod leg;

const G: f64 = 9.81;

fn topology(name: &str) -> Topology {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("problems/topologies/{name}.toml"));
    parse_topology(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// Each shipped topology's example as a linkage, with its bodies (the patient's too for legs).
fn examples() -> Vec<(String, Linkage, Vec<Body>)> {
    [
        "paper-second",
        "paper-first",
        "four-bar-leg",
        "stephenson-leg",
        "four-bar",
    ]
    .iter()
    .map(|name| {
        let t = topology(name);
        let ex = t.example.as_ref().unwrap();
        let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
        let l = Linkage::from_steps(&names, &t.steps(&ex.values, &ex.modes)).unwrap();
        let b = bodies(&l, t.aligned(), &DynamicsSpec::default());
        (name.to_string(), l, b)
    })
    .collect()
}

/// A body's centre of mass (m) and angle (rad) at crank angle `phi`, from a plain pose.
fn state(l: &Linkage, b: &Body, phi: f64) -> (Point2<f64>, f64) {
    let pose = l.pose_at_angle(phi);
    let (p, q) = (pose.joints[b.from], pose.joints[b.to]);
    let c = p + (q - p) * b.com;
    (
        Point2::new(c.x * 1e-3, c.y * 1e-3),
        (q.y - p.y).atan2(q.x - p.x),
    )
}

fn potential(l: &Linkage, bodies: &[Body], phi: f64) -> f64 {
    bodies
        .iter()
        .map(|b| b.mass_kg * G * state(l, b, phi).0.y)
        .sum()
}

/// Kinetic energy at constant speed omega, velocities by central differences of positions.
fn kinetic(l: &Linkage, bodies: &[Body], phi: f64, omega: f64) -> f64 {
    let h = 1e-5;
    bodies
        .iter()
        .map(|b| {
            let (c1, a1) = state(l, b, phi + h);
            let (c0, a0) = state(l, b, phi - h);
            let v = (c1 - c0) / (2.0 * h) * omega;
            let mut da = a1 - a0;
            if da > PI {
                da -= TAU;
            } else if da < -PI {
                da += TAU;
            }
            let w = da / (2.0 * h) * omega;
            0.5 * b.mass_kg * v.norm_squared() + 0.5 * b.inertia_kg_m2 * w * w
        })
        .sum()
}

fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn a_pendulum_crank_needs_m_g_half_l_cos_phi_at_any_speed() {
    let l = LinkageBuilder::new()
        .fixed("O", Point2::origin())
        .unwrap()
        .crank("P", "O", 300.0, 0.4)
        .unwrap()
        .build()
        .unwrap();
    let rod = Body::bar(1, 0, 1, 0.3, 2.0); // 0.6 kg
    let grid = CrankGrid::uniform(72);
    let t = crank_torque(&l, &[rod], &grid, 7.0, G, None);
    for (i, phi) in grid.angles().iter().enumerate() {
        let closed = 0.6 * G * 0.15 * (phi + 0.4).cos();
        assert!(
            (t.total(i) - closed).abs() < 1e-12,
            "at {phi}: {} vs {closed}",
            t.total(i)
        );
        assert!(t.inertia_nm[i].abs() < 1e-12);
    }
}

#[test]
fn a_parallelogram_four_bar_matches_its_closed_form() {
    // crank O-A and rocker Q-B of 100 mm, coupler A-B of 250 mm, ground O-Q 250 mm: the coupler
    // translates on a circle, so at constant speed no body's kinetic energy changes
    // (each centre moves on a circle at constant speed) and only gravity needs torque:
    // tau = g r cos(phi) (m_crank / 2 + m_coupler + m_rocker / 2).
    let l = LinkageBuilder::new()
        .fixed("O", Point2::origin())
        .unwrap()
        .fixed("Q", Point2::new(250.0, 0.0))
        .unwrap()
        .crank("A", "O", 100.0, 0.0)
        .unwrap()
        .dyad(
            "B",
            "A",
            "Q",
            250.0,
            100.0,
            exosynth::linkage::AssemblyMode::Plus,
        )
        .unwrap()
        .build()
        .unwrap();
    // At phi = 0 and pi the linkage folds flat and may change branch; keep to the upper half
    // turn, where this assembly mode is the parallelogram.
    let grid = CrankGrid::from_angles((1..90).map(|i| PI * i as f64 / 90.0).collect());
    for phi in grid.angles() {
        let p = l.pose_at_angle(*phi);
        assert!((p.joints[3] - p.joints[2] - nalgebra::Vector2::new(250.0, 0.0)).norm() < 1e-9);
    }
    let b = bodies(&l, None, &DynamicsSpec::default());
    assert_eq!(b.len(), 3);
    let m: f64 = 0.6 * 0.1; // crank and rocker
    let mc: f64 = 0.6 * 0.25;
    let t = crank_torque(&l, &b, &grid, 5.0, G, None);
    for (i, phi) in grid.angles().iter().enumerate() {
        let closed = G * 0.1 * phi.cos() * (m / 2.0 + mc + m / 2.0);
        assert!(
            (t.total(i) - closed).abs() < 1e-12,
            "{} vs {closed}",
            t.total(i)
        );
    }
}

#[test]
fn gravity_torque_is_the_derivative_of_the_potential_energy_and_does_no_work_over_a_turn() {
    let grid = CrankGrid::uniform(720);
    for (name, l, b) in examples() {
        let t = crank_torque(&l, &b, &grid, 3.0, G, None);
        let scale = peak(&t.gravity_nm);
        assert!(scale > 0.0, "{name}: no gravity torque at all");
        let h = 1e-5;
        for (i, phi) in grid.angles().iter().enumerate().step_by(7) {
            let dv = (potential(&l, &b, phi + h) - potential(&l, &b, phi - h)) / (2.0 * h);
            assert!(
                (t.gravity_nm[i] - dv).abs() < 1e-6 * scale,
                "{name} at {phi}: {} vs dV/dphi {dv}",
                t.gravity_nm[i]
            );
        }
        let work_g: f64 = t.gravity_nm.iter().sum::<f64>() * TAU / 720.0;
        let work_i: f64 = t.inertia_nm.iter().sum::<f64>() * TAU / 720.0;
        assert!(
            work_g.abs() < 1e-9 * scale,
            "{name}: gravity does {work_g} J a turn"
        );
        assert!(
            work_i.abs() < 1e-9 * peak(&t.inertia_nm).max(1e-9),
            "{name}: inertia does {work_i} J a turn"
        );
    }
}

#[test]
fn torque_times_speed_is_the_rate_of_change_of_total_energy_at_every_angle() {
    let grid = CrankGrid::uniform(360);
    let omega = 5.3;
    for (name, l, b) in examples() {
        let t = crank_torque(&l, &b, &grid, omega, G, None);
        let scale = peak(&t.totals());
        let h = 1e-3;
        let energy = |phi: f64| kinetic(&l, &b, phi, omega) + potential(&l, &b, phi);
        for (i, phi) in grid.angles().iter().enumerate().step_by(5) {
            // dE/dt = omega dE/dphi
            let de_dt = omega * (energy(phi + h) - energy(phi - h)) / (2.0 * h);
            let power = t.total(i) * omega;
            assert!(
                (power - de_dt).abs() < 1e-4 * scale * omega,
                "{name} at {phi}: tau omega {power} vs dE/dt {de_dt}"
            );
        }
    }
}

#[test]
fn inertia_grows_with_the_square_of_speed_and_the_shaft_sums_both_legs() {
    let (_, l, b) = examples().remove(0);
    let grid = CrankGrid::uniform(360);
    let slow = crank_torque(&l, &b, &grid, 3.0, G, None);
    let fast = crank_torque(&l, &b, &grid, 6.0, G, None);
    let scaled = slow.at_speed(6.0);
    for i in 0..360 {
        assert!((fast.inertia_nm[i] - 4.0 * slow.inertia_nm[i]).abs() < 1e-12);
        assert!((scaled.total(i) - fast.total(i)).abs() < 1e-12);
    }
    let shaft = slow.shaft(&slow).unwrap();
    assert!((shaft.total(10) - slow.total(10) - slow.total(190)).abs() < 1e-12);
    // a shaft of two identical legs half a turn apart repeats every half turn
    assert!((shaft.total(10) - shaft.total(190)).abs() < 1e-12);
}

#[test]
fn a_stance_load_at_the_ankle_costs_its_work_and_the_leg_carries_the_patient() {
    let t = topology("paper-second");
    let ex = t.example.as_ref().unwrap();
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    let l = Linkage::from_steps(&names, &t.steps(&ex.values, &ex.modes)).unwrap();
    let at = t.aligned().unwrap();
    let b = bodies(
        &l,
        Some(at),
        &DynamicsSpec {
            mass_kg: 80.0,
            ..Default::default()
        },
    );
    let kinds: Vec<BodyKind> = b.iter().map(|b| b.kind).collect();
    assert!(kinds.contains(&BodyKind::Thigh) && kinds.contains(&BodyKind::Foot));
    let patient: f64 = b
        .iter()
        .filter(|b| !matches!(b.kind, BodyKind::Bar { .. }))
        .map(|b| b.mass_kg)
        .sum();
    assert!((patient - 80.0 * (0.1 + 0.0465 + 0.0145)).abs() < 1e-12);
    // a constant upward 100 N at M: torque -F dy_M/dphi, whose integral over a turn is zero
    let grid = CrankGrid::uniform(360);
    let load = vec![100.0; 360];
    let with = crank_torque(&l, &b, &grid, 3.0, G, Some((at.ankle, &load)));
    let h = 1e-6;
    for i in (0..360).step_by(11) {
        let phi = grid.angles()[i];
        let dy = (l.pose_at_angle(phi + h).joints[at.ankle].y
            - l.pose_at_angle(phi - h).joints[at.ankle].y)
            / (2.0 * h)
            * 1e-3;
        assert!((with.load_nm[i] + 100.0 * dy).abs() < 1e-6);
    }
    assert!(with.load_nm.iter().sum::<f64>().abs() < 1e-9);
}

#[test]
fn walking_on_a_known_path_gives_its_stance_step_height_and_clearance() {
    // An ankle path relative to the hip: a flat 240 mm stroke back along y = -850 over 62 % of
    // the turn, then a return lifted by 80 sin (pi u); the hip is carried level.
    let n = 400;
    let path: Vec<Point2<f64>> = (0..n)
        .map(|i| {
            let s = i as f64 / n as f64;
            if s < 0.62 {
                Point2::new(120.0 - 240.0 * s / 0.62, -850.0)
            } else {
                let u = (s - 0.62) / 0.38;
                Point2::new(-120.0 + 240.0 * u, -850.0 + 80.0 * (PI * u).sin())
            }
        })
        .collect();
    let w = walk(&path, 10.0, TAU * 0.85).unwrap();
    // contact also in the swing's first and last 10 mm of lift: u < asin(1/8) / pi
    let lift = (1.0f64 / 8.0).asin() / PI * 0.38;
    assert!((w.stance_share - (0.62 + 2.0 * lift)).abs() < 2.0 / n as f64);
    // both feet down while the other's stance overlaps: 2 x (0.62 + 2 lift - 0.5)
    assert!((w.double_support_share - 2.0 * (0.62 + 2.0 * lift - 0.5)).abs() < 3.0 / n as f64);
    assert!(w.hip_vertical_excursion_mm.abs() < 1e-9);
    let stride = 240.0 / 0.62;
    assert!(
        (w.stride_length_mm - stride).abs() < 0.01 * stride,
        "{}",
        w.stride_length_mm
    );
    assert!((w.walking_speed_m_s - stride * 1e-3 * 0.85).abs() < 0.01);
    // the swing is where the lift exceeds 10 mm, u0 < u < 1 - u0; its middle half starts a
    // quarter of the way in
    let u0 = (1.0f64 / 8.0).asin() / PI;
    let clearance = 80.0 * (PI * (u0 + (1.0 - 2.0 * u0) / 4.0)).sin();
    assert!(
        (w.swing_clearance_mm - clearance).abs() < 2.0,
        "{}",
        w.swing_clearance_mm
    );
    // an odd grid has no ankle half a turn later
    assert!(walk(&path[1..], 10.0, 1.0).is_none());
}

#[test]
fn a_hip_that_bobs_is_measured_from_the_lower_ankle() {
    // both ankles on circles of radius 40 mm: the lower one is 40 |sin| below the centre
    let n = 360;
    let path: Vec<Point2<f64>> = (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            Point2::new(40.0 * a.cos(), -800.0 + 40.0 * a.sin())
        })
        .collect();
    let w = walk(&path, 0.0, 1.0).unwrap();
    // the lower of the two is at -800 - 40 |sin a|: hip height 800 .. 840
    assert!((w.hip_vertical_excursion_mm - 40.0).abs() < 1e-9);
}

// ---- through the command line ----

use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn exosynth_in(dir: &std::path::Path, args: &[&str], threads: usize) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .expect("run exosynth")
}

/// A scratch copy of problems/ (the files the problems name).
fn problems_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("problems");
    for sub in ["topologies", "gait", "seeds"] {
        std::fs::create_dir_all(p.join(sub)).unwrap();
        for e in std::fs::read_dir(repo().join("problems").join(sub)).unwrap() {
            let e = e.unwrap().path();
            std::fs::copy(&e, p.join(sub).join(e.file_name().unwrap())).unwrap();
        }
    }
    for f in [
        "paper-leg.toml",
        "paper-second-synthesis.toml",
        "leg-synthesis.toml",
    ] {
        std::fs::copy(repo().join("problems").join(f), p.join(f)).unwrap();
    }
    dir
}

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no {name}"));
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn analyse_reports_torque_and_walking_and_curves_csv_agrees() {
    let dir = problems_copy();
    let o = exosynth_in(
        dir.path(),
        &["analyse", "problems/paper-leg.toml", "--json"],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = &v["forces"];
    let csv = std::fs::read_to_string(dir.path().join("results/paper-leg/curves.csv")).unwrap();
    let crank = column(&csv, "crank_torque_nm");
    let shaft = column(&csv, "shaft_torque_nm");
    let parts: Vec<f64> = ["gravity_torque_nm", "inertia_torque_nm", "load_torque_nm"]
        .iter()
        .map(|c| column(&csv, c))
        .fold(vec![0.0; 360], |acc, c| {
            acc.iter().zip(c).map(|(a, b)| a + b).collect()
        });
    for i in 0..360 {
        // the shaft carries this leg and its twin half a turn later; the parts sum up
        assert!((shaft[i] - crank[i] - crank[(i + 180) % 360]).abs() < 3e-6);
        assert!((parts[i] - crank[i]).abs() < 3e-6);
    }
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let json_peak = f["at_file_speed"]["crank"]["peak_crank_torque_nm"]
        .as_f64()
        .unwrap();
    assert!((json_peak - peak(&crank)).abs() < 1e-6);
    assert!(
        (f["at_file_speed"]["shaft"]["peak_crank_torque_nm"]
            .as_f64()
            .unwrap()
            - peak(&shaft))
        .abs()
            < 1e-6
    );
    // the file's cadence: 51.06 strides per minute
    let omega = f["at_cadence"]["omega_rad_s"].as_f64().unwrap();
    assert!((omega - TAU * 51.06 / 60.0).abs() < 1e-12);
    for key in [
        "stance_share",
        "double_support_share",
        "hip_vertical_excursion_mm",
        "step_length_mm",
        "walking_speed_m_s",
        "swing_clearance_mm",
    ] {
        assert!(f["walking"][key].is_number(), "walking.{key}");
    }
    for svg in ["torque.svg", "walking.svg", "animation.svg"] {
        let text = std::fs::read_to_string(dir.path().join("results/paper-leg").join(svg)).unwrap();
        assert!(
            text.contains("<desc>exosynth"),
            "{svg} lacks its provenance"
        );
    }
    let anim = std::fs::read_to_string(dir.path().join("results/paper-leg/animation.svg")).unwrap();
    assert_eq!(anim.matches("<line").count(), 8); // the paper leg's 8 bars
    assert!(anim.contains("repeatCount=\"indefinite\""));
}

#[test]
fn the_paper_leg_has_the_same_forces_through_its_topology_file() {
    // problems/paper-leg.toml in the flat form of earlier versions (read through the compat
    // module), and the same numbers written as a paper-second design: the same forces
    let dir = problems_copy();
    let leg = LegDesignValues::paper();
    let mut text = String::from(
        "topology = \"topologies/paper-second.toml\"\nforward = \"-x\"\nomega_rad_s = 3.0\n\n[values]\n",
    );
    for (k, v) in leg.0 {
        text.push_str(&format!("\"{k}\" = {v:?}\n"));
    }
    text.push_str(
        "\n[modes]\nmode_B = -1\nmode_G = -1\n\n[dynamics]\ncadence_strides_per_min = 51.06\n",
    );
    std::fs::write(dir.path().join("problems/paper-as-topology.toml"), text).unwrap();
    for file in ["problems/paper-leg.toml", "problems/paper-as-topology.toml"] {
        let o = exosynth_in(dir.path(), &["analyse", file], 1);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = std::fs::read_to_string(dir.path().join("results/paper-leg/curves.csv")).unwrap();
    let b =
        std::fs::read_to_string(dir.path().join("results/paper-as-topology/curves.csv")).unwrap();
    // paper-leg.toml has a patient whose fit runs with the crank, the topology file none:
    // both turn the crank forwards
    for c in ["crank_torque_nm", "shaft_torque_nm", "gravity_torque_nm"] {
        let (x, y) = (column(&a, c), column(&b, c));
        assert_eq!(x.len(), y.len());
        for (p, q) in x.iter().zip(&y) {
            assert!((p - q).abs() < 2e-6, "{c}: {p} vs {q}");
        }
    }
}

/// The paper's published leg by the topology file's dimension names (angles in degrees).
struct LegDesignValues(Vec<(&'static str, f64)>);

impl LegDesignValues {
    fn paper() -> Self {
        // the values the tests' own closed-form leg carries, not the interpreter's
        LegDesignValues(leg::Leg::paper().named_parameters().to_vec())
    }
}

#[test]
fn bad_force_and_walking_input_exits_2_naming_file_and_key() {
    let dir = problems_copy();
    let leg = std::fs::read_to_string(repo().join("problems/paper-leg.toml")).unwrap();
    let mech =
        std::fs::read_to_string(repo().join("problems/paper-second-synthesis.toml")).unwrap();
    let synth = std::fs::read_to_string(repo().join("problems/leg-synthesis.toml")).unwrap();
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "analyse",
            leg.replace("shank_mm = 440.0", "shank_mm = 440.0\nmass_kg = 250.0"),
            "patient.mass_kg",
            "30 to 200",
        ),
        (
            "analyse",
            leg.replace("shank_mm = 440.0", "shank_mm = 440.0\nmass_kg = -70.0"),
            "patient.mass_kg",
            "30 to 200",
        ),
        (
            "analyse",
            leg.replace("link_kg_per_m = 0.6", "link_kg_per_m = -0.6"),
            "dynamics.link_kg_per_m",
            ">= 0",
        ),
        (
            "analyse",
            leg.replace("link_kg_per_m = 0.6", "stance_load_share = 1.5"),
            "dynamics.stance_load_share",
            "[0, 1]",
        ),
        (
            "analyse",
            leg.replace("link_kg_per_m = 0.6", "reducer_efficiency = 0.0"),
            "dynamics.reducer_efficiency",
            "(0, 1]",
        ),
        (
            "analyse",
            leg.replace("link_kg_per_m = 0.6", "reducer_ratio = -3.0"),
            "dynamics.reducer_ratio",
            "> 0",
        ),
        (
            "analyse",
            leg.replace("link_kg_per_m = 0.6", "motor = 3.0"),
            "motor",
            "unknown field",
        ),
        (
            "optimise",
            mech.replace("[budget]", "[dynamics]\ncontact_tol_mm = nan\n\n[budget]"),
            "dynamics.contact_tol_mm",
            ">= 0",
        ),
        (
            "optimise",
            mech.replace(
                "hip_flexion_deg = [-30.0, 90.0]",
                "hip_flexion_deg = [-30.0, 90.0]\nmax_peak_torque_nm = 0.0",
            ),
            "constraints.max_peak_torque_nm",
            "> 0",
        ),
        (
            "optimise",
            mech.replace(
                "hip_flexion_deg = [-30.0, 90.0]",
                "hip_flexion_deg = [-30.0, 90.0]\nmax_hip_vertical_excursion_mm = -4.0",
            ),
            "constraints.max_hip_vertical_excursion_mm",
            "> 0",
        ),
        // the paper's leg takes force limits as every topology does, and refuses bad ones alike
        (
            "optimise",
            synth.replace("[constraints]", "[constraints]\nmax_peak_torque_nm = -3.0"),
            "constraints.max_peak_torque_nm",
            "> 0",
        ),
        (
            "pareto",
            synth.replace("[constraints]", "[constraints]\nmax_peak_torque_nm = nan"),
            "constraints.max_peak_torque_nm",
            "> 0",
        ),
    ];
    for (command, text, key, reason) in cases {
        let path = dir.path().join("problems/bad.toml");
        std::fs::write(&path, &text).unwrap();
        let o = exosynth_in(
            dir.path(),
            &[command, "problems/bad.toml", "--out", "out"],
            1,
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains("bad.toml"), "{key}: {err}");
        assert!(err.contains(key), "{key}: {err}");
        assert!(err.contains(reason), "{key}: {err}");
        assert!(
            !dir.path().join("out").exists(),
            "{key}: something was written"
        );
    }
    // a zero torque level on the command line
    let o = exosynth_in(
        dir.path(),
        &[
            "pareto",
            "problems/paper-second-synthesis.toml",
            "--levels",
            "2,0",
            "--out",
            "out",
        ],
        1,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--levels"));
}

#[test]
fn a_stance_load_and_a_reducer_show_in_the_figures() {
    let dir = problems_copy();
    let leg = std::fs::read_to_string(repo().join("problems/paper-leg.toml")).unwrap();
    let text = leg.replace("link_kg_per_m = 0.6", "link_kg_per_m = 0.6\nstance_load_share = 0.5\nreducer_ratio = 40.0\nreducer_efficiency = 0.8");
    std::fs::write(dir.path().join("problems/loaded.toml"), text).unwrap();
    let o = exosynth_in(
        dir.path(),
        &["analyse", "problems/loaded.toml", "--json"],
        1,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let fig = &v["forces"]["at_file_speed"];
    let peak = fig["shaft"]["peak_crank_torque_nm"].as_f64().unwrap();
    let motor = fig["motor_peak_torque_nm"].as_f64().unwrap();
    assert!((motor - peak / (40.0 * 0.8)).abs() < 1e-12);
    let rpm = fig["motor_speed_rpm"].as_f64().unwrap();
    assert!((rpm - 3.0 * 40.0 * 60.0 / TAU).abs() < 1e-9);
    let csv = std::fs::read_to_string(dir.path().join("results/loaded/curves.csv")).unwrap();
    let load = column(&csv, "load_torque_nm");
    // the load acts only while the ankle is on the ground, and then it is -F dy/dphi
    let on = load.iter().filter(|t| **t != 0.0).count();
    let stance = v["forces"]["walking"]["stance_share"].as_f64().unwrap();
    assert!(
        ((on as f64) / 360.0 - stance).abs() < 0.02,
        "{on} loaded samples, stance {stance}"
    );
}

#[test]
fn the_crank_turned_backwards_needs_the_opposite_torque() {
    use exosynth::dynamics::{Drive, DynamicsSpec, analyse_forces};
    let d = leg::Leg::paper();
    let l = d.linkage().unwrap();
    let at = exosynth::problem::built_in_leg().aligned();
    let spec = DynamicsSpec::default();
    let ahead = analyse_forces(
        &l,
        at,
        Drive {
            forward: d.forward,
            omega_rad_s: 3.0,
            direction: 1,
        },
        &spec,
        None,
        360,
    )
    .unwrap();
    let back = analyse_forces(
        &l,
        at,
        Drive {
            forward: d.forward,
            omega_rad_s: 3.0,
            direction: -1,
        },
        &spec,
        None,
        360,
    )
    .unwrap();
    for i in 0..360 {
        assert!((ahead.crank.total(i) + back.crank.total(i)).abs() < 1e-12);
    }
    assert_eq!(
        ahead.at_file_speed.crank.peak_crank_torque_nm,
        back.at_file_speed.crank.peak_crank_torque_nm
    );
    assert!(
        (ahead.at_file_speed.crank.peak_crank_power_w + back.at_file_speed.crank.min_crank_power_w)
            .abs()
            < 1e-12
    );
    // the walk runs the other way round the ankle's loop
    let (wa, wb) = (ahead.walking.unwrap(), back.walking.unwrap());
    assert!(wa.stride_length_mm * wb.stride_length_mm < 0.0);
    assert!((wa.hip_vertical_excursion_mm - wb.hip_vertical_excursion_mm).abs() < 1e-9);
}

#[test]
fn pareto_keeps_the_non_dominated_designs_each_within_its_torque_limit() {
    let dir = problems_copy();
    let run = |threads: usize, out: &str| {
        let o = exosynth_in(
            dir.path(),
            &[
                "pareto",
                "problems/paper-second-synthesis.toml",
                "--evaluations",
                "20000",
                "--levels",
                "4.5,0.2",
                "--seeds",
                "1,2",
                "--out",
                out,
                "--quiet",
            ],
            threads,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(
            dir.path()
                .join(out)
                .join("paper-second-synthesis-pareto/pareto.csv"),
        )
        .unwrap()
    };
    let csv = run(2, "two");
    assert_eq!(csv, run(1, "one"), "1 and 2 threads differ");
    // verify re-checks every point on the front from its design file
    let folder = dir.path().join("one/paper-second-synthesis-pareto");
    let o = exosynth_in(dir.path(), &["verify", folder.to_str().unwrap()], 1);
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let front_rows = csv
        .lines()
        .skip(2)
        .filter(|l| l.split(',').nth(3) == Some("true"))
        .count();
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .contains(&format!("verified {front_rows} designs: 0 findings"))
    );
    // ... and finds a torque the file does not give
    let first = csv
        .lines()
        .skip(2)
        .find(|l| l.split(',').nth(3) == Some("true"))
        .unwrap();
    let cells: Vec<&str> = first.split(',').collect();
    let changed = first.replacen(cells[5], "0.123", 1);
    std::fs::write(folder.join("pareto.csv"), csv.replacen(first, &changed, 1)).unwrap();
    let o = exosynth_in(dir.path(), &["verify", folder.to_str().unwrap()], 1);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("shaft_peak_torque_nm"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(2)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    // unconstrained and two limits (a third, 3.5 N m, cost CI 25 s since limited searches
    // carry their unlimited designs onto the limit)
    assert_eq!(rows.len(), 3);
    // 0.2 N m cannot even hold the leg up: nothing feasible
    assert_eq!(rows[2][2], "false");
    let pairs: Vec<Option<(f64, f64)>> = rows
        .iter()
        .map(|r| (r[2] == "true").then(|| (r[4].parse().unwrap(), r[5].parse().unwrap())))
        .collect();
    for (i, r) in rows.iter().enumerate() {
        let Some((rms, peak)) = pairs[i] else {
            continue;
        };
        let dominated = pairs.iter().enumerate().any(|(j, q)| {
            j != i
                && q.is_some_and(|(r2, t2)| {
                    r2 <= rms && t2 <= peak && (r2 < rms || t2 < peak || j < i)
                })
        });
        assert_eq!(r[3] == "true", !dominated, "row {i}");
        if let Ok(limit) = r[1].parse::<f64>() {
            assert!(
                peak <= limit * (1.0 + 1e-12),
                "row {i}: {peak} N m over its limit {limit}"
            );
        }
        if r[3] == "true" {
            // the design file re-checks by analyse, forces included
            let file = format!("two/paper-second-synthesis-pareto/{}", r[10]);
            let o = exosynth_in(dir.path(), &["analyse", &file, "--out", "check"], 1);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let name = format!("paper-second-synthesis-pareto-{i}");
            let t = std::fs::read_to_string(dir.path().join("check").join(name).join("curves.csv"))
                .unwrap();
            let again = column(&t, "shaft_torque_nm")
                .iter()
                .fold(0.0f64, |m, x| m.max(x.abs()));
            // curves.csv keeps 6 decimals
            assert!((again - peak).abs() < 1e-6, "row {i}: {again} vs {peak}");
        }
    }
}

#[test]
fn a_hip_excursion_limit_holds_for_every_feasible_design() {
    let dir = problems_copy();
    let text = std::fs::read_to_string(repo().join("problems/paper-second-synthesis.toml"))
        .unwrap()
        .replace(
            "hip_flexion_deg = [-30.0, 90.0]",
            "hip_flexion_deg = [-30.0, 90.0]\nmax_hip_vertical_excursion_mm = 60.0",
        );
    std::fs::write(dir.path().join("problems/flat.toml"), text).unwrap();
    let o = exosynth_in(
        dir.path(),
        &[
            "optimise",
            "problems/flat.toml",
            "--evaluations",
            "60000",
            "--quiet",
        ],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(
        dir.path()
            .join("results/paper-second-synthesis/designs.csv"),
    )
    .unwrap();
    let hip = column(&csv, "hip_vertical_excursion_mm");
    let feasible: Vec<bool> = csv
        .lines()
        .skip(2)
        .map(|l| l.split(',').nth(1) == Some("true"))
        .collect();
    assert!(feasible.iter().any(|f| *f), "no feasible design at all");
    for (h, f) in hip.iter().zip(&feasible) {
        if *f {
            assert!(*h <= 60.0, "a feasible design bobs {h} mm");
        }
    }
}

#[test]
fn the_shipped_pareto_front_re_checks() {
    // The front (7 points, each the best of 3 seeds at 1,000,000 evaluations) is re-checked
    // by `verify` from its design files, not regenerated, to keep the CI run within its
    // budget; results/regenerate remakes it. A front's determinism on 1 and 2 threads is
    // pareto_keeps_the_non_dominated_designs_each_within_its_torque_limit's.
    let shipped = repo().join("results/paper-second-synthesis-pareto");
    let csv = std::fs::read_to_string(shipped.join("pareto.csv")).unwrap();
    let rows = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("point"))
        .count();
    assert_eq!(rows, 7);
    let o = exosynth_in(&repo(), &["verify", shipped.to_str().unwrap()], 1);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && out.contains("0 findings"), "{out}");
}

/// Under a tight torque limit the search carries its unlimited designs onto the limit
/// (src/optimise/search.rs, continued_under_limits): paper-second at 1750 mm under 3.0 N m
/// of shaft torque, seed 1, its full budget. Before the continuation this run ended at
/// 62.42 mm (seeds 1-5: 34.3-67.3 mm); the unlimited optimum is 17.00 mm at 4.66 N m and a
/// 3.0 N m design at 19.36 mm was found from the shipped front's 3.26 N m point. Checked by
/// `analyse` of the design file, not the search's own figures: within 25 mm and within the
/// limit.
#[test]
fn a_torque_limited_search_finds_the_design_along_the_limit() {
    let dir = problems_copy();
    let text = std::fs::read_to_string(repo().join("problems/paper-second-synthesis.toml"))
        .unwrap()
        .replace(
            "hip_flexion_deg = [-30.0, 90.0]",
            "hip_flexion_deg = [-30.0, 90.0]\nmax_peak_torque_nm = 3.0",
        );
    std::fs::write(dir.path().join("problems/limited.toml"), text).unwrap();
    let o = exosynth_in(
        dir.path(),
        &["optimise", "problems/limited.toml", "--quiet"],
        2,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let design = dir
        .path()
        .join("results/paper-second-synthesis/design-1.toml");
    let o = exosynth_in(
        dir.path(),
        &[
            "analyse",
            design.to_str().unwrap(),
            "--json",
            "--out",
            dir.path().join("a").to_str().unwrap(),
        ],
        1,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rms = v["fit"]["path_rms_mm"].as_f64().unwrap();
    let peak = v["forces"]["at_file_speed"]["shaft"]["peak_crank_torque_nm"]
        .as_f64()
        .unwrap();
    assert!(rms < 25.0, "{rms} mm under 3.0 N m");
    assert!(peak <= 3.0 + 1e-9, "{peak} N m over the 3.0 N m limit");
}
