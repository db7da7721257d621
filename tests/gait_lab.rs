//! `exosynth gait import` of OpenSim motion files, on fixtures written here from the
//! normative cycle (a few strides with stride-time variation and noise): the imported table
//! recovers the cycle, the unit and knee-sign conventions give one table, and bad files are
//! refused naming file and label.

mod common;
use common::Rng;

use exosynth::gait::GaitTable;
use std::f64::consts::TAU;
use std::path::Path;
use std::process::{Command, Output};

fn normative() -> GaitTable {
    GaitTable::parse("normative.csv", exosynth::gait::NORMATIVE_CSV).unwrap()
}

/// How a fixture writes its angles.
#[derive(Clone, Copy)]
struct Style {
    radians: bool,
    knee_negative: bool,
    noise_deg: f64,
}

/// A .mot of 6 strides of the normative cycle (stride time 1.1 s +- 10 %), 100 Hz, both
/// sides (the left half a cycle later), pelvis_tilt posterior-positive as OpenSim writes it.
fn mot(style: Style) -> String {
    let table = normative();
    let (hip, knee) = table.splines();
    let tilt = table.pelvic_tilt_deg.clone().unwrap();
    let tilt_at = |p: f64| {
        let n = tilt.len();
        let x = p.rem_euclid(1.0) * n as f64;
        let (i, w) = (x.floor() as usize % n, x.fract());
        tilt[i] * (1.0 - w) + tilt[(i + 1) % n] * w
    };
    let mut rng = Rng(11);
    let durations: Vec<f64> = (0..6)
        .map(|_| 1.1 * (1.0 + 0.1 * (2.0 * rng.next() - 1.0)))
        .collect();
    let unit = if style.radians {
        1.0f64.to_radians()
    } else {
        1.0
    };
    let k = if style.knee_negative { -1.0 } else { 1.0 };
    let mut s = String::new();
    let (mut t, mut start, mut stride) = (0.0f64, 0.0, 0);
    while stride < durations.len() {
        let p = (t - start) / durations[stride];
        let mut noise = || style.noise_deg * rng.normal();
        let row = [
            -tilt_at(p) + noise(),
            hip.eval(p) + noise(),
            k * (knee.eval(p) + noise()),
            hip.eval(p + 0.5) + noise(),
            k * (knee.eval(p + 0.5) + noise()),
        ];
        let cells: Vec<String> = row.iter().map(|v| format!("{:.8}", v * unit)).collect();
        s += &format!("{t:.4}\t{}\n", cells.join("\t"));
        t += 0.01;
        if t - start >= durations[stride] {
            start += durations[stride];
            stride += 1;
        }
    }
    format!(
        "walk\nversion=1\nnRows={}\nnColumns=6\ninDegrees={}\nendheader\ntime\tpelvis_tilt\thip_flexion_r\tknee_angle_r\thip_flexion_l\tknee_angle_l\n{s}",
        s.lines().count(),
        if style.radians { "no" } else { "yes" }
    )
}

fn exosynth(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run exosynth")
}

fn import(dir: &Path, text: &str, name: &str, extra: &[&str]) -> (Output, Option<GaitTable>) {
    std::fs::write(dir.join(name), text).unwrap();
    let out = format!("{name}.csv");
    let mut args = vec!["gait", "import", name, "-o", &out];
    args.extend(extra);
    let o = exosynth(dir, &args);
    let table = GaitTable::from_path(dir.join(&out)).ok();
    (o, table)
}

