//! `exosynth gait import` on C3D files this project did not write: three Vicon trials from
//! BTKData (tests/data/c3d/, BSD, Copyright.txt beside them), checked against what an
//! independent reader (ezc3d 1.6) lists in them and against a second computation of the mean
//! cycle in this file; and on files written by the tests' own C3D writer (tests/common/c3d.rs)
//! for what the real files do not hold: more than 18 events, gaps inside strides, and every
//! refusal.

#[path = "common/c3d.rs"]
mod c3d_writer;
mod common;

use c3d_writer::Spec;
use common::Rng;
use exosynth::gait::GaitTable;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/c3d")
        .join(name)
}

fn exosynth(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run exosynth")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The events ezc3d 1.6 lists in each file (seconds from the start of capture, sorted), as
/// ../shared/data/c3d/README.md gives them: context, label, time.
#[allow(clippy::approx_constant)] // 3.140 s is an event time, not pi
fn ezc3d_events(file: &str) -> Vec<(&'static str, &'static str, f64)> {
    let (rs, ls, ro, lo) = ("Right", "Left", "Right", "Left");
    let (fs, fo) = ("Foot Strike", "Foot Off");
    match file {
        "PiG_Motion-FlatFoot-Full.c3d" => vec![
            (rs, fs, 1.530),
            (ls, fs, 2.020),
            (ro, fo, 2.120),
            (rs, fs, 2.540),
            (lo, fo, 2.650),
            (ls, fs, 3.050),
            (ro, fo, 3.140),
            (rs, fs, 3.570),
            (lo, fo, 3.660),
            (ls, fs, 4.050),
            (ro, fo, 4.170),
            (rs, fs, 4.590),
        ],
        "PlugInC3D.c3d" => vec![
            (rs, fs, 1.117),
            (lo, fo, 1.300),
            (ls, fs, 1.800),
            (ro, fo, 1.917),
            (rs, fs, 2.317),
            (lo, fo, 2.467),
            (ls, fs, 3.017),
            (ro, fo, 3.100),
        ],
        "PiG_Motion3_FF.c3d" => vec![
            (rs, fs, 7.310),
            (lo, fo, 7.430),
            (ls, fs, 7.850),
            (ro, fo, 7.970),
            (rs, fs, 8.380),
            (lo, fo, 8.510),
            (ls, fs, 8.930),
            (ro, fo, 9.020),
            (rs, fs, 9.460),
            (lo, fo, 9.590),
            (ls, fs, 10.010),
            (ro, fo, 10.140),
        ],
        _ => unreachable!(),
    }
}

const REAL: [(&str, f64); 3] = [
    ("PiG_Motion-FlatFoot-Full.c3d", 100.0),
    ("PlugInC3D.c3d", 60.0),
    ("PiG_Motion3_FF.c3d", 100.0),
];

/// The angle labels each real file needs.
fn labels_of(file: &str) -> Option<&'static str> {
    (file == "PiG_Motion3_FF.c3d").then_some("{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisAnglesV")
}

#[test]
fn events_read_from_the_event_group_equal_the_independent_readers() {
    use exosynth::gait::c3d::parameters::{EventSource, ParameterSection, events};
    for (file, rate) in REAL {
        let bytes = std::fs::read(data(file)).unwrap();
        let section = ParameterSection::read(&bytes).unwrap();
        let (mut got, from) = events(&bytes, &section).unwrap();
        assert_eq!(from, EventSource::Parameters, "{file}");
        got.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        let want = ezc3d_events(file);
        assert_eq!(got.len(), want.len(), "{file}");
        for (g, (context, label, t)) in got.iter().zip(&want) {
            assert_eq!(
                (g.context.as_str(), g.label.as_str()),
                (*context, *label),
                "{file}"
            );
            // ezc3d's list is rounded to 1 ms; half a frame is the promise
            assert!(
                (g.time_s - t).abs() < 0.5 / rate,
                "{file}: {} vs {t}",
                g.time_s
            );
        }
    }
}

