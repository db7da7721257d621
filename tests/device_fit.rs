//! `exosynth fit`: a new patient on a device that exists. Checked against the family search
//! that built the device (its own patients get the family's settings back), against the
//! device's ranges, across the frames of a `--frames` device, bit for bit against the shipped
//! fit folders, and on bad input.

use exosynth::optimise::{FrameChoice, fit_frames};
use exosynth::problem::read_devices;
use exosynth::problem::{GaitSource, PatientSpec, SweepPatient};
use std::path::Path;
use std::process::{Command, Output};

fn exosynth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run exosynth")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A patient of the normative gait at height `h`.
fn patient(h: f64) -> (SweepPatient, PatientSpec) {
    let who = SweepPatient {
        id: format!("h{h}"),
        height_mm: Some(h),
        thigh_mm: None,
        shank_mm: None,
        gait: None,
    };
    let spec = PatientSpec {
        source: "command line".into(),
        height_mm: Some(h),
        thigh_mm: None,
        shank_mm: None,
        gait: GaitSource::Normative,
        reference: exosynth::gait::ThighReference::Pelvis,
    };
    (who, spec)
}

/// A setting's value of the dimension `name`.
fn value(s: &exosynth::optimise::Setting, name: &str) -> f64 {
    let m = &s.mechanism;
    let i = m
        .topology
        .dimensions
        .iter()
        .position(|(n, _)| n == name)
        .unwrap();
    m.values[i]
}

fn fit(device: &str, h: f64) -> FrameChoice {
    let frames = read_devices(&root().join(device)).unwrap();
    let (who, spec) = patient(h);
    fit_frames(&frames, &who, &spec, 1).unwrap()
}

/// settings.csv's rows by patient id: every column by name.
fn rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let body: String = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut r = csv::Reader::from_reader(body.as_bytes());
    let headers = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            headers
                .iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// The family search wrote each patient's settings; fitting the same patient to the
/// device.toml it wrote must give them back exactly (the device record is complete: shared
/// dimensions, modes, direction, constraints, frame, reference), for the modules-only device;
/// with three slots, exactly too, or one of the two is strictly better (the family's joint
/// refinement, or fit's further refinement).
#[test]
fn a_family_patient_fitted_to_its_device_gets_the_family_settings() {
    for family in ["family-1500-1900", "family-1500-1900-adjustable"] {
        let table = rows(&root().join("results").join(family).join("settings.csv"));
        assert_eq!(table.len(), 9);
        let mut exact = 0;
        for row in &table {
            let h: f64 = row["height_mm"].parse().unwrap();
            let choice = fit(&format!("results/{family}"), h);
            let s = &choice.best().setting;
            let m = &s.metrics;
            let mut fresh = vec![
                ("AF", value(s, "AF")),
                ("FM", value(s, "FM")),
                ("phase_offset_deg", m.phase_offset_deg),
                ("path_rms_mm", m.path_rms_mm),
                ("shape_mm", m.shape_mm),
                ("hip_rom_error_deg", m.hip_rom_error_deg),
                ("min_transmission_deg", m.min_transmission_deg),
                ("violation", s.violation),
            ];
            if row.contains_key("AB") {
                fresh.extend([
                    ("AB", value(s, "AB")),
                    ("FG", value(s, "FG")),
                    ("D.x", value(s, "D.x")),
                    ("D.y", value(s, "D.y")),
                ]);
            }
            let same = fresh
                .iter()
                .all(|(k, v)| row[*k].parse::<f64>().unwrap() == *v);
            if same {
                exact += 1;
                continue;
            }
            // They differ only with adjustments to set: the family keeps a patient's
            // joint-refinement setting where it beats the inner searches, and fit refines the
            // settings further (SQP, and from the family's trend), keeping only improvements.
            // Either way the two are not the same point, and neither side may be a setting
            // that the other's procedure would have kept over it: fit's is the family's own
            // procedure plus steps that keep only improvements, so fit is at least as good
            // unless the family's joint step found better.
            assert!(
                row.contains_key("AB"),
                "{family} {}: {fresh:?}",
                row["patient"]
            );
            assert_eq!(value(s, "AF"), row["AF"].parse::<f64>().unwrap());
            let stored = (
                row["violation"].parse::<f64>().unwrap(),
                row["path_rms_mm"].parse::<f64>().unwrap(),
            );
            let fit_better =
                s.violation < stored.0 || (s.violation == stored.0 && m.path_rms_mm < stored.1);
            let family_better =
                stored.0 < s.violation || (stored.0 == s.violation && stored.1 < m.path_rms_mm);
            assert!(
                fit_better || family_better,
                "{family} {}: different settings of the same rank ({stored:?})",
                row["patient"]
            );
        }
        // without adjustments every patient's row is fit's, bit for bit
        if !table[0].contains_key("AB") {
            assert_eq!(exact, table.len(), "{family}");
        }
    }
}

