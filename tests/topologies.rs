//! Every shipped topology file: mobility, loop closure and derivatives of the one generic
//! kinematics; the mechanism search on each leg topology; the point-target benchmarks against
//! their published values; `compare`; and bad mechanism files.

use exosynth::linkage::{
    AssemblyMode, CrankGrid, DyadSolution, Linkage, MAX_JOINTS, Program, Scalar, Topology,
};
use exosynth::problem::parse_topology;
use nalgebra::{Point2, Vector2};
use num_dual::DualSVec64;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const TOPOLOGIES: [&str; 5] = [
    "paper-second",
    "paper-first",
    "four-bar-leg",
    "stephenson-leg",
    "four-bar",
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn topology(name: &str) -> Topology {
    let path = repo().join(format!("problems/topologies/{name}.toml"));
    parse_topology(&path, &std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn linkage_of(t: &Topology, values: &[f64], modes: &[AssemblyMode]) -> Linkage {
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    Linkage::from_steps(&names, &t.steps(values, modes)).unwrap()
}

fn exosynth(args: &[&str], threads: usize) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(repo())
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .expect("run exosynth")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The example design with every value scaled by a factor in [0.9, 1.1] (angles shifted by
/// up to 0.1 rad): random designs near a known good one.
fn perturbed(t: &Topology, factors: &[f64]) -> Vec<f64> {
    let ex = t.example.as_ref().unwrap();
    ex.values
        .iter()
        .zip(&t.dimensions)
        .zip(factors.iter().cycle())
        .map(|((v, (_, kind)), f)| match kind {
            exosynth::linkage::DimensionKind::AngleDeg => v + 10.0 * (f - 1.0),
            _ => v * f,
        })
        .collect()
}

#[test]
fn every_shipped_topology_has_mobility_one_and_an_example_that_assembles() {
    for name in TOPOLOGIES {
        let t = topology(name);
        assert_eq!(t.mobility(), Some(1), "{name}");
        let ex = t.example.as_ref().unwrap();
        let l = linkage_of(&t, &ex.values, &ex.modes);
        assert_eq!(l.mobility(), 1, "{name}");
        let grid = CrankGrid::uniform(360);
        let check = l.check_turn(&grid, &l.simulate(&grid));
        assert!(check.assembles(), "{name}: its example locks");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Loop closure, checked on the solved joints alone: every pair of joints on one link
    /// keeps its distance over the turn, wherever every dyad assembles.
    #[test]
    fn every_topology_keeps_its_links_rigid(
        which in 0usize..TOPOLOGIES.len(),
        factors in prop::collection::vec(0.9f64..1.1, 16),
    ) {
        let t = topology(TOPOLOGIES[which]);
        let values = perturbed(&t, &factors);
        let ex = t.example.as_ref().unwrap();
        let l = linkage_of(&t, &values, &ex.modes);
        let grid = CrankGrid::uniform(90);
        let cycle = l.simulate(&grid);
        let rigid: Vec<&Vec<usize>> = l.links().iter().collect();
        let first = (0..cycle.len()).find(|&i| cycle.margin(i) > 0.0);
        prop_assume!(first.is_some());
        let first = first.unwrap();
        for i in 0..cycle.len() {
            if cycle.margin(i) <= 0.0 {
                continue;
            }
            for link in &rigid {
                for (a, &ja) in link.iter().enumerate() {
                    for &jb in &link[a + 1..] {
                        let d0 = (cycle.joint(first, ja) - cycle.joint(first, jb)).norm();
                        let d = (cycle.joint(i, ja) - cycle.joint(i, jb)).norm();
                        prop_assert!((d - d0).abs() < 1e-7 * (1.0 + d0),
                            "{}: {}-{} {} vs {}", t.name, t.joints[ja], t.joints[jb], d, d0);
                    }
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The search poses several crank angles at once: every lane must equal the one-pose
    /// solver bit for bit, on every topology, for designs that assemble and designs that lock
    /// (values scaled by 0.5-1.5), and in a short block's repeated lanes.
    #[test]
    fn lane_poses_equal_single_poses_bit_for_bit(
        which in 0usize..TOPOLOGIES.len(),
        factors in prop::collection::vec(0.5f64..1.5, 16),
        angles in prop::collection::vec(-10.0f64..10.0, exosynth::linkage::LANES),
    ) {
        use exosynth::linkage::{JointLanes, PoseLanes, LANES};
        let t = topology(TOPOLOGIES[which]);
        let values = perturbed(&t, &factors);
        let ex = t.example.as_ref().unwrap();
        let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
        let Ok(l) = Linkage::from_steps(&names, &t.steps(&values, &ex.modes)) else {
            return Ok(()); // a negative length: not a linkage
        };
        let mut dirs = JointLanes::ZERO;
        for (i, a) in angles.iter().enumerate() {
            dirs.set(i, Point2::new(a.cos(), a.sin()));
        }
        let mut lanes = PoseLanes::new();
        l.pose_lanes(&dirs, &mut lanes);
        for i in 0..LANES {
            let (mut j, mut d) = ([Point2::origin(); MAX_JOINTS], [DyadSolution::UNSOLVED; MAX_JOINTS]);
            l.pose(Vector2::new(dirs.x[i], dirs.y[i]), &mut j, &mut d);
            for (k, (lane, one)) in lanes.joints.iter().zip(&j).take(l.joint_count()).enumerate() {
                prop_assert_eq!(lane.at(i).x.to_bits(), one.x.to_bits(), "{} joint {} lane {}", t.name, k, i);
                prop_assert_eq!(lane.at(i).y.to_bits(), one.y.to_bits());
            }
            for (lane, one) in lanes.dyads.iter().zip(&d).take(l.dyad_apexes().len()) {
                prop_assert_eq!(lane.margin[i].to_bits(), one.margin.to_bits());
                prop_assert_eq!(lane.cos_apex[i].to_bits(), one.cos_apex.to_bits());
            }
        }
    }
}

type D = DualSVec64<16>;

/// Every joint's coordinates at crank angle `theta`, in any number type.
fn joints_in<S: Scalar>(t: &Topology, values: &[S], modes: &[AssemblyMode], theta: S) -> Vec<S> {
    let program = Program::compile(&t.steps(values, modes));
    let mut joints = [Point2::new(S::from(0.0), S::from(0.0)); MAX_JOINTS];
    let zero = S::from(0.0);
    let mut dyads = [DyadSolution {
        apex: Point2::new(zero, zero),
        margin: zero,
        cos_apex: zero,
    }; MAX_JOINTS];
    program.pose(
        Vector2::new(theta.cos(), theta.sin()),
        &mut joints,
        &mut dyads,
    );
    joints[..t.joints.len()]
        .iter()
        .flat_map(|p| [p.x, p.y])
        .collect()
}

/// The generic kinematics in dual numbers against central differences of the same code in
/// f64, for every shipped topology: every joint coordinate by every dimension and the crank
/// angle.
#[test]
fn dual_derivatives_match_central_differences_for_every_topology() {
    for name in TOPOLOGIES {
        let t = topology(name);
        let ex = t.example.as_ref().unwrap();
        let n = t.dimensions.len();
        assert!(n < 16, "{name} has {n} dimensions");
        for theta in [0.4, 2.1, 4.9] {
            let x: Vec<D> = ex
                .values
                .iter()
                .enumerate()
                .map(|(i, v)| D::from_re(*v).derivative(i))
                .collect();
            let duals = joints_in(&t, &x, &ex.modes, D::from_re(theta).derivative(n));
            for var in 0..=n {
                let h = 1e-6;
                let at = |s: f64| {
                    let mut v = ex.values.clone();
                    if var < n {
                        v[var] += s;
                        joints_in(&t, &v, &ex.modes, theta)
                    } else {
                        joints_in(&t, &v, &ex.modes, theta + s)
                    }
                };
                let (plus, minus) = (at(h), at(-h));
                for (o, d) in duals.iter().enumerate() {
                    let value = joints_in(&t, &ex.values, &ex.modes, theta)[o];
                    assert!(
                        (d.re - value).abs() <= 1e-12 * (1.0 + value.abs()),
                        "{name}: {} vs {value}",
                        d.re
                    );
                    let fd = (plus[o] - minus[o]) / (2.0 * h);
                    let ad = d.eps.unwrap_generic(nalgebra::Const::<16>, nalgebra::U1)[var];
                    assert!(
                        (fd - ad).abs() < 1e-5 * (1.0 + ad.abs()),
                        "{name}: coordinate {o}, variable {var}, theta {theta}: AD {ad} vs FD {fd}"
                    );
                }
            }
        }
    }
}

/// The knee-band rule: paper-first's pantograph dyads (Q and R) do not count against the
/// transmission minimum, so its turn check is the lambda dyad's alone, computed here from
/// the solved dyads directly.
#[test]
fn knee_band_dyads_do_not_count_against_the_transmission_minimum() {
    let t = topology("paper-first");
    assert_eq!(t.knee_band_dyads(), 0b110);
    let ex = t.example.as_ref().unwrap();
    let l = linkage_of(&t, &ex.values, &ex.modes);
    let grid = CrankGrid::uniform(3600);
    let cycle = l.simulate(&grid);
    let lambda = (0..cycle.len())
        .map(|i| cycle.dyad(i, 0).cos_apex.abs())
        .fold(0.0f64, f64::max)
        .acos()
        .to_degrees();
    // the rule the other way round: only the pantograph's dyads counted
    let pantograph = (0..cycle.len())
        .flat_map(|i| (1..3).map(move |k| (i, k)))
        .map(|(i, k)| cycle.dyad(i, k).cos_apex.abs())
        .fold(0.0f64, f64::max)
        .acos()
        .to_degrees();
    let coarse = CrankGrid::uniform(72);
    let check = l.check_turn_counting(&coarse, &l.simulate(&coarse), t.knee_band_dyads());
    assert_eq!(check.transmission.dyad, 0);
    assert!(
        (check.transmission.value - lambda).abs() < 1e-3,
        "{} vs {lambda}",
        check.transmission.value
    );
    let other = l.check_turn_counting(&coarse, &l.simulate(&coarse), 0b001);
    assert!(other.transmission.dyad > 0);
    assert!(
        (other.transmission.value - pantograph).abs() < 1e-3,
        "{} vs {pantograph}",
        other.transmission.value
    );
    assert!(
        (pantograph - lambda).abs() > 1.0,
        "the check should tell the dyads apart"
    );
}

/// The published and best-known values, from the shipped copy of fourbar-cases.json.
fn best_known(case: &str) -> f64 {
    let text = std::fs::read_to_string(repo().join("problems/fourbar/cases.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["cases"][case]["best_known"]["value"].as_f64().unwrap()
}

/// A four-bar's coupler point by the textbook closed form (circle intersection in the ground
/// frame, then the ground frame placed at (x0, y0) turned by theta0): independent of the
/// topology file and of exosynth's dyad solver.
fn closed_form_sum_sq(x: &[f64; 9], branch: f64, points: &[(f64, f64)], angles: &[f64]) -> f64 {
    let [r1, r2, r3, r4, rcx, rcy, x0, y0, th0] = *x;
    let mut total = 0.0;
    for (&(px, py), &t) in points.iter().zip(angles) {
        let (p2x, p2y) = (r2 * t.cos(), r2 * t.sin());
        let (dx, dy) = (r1 - p2x, -p2y);
        let d = dx.hypot(dy);
        let a = (r3 * r3 - r4 * r4 + d * d) / (2.0 * d);
        let h = (r3 * r3 - a * a).max(0.0).sqrt();
        let (ux, uy) = (dx / d, dy / d);
        let (p3x, p3y) = (
            p2x + a * ux - branch * h * uy,
            p2y + a * uy + branch * h * ux,
        );
        let (ex, ey) = ((p3x - p2x) / r3, (p3y - p2y) / r3);
        let (cx, cy) = (p2x + rcx * ex - rcy * ey, p2y + rcx * ey + rcy * ex);
        let (c, s) = (th0.cos(), th0.sin());
        let (wx, wy) = (x0 + c * cx - s * cy, y0 + s * cx + c * cy);
        total += (wx - px).powi(2) + (wy - py).powi(2);
    }
    total
}

/// A design file's values, by name.
fn design_values(path: &Path) -> (toml::Table, f64) {
    let t: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    let values = t["values"].as_table().unwrap().clone();
    let branch = t["modes"]["branch"].as_integer().unwrap() as f64;
    (values, branch)
}

/// The published values of a case, from the shipped copy of fourbar-cases.json.
fn published(case: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(repo().join("problems/fourbar/cases.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let map = v["cases"][case]["published"].as_object().unwrap();
    map.values().map(|x| x.as_f64().unwrap()).collect()
}

/// A design file's four-bar vector (r1 r2 r3 r4 rcx rcy x0 y0 theta0, theta0 in rad), its
/// branch, its points and each point's crank angle (rad).
#[allow(clippy::type_complexity)]
fn point_design(design: &Path) -> ([f64; 9], f64, Vec<(f64, f64)>, Vec<f64>) {
    let (v, branch) = design_values(design);
    let get = |k: &str| v[k].as_float().unwrap();
    let x = [
        get("r1"),
        get("r2"),
        get("r3"),
        get("r4"),
        get("rcx"),
        get("rcy"),
        get("O2.x"),
        get("O2.y"),
        get("theta0").to_radians(),
    ];
    let t: toml::Table = std::fs::read_to_string(design).unwrap().parse().unwrap();
    let points: Vec<(f64, f64)> = t["target"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_float().unwrap(), p[1].as_float().unwrap()))
        .collect();
    let angles: Vec<f64> = t["target"]["crank_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_float().unwrap().to_radians())
        .collect();
    (x, branch, points, angles)
}

/// `exosynth analyse` of a point design: the sum of squares it prints.
fn analysed_sum_sq(design: &Path, out: &Path) -> f64 {
    let analysed = ok(&exosynth(
        &[
            "analyse",
            design.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    ));
    let line = analysed
        .lines()
        .find(|l| l.starts_with("sum of squares"))
        .unwrap();
    line.trim_start_matches("sum of squares ").parse().unwrap()
}

/// The four classic cases, timed and untimed, as shipped (which
/// shipped_mechanism_results_are_regenerated_bit_for_bit proves the code gives): each best
/// design re-checked by `exosynth analyse` and by a textbook closed form of the four-bar
/// written here (circle intersection, independent of the topology file and the dyad solver).
/// The timed cases reach the best-known value within 1 %; the line below the best published
/// value, with the crank the shortest link; the ellipse the best-known value within 1.5 %. The
/// constraints hold: Grashof's condition, and the free angles in cyclic order within a turn
/// (the ellipse's closing point exactly one turn after its first).
#[test]
fn the_point_target_benchmarks_reach_the_best_known_values() {
    let out = tempfile::tempdir().unwrap();
    for (problem, case) in [
        ("fourbar-arc-5", "arc_5_points_prescribed_timing"),
        (
            "fourbar-closed-18",
            "closed_curve_18_points_20_degree_steps",
        ),
        ("fourbar-line-6", "vertical_line_6_points_free_timing"),
        ("fourbar-ellipse-10", "ellipse_10_points_free_timing"),
    ] {
        let design = repo().join("results").join(problem).join("design-1.toml");
        let (x, branch, points, angles) = point_design(&design);
        let hand = closed_form_sum_sq(&x, branch, &points, &angles);
        let bound = match problem {
            "fourbar-line-6" => published(case).into_iter().fold(f64::INFINITY, f64::min),
            // seed 1 ends in the second of the ellipse's two basins, 1.45 % above the best
            // (8 of seeds 1-10 reach the best: docs/formats.md, "Point targets")
            "fourbar-ellipse-10" => 1.015 * best_known(case),
            _ => 1.01 * best_known(case),
        };
        assert!(hand <= bound, "{problem}: {hand} against {bound}");
        let l = [x[0], x[1], x[2], x[3]];
        let mut s = l;
        s.sort_by(f64::total_cmp);
        assert!(
            s[0] + s[3] <= s[1] + s[2] + 1e-12,
            "{problem}: not Grashof: {l:?}"
        );
        match problem {
            // the angles of a prescribed case are the file's own
            "fourbar-arc-5" => {
                let want = [30.0f64, 45.0, 60.0, 75.0, 90.0];
                for (a, w) in angles.iter().zip(want) {
                    assert!((a.to_degrees() - w).abs() < 1e-9);
                }
            }
            "fourbar-line-6" | "fourbar-ellipse-10" => {
                assert!(angles.windows(2).all(|w| w[1] >= w[0]), "{angles:?}");
                let span = angles[angles.len() - 1] - angles[0];
                assert!(span <= std::f64::consts::TAU + 1e-12, "{angles:?}");
                if problem == "fourbar-line-6" {
                    // the crank turns fully: the shortest of the four links
                    assert_eq!(x[1], s[0], "{l:?}");
                } else {
                    assert_eq!(span, std::f64::consts::TAU, "the closing point");
                }
            }
            _ => {}
        }
        let printed = analysed_sum_sq(&design, out.path());
        assert!(
            (printed - hand).abs() <= 1e-4 * hand.max(1e-15),
            "{problem}: analyse {printed}, hand {hand}"
        );
    }
}

/// The published vector of the ellipse that fourbar-cases.json gives (as W.-Y. Lin's),
/// re-evaluated by the four-bar topology through `exosynth analyse` of a design file holding
/// it, at its own ten crank angles, and by the closed form: both give 4.76647e-3. That is the
/// value published for MUMSA (4.7665e-3), not the 4.019922e-4 the file states for the vector:
/// no permutation of its numbers, branch or sign convention we tried gives 4.0199e-4. The
/// search itself reaches 4.01992e-4 (the_point_target_benchmarks_reach_the_best_known_values).
#[test]
fn the_published_ellipse_vector_re_evaluates_to_its_value() {
    let text = std::fs::read_to_string(repo().join("problems/fourbar/cases.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let case = &v["cases"]["ellipse_10_points_free_timing"];
    let x: Vec<f64> = case["best_known"]["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_f64().unwrap())
        .collect();
    let want = case["published"]["MUMSA"].as_f64().unwrap();
    let points: Vec<(f64, f64)> = case["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    let angles = &x[9..];
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        repo().join("problems/topologies/four-bar.toml"),
        dir.path().join("topology.toml"),
    )
    .unwrap();
    let list = |v: Vec<String>| v.join(", ");
    let design = format!(
        "name = \"lin\"\ntopology = \"topology.toml\"\n[values]\nr1 = {}\nr2 = {}\nr3 = {}\nr4 = {}\nrcx = {}\nrcy = {}\n\"O2.x\" = {}\n\"O2.y\" = {}\ntheta0 = {}\n[modes]\nbranch = {}\n[target]\npoints = [{}]\ncrank_deg = [{}]\n",
        x[0],
        x[1],
        x[2],
        x[3],
        x[4],
        x[5],
        x[6],
        x[7],
        x[8].to_degrees(),
        BRANCH_OF_LIN,
        list(
            points
                .iter()
                .map(|p| format!("[{}, {}]", p.0, p.1))
                .collect()
        ),
        list(angles.iter().map(|a| a.to_degrees().to_string()).collect()),
    );
    let file = dir.path().join("lin.toml");
    std::fs::write(&file, design).unwrap();
    let by_topology = analysed_sum_sq(&file, dir.path());
    let x9: [f64; 9] = x[..9].try_into().unwrap();
    let hand = closed_form_sum_sq(&x9, f64::from(BRANCH_OF_LIN), &points, angles);
    // the published value has 5 digits
    assert!(
        (hand - want).abs() <= 1e-4 * want,
        "closed form {hand} vs {want}"
    );
    // analyse prints 5 significant digits
    assert!(
        (by_topology - hand).abs() <= 1e-4 * hand,
        "topology {by_topology} vs closed form {hand}"
    );
}

/// The assembly of the published ellipse design (the json gives none; the other scores 1140).
const BRANCH_OF_LIN: i32 = 1;

/// The mechanism search on every leg topology, on 1 and on 2 threads: byte-identical files
/// (manifest times aside), a feasible best design, and `analyse` of its design file gives the
/// designs.csv path RMS again.
#[test]
fn every_leg_topology_is_searched_reproducibly_and_its_design_re_checks() {
    for name in [
        "paper-second",
        "paper-first",
        "four-bar-leg",
        "stephenson-leg",
    ] {
        let problem = format!("problems/{name}-synthesis.toml");
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        for (dir, threads) in [(&a, 1), (&b, 2)] {
            let d = dir.path().to_str().unwrap();
            ok(&exosynth(
                &[
                    "optimise",
                    &problem,
                    "--evaluations",
                    "60000",
                    "--out",
                    d,
                    "--quiet",
                ],
                threads,
            ));
        }
        let folder = format!("{name}-synthesis");
        for file in ["designs.csv", "design-1.toml", "topology.toml"] {
            let x = std::fs::read(a.path().join(&folder).join(file)).unwrap();
            let y = std::fs::read(b.path().join(&folder).join(file)).unwrap();
            assert!(x == y, "{name}: {file} differs between 1 and 2 threads");
        }
        let csv = std::fs::read_to_string(a.path().join(&folder).join("designs.csv")).unwrap();
        let mut rows = csv.lines().filter(|l| !l.starts_with('#'));
        let header: Vec<&str> = rows.next().unwrap().split(',').collect();
        let best: Vec<&str> = rows.next().unwrap().split(',').collect();
        let col = |n: &str| best[header.iter().position(|h| *h == n).unwrap()];
        let rms: f64 = col("path_rms_mm").parse().unwrap();
        assert!(rms.is_finite() && rms > 0.0);
        let design = a.path().join(&folder).join("design-1.toml");
        let out = a.path().to_str().unwrap();
        let analysed = ok(&exosynth(
            &["analyse", design.to_str().unwrap(), "--out", out, "--json"],
            1,
        ));
        let v: serde_json::Value = serde_json::from_str(&analysed).unwrap();
        let again = v["fit"]["path_rms_mm"].as_f64().unwrap();
        assert!(
            (again - rms).abs() <= 1e-9 * rms,
            "{name}: analyse gives {again} mm, designs.csv {rms} mm"
        );
    }
}

/// `compare` on two topologies and two heights: one row per run, a plot, a table.
#[test]
fn compare_writes_one_row_per_run_and_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    std::fs::create_dir_all(problems.join("topologies")).unwrap();
    std::fs::create_dir_all(problems.join("gait")).unwrap();
    std::fs::create_dir_all(problems.join("seeds")).unwrap();
    for f in [
        "topologies/four-bar-leg.toml",
        "topologies/paper-second.toml",
        "gait/normative.csv",
        "seeds/four-bar-leg.csv",
        "seeds/paper-second.csv",
    ] {
        std::fs::copy(repo().join("problems").join(f), problems.join(f)).unwrap();
    }
    for p in ["four-bar-leg-synthesis", "paper-second-synthesis"] {
        let text = std::fs::read_to_string(repo().join(format!("problems/{p}.toml"))).unwrap();
        let text = text.replace("evaluations = 1000000", "evaluations = 30000");
        std::fs::write(problems.join(format!("{p}.toml")), text).unwrap();
    }
    std::fs::write(
        problems.join("c.toml"),
        "name = \"c\"\nproblems = [\"four-bar-leg-synthesis.toml\", \"paper-second-synthesis.toml\"]\nheights_mm = [1600.0, 1800.0]\nseeds = [1]\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(["compare", "problems/c.toml", "--out", "out"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let table = ok(&o);
    assert!(table.contains("| four-bar-leg | 3, 4 | 1600 |"), "{table}");
    let csv = std::fs::read_to_string(dir.path().join("out/c/compare.csv")).unwrap();
    let rows: Vec<&str> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 4);
    assert!(rows[0].starts_with("four-bar-leg,3,4,1600,1,"));
    assert!(rows[3].starts_with("paper-second,5,7,1800,1,"));
    assert!(
        std::fs::read_to_string(dir.path().join("out/c/compare.svg"))
            .unwrap()
            .contains("<svg")
    );
}

/// Bad mechanism files exit 2 with one message naming the file, the key and (where it has
/// one) the line.
#[test]
fn bad_mechanism_files_exit_2_naming_file_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    std::fs::create_dir_all(problems.join("topologies")).unwrap();
    std::fs::create_dir_all(problems.join("gait")).unwrap();
    std::fs::create_dir_all(problems.join("fourbar")).unwrap();
    std::fs::create_dir_all(problems.join("seeds")).unwrap();
    for f in [
        "topologies/four-bar-leg.toml",
        "topologies/four-bar.toml",
        "gait/normative.csv",
        "fourbar/arc-5-points.csv",
        "seeds/four-bar-leg.csv",
    ] {
        std::fs::copy(repo().join("problems").join(f), problems.join(f)).unwrap();
    }
    let leg = std::fs::read_to_string(repo().join("problems/four-bar-leg-synthesis.toml")).unwrap();
    let arc = std::fs::read_to_string(repo().join("problems/fourbar-arc-5.toml")).unwrap();
    let topo =
        std::fs::read_to_string(repo().join("problems/topologies/four-bar-leg.toml")).unwrap();
    // The seed file with one named column of its design row changed.
    let seeds = std::fs::read_to_string(repo().join("problems/seeds/four-bar-leg.csv")).unwrap();
    let seed_with = |column: &str, value: &str| {
        let lines: Vec<&str> = seeds.lines().filter(|l| !l.starts_with('#')).collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        let mut row: Vec<&str> = lines[1].split(',').collect();
        row[header.iter().position(|h| *h == column).unwrap()] = value;
        format!("{}\n{}\n", lines[0], row.join(","))
    };
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "seeds/four-bar-leg.csv",
            seeds.replace(",direction", ",dir"),
            "direction",
            "no such column",
        ),
        (
            "seeds/four-bar-leg.csv",
            seed_with("direction", "0.5"),
            "direction",
            "+1 or -1",
        ),
        (
            "seeds/four-bar-leg.csv",
            seed_with("DE", "-5"),
            "DE",
            "cannot be negative",
        ),
        (
            "seeds/four-bar-leg.csv",
            seed_with("FM", "0"),
            "FM",
            "must be positive",
        ),
        (
            "seeds/four-bar-leg.csv",
            seed_with("offset_M_deg", "inf"),
            "offset_M_deg",
            "finite",
        ),
        (
            "p.toml",
            leg.replace("seeds/four-bar-leg.csv", "seeds/none.csv"),
            "seed_designs",
            "no file",
        ),
        (
            "p.toml",
            arc.replacen("\n[", "\nseed_designs = \"seeds/four-bar-leg.csv\"\n\n[", 1),
            "seed_designs",
            "a leg's",
        ),
        (
            "p.toml",
            leg.replace("DE = [5.0", "DQ = [5.0"),
            "free.DQ",
            "no such dimension",
        ),
        (
            "p.toml",
            leg.replace("FE = [20.0, 600.0]", "AF = [20.0, 600.0]"),
            "free.AF",
            "is a module",
        ),
        (
            "p.toml",
            leg.replace("FE = [20.0, 600.0]\n", ""),
            "FE",
            "neither free",
        ),
        (
            "p.toml",
            leg.replace("FM = [350.0, 550.0]", "FM = [350.0, 400.0]"),
            "modules.FM",
            "cannot hold",
        ),
        (
            "p.toml",
            leg.replace("[budget]", "[modes]\nmode_X = 1\n\n[budget]"),
            "modes.mode_X",
            "no such mode",
        ),
        (
            "p.toml",
            leg.replace("topologies/four-bar-leg.toml", "topologies/none.toml"),
            "topology",
            "cannot read",
        ),
        (
            "p.toml",
            arc.replace("timing = \"prescribed\"", "timing = \"sometimes\""),
            "target.timing",
            "prescribed",
        ),
        (
            "p.toml",
            arc.replace("\"r4\"]", "\"rcx\"]"),
            "target.grashof",
            "not a length",
        ),
        (
            "p.toml",
            arc.replace("timing = \"prescribed\"", "timing = \"uniform\""),
            "target.step_deg",
            "missing",
        ),
        (
            "topologies/four-bar-leg.toml",
            topo.replace("mode = \"mode_F\"", "mode = \"mode_F\"\nlimit = \"loose\""),
            "joint[3].limit",
            "knee-band",
        ),
        (
            "topologies/four-bar-leg.toml",
            topo.replace(
                "distance = \"FM\"",
                "distance = \"FM\"\nlimit = \"knee-band\"",
            ),
            "joint[4].limit",
            "only a dyad",
        ),
        (
            "topologies/four-bar-leg.toml",
            topo.replace(
                "mode = \"mode_F\"",
                "mode = \"mode_F\"\nlimit = \"knee-band\"",
            ),
            "joint",
            "at least one must count",
        ),
    ];
    for (file, text, key, reason) in cases {
        let path = problems.join(file);
        let original = std::fs::read_to_string(&path).ok();
        std::fs::write(&path, &text).unwrap();
        let target = if file == "p.toml" {
            "problems/p.toml".to_string()
        } else {
            // a topology error shows through the problem that names it
            std::fs::write(problems.join("q.toml"), &leg).unwrap();
            "problems/q.toml".to_string()
        };
        let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
            .args(["optimise", &target, "--out", "out", "--quiet"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(&format!("`{key}`")), "{key}: {err}");
        assert!(err.contains(reason), "{key}: {err}");
        assert!(
            err.contains(file.rsplit('/').next().unwrap()),
            "{key}: {err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            !dir.path().join("out").exists(),
            "{key}: something was written"
        );
        if let Some(o) = original {
            std::fs::write(&path, o).unwrap();
        }
    }
}

/// `verify` re-checks a mechanism results folder from its own files, and finds a changed value
/// or a changed score.
#[test]
fn verify_rechecks_mechanism_results_and_finds_a_changed_design() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().to_str().unwrap();
    ok(&exosynth(
        &[
            "optimise",
            "problems/fourbar-arc-5.toml",
            "--evaluations",
            "40000",
            "--out",
            o,
            "--quiet",
        ],
        2,
    ));
    let folder = dir.path().join("fourbar-arc-5");
    let clean = ok(&exosynth(&["verify", folder.to_str().unwrap()], 1));
    assert!(clean.contains("0 findings"), "{clean}");
    let design = folder.join("design-2.toml");
    let text = std::fs::read_to_string(&design).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("\"r2\" = "))
        .unwrap()
        .to_string();
    let v: f64 = line.trim_start_matches("\"r2\" = ").parse().unwrap();
    std::fs::write(
        &design,
        text.replace(&line, &format!("\"r2\" = {:?}", v * 1.001)),
    )
    .unwrap();
    let o = exosynth(&["verify", folder.to_str().unwrap()], 1);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(
        out.contains("design-2.toml") && out.contains("r2") && out.contains("sum_sq"),
        "{out}"
    );
}

/// The shipped mechanism results regenerate bit for bit from their problems (the manifest's
/// times aside); the comparison's (5 minutes) by `bash results/regenerate`.
#[test]
fn shipped_mechanism_results_are_regenerated_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().to_str().unwrap();
    for p in [
        "fourbar-arc-5",
        "fourbar-closed-18",
        "fourbar-line-6",
        "fourbar-ellipse-10",
        "four-bar-leg-synthesis",
    ] {
        ok(&exosynth(
            &[
                "optimise",
                &format!("problems/{p}.toml"),
                "--out",
                o,
                "--quiet",
            ],
            2,
        ));
        let shipped = repo().join("results").join(p);
        let mut names: Vec<String> = std::fs::read_dir(&shipped)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "manifest.json")
            .collect();
        names.sort();
        assert!(names.iter().any(|n| n == "design-1.toml"), "{p}: {names:?}");
        for n in names {
            let a = std::fs::read(shipped.join(&n)).unwrap();
            let b = std::fs::read(dir.path().join(p).join(&n)).unwrap();
            assert!(a == b, "{p}/{n} is not what its problem gives");
        }
    }
}

/// A sweep whose variants are topologies: the paper's leg by its own search and a four-bar
/// leg by the mechanism search, side by side for each patient; `verify` re-checks both kinds
/// of job folder.
#[test]
fn a_sweep_may_vary_the_topology() {
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    std::fs::create_dir_all(problems.join("topologies")).unwrap();
    std::fs::create_dir_all(problems.join("gait")).unwrap();
    std::fs::create_dir_all(problems.join("seeds")).unwrap();
    for f in [
        "topologies/four-bar-leg.toml",
        "gait/normative.csv",
        "seeds/leg-designs.csv",
        "seeds/four-bar-leg.csv",
        "leg-synthesis.toml",
        "four-bar-leg-synthesis.toml",
    ] {
        std::fs::copy(repo().join("problems").join(f), problems.join(f)).unwrap();
    }
    std::fs::write(
        problems.join("s.toml"),
        "name = \"s\"\nproblem = \"leg-synthesis.toml\"\nevaluations = 30000\n\n[patients]\nheights_mm = { from = 1600.0, to = 1800.0, step = 200.0 }\n\n[[variants]]\nname = \"paper-second\"\n\n[[variants]]\nname = \"four-bar-leg\"\nproblem = \"four-bar-leg-synthesis.toml\"\n",
    )
    .unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_exosynth"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    ok(&run(&[
        "sweep",
        "problems/s.toml",
        "--out",
        "out",
        "--quiet",
    ]));
    let summary = std::fs::read_to_string(dir.path().join("out/s/summary.csv")).unwrap();
    let rows: Vec<&str> = summary
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 4, "{summary}");
    assert!(
        rows[1].starts_with("h1600,1600,") && rows[1].contains(",four-bar-leg,1,done,"),
        "{}",
        rows[1]
    );
    let job: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/s/h1600/four-bar-leg/job.json")).unwrap(),
    )
    .unwrap();
    assert!(job["best"]["mode_F"].is_i64(), "{job}");
    assert!(job["best"]["parameters"]["FE"].is_f64(), "{job}");
    let leg: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/s/h1600/paper-second/job.json")).unwrap(),
    )
    .unwrap();
    assert!(
        leg["best"]["mode_B"].is_i64() && leg["best"]["mode_G"].is_i64(),
        "{leg}"
    );
    let verified = ok(&run(&["verify", "out/s"]));
    assert!(verified.contains("0 findings"), "{verified}");
}

/// Bad compare files exit 2, naming the file and the key, and write nothing.
#[test]
fn bad_compare_files_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    for sub in ["topologies", "gait", "fourbar", "seeds"] {
        std::fs::create_dir_all(problems.join(sub)).unwrap();
    }
    for f in [
        "topologies/four-bar-leg.toml",
        "topologies/four-bar.toml",
        "gait/normative.csv",
        "fourbar/arc-5-points.csv",
        "seeds/four-bar-leg.csv",
        "four-bar-leg-synthesis.toml",
        "fourbar-arc-5.toml",
    ] {
        std::fs::copy(repo().join("problems").join(f), problems.join(f)).unwrap();
    }
    let good =
        "name = \"c\"\nproblems = [\"four-bar-leg-synthesis.toml\"]\nheights_mm = [1600.0]\n";
    for (text, key, reason) in [
        (
            good.replace("[\"four-bar-leg-synthesis.toml\"]", "[]"),
            "problems",
            "at least one",
        ),
        (
            good.replace("four-bar-leg-synthesis.toml", "fourbar-arc-5.toml"),
            "problems",
            "point target",
        ),
        (
            good.replace(
                "[\"four-bar-leg-synthesis.toml\"]",
                "[\"four-bar-leg-synthesis.toml\", \"four-bar-leg-synthesis.toml\"]",
            ),
            "problems",
            "twice",
        ),
        (good.replace("[1600.0]", "[]"), "heights_mm", "at least one"),
        (
            good.replace("[1600.0]", "[1300.0]"),
            "heights_mm",
            "does not fit",
        ),
        (format!("{good}seeds = [-1]\n"), "seeds", ">= 0"),
        (format!("{good}evaluations = 0\n"), "evaluations", "> 0"),
    ] {
        std::fs::write(problems.join("c.toml"), &text).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
            .args(["compare", "problems/c.toml", "--out", "out", "--quiet"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(
            err.contains("c.toml") && err.contains(&format!("`{key}`")),
            "{key}: {err}"
        );
        assert!(err.contains(reason), "{key}: {err}");
        assert!(!dir.path().join("out").exists());
    }
}

/// A leg problem's seed design reaches the search: at the seed's own patient and a budget far
/// too small to find its basin otherwise, every leg topology's search ends no worse than the
/// seed itself, scored independently of the search (the seed's design file values through
/// `evaluate_aligned`), and the search without the seed ends worse on the Stephenson leg.
#[test]
fn a_seed_design_is_where_a_small_search_starts() {
    use exosynth::fit::evaluate_aligned;
    use exosynth::linkage::Mechanism;
    use exosynth::optimise::optimise;
    use exosynth::problem::{Goal, parse_problem};
    for name in ["four-bar-leg", "stephenson-leg", "paper-first"] {
        let path = repo().join(format!("problems/{name}-synthesis.toml"));
        let mut p = parse_problem(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
        p.budget.evaluations = 20_000;
        let Goal::Leg { patient, .. } = &p.goal else {
            panic!("{name} is a leg problem")
        };
        let target = patient.target().unwrap();
        let sizes = patient.patient().unwrap();
        // the seed designed for this very patient (the others scale, and may be clipped)
        let femur = p.topology.roles.unwrap().femur;
        let seed = p
            .seed_designs
            .as_ref()
            .unwrap()
            .designs
            .iter()
            .find(|s| s.values[femur] == sizes.thigh_mm)
            .unwrap()
            .clone();
        let seed_design = Mechanism {
            topology: p.topology.clone(),
            values: seed.scaled_to(&p.topology, sizes.thigh_mm, sizes.shank_mm),
            modes: seed.modes.clone(),
            forward: p.forward,
            omega_rad_s: p.omega_rad_s,
            schedule: Default::default(),
        };
        let at = p.topology.aligned().unwrap();
        let seed_rms = evaluate_aligned(&seed_design.linkage().unwrap(), at, p.forward, &target)
            .metrics
            .path_rms_mm;
        let out = optimise(&p, Some(&target), &Default::default()).unwrap();
        let best = &out.designs[0];
        assert!(best.feasible(), "{name}");
        assert!(
            best.objective() <= seed_rms + 1e-9,
            "{name}: {} against the seed's {seed_rms}",
            best.objective()
        );
        if name == "stephenson-leg" {
            p.seed_designs = None;
            let alone = optimise(&p, Some(&target), &Default::default()).unwrap();
            assert!(alone.designs[0].objective() > 1.05 * best.objective());
        }
    }
}

/// `optimise --no-seeds` searches without the problem's seed designs, says so in the line that
/// reproduces the run, and leaves them out of the manifest; on the Stephenson leg at a small
/// budget that costs path (the seeded search ends better).
#[test]
fn no_seeds_searches_without_the_seed_designs() {
    let dir = tempfile::tempdir().unwrap();
    let rms = |flag: Option<&str>, out: &str| {
        let out = dir.path().join(out);
        let mut args = vec![
            "optimise",
            "problems/stephenson-leg-synthesis.toml",
            "--evaluations",
            "20000",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(flag);
        ok(&exosynth(&args, 2));
        let folder = out.join("stephenson-leg-synthesis");
        let csv = std::fs::read_to_string(folder.join("designs.csv")).unwrap();
        let manifest = std::fs::read_to_string(folder.join("manifest.json")).unwrap();
        let first = csv.lines().next().unwrap().to_string();
        let row = csv.lines().nth(2).unwrap().to_string();
        let rms: f64 = row.split(',').nth(3).unwrap().parse().unwrap();
        (rms, first, manifest)
    };
    let (seeded, line, manifest) = rms(None, "a");
    assert!(!line.contains("--no-seeds") && manifest.contains("\"seed_designs\""));
    let (alone, line, manifest) = rms(Some("--no-seeds"), "b");
    assert!(line.contains("--no-seeds"), "{line}");
    assert!(!manifest.contains("\"seed_designs\""));
    assert!(alone > 1.05 * seeded, "{alone} against {seeded}");
}

/// A leg design file of the paper's leg names its topology file, copied beside it byte for
/// byte from the built-in `paper-second`; the same design naming the built-in leg by name (no
/// file) analyses to the same fit, and so does the paper-second file of problems/.
#[test]
fn leg_design_files_name_the_built_in_paper_second() {
    let shipped = repo().join("results/leg-synthesis");
    let text = std::fs::read_to_string(shipped.join("design-1.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("topology = "))
        .expect("a leg design file names its topology");
    assert!(line.starts_with("topology = \"topology.toml\""), "{line}");
    assert!(line.ends_with("# paper-second"), "{line}");
    let copied = std::fs::read(shipped.join("topology.toml")).unwrap();
    let built_in = std::fs::read(repo().join("problems/topologies/paper-second.toml")).unwrap();
    assert!(copied == built_in, "topology.toml is not paper-second.toml");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(shipped.join("gait.csv"), d.join("gait.csv")).unwrap();
    std::fs::copy(shipped.join("topology.toml"), d.join("topology.toml")).unwrap();
    std::fs::copy(
        repo().join("problems/topologies/paper-second.toml"),
        d.join("paper-second.toml"),
    )
    .unwrap();
    std::fs::write(d.join("with.toml"), &text).unwrap();
    std::fs::write(
        d.join("by-name.toml"),
        text.replace(line, "topology = \"paper-second\""),
    )
    .unwrap();
    std::fs::write(
        d.join("problems-file.toml"),
        text.replace(line, "topology = \"paper-second.toml\""),
    )
    .unwrap();
    let out = d.join("out");
    let leg_rms = |file: &str| -> f64 {
        let o = ok(&exosynth(
            &[
                "analyse",
                d.join(file).to_str().unwrap(),
                "--json",
                "--out",
                out.to_str().unwrap(),
            ],
            1,
        ));
        let j: serde_json::Value = serde_json::from_str(&o).unwrap();
        j["fit"]["path_rms_mm"].as_f64().unwrap()
    };
    let with = leg_rms("with.toml");
    assert_eq!(with, leg_rms("by-name.toml"));
    assert_eq!(with, leg_rms("problems-file.toml"));
    // designs.csv's figure, independently of the design file
    let csv = std::fs::read_to_string(shipped.join("designs.csv")).unwrap();
    let mut rows = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let first: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "path_rms_mm").unwrap();
    let listed: f64 = first[col].parse().unwrap();
    assert!(
        (with - listed).abs() <= 1e-9 * listed,
        "{with} against {listed}"
    );
    // a synthesis problem of the leg may name it too, and is the same problem
    let problem = std::fs::read_to_string(repo().join("problems/leg-synthesis.toml"))
        .unwrap()
        .replace("evaluations = 2000000", "evaluations = 3000");
    let folder = repo().join("problems");
    let named = format!("topology = \"paper-second\"\n{problem}");
    for (name, body) in [("plain", &problem), ("named", &named)] {
        let f = d.join(format!("{name}.toml"));
        // the gait and seeds it names are found next to it
        std::fs::write(
            &f,
            body.replace("\"gait/", &format!("\"{}/gait/", folder.display()))
                .replace("\"seeds/", &format!("\"{}/seeds/", folder.display()))
                .replace("name = \"leg-synthesis\"", &format!("name = \"{name}\"")),
        )
        .unwrap();
        ok(&exosynth(
            &[
                "optimise",
                f.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ],
            2,
        ));
    }
    let table = |name: &str| -> Vec<String> {
        std::fs::read_to_string(out.join(name).join("designs.csv"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(String::from)
            .collect()
    };
    assert_eq!(table("plain"), table("named"));
    // the library refuses another topology in a file of the leg's own keys
    let other = text.replace(line, "topology = \"four-bar.toml\"");
    let e = exosynth::problem::parse_design(d.join("with.toml"), &other).unwrap_err();
    assert_eq!(
        (e.key.as_deref(), e.line),
        (Some("topology"), Some(4)),
        "{e}"
    );
}

/// Bad free-timing targets exit 2 with one message naming the file, the key and the reason,
/// and write nothing: a crank_deg column, fewer than 3 distinct points, a point equal to the
/// one before it, a closing point that is not the first, `closes` on another timing, and a
/// step with a free timing.
#[test]
fn bad_free_timing_targets_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    std::fs::create_dir_all(problems.join("topologies")).unwrap();
    std::fs::create_dir_all(problems.join("fourbar")).unwrap();
    std::fs::copy(
        repo().join("problems/topologies/four-bar.toml"),
        problems.join("topologies/four-bar.toml"),
    )
    .unwrap();
    let line = std::fs::read_to_string(repo().join("problems/fourbar-line-6.toml")).unwrap();
    let points = "x,y\n20,20\n20,25\n20,30\n20,35\n";
    let closed = line.replace("timing = \"free\"", "timing = \"free\"\ncloses = true");
    let cases: Vec<(&str, String, &str, &str, &str)> = vec![
        (
            "x,y,crank_deg\n20,20,0\n20,25,10\n20,30,20\n",
            line.clone(),
            "line-6-points.csv",
            "crank_deg",
            "searches the crank angles",
        ),
        (
            "x,y\n20,20\n20,25\n",
            line.clone(),
            "line-6-points.csv",
            "points",
            "at least 3 distinct",
        ),
        (
            "x,y\n20,20\n20,25\n20,25\n20,30\n",
            line.clone(),
            "line-6-points.csv:4",
            "points",
            "equals the one before",
        ),
        (
            "x,y\n20,20\n20,25\n20,30\n20,20\n",
            line.clone(),
            "line-6-points.csv:5",
            "points",
            "closes = true",
        ),
        (
            "x,y\n20,20\n20,25\n20,30\n20,35\n",
            closed.clone(),
            "line-6-points.csv:5",
            "points",
            "must repeat the first",
        ),
        (
            "x,y\n20,20\n20,25\n20,20\n",
            closed,
            "line-6-points.csv",
            "points",
            "at least 3 distinct",
        ),
        (
            points,
            line.replace(
                "timing = \"free\"",
                "timing = \"uniform\"\nstep_deg = 10.0\ncloses = true",
            ),
            "p.toml",
            "target.closes",
            "only a \"free\" timing",
        ),
        (
            points,
            line.replace("timing = \"free\"", "timing = \"free\"\nstep_deg = 10.0"),
            "p.toml",
            "target.step_deg",
            "remove step_deg",
        ),
    ];
    for (csv, problem, file, key, reason) in cases {
        std::fs::write(problems.join("fourbar/line-6-points.csv"), csv).unwrap();
        std::fs::write(problems.join("p.toml"), &problem).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
            .args(["optimise", "problems/p.toml", "--out", "out", "--quiet"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(&format!("`{key}`")), "{key}: {err}");
        assert!(err.contains(reason), "{key}: {err}");
        assert!(err.contains(file), "{file}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            !dir.path().join("out").exists(),
            "{key}: something was written"
        );
    }
}

/// `verify` re-checks a free timing's crank angles: a changed `crank_deg_3` in designs.csv is
/// found, against the design file's angles.
#[test]
fn verify_re_checks_each_points_crank_angle() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("fourbar-line-6");
    std::fs::create_dir_all(&folder).unwrap();
    for e in std::fs::read_dir(repo().join("results/fourbar-line-6")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), folder.join(e.file_name())).unwrap();
    }
    let check = |expect: &str| {
        let o = exosynth(&["verify", folder.to_str().unwrap()], 1);
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(out.contains(expect), "{out}");
    };
    check("verified 5 designs: 0 findings");
    let csv = std::fs::read_to_string(folder.join("designs.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[1].split(',').collect();
    let i = header.iter().position(|h| *h == "crank_deg_3").unwrap();
    let mut row: Vec<String> = lines[2].split(',').map(String::from).collect();
    row[i] = format!("{:?}", row[i].parse::<f64>().unwrap() + 0.5);
    let changed = csv.replacen(lines[2], &row.join(","), 1);
    std::fs::write(folder.join("designs.csv"), changed).unwrap();
    check("crank_deg_3: recomputed");
    check("1 findings");
}