/// The mean cycle computed here by a second path: the raw angle samples read with c3dio
/// (the file's points only), cut at the independent reader's foot strikes, resampled by
/// linear interpolation at 50 phases and averaged. Returns hip and knee.
fn second_path(file: &str, side: &str, suffix: &str, rate: f64) -> (Vec<f64>, Vec<f64>) {
    let c3d = c3dio::C3d::from_bytes(&std::fs::read(data(file)).unwrap()).unwrap();
    let p = &c3d.points;
    let s = &side[..1].to_ascii_uppercase();
    let col = |what: &str| {
        let name = format!("{s}{what}Angles{suffix}");
        p.labels
            .iter()
            .position(|l| l.trim() == name)
            .unwrap_or_else(|| panic!("{file}: no {name}"))
    };
    let first = f64::from(p.first_frame);
    let series = |c: usize| -> Vec<f64> {
        (0..p.points.rows())
            .map(|f| {
                let m = &p.points[(f, c)];
                if m.residual < 0.0 {
                    f64::NAN
                } else {
                    f64::from(m.point[0])
                }
            })
            .collect()
    };
    let (hip, knee) = (series(col("Hip")), series(col("Knee")));
    // frame k (0-based here) is at (first + k - 1) / rate
    let at = |v: &[f64], t: f64| -> f64 {
        let x = t * rate - (first - 1.0);
        let (i, w) = (x.floor() as usize, x - x.floor());
        let value = v[i] * (1.0 - w) + v[i + 1] * w;
        assert!(value.is_finite(), "{file}: a gap inside a stride at {t} s");
        value
    };
    let context = if side == "left" { "Left" } else { "Right" };
    let strikes: Vec<f64> = ezc3d_events(file)
        .into_iter()
        .filter(|e| e.0 == context && e.1 == "Foot Strike")
        .map(|e| e.2)
        .collect();
    let n = strikes.len() as f64 - 1.0;
    let mean = |v: &[f64]| -> Vec<f64> {
        (0..50)
            .map(|k| {
                strikes
                    .windows(2)
                    .map(|w| at(v, w[0] + (w[1] - w[0]) * k as f64 / 50.0))
                    .sum::<f64>()
                    / n
            })
            .collect()
    };
    (mean(&hip), mean(&knee))
}

/// `gait import` of a real file's side into `dir`; the table and what was said.
fn import_real(dir: &Path, file: &str, side: &str) -> (GaitTable, String) {
    let path = data(file);
    let out = format!("{file}-{side}.csv");
    let mut args = vec![
        "gait",
        "import",
        path.to_str().unwrap(),
        "-o",
        &out,
        "--side",
        side,
    ];
    if let Some(l) = labels_of(file) {
        args.extend(["--angle-labels", l]);
    }
    let o = exosynth(dir, &args);
    let (said, err) = text(&o);
    assert!(o.status.success(), "{file} {side}: {err}");
    (GaitTable::from_path(dir.join(&out)).unwrap(), said)
}

#[test]
fn every_real_trial_imports_to_the_mean_cycle_a_second_path_computes() {
    let dir = tempfile::tempdir().unwrap();
    for (file, rate) in REAL {
        for side in ["left", "right"] {
            let (t, said) = import_real(dir.path(), file, side);
            assert!(
                said.contains("events read from the EVENT parameter group"),
                "{said}"
            );
            let suffix = if labels_of(file).is_some() { "V" } else { "" };
            let (hip, knee) = second_path(file, side, suffix, rate);
            assert_eq!(t.len(), 50);
            let e: f64 = (0..50)
                .map(|k| (t.hip_deg[k] - hip[k]).powi(2) + (t.knee_deg[k] - knee[k]).powi(2))
                .sum();
            let rms = (e / 100.0).sqrt();
            assert!(
                rms < 0.5,
                "{file} {side}: {rms} deg RMS from the second path"
            );
            // a real stride of walking, never the flat cycle of zero-length strides
            let range = |v: &[f64]| {
                v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    - v.iter().cloned().fold(f64::INFINITY, f64::min)
            };
            assert!(range(&t.knee_deg) > 30.0, "{file} {side}: a flat cycle");
            let csv =
                std::fs::read_to_string(dir.path().join(format!("{file}-{side}.csv"))).unwrap();
            assert!(csv.contains("phase 0 % is the foot strike"), "{csv}");
            assert!(!csv.contains("stride time 0.000 s"), "{csv}");
        }
    }
}