/// Patients between the family's heights: the modules at Winter's proportions and within
/// their ranges, every setting within its slot, never worse than every slot at its centre.
#[test]
fn a_new_patient_is_set_within_the_device_ranges_and_never_worse_than_the_centre() {
    let frames = read_devices(&root().join("results/family-1500-1900-adjustable")).unwrap();
    let d = &frames[0].device;
    for h in [1525.0, 1725.0, 1875.0] {
        let choice = fit("results/family-1500-1900-adjustable", h);
        let f = choice.best();
        let s = &f.setting;
        assert_eq!(value(s, "AF"), 0.245 * h);
        assert_eq!(value(s, "FM"), 0.246 * h);
        assert!(s.rank() <= f.centre.rank(), "h{h}: worse than the centre");
        assert_eq!(s.offsets_mm.len(), 3);
        for (a, off) in d.adjustments.iter().zip(&s.offsets_mm) {
            assert!(off.abs() <= 0.5 * a.travel + 1e-12, "h{h}: {a:?} at {off}");
        }
        // AB and FG are the device's centres plus their offsets; D moves along its 90 deg slot
        let centre = |n: &str| {
            let i = d
                .topology
                .dimensions
                .iter()
                .position(|(k, _)| k == n)
                .unwrap();
            d.values[i]
        };
        assert!((value(s, "AB") - (centre("AB") + s.offsets_mm[0])).abs() < 1e-12);
        assert!((value(s, "FG") - (centre("FG") + s.offsets_mm[1])).abs() < 1e-12);
        assert!((value(s, "D.x") - centre("D.x")).abs() < 1e-9);
        assert!((value(s, "D.y") - (centre("D.y") + s.offsets_mm[2])).abs() < 1e-9);
        // the shared dimensions are the device's
        for n in ["BE", "CE", "CG", "DE"] {
            assert_eq!(value(s, n), centre(n), "h{h}: {n}");
        }
    }
}

/// With several frames, the one chosen is the best of fitting each frame's device.toml on
/// its own, and a patient of a frame's own family gets that frame's settings.
#[test]
fn a_frames_device_picks_the_frame_that_serves_best() {
    let frames = read_devices(&root().join("results/family-1500-1900-frames")).unwrap();
    let labels: Vec<_> = frames.iter().map(|f| f.label.clone().unwrap()).collect();
    assert_eq!(labels, ["S", "M", "L"]);
    for h in [1500.0, 1725.0, 1900.0] {
        let choice = fit("results/family-1500-1900-frames", h);
        let alone: Vec<_> = labels
            .iter()
            .map(|l| {
                fit(
                    &format!("results/family-1500-1900-frames/{l}/device.toml"),
                    h,
                )
                .best()
                .setting
                .rank()
            })
            .collect();
        let best = alone.iter().min().unwrap();
        assert_eq!(&choice.best().setting.rank(), best, "h{h}");
        assert_eq!(choice.fits.len(), 3);
    }
    // h1500 is S's shortest patient: S's own settings come back
    let s_rows = rows(&root().join("results/family-1500-1900-frames/S/settings.csv"));
    let choice = fit("results/family-1500-1900-frames", 1500.0);
    assert_eq!(choice.best().frame.as_deref(), Some("S"));
    let stored: f64 = s_rows[0]["path_rms_mm"].parse().unwrap();
    assert_eq!(choice.best().setting.metrics.path_rms_mm, stored);
}