/// RMS distance (deg) of a table from the normative cycle at the best phase shift (the
/// import cuts at mid-swing, not at foot strike).
fn misfit(t: &GaitTable) -> f64 {
    let (hip, knee) = normative().splines();
    let at = |shift: f64| -> f64 {
        let e: f64 = (0..t.len())
            .map(|k| {
                let p = t.phase[k] + shift;
                (hip.eval(p) - t.hip_deg[k]).powi(2) + (knee.eval(p) - t.knee_deg[k]).powi(2)
            })
            .sum();
        (e / (2.0 * t.len() as f64)).sqrt()
    };
    (0..2000)
        .map(|i| at(i as f64 / 2000.0))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_motion_file_imports_back_to_its_generating_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let style = Style {
        radians: false,
        knee_negative: false,
        noise_deg: 1.0,
    };
    let (o, table) = import(dir.path(), &mot(style), "walk.mot", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = table.unwrap();
    let m = misfit(&t);
    assert!(m < 1.0, "imported cycle is {m} deg RMS from the generator");
    // the pelvis becomes anterior tilt: the normative table's own range, sign and all
    let tilt = t.pelvic_tilt_deg.as_ref().expect("a pelvic tilt column");
    let mean = tilt.iter().sum::<f64>() / tilt.len() as f64;
    let norm = normative().pelvic_tilt_deg.unwrap();
    let norm_mean = norm.iter().sum::<f64>() / norm.len() as f64;
    assert!((mean - norm_mean).abs() < 0.5, "{mean} vs {norm_mean}");
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("no gait events"), "{said}");
    assert!(said.contains("averaged"), "{said}");
    assert!(
        std::fs::read_to_string(dir.path().join("walk.mot.svg"))
            .unwrap()
            .contains("<svg")
    );
    // the left side is the same cycle half a stride later
    let (o, left) = import(dir.path(), &mot(style), "walk.mot", &["--side", "left"]);
    assert!(o.status.success());
    assert!(misfit(&left.unwrap()) < 1.0);
}

#[test]
fn radians_and_a_negative_knee_give_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let exact = |radians, knee_negative| Style {
        radians,
        knee_negative,
        noise_deg: 0.0,
    };
    let (_, plain) = import(dir.path(), &mot(exact(false, false)), "a.mot", &[]);
    let (o, rad) = import(dir.path(), &mot(exact(true, false)), "b.mot", &[]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("radians, converted"));
    let (o, neg) = import(dir.path(), &mot(exact(false, true)), "c.sto", &[]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("negative, sign flipped"));
    let (o, forced) = import(
        dir.path(),
        &mot(exact(true, true)),
        "d.mot",
        &["--knee-sign", "negative"],
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("as the command line says"));
    let plain = plain.unwrap();
    for other in [rad.unwrap(), neg.unwrap(), forced.unwrap()] {
        for k in 0..plain.len() {
            // 8 decimals of radians in the file: agreement to 1e-4 deg
            assert!((plain.hip_deg[k] - other.hip_deg[k]).abs() < 1e-4);
            assert!((plain.knee_deg[k] - other.knee_deg[k]).abs() < 1e-4);
        }
    }
    // and a wrong sign forced on the command line is not silently corrected
    let (_, wrong) = import(
        dir.path(),
        &mot(exact(false, true)),
        "e.mot",
        &["--knee-sign", "positive"],
    );
    assert!(wrong.unwrap().knee_deg.iter().all(|k| *k < 1.0));
}