fn extremes(v: &[f64]) -> (f64, f64) {
    (
        v.iter().cloned().fold(f64::INFINITY, f64::min),
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

#[test]
fn the_flat_foot_trial_is_a_clean_walk_on_both_sides() {
    let dir = tempfile::tempdir().unwrap();
    for (side, strides) in [("left", 2), ("right", 3)] {
        let (t, said) = import_real(dir.path(), "PiG_Motion-FlatFoot-Full.c3d", side);
        assert!(
            said.contains(&format!("averaged {strides} strides (0 dropped)")),
            "{said}"
        );
        let (_, knee_peak) = extremes(&t.knee_deg);
        let (lo, hi) = extremes(&t.hip_deg);
        assert!(
            (48.0..=58.0).contains(&knee_peak),
            "{side}: knee peak {knee_peak}"
        );
        assert!(
            (33.0..=40.0).contains(&(hi - lo)),
            "{side}: hip range {}",
            hi - lo
        );
        // the stride time is the events', not zero
        let csv = std::fs::read_to_string(
            dir.path()
                .join(format!("PiG_Motion-FlatFoot-Full.c3d-{side}.csv")),
        )
        .unwrap();
        let stride: f64 = csv
            .split("stride time ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap();
        assert!(
            (0.95..=1.1).contains(&stride),
            "{side}: stride time {stride}"
        );
    }
}

#[test]
fn plugin_c3d_is_imported_but_is_not_a_clean_walk() {
    // What is accepted from this file: one stride per side (two foot strikes each), its
    // gaps (up to 134 invalid frames of 281) all outside the strides, so nothing dropped.
    // The left side walks (knee peak about 49 deg); the right knee never straightens (38 to
    // 81 deg): the file's angles say so, and the import reports them as they are.
    let dir = tempfile::tempdir().unwrap();
    let (left, said) = import_real(dir.path(), "PlugInC3D.c3d", "left");
    assert!(said.contains("averaged 1 strides (0 dropped)"), "{said}");
    let (_, peak) = extremes(&left.knee_deg);
    assert!((46.0..=52.0).contains(&peak), "left knee peak {peak}");
    let (right, said) = import_real(dir.path(), "PlugInC3D.c3d", "right");
    assert!(said.contains("averaged 1 strides (0 dropped)"), "{said}");
    let (lo, hi) = extremes(&right.knee_deg);
    assert!(
        (35.0..=42.0).contains(&lo) && (77.0..=84.0).contains(&hi),
        "right knee {lo}..{hi}"
    );
}

#[test]
fn suffixed_labels_need_the_template_and_the_refusal_says_which() {
    let dir = tempfile::tempdir().unwrap();
    let path = data("PiG_Motion3_FF.c3d");
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            path.to_str().unwrap(),
            "-o",
            "x.csv",
            "--side",
            "left",
        ],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`LHipAngles`: no such point label"), "{err}");
    assert!(
        err.contains("the closest the file has: LHipAnglesV"),
        "{err}"
    );
    assert!(
        err.contains("--angle-labels '{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisAnglesV'"),
        "{err}"
    );
    assert!(!dir.path().join("x.csv").exists());
    // an explicit template whose pelvis the file lacks is refused, naming the template
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            path.to_str().unwrap(),
            "-o",
            "x.csv",
            "--side",
            "left",
            "--angle-labels",
            "{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisTiltV",
        ],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`LPelvisTiltV`") && err.contains("angle labels '{S}HipAnglesV"),
        "{err}"
    );
    // a malformed template is refused by the argument parser (exit 2)
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            path.to_str().unwrap(),
            "-o",
            "x.csv",
            "--angle-labels",
            "{S}Hip",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("two or three"));
    assert!(!dir.path().join("x.csv").exists());
}