/// The shipped fit folders regenerate bit for bit (manifest.json's wall time and threads
/// aside), on one thread and on two, and `verify` re-checks them.
#[test]
fn the_shipped_fit_folders_regenerate_bit_for_bit() {
    for (device, folder) in [
        (
            "results/family-1500-1900-adjustable",
            "family-1500-1900-adjustable-fit-h1725",
        ),
        (
            "results/family-1500-1900-frames",
            "family-1500-1900-S-fit-h1725",
        ),
    ] {
        let shipped = root().join("results").join(folder);
        for threads in ["1", "2"] {
            let out = tempfile::tempdir().unwrap();
            let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
                .args(["fit", device, "--height-mm", "1725", "--quiet", "--out"])
                .arg(out.path())
                .env("RAYON_NUM_THREADS", threads)
                .current_dir(root())
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            let mut names: Vec<_> = std::fs::read_dir(&shipped)
                .unwrap()
                .map(|e| e.unwrap().file_name())
                .collect();
            names.sort();
            assert!(names.len() >= 6, "{names:?}");
            for n in names {
                let a = std::fs::read(shipped.join(&n)).unwrap();
                let b = std::fs::read(out.path().join(folder).join(&n)).unwrap();
                if n == "manifest.json" {
                    let strip = |v: &[u8]| {
                        let mut j: serde_json::Value = serde_json::from_slice(v).unwrap();
                        j["wall_time_s"] = 0.into();
                        j["threads"] = 0.into();
                        j
                    };
                    assert_eq!(strip(&a), strip(&b), "{folder}/manifest.json");
                } else {
                    assert!(
                        a == b,
                        "{folder}/{} differs on {threads} threads",
                        n.display()
                    );
                }
            }
        }
        let o = exosynth(&["verify", &format!("results/{folder}")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    }
}

/// `verify` catches a fitted design outside the device: the femur module past its range.
#[test]
fn verify_refuses_a_setting_outside_the_device_range() {
    let dir = tempfile::tempdir().unwrap();
    let folder = root().join("results/family-1500-1900-adjustable-fit-h1725");
    for e in std::fs::read_dir(&folder).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dir.path().join(e.file_name())).unwrap();
    }
    let ok = exosynth(&["verify", dir.path().to_str().unwrap()]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
    let device = dir.path().join("device.toml");
    let text = std::fs::read_to_string(&device).unwrap();
    let narrowed = text.replacen("range_mm = [350.0, 550.0]", "range_mm = [350.0, 400.0]", 1);
    assert_ne!(narrowed, text);
    std::fs::write(&device, narrowed).unwrap();
    let o = exosynth(&["verify", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("AF is 422.625, outside device.toml's modules.AF.range_mm [350.0, 400.0]"),
        "{out}"
    );
}

/// Bad input: exit 2, one message naming the file or flag and the key.
#[test]
fn bad_input_is_refused_naming_the_key() {
    // a thigh the femur module cannot reach
    let o = exosynth(&[
        "fit",
        "results/family-1500-1900-adjustable",
        "--thigh-mm",
        "560",
        "--shank-mm",
        "500",
        "--out",
        "/nonexistent/never-written",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("modules.AF.range_mm") && e.contains("(350.0, 550.0)") && e.contains("560.00"),
        "{e}"
    );
    // no patient; a bad id
    let o = exosynth(&["fit", "results/family-1500-1900"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--height-mm"), "{}", stderr(&o));
    let o = exosynth(&[
        "fit",
        "results/family-1500-1900",
        "--height-mm",
        "1700",
        "--id",
        "../x",
        "--out",
        "/nonexistent/never-written",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--id"), "{}", stderr(&o));
    // a folder with no device
    let o = exosynth(&[
        "fit",
        "problems",
        "--height-mm",
        "1700",
        "--out",
        "/nonexistent/never-written",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("neither device.toml nor frames.csv"),
        "{}",
        stderr(&o)
    );
    // edited device files
    let good =
        std::fs::read_to_string(root().join("results/family-1500-1900-adjustable/device.toml"))
            .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("device.toml");
    // the device's own topology and gait files beside it, as a device folder has them
    for f in ["topology.toml", "gait.csv"] {
        std::fs::copy(
            root().join("results/family-1500-1900-adjustable").join(f),
            dir.path().join(f),
        )
        .unwrap();
    }
    let cases: Vec<(String, &str)> = vec![
        (good.replace("mode_B = 1", "mode_B = 2"), "mode_B"),
        (good.replace("mode_G = 1", "mode_G = \"search\""), "mode_G"),
        (
            good.replacen("direction = ", "direction = 3 # ", 1),
            "direction",
        ),
        (
            good.replacen("omega_rad_s = 3.0", "omega_rad_s = -3.0", 1),
            "omega_rad_s",
        ),
        (good.replacen("DE = ", "DE = -", 1), "dimensions.DE"),
        (
            good.replacen("DE = ", "XY = 1.0\nDE = ", 1),
            "dimensions.XY",
        ),
        (
            good.replacen(
                "min_transmission_deg = 30.0",
                "min_transmission_deg = nan",
                1,
            ),
            "constraints.min_transmission_deg",
        ),
        (
            good.replacen("travel_mm = 40.0", "travel_mm = 30.0", 1),
            "adjustments.AB.slot_mm",
        ),
        (
            good.replacen(
                "thigh_reference = \"pelvis\"",
                "thigh_reference = \"pelvic\"",
                1,
            ),
            "thigh_reference",
        ),
        (
            good.replacen(
                "path_rms_threshold_mm = 70.0",
                "path_rms_threshold_mm = 0.0",
                1,
            ),
            "path_rms_threshold_mm",
        ),
        (
            good.replacen("forward = \"+x\"\n", "", 1),
            "missing field `forward`",
        ),
        (
            good.replacen("patients = 9", "patients = 9\ncolour = \"red\"", 1),
            "colour",
        ),
    ];
    for (text, key) in cases {
        assert_ne!(text, good, "{key}: the edit did not apply");
        std::fs::write(&file, &text).unwrap();
        let out = dir.path().join("out");
        let o = exosynth(&[
            "fit",
            file.to_str().unwrap(),
            "--height-mm",
            "1700",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("device.toml") && e.contains(key), "{key}: {e}");
    }
    // a device.toml from before fit: says so
    let old: String = good
        .lines()
        .filter(|l| !l.starts_with("direction") && !l.starts_with("name"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&file, old).unwrap();
    let out = dir.path().join("out");
    let o = exosynth(&[
        "fit",
        file.to_str().unwrap(),
        "--height-mm",
        "1700",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    assert!(
        stderr(&o).contains("run its family again"),
        "{}",
        stderr(&o)
    );
}