#[test]
fn bad_motion_files_exit_2_naming_file_and_label() {
    let dir = tempfile::tempdir().unwrap();
    let good = mot(Style {
        radians: false,
        knee_negative: false,
        noise_deg: 0.0,
    });
    let nan_knee: String = good
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i > 6 {
                let mut c: Vec<&str> = l.split('\t').collect();
                c[3] = "NaN";
                c.join("\t")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let cases: Vec<(&str, String, &[&str], &str)> = vec![
        ("a.mot", good.replace("endheader\n", ""), &[], "endheader"),
        (
            "b.mot",
            good.replace("hip_flexion_r", "hip_flex_r"),
            &[],
            "hip_flexion_r",
        ),
        ("c.mot", nan_knee, &[], "knee_angle_r"),
        (
            "d.mot",
            good.replace("inDegrees=yes", "inDegrees=maybe"),
            &[],
            "inDegrees",
        ),
        (
            "e.mot",
            good.replacen("0.0100\t", "0.0000\t", 1),
            &[],
            "time",
        ),
        ("f.txt", good.clone(), &[], ".mot and .sto"),
        (
            "g.mot",
            good.lines().take(60).collect::<Vec<_>>().join("\n"),
            &[],
            "truncated",
        ),
        (
            "g2.mot",
            good.lines()
                .take(60)
                .collect::<Vec<_>>()
                .join("\n")
                .replacen(
                    &format!("nRows={}", good.lines().count() - 7),
                    "nRows=53",
                    1,
                ),
            &[],
            "at least 3",
        ),
    ];
    for (name, text, extra, fragment) in cases {
        let (o, table) = import(dir.path(), &text, name, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(fragment), "{name}: {err}");
        assert!(table.is_none(), "{name}: a table was written");
    }
    // the missing label's message lists the columns that are there
    let (o, _) = import(
        dir.path(),
        &good.replace("hip_flexion_r", "hip_flex_r"),
        "h.mot",
        &[],
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("hip_flex_r, knee_angle_r"));
}

// ---- C3D, fixtures written with c3dio's own writer ----

use c3dio::prelude::*;
use c3dio::{Event, MarkerPoint};

const THIGH_MM: f64 = 432.1;
const SHANK_MM: f64 = 421.7;

/// A Plug-in Gait trial of `strides` left strides (stride time 1.1 s +- 10 %), 100 Hz: the
/// angles, the left joint centres (thigh and shank of known length, 0.5 mm noise), and a
/// "Foot Strike"/"Left" event at each stride's start when `events`.
fn c3d_trial(path: &Path, strides: usize, events: bool, labels: &[&str]) {
    let table = normative();
    let (hip, knee) = table.splines();
    let mut rng = Rng(5);
    let durations: Vec<f64> = (0..strides)
        .map(|_| 1.1 * (1.0 + 0.1 * (2.0 * rng.next() - 1.0)))
        .collect();
    let mut rows: Vec<Vec<[f32; 3]>> = Vec::new();
    let mut strikes = vec![0.0];
    let (mut t, mut start, mut stride) = (0.0f64, 0.0, 0);
    while stride < strides {
        let p = (t - start) / durations[stride];
        let (h, k) = (
            hip.eval(p) + 0.5 * rng.normal(),
            knee.eval(p) + 0.5 * rng.normal(),
        );
        let (hr, sr) = (h.to_radians(), (h - k).to_radians());
        let fep = [10.0 * t, 0.0, 900.0];
        let feo = [
            fep[0] + THIGH_MM * hr.sin(),
            0.0,
            fep[2] - THIGH_MM * hr.cos(),
        ];
        let tio = [
            feo[0] + SHANK_MM * sr.sin(),
            0.0,
            feo[2] - SHANK_MM * sr.cos(),
        ];
        let mut jitter = |q: [f64; 3]| q.map(|v| (v + 0.5 * rng.normal()) as f32);
        let mut row = vec![[h as f32, 0.0, 0.0], [k as f32, 0.0, 0.0], [10.0, 0.0, 0.0]];
        row.extend([jitter(fep), jitter(feo), jitter(tio)]);
        rows.push(row);
        t += 0.01;
        if t - start >= durations[stride] {
            start += durations[stride];
            stride += 1;
            strikes.push(start);
        }
    }
    let mut c = C3d::new();
    for g in [
        "POINT",
        "ANALOG",
        "FORCE_PLATFORM",
        "EVENT",
        "EVENT_CONTEXT",
        "MANUFACTURER",
        "SEG",
        "TRIAL",
        "SUBJECTS",
        "PROCESSING",
    ] {
        c.parameters.insert_group(g, String::new());
    }
    c.points.labels = labels.iter().map(|l| l.to_string()).collect();
    c.points.descriptions = vec![String::new(); labels.len()];
    c.points.frame_rate = 100.0;
    c.points.scale_factor = 1.0;
    c.points.format = c3dio::DataFormat::Float;
    c.points.units = ['m', 'm', ' ', ' '];
    let mut g = grid::Grid::new(rows.len(), labels.len());
    for (f, row) in rows.iter().enumerate() {
        for (j, p) in row.iter().enumerate().take(labels.len()) {
            g[(f, j)] = MarkerPoint {
                point: *p,
                residual: 0.0,
                cameras: [false; 7],
            };
        }
    }
    c.points.points = g;
    c.points.first_frame = 1;
    c.points.last_frame = rows.len() as u16;
    if events {
        c.events.supports_events_labels = true;
        for s in &strikes {
            let mut e = Event::new();
            e.label = "Foot Strike".into();
            e.context = "Left".into();
            e.time = *s as f32;
            e.id = ['L', 'F', 'S', ' '];
            c.events.push(e);
        }
    }
    c.parameters.insert(
        "PROCESSING",
        "Bodymass",
        Parameter::floats(vec![71.5]).unwrap(),
    );
    c.parameters.insert(
        "PROCESSING",
        "Height",
        Parameter::floats(vec![1762.0]).unwrap(),
    );
    c.write_path(path.to_path_buf()).unwrap();
}

/// The stride times `c3d_trial` draws for `strides` strides (its generator, first draws).
fn durations(strides: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    (0..strides)
        .map(|_| 1.1 * (1.0 + 0.1 * (2.0 * rng.next() - 1.0)))
        .collect()
}

const PIG: [&str; 6] = [
    "LHipAngles",
    "LKneeAngles",
    "LPelvisAngles",
    "LFEP",
    "LFEO",
    "LTIO",
];

#[test]
fn a_c3d_trial_imports_its_cycle_and_the_patients_own_segments() {
    let dir = tempfile::tempdir().unwrap();
    c3d_trial(&dir.path().join("trial.c3d"), 3, true, &PIG);
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            "trial.c3d",
            "-o",
            "mean.csv",
            "--side",
            "left",
        ],
    );
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(said.contains("left foot strikes"), "{said}");
    assert!(said.contains("averaged 3 strides"), "{said}");
    let t = GaitTable::from_path(dir.path().join("mean.csv")).unwrap();
    // cut at foot strike, as the table is: no phase shift needed
    let (hip, knee) = normative().splines();
    let e: f64 = (0..t.len())
        .map(|k| {
            (hip.eval(t.phase[k]) - t.hip_deg[k]).powi(2)
                + (knee.eval(t.phase[k]) - t.knee_deg[k]).powi(2)
        })
        .sum();
    let rms = (e / (2.0 * t.len() as f64)).sqrt();
    assert!(rms < 1.0, "{rms} deg RMS from the generator");
    assert!(
        t.pelvic_tilt_deg
            .as_ref()
            .unwrap()
            .iter()
            .all(|v| (v - 10.0).abs() < 1e-4)
    );
    // the patient file: the segments within 1 mm, the subject's height, the table
    let p = std::fs::read_to_string(dir.path().join("mean.patient.toml")).unwrap();
    let v: toml::Table = toml::from_str(&p).unwrap();
    let thigh = v["patient"]["thigh_mm"].as_float().unwrap();
    let shank = v["patient"]["shank_mm"].as_float().unwrap();
    assert!(
        (thigh - THIGH_MM).abs() < 1.0 && (shank - SHANK_MM).abs() < 1.0,
        "{thigh} {shank}"
    );
    assert_eq!(v["patient"]["height_mm"].as_float(), Some(1762.0));
    assert_eq!(v["patient"]["gait"].as_str(), Some("mean.csv"));
    assert!(p.contains("mass_kg = 71.5"));
    // the patient section is one a leg design file accepts
    let leg = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper-leg.toml"),
    )
    .unwrap();
    let at = leg.find("[patient]").unwrap();
    let end = leg[at..].find("\n\n").map_or(leg.len(), |e| at + e);
    std::fs::write(
        dir.path().join("leg.toml"),
        format!(
            "{}{}{}",
            &leg[..at],
            p.replace("# mass_kg", "mass_kg"),
            &leg[end..]
        ),
    )
    .unwrap();
    let o = exosynth(dir.path(), &["analyse", "leg.toml"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_c3d_without_events_still_imports() {
    let dir = tempfile::tempdir().unwrap();
    c3d_trial(&dir.path().join("free.c3d"), 5, false, &PIG);
    let o = exosynth(
        dir.path(),
        &[
            "gait", "import", "free.c3d", "-o", "m.csv", "--side", "left",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("no gait events"));
    assert!(misfit(&GaitTable::from_path(dir.path().join("m.csv")).unwrap()) < 1.0);
}

#[test]
fn bad_c3d_files_exit_2_naming_file_and_label() {
    let dir = tempfile::tempdir().unwrap();
    c3d_trial(&dir.path().join("good.c3d"), 3, true, &PIG);
    let bytes = std::fs::read(dir.path().join("good.c3d")).unwrap();
    std::fs::write(dir.path().join("cut.c3d"), &bytes[..bytes.len() - 2048]).unwrap();
    std::fs::write(dir.path().join("junk.c3d"), b"not a c3d file at all").unwrap();
    c3d_trial(
        &dir.path().join("markers.c3d"),
        3,
        true,
        &["LASI", "RASI", "LKNE"],
    );
    // right-side angles, but only left foot strikes
    let right = [
        "RHipAngles",
        "RKneeAngles",
        "RPelvisAngles",
        "RFEP",
        "RFEO",
        "RTIO",
    ];
    c3d_trial(&dir.path().join("right.c3d"), 3, true, &right);
    let cases: [(&str, &str, &str); 4] = [
        ("cut.c3d", "left", "truncated"),
        ("junk.c3d", "left", "not a readable C3D"),
        ("markers.c3d", "left", "LHipAngles"),
        ("right.c3d", "right", "Foot Strike"),
    ];
    for (file, side, fragment) in cases {
        let o = exosynth(
            dir.path(),
            &["gait", "import", file, "-o", "x.csv", "--side", side],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(
            err.contains(file) && err.contains(fragment),
            "{file}: {err}"
        );
        assert!(
            !dir.path().join("x.csv").exists(),
            "{file}: a table was written"
        );
    }
    // the missing labels' message lists those there
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            "markers.c3d",
            "-o",
            "x.csv",
            "--side",
            "left",
        ],
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("LASI, RASI, LKNE"));
}

// ---- lab files named directly by problems and patient lists ----

/// A scratch folder with two left C3D trials of one patient and the leg problem files.
fn lab_folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    c3d_trial(&dir.path().join("t1.c3d"), 2, true, &PIG);
    c3d_trial(&dir.path().join("t2.c3d"), 3, true, &PIG);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in [
        "paper-leg.toml",
        "leg-synthesis.toml",
        "seeds/leg-designs.csv",
        "gait/normative.csv",
    ] {
        let to = dir.path().join(f);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(repo.join("problems").join(f), to).unwrap();
    }
    dir
}

fn with_gait(dir: &Path, name: &str, gait: &str) {
    let leg = std::fs::read_to_string(dir.join("paper-leg.toml")).unwrap();
    std::fs::write(
        dir.join(name),
        leg.replace("gait = \"gait/normative.csv\"", gait),
    )
    .unwrap();
}

#[test]
fn a_design_file_may_name_lab_trials_which_are_pooled_as_gait_import_pools_them() {
    let dir = lab_folder();
    let o = exosynth(
        dir.path(),
        &[
            "gait", "import", "t1.c3d", "t2.c3d", "-o", "m.csv", "--side", "left",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("averaged 5 strides"));
    with_gait(dir.path(), "by-table.toml", "gait = \"m.csv\"");
    with_gait(
        dir.path(),
        "by-lab.toml",
        "gait = [\"t1.c3d\", \"t2.c3d\"]\nside = \"left\"",
    );
    let rms = |file: &str| -> f64 {
        let o = exosynth(dir.path(), &["analyse", file, "--json"]);
        assert!(
            o.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["fit"]["path_rms_mm"].as_f64().unwrap()
    };
    assert_eq!(rms("by-table.toml"), rms("by-lab.toml"));
    // the forces are also given at the patient's own cadence: 60 / the trials' mean stride time
    // (paper-leg.toml's own cadence key taken out: a file's cadence comes first)
    let own = std::fs::read_to_string(dir.path().join("by-lab.toml"))
        .unwrap()
        .replace("cadence_strides_per_min = 51.06", "");
    std::fs::write(dir.path().join("own.toml"), own).unwrap();
    let o = exosynth(dir.path(), &["analyse", "own.toml", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let omega = v["forces"]["at_cadence"]["omega_rad_s"].as_f64().unwrap();
    let strides: Vec<f64> = [(2usize, 5u64), (3, 5)]
        .iter()
        .flat_map(|&(n, seed)| durations(n, seed))
        .collect();
    let mean = strides.iter().sum::<f64>() / strides.len() as f64;
    // event times are f32 in a C3D file: agreement to about 1e-7
    assert!(
        (omega / (TAU / mean) - 1.0).abs() < 1e-6,
        "{omega} vs {}",
        TAU / mean
    );
    // the command line names them too
    let o = exosynth(
        dir.path(),
        &[
            "analyse",
            "paper-leg.toml",
            "--json",
            "--gait",
            "t1.c3d",
            "--gait",
            "t2.c3d",
            "--side",
            "left",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let patient_rms = v["fit"]["path_rms_mm"].as_f64().unwrap();
    assert!(patient_rms.is_finite());
}

#[test]
fn lab_files_without_a_side_or_mixed_with_a_table_are_refused() {
    let dir = lab_folder();
    std::fs::write(dir.path().join("g.csv"), exosynth::gait::NORMATIVE_CSV).unwrap();
    let cases = [
        ("a.toml", "gait = \"t1.c3d\"", "side"),
        (
            "b.toml",
            "gait = [\"t1.c3d\", \"g.csv\"]\nside = \"left\"",
            "mixes",
        ),
        ("c.toml", "gait = \"t1.c3d\"\nside = \"up\"", "patient.side"),
        (
            "d.toml",
            "gait = \"g.csv\"\nside = \"left\"",
            "not gait tables",
        ),
        (
            "e.toml",
            "gait = [\"t1.c3d\", \"t2.c3d\"]\nside = \"right\"",
            "RHipAngles",
        ),
    ];
    for (name, gait, fragment) in cases {
        with_gait(dir.path(), name, gait);
        let o = exosynth(dir.path(), &["analyse", name, "--out", "out"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(fragment), "{name}: {err}");
        assert!(
            !dir.path().join("out").exists(),
            "{name}: something was written"
        );
    }
}

#[test]
fn a_patient_list_may_point_at_the_labs_files() {
    let dir = lab_folder();
    let sweep = "name = \"lab-sweep\"\nproblem = \"leg-synthesis.toml\"\nseeds = [1]\nevaluations = 1000\n\n[patients]\ncsv = \"patients.csv\"\n";
    std::fs::write(dir.path().join("sweep.toml"), sweep).unwrap();
    let parse = |csv: &str| {
        std::fs::write(dir.path().join("patients.csv"), csv).unwrap();
        let path = dir.path().join("sweep.toml");
        exosynth::sweep::parse_sweep(&path, sweep)
    };
    let s =
        parse("id,height_mm,gait_file,side\nanna,1700,t1.c3d;t2.c3d,left\nben,1800,,\n").unwrap();
    let jobs = s.jobs();
    assert!(
        matches!(&jobs[0].patient.gait, Some(exosynth::problem::GaitSource::Lab { files, .. }) if files.len() == 2)
    );
    assert!(jobs[1].patient.gait.is_none());
    // checked before any job starts: a side without foot strikes, a missing side, a bad side
    for (csv, fragment) in [
        (
            "id,height_mm,gait_file,side\nanna,1700,t1.c3d,right\n",
            "RHipAngles",
        ),
        ("id,height_mm,gait_file\nanna,1700,t1.c3d\n", "side"),
        (
            "id,height_mm,gait_file,side\nanna,1700,t1.c3d,up\n",
            "\"up\"",
        ),
        (
            "id,height_mm,gait_file,side\nanna,1700,t9.c3d,left\n",
            "no such gait file",
        ),
    ] {
        let e = parse(csv).unwrap_err();
        assert!(e.to_string().contains(fragment), "{csv}: {e}");
    }
}

#[test]
fn optimise_takes_the_patient_from_the_command_line_lab_files_included() {
    let dir = lab_folder();
    let o = exosynth(
        dir.path(),
        &[
            "optimise",
            "leg-synthesis.toml",
            "--evaluations",
            "3000",
            "--quiet",
            "--thigh-mm",
            "432.1",
            "--shank-mm",
            "421.7",
            "--gait",
            "t1.c3d",
            "--gait",
            "t2.c3d",
            "--side",
            "left",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("results/leg-synthesis");
    let design = std::fs::read_to_string(out.join("design-1.toml")).unwrap();
    assert!(
        design.contains("thigh_mm = 432.1") && design.contains("shank_mm = 421.7"),
        "{design}"
    );
    assert!(
        design.contains("--gait t1.c3d --gait t2.c3d --side left"),
        "{design}"
    );
    // the folder holds the imported table, and re-checks on its own
    let gait = std::fs::read_to_string(out.join("gait.csv")).unwrap();
    assert!(gait.contains("imported from"), "{gait}");
    let o = exosynth(dir.path(), &["verify", "results/leg-synthesis"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    // a patient the modules cannot hold
    let o = exosynth(
        dir.path(),
        &[
            "optimise",
            "leg-synthesis.toml",
            "--evaluations",
            "3000",
            "--thigh-mm",
            "590",
            "--shank-mm",
            "560",
            "--out",
            "out",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("modules.AF") && err.contains("cannot hold"),
        "{err}"
    );
    assert!(!dir.path().join("out").exists());
}

#[test]
fn opensim_headers_with_extra_keys_and_a_late_start_give_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let exact = Style {
        radians: false,
        knee_negative: false,
        noise_deg: 0.0,
    };
    let good = mot(exact);
    let (_, plain) = import(dir.path(), &good, "a.mot", &[]);
    let plain = plain.unwrap();
    // keys OpenSim 4 writes, and one of a lab's own, are read past
    let extra = good.replace(
        "inDegrees=yes\n",
        "inDegrees=yes\nDataRate=100.000000\nOpenSimVersion=4.4\nlab_operator=someone\n",
    );
    let (o, with_keys) = import(dir.path(), &extra, "b.mot", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(with_keys.unwrap().hip_deg, plain.hip_deg);
    // a trial cut from a longer capture: time starts at 12.5 s
    let late: String = good
        .lines()
        .map(|l| match l.split_once('\t') {
            Some((t, rest)) if t.parse::<f64>().is_ok() => {
                format!("{:.4}\t{rest}", t.parse::<f64>().unwrap() + 12.5)
            }
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let (o, shifted) = import(dir.path(), &late, "c.mot", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let shifted = shifted.unwrap();
    // the shifted times differ from the plain ones in their last bits (12.51 - 12.5 is not
    // 0.01), which moves the hip-rise cuts by a small fraction of a sample: 0.03 deg
    for k in 0..plain.len() {
        assert!((shifted.hip_deg[k] - plain.hip_deg[k]).abs() < 0.1);
        assert!((shifted.knee_deg[k] - plain.knee_deg[k]).abs() < 0.1);
    }
}

#[test]
fn opensim_columns_differing_only_in_case_and_a_wrong_row_count_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = mot(Style {
        radians: false,
        knee_negative: false,
        noise_deg: 0.0,
    });
    // a second hip column that differs only in case
    let twice: String = good
        .lines()
        .enumerate()
        .map(|(i, l)| match i {
            6 => format!("{l}\tHip_Flexion_R"),
            i if i > 6 => format!("{l}\t0.0"),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let (o, table) = import(dir.path(), &twice, "twice.mot", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("twice.mot:7")
            && err.contains("`hip_flexion_r` and `Hip_Flexion_R` differ only in case"),
        "{err}"
    );
    assert!(table.is_none());
    // a column in another case alone is found
    let (o, table) = import(
        dir.path(),
        &good.replace("knee_angle_r", "Knee_Angle_R"),
        "case.mot",
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(table.is_some());
    // more rows than nRows promises: the header and the table disagree
    let rows = good.lines().count() - 7;
    let (o, table) = import(
        dir.path(),
        &good.replace(&format!("nRows={rows}"), &format!("nRows={}", rows - 5)),
        "rows.mot",
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("rows.mot:3") && err.contains("nRows") && err.contains("disagree"),
        "{err}"
    );
    assert!(table.is_none());
}