#[test]
fn angle_labels_are_read_from_patient_sections_and_patient_lists() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(data("PiG_Motion3_FF.c3d"), dir.path().join("ff.c3d")).unwrap();
    let leg = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper-leg.toml"),
    )
    .unwrap();
    let at = leg.find("[patient]").unwrap();
    let with = |extra: &str| {
        format!(
            "{}[patient]\nheight_mm = 1760.0\ngait = \"ff.c3d\"\nside = \"left\"\n{extra}\n",
            &leg[..at]
        )
    };
    std::fs::write(
        dir.path().join("leg.toml"),
        with("angle_labels = \"{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisAnglesV\""),
    )
    .unwrap();
    let o = exosynth(dir.path(), &["analyse", "leg.toml", "--out", "r"]);
    assert!(o.status.success(), "{}", text(&o).1);
    // the same labels on the command line give the same gait copy
    std::fs::write(dir.path().join("leg.toml"), with("")).unwrap();
    std::fs::write(dir.path().join("plain.toml"), with("")).unwrap();
    let o = exosynth(
        dir.path(),
        &[
            "analyse",
            "leg.toml",
            "--out",
            "c",
            "--angle-labels",
            "{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisAnglesV",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    // the same target: the plot of the fit's angles against the patient's is the same
    // (apart from the provenance line: the two leg.toml differ, and the flag is recorded)
    let a = std::fs::read_to_string(dir.path().join("r/leg/fit-angles.svg")).unwrap();
    let b = std::fs::read_to_string(dir.path().join("c/leg/fit-angles.svg")).unwrap();
    let body = |s: &str| {
        s.lines()
            .filter(|l| !l.starts_with("<desc>"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert!(
        body(&a) == body(&b),
        "the labels of [patient] and of --angle-labels fit differently"
    );
    assert!(
        b.contains("--angle-labels '{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisAnglesV'"),
        "{}",
        &b[..300]
    );
    // without them, the refusal names the file and suggests the key
    let o = exosynth(dir.path(), &["analyse", "plain.toml", "--out", "d"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).1.contains("angle_labels in [patient]"),
        "{}",
        text(&o).1
    );
    // a bad template in the file names the key and its line
    std::fs::write(
        dir.path().join("bad.toml"),
        with("angle_labels = \"{S}Hip\""),
    )
    .unwrap();
    let o = exosynth(dir.path(), &["analyse", "bad.toml", "--out", "e"]);
    let err = text(&o).1;
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.toml:") && err.contains("patient.angle_labels"),
        "{err}"
    );
    // labels for a gait table are refused
    std::fs::write(
        dir.path().join("table.toml"),
        format!(
            "{}[patient]\nheight_mm = 1760.0\nangle_labels = \"{{S}}A,{{S}}B\"\n",
            &leg[..at]
        ),
    )
    .unwrap();
    let o = exosynth(dir.path(), &["analyse", "table.toml", "--out", "f"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).1.contains("angle labels are for gait-lab files"),
        "{}",
        text(&o).1
    );
    // a patient list's angle_labels column
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in ["leg-synthesis.toml", "seeds/leg-designs.csv"] {
        let to = dir.path().join(f);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(repo.join("problems").join(f), to).unwrap();
    }
    std::fs::write(
        dir.path().join("patients.csv"),
        "id,height_mm,gait_file,side,angle_labels\nff,1760,ff.c3d,left,\"{S}HipAnglesV,{S}KneeAnglesV\"\n",
    )
    .unwrap();
    let sweep = "name = \"s\"\nproblem = \"leg-synthesis.toml\"\nseeds = [1]\nevaluations = 1000\n\n[patients]\ncsv = \"patients.csv\"\n";
    let path = dir.path().join("sweep.toml");
    let s = exosynth::sweep::parse_sweep(&path, sweep).unwrap();
    let jobs = s.jobs();
    match &jobs[0].patient.gait {
        Some(exosynth::problem::GaitSource::Lab { labels, .. }) => {
            assert_eq!(labels.template(), "{S}HipAnglesV,{S}KneeAnglesV")
        }
        other => panic!("{other:?}"),
    }
    std::fs::write(
        dir.path().join("patients.csv"),
        "id,height_mm,gait_file,side,angle_labels\nff,1760,ff.c3d,left,{S}Hip\n",
    )
    .unwrap();
    let err = exosynth::sweep::parse_sweep(&path, sweep)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("patients.csv:2") && err.contains("angle_labels"),
        "{err}"
    );
}

#[test]
fn a_c3d_reader_panic_is_a_refusal_naming_the_file() {
    // FORCE_PLATFORM:CHANNEL renamed: c3dio 0.8.0 unwraps its absence and panics
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(data("PiG_Motion-FlatFoot-Full.c3d")).unwrap();
    let at = bytes
        .windows(7)
        .position(|w| w == b"CHANNEL")
        .expect("FORCE_PLATFORM:CHANNEL");
    bytes[at + 6] = b'X';
    std::fs::write(dir.path().join("nochannel.c3d"), &bytes).unwrap();
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            "nochannel.c3d",
            "-o",
            "x.csv",
            "--side",
            "left",
        ],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("nochannel.c3d") && err.contains("the C3D reader (c3dio) failed"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "the panic was printed: {err}");
    assert!(!dir.path().join("x.csv").exists());
}

// ---- files of the tests' own writer ----

const LABELS: [&str; 3] = ["LHipAngles", "LKneeAngles", "LPelvisAngles"];

/// A left trial of `durations` strides of the normative cycle, 100 Hz from `first_frame`,
/// with 0.3 deg noise: the spec (no events yet) and the foot strikes, s.
fn trial(durations: &[f64], first_frame: u16) -> (Spec, Vec<f64>) {
    let table = GaitTable::parse("normative.csv", exosynth::gait::NORMATIVE_CSV).unwrap();
    let (hip, knee) = table.splines();
    let mut rng = Rng(3);
    let mut spec = Spec::new(&LABELS);
    spec.first_frame = first_frame;
    let t0 = (f64::from(first_frame) - 1.0) / 100.0;
    let mut strikes = vec![t0 + 0.2];
    for d in durations {
        strikes.push(strikes.last().unwrap() + d);
    }
    let end = strikes.last().unwrap() + 0.2;
    let mut t = t0;
    while t <= end {
        let i = strikes
            .partition_point(|s| *s <= t)
            .clamp(1, durations.len());
        let p = (t - strikes[i - 1]) / durations[i - 1];
        let h = hip.eval(p) + 0.3 * rng.normal();
        let k = knee.eval(p) + 0.3 * rng.normal();
        spec.frames.push(vec![
            ([h as f32, 0.0, 0.0], true),
            ([k as f32, 0.0, 0.0], true),
            ([10.0, 0.0, 0.0], true),
        ]);
        t += 0.01;
    }
    (spec, strikes)
}

fn strike_events(strikes: &[f64], context: &str) -> Vec<(f64, String, String)> {
    strikes
        .iter()
        .map(|t| (*t, "Foot Strike".to_string(), context.to_string()))
        .collect()
}

/// `gait import` of a written file (left side): exit status, output, error, the table.
fn import(
    dir: &Path,
    name: &str,
    bytes: &[u8],
) -> (Option<i32>, String, String, Option<GaitTable>) {
    std::fs::write(dir.join(name), bytes).unwrap();
    let out = format!("{name}.csv");
    let _ = std::fs::remove_file(dir.join(&out));
    let o = exosynth(dir, &["gait", "import", name, "-o", &out, "--side", "left"]);
    let (said, err) = text(&o);
    (
        o.status.code(),
        said,
        err,
        GaitTable::from_path(dir.join(&out)).ok(),
    )
}

/// RMS (deg) of a foot-strike-cut table from the normative cycle.
fn misfit(t: &GaitTable) -> f64 {
    let (hip, knee) = GaitTable::parse("n", exosynth::gait::NORMATIVE_CSV)
        .unwrap()
        .splines();
    let e: f64 = (0..t.len())
        .map(|k| {
            (hip.eval(t.phase[k]) - t.hip_deg[k]).powi(2)
                + (knee.eval(t.phase[k]) - t.knee_deg[k]).powi(2)
        })
        .sum();
    (e / (2.0 * t.len() as f64)).sqrt()
}

fn durations(n: usize) -> Vec<f64> {
    let mut rng = Rng(9);
    (0..n)
        .map(|_| 1.1 * (1.0 + 0.08 * (2.0 * rng.next() - 1.0)))
        .collect()
}

#[test]
fn sixty_events_in_the_parameter_group_only() {
    // 30 left foot strikes and 30 right ones, none in the header (as Vicon writes them):
    // c3dio alone reads 0 times for all and panics past 51
    let dir = tempfile::tempdir().unwrap();
    let d = durations(29);
    let (mut spec, strikes) = trial(&d, 148);
    let mut events = strike_events(&strikes, "Left");
    events.extend(strike_events(
        &strikes.iter().map(|t| t + 0.55).collect::<Vec<_>>(),
        "Right",
    ));
    // the format does not order events: right ones first
    events.rotate_left(30);
    assert_eq!(events.len(), 60);
    spec.events = events;
    let (code, said, err, table) = import(dir.path(), "sixty.c3d", &c3d_writer::write(&spec));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        said.contains("cycles cut at the left foot strikes (30 events"),
        "{said}"
    );
    assert!(said.contains("averaged 29 strides (0 dropped)"), "{said}");
    let t = table.unwrap();
    let m = misfit(&t);
    assert!(m < 0.5, "{m} deg RMS from the generator");
    // the stride time is the events': the generator's mean
    let csv = std::fs::read_to_string(dir.path().join("sixty.c3d.csv")).unwrap();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    assert!(
        csv.contains(&format!("stride time {mean:.3} s mean")),
        "{csv}"
    );
}

#[test]
fn header_events_are_the_fallback_where_the_group_has_no_times() {
    let dir = tempfile::tempdir().unwrap();
    let (mut spec, strikes) = trial(&durations(3), 1);
    spec.header_events = strikes.iter().map(|t| (*t as f32, *b"LFS ")).collect();
    let (code, said, err, table) = import(dir.path(), "header.c3d", &c3d_writer::write(&spec));
    assert_eq!(code, Some(0), "{err}");
    assert!(said.contains("the header's event slots"), "{said}");
    assert!(said.contains("averaged 3 strides"), "{said}");
    assert!(misfit(&table.unwrap()) < 0.5);
}

#[test]
fn an_event_outside_the_trial_is_not_used_and_the_output_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (mut spec, mut strikes) = trial(&durations(3), 200);
    strikes.push(60.0); // a minute in: long after the trial's last frame
    spec.events = strike_events(&strikes, "Left");
    let (code, said, err, _) = import(dir.path(), "late.c3d", &c3d_writer::write(&spec));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        said.contains("the left foot strike at 60.000 s is outside the trial's frames"),
        "{said}"
    );
    assert!(said.contains("averaged 3 strides"), "{said}");
}

#[test]
fn strides_that_are_not_gait_cycles_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, strikes) = trial(&durations(4), 1);
    let case = |name: &str, strikes: Vec<f64>, used: Option<i16>| {
        let mut s = Spec {
            events: strike_events(&strikes, "Left"),
            used_override: used,
            ..Spec::new(&LABELS)
        };
        s.frames = spec.frames.clone();
        import(dir.path(), name, &c3d_writer::write(&s))
    };
    // a repeated strike: a stride of zero duration
    let mut repeated = strikes.clone();
    repeated.insert(2, strikes[2]);
    // one strike missed: a stride of 2.2 s is still walking; two strikes 0.3 s apart are not
    let mut close = strikes.clone();
    close.insert(2, strikes[2] - 0.3);
    // the file says 9 events, its TIMES holds 5
    type Case<'a> = (&'a str, Vec<f64>, Option<i16>, Vec<&'a str>);
    let cases: Vec<Case> = vec![
        (
            "repeated.c3d",
            repeated,
            None,
            vec!["left foot strikes", "do not increase", "two at"],
        ),
        (
            "close.c3d",
            close,
            None,
            vec!["left foot strikes", "a stride of 0.300 s", "0.5-5 s"],
        ),
        (
            "used.c3d",
            strikes.clone(),
            Some(9),
            vec!["EVENT:USED", "says 9 events"],
        ),
        (
            "one.c3d",
            strikes[..1].to_vec(),
            None,
            vec!["1 \"Foot Strike\" event (at 0.200 s)"],
        ),
    ];
    for (name, s, used, fragments) in cases {
        let (code, _, err, table) = case(name, s, used);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(err.contains(name), "{name}: {err}");
        for f in fragments {
            assert!(err.contains(f), "{name}: no {f:?} in {err}");
        }
        assert!(table.is_none(), "{name}: a table was written");
    }
    // the event times are in the message
    let mut repeated = strikes.clone();
    repeated.insert(2, strikes[2]);
    let (_, _, err, _) = case("times.c3d", repeated, None);
    assert!(
        err.contains(&format!(
            "{:.3}, {:.3}, {:.3}",
            strikes[1], strikes[2], strikes[2]
        )),
        "{err}"
    );
    // and a stride of 6 s (the patient stopped) is refused too
    let mut spec6 = more_frames(&spec, 7.5);
    spec6.events = strike_events(&[0.2, 1.3, 7.3], "Left");
    let (code, _, err, _) = import(dir.path(), "pause.c3d", &c3d_writer::write(&spec6));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("a stride of 6.000 s"), "{err}");
}

/// A spec of the same labels with `spec`'s frames repeated until `seconds` of recording.
fn more_frames(spec: &Spec, seconds: f64) -> Spec {
    let mut s = Spec::new(&LABELS);
    let n = (seconds * 100.0) as usize + 1;
    s.frames = (0..n)
        .map(|i| spec.frames[i % spec.frames.len()].clone())
        .collect();
    s
}

#[test]
fn a_stride_with_a_long_gap_is_dropped_and_none_left_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (mut spec, strikes) = trial(&durations(3), 1);
    spec.events = strike_events(&strikes, "Left");
    // the knee invalid for 20 frames (0.21 s) in the second stride; 3 frames in the third
    let frame = |t: f64| (t * 100.0).round() as usize;
    for f in frame(strikes[1] + 0.3)..frame(strikes[1] + 0.5) {
        spec.frames[f][1].1 = false;
    }
    for f in frame(strikes[2] + 0.3)..frame(strikes[2] + 0.33) {
        spec.frames[f][1].1 = false;
    }
    let (code, said, err, table) = import(dir.path(), "gaps.c3d", &c3d_writer::write(&spec));
    assert_eq!(code, Some(0), "{err}");
    assert!(said.contains("averaged 2 strides (1 dropped)"), "{said}");
    assert!(said.contains("LKneeAngles has a gap of 0.210 s"), "{said}");
    assert!(said.contains("5 % of the stride"), "{said}");
    assert!(misfit(&table.unwrap()) < 0.5);
    // a gap in every stride: nothing left, and the refusal counts the missing frames
    for s in &strikes[..3] {
        for f in frame(s + 0.3)..frame(s + 0.5) {
            spec.frames[f][1].1 = false;
        }
    }
    let missing = spec.frames.iter().filter(|f| !f[1].1).count();
    let total = spec.frames.len();
    let (code, _, err, table) = import(dir.path(), "holes.c3d", &c3d_writer::write(&spec));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("holes.c3d") && err.contains("no complete left stride"),
        "{err}"
    );
    assert!(
        err.contains(&format!("LKneeAngles {missing} of {total}")),
        "{err}"
    );
    assert!(table.is_none());
}

#[test]
fn files_with_and_without_events_are_not_pooled() {
    let dir = tempfile::tempdir().unwrap();
    let (mut with, strikes) = trial(&durations(3), 1);
    let (without, _) = trial(&durations(6), 1);
    with.events = strike_events(&strikes, "Left");
    std::fs::write(dir.path().join("with.c3d"), c3d_writer::write(&with)).unwrap();
    std::fs::write(dir.path().join("without.c3d"), c3d_writer::write(&without)).unwrap();
    let o = exosynth(
        dir.path(),
        &[
            "gait",
            "import",
            "with.c3d",
            "without.c3d",
            "-o",
            "x.csv",
            "--side",
            "left",
        ],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("without.c3d") && err.contains("cannot be pooled"),
        "{err}"
    );
    assert!(!dir.path().join("x.csv").exists());
}

/// The thigh and shank the importer measures from the joint centres are those an independent
/// reader finds (the `c3d` Python package, 0.6: the median over frames with both centres
/// reconstructed, residual >= 0), and each is an adult's: they make a patient file.
/// PlugInC3D's sides differ by 70 mm; the file's own joint centres say so (checked with that
/// reader), and each side is still within an adult's limits.
#[test]
fn joint_centre_lengths_match_an_independent_reader_and_are_an_adults() {
    use exosynth::gait::Patient;
    use exosynth::gait::lab::{LabOptions, import_lab};
    use exosynth::gait::opensim::Side;
    for (file, side, thigh, shank) in [
        ("PiG_Motion-FlatFoot-Full.c3d", Side::Left, 394.277, 388.843),
        (
            "PiG_Motion-FlatFoot-Full.c3d",
            Side::Right,
            399.302,
            375.244,
        ),
        ("PlugInC3D.c3d", Side::Left, 425.454, 452.555),
        ("PlugInC3D.c3d", Side::Right, 496.160, 524.388),
    ] {
        let lab = import_lab(&[data(file)], &LabOptions::new(side)).unwrap();
        let (t, s) = lab.segments_mm.expect("joint centres");
        assert!(
            (t - thigh).abs() < 0.01 && (s - shank).abs() < 0.01,
            "{file}: {t} {s}"
        );
        assert!(Patient::new(file, None, Some(t), Some(s)).is_ok(), "{file}");
        if let Some(h) = lab.height_mm {
            assert!((1200.0..=2200.0).contains(&h), "{file}: height {h}");
        }
        if let Some(m) = lab.mass_kg {
            assert!((30.0..=200.0).contains(&m), "{file}: mass {m}");
        }
    }
}
