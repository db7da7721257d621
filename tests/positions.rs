//! A device built with discrete positions: the family, `fit` and `verify` all work in them.
//! Checked against the positions computed here by hand (every pitch from the range's low end),
//! against every one-position neighbour of each patient's settings re-analysed from design
//! files (the search over positions must not be beaten by a step of one position), and on
//! bad input.

use exosynth::analysis::{PatientOverrides, analyse};
use exosynth::problem::{parse_design, read_device_record};
use std::path::{Path, PathBuf};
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

fn problem() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/leg-synthesis.toml")
}

/// A three-patient family of the paper's leg on positions: the modules every 5 mm, B every
/// 5 mm on its 40 mm slide, G at a listed 10 mm spacing, the crank pivot every 5 mm.
fn family_text(extra: &str) -> String {
    format!(
        r#"name = "positions"
problem = "{}"
path_rms_threshold_mm = 70.0
evaluations = 100000
[patients]
heights_mm = {{ from = 1600.0, to = 1800.0, step = 100.0 }}
[adjustments]
AB = {{ travel_mm = 40.0, pitch_mm = 5.0 }}
FG = {{ travel_mm = 40.0, positions_mm = [0.0, 10.0, 20.0, 30.0, 40.0] }}
D = {{ slot_deg = 90.0, travel_mm = 40.0, pitch_mm = 5.0 }}
{extra}
[modules]
AF = {{ pitch_mm = 5.0 }}
FM = {{ pitch_mm = 5.0 }}
"#,
        problem().display()
    )
}

/// Rows of a CSV with a comment line first, as (header, rows).
fn table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], row: &[String], name: &str) -> f64 {
    let i = header.iter().position(|h| h == name).unwrap();
    row[i].parse().unwrap()
}

/// Whether `v` is `lo + i * pitch` for a whole i, within rounding.
fn on_pitch(v: f64, lo: f64, pitch: f64) -> Option<usize> {
    let i = ((v - lo) / pitch).round();
    ((v - lo - i * pitch).abs() < 1e-6).then_some(i as usize)
}

/// The family on positions, then the checks a workshop needs: every setting is one of its
/// positions (computed here from the pitch), each position column says which, a module
/// is within one pitch of the patient's segment, `verify` passes, and it catches a
/// setting moved off its positions; `fit` of a new patient also sets positions.
#[test]
fn a_family_on_positions_sets_every_patient_on_them() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("positions.toml");
    std::fs::write(&file, family_text("")).unwrap();
    let out = dir.path().join("out");
    let o = exosynth(&[
        "family",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let folder = out.join("positions");
    let device = read_device_record(&folder.join("device.toml")).unwrap();
    let ab_low = device.adjustments["AB"].slot_mm.unwrap()[0];
    let fg_low = device.adjustments["FG"].slot_mm.unwrap()[0];
    let (h, rows) = table(&folder.join("settings.csv"));
    assert_eq!(rows.len(), 3);
    for r in &rows {
        let height = col(&h, r, "height_mm");
        for (m, segment) in [("AF", 0.245 * height), ("FM", 0.246 * height)] {
            let v = col(&h, r, m);
            let i = on_pitch(v, 350.0, 5.0).unwrap_or_else(|| panic!("{m} {v} off its 5 mm pitch"));
            assert_eq!(i as f64, col(&h, r, &format!("{m}_position")));
            assert!(
                (v - segment).abs() < 5.0,
                "{m} {v} mm for a {segment} mm segment"
            );
        }
        let ab = on_pitch(col(&h, r, "AB"), ab_low, 5.0).expect("AB on its pitch");
        assert_eq!(ab as f64, col(&h, r, "AB_position"));
        let fg = on_pitch(col(&h, r, "FG"), fg_low, 10.0).expect("FG on its list");
        assert_eq!(fg as f64, col(&h, r, "FG_position"));
        // the slot's offset from its centre, from the low end at -20 mm
        let d = on_pitch(col(&h, r, "D_slot_offset_mm"), -20.0, 5.0).expect("D on its pitch");
        assert_eq!(d as f64, col(&h, r, "D_position"));
    }
    let o = exosynth(&["verify", folder.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // a setting moved 1 mm off its positions is caught
    let design = folder.join("design-h1700.toml");
    let text = std::fs::read_to_string(&design).unwrap();
    let line = text.lines().find(|l| l.starts_with("\"AB\" = ")).unwrap();
    let v: f64 = line.trim_start_matches("\"AB\" = ").parse().unwrap();
    std::fs::write(
        &design,
        text.replace(line, &format!("\"AB\" = {}", v + 1.0)),
    )
    .unwrap();
    let o = exosynth(&["verify", folder.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        report.contains("not one of device.toml's adjustments.AB.positions_mm"),
        "{report}"
    );
    // a new patient between the family's heights is set on positions too
    let o = exosynth(&[
        "fit",
        folder.to_str().unwrap(),
        "--height-mm",
        "1650",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains("position "), "{printed}");
    let (h, rows) = table(&out.join("positions-fit-h1650/settings.csv"));
    assert!(on_pitch(col(&h, &rows[0], "AF"), 350.0, 5.0).is_some());
    assert!(on_pitch(col(&h, &rows[0], "AB"), ab_low, 5.0).is_some());
    // the settings sheet draws the device with every part labelled by its value and position
    let svg = std::fs::read_to_string(out.join("positions-fit-h1650/settings.svg")).unwrap();
    for (part, value) in [
        ("AF", col(&h, &rows[0], "AF")),
        ("AB", col(&h, &rows[0], "AB")),
    ] {
        let label = format!("{part} {value:.2} mm");
        assert!(svg.contains(&label), "{label} not in settings.svg");
    }
    let ab = col(&h, &rows[0], "AB_position");
    assert!(
        svg.contains(&format!("position {ab}")),
        "AB's position not drawn"
    );
}

/// The settings a patient gets are not beaten by moving any one of them a position up or
/// down: each neighbour is written into the patient's design file and re-analysed (the
/// analysis, not the search's own scoring), ranked by feasibility, then path RMS.
#[test]
fn no_one_position_step_beats_the_settings_found() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("positions.toml");
    std::fs::write(&file, family_text("")).unwrap();
    let out = dir.path().join("out");
    let o = exosynth(&[
        "family",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let folder = out.join("positions");
    let device = read_device_record(&folder.join("device.toml")).unwrap();
    let constraints = device.constraints.leg;
    // (shortfall of the constraints, path RMS): the shortfall first, the path RMS among the
    // feasible
    let rank = |text: &str, path: &Path| -> (f64, f64) {
        let d = parse_design(path, text).unwrap();
        match analyse(d, 360, &PatientOverrides::default()) {
            Ok(a) => {
                let m = a.patient.unwrap().fit.metrics;
                (constraints.violation(&m.constraint_values()), m.path_rms_mm)
            }
            Err(_) => (f64::INFINITY, f64::INFINITY), // does not assemble
        }
    };
    let better = |a: (f64, f64), b: (f64, f64)| {
        if a.0 > 0.0 || b.0 > 0.0 {
            a.0 < b.0 - 1e-9
        } else {
            a.1 < b.1 - 1e-9
        }
    };
    let mut neighbours = 0;
    for id in ["h1600", "h1700", "h1800"] {
        let path = folder.join(format!("design-{id}.toml"));
        let text = std::fs::read_to_string(&path).unwrap();
        let found = rank(&text, &path);
        // the lengths on a pitch: the modules (5 mm) and the two slides (5 and 10 mm)
        for (name, step) in [("AF", 5.0), ("FM", 5.0), ("AB", 5.0), ("FG", 10.0)] {
            let line = text
                .lines()
                .find(|l| l.starts_with(&format!("\"{name}\" = ")))
                .unwrap();
            let v: f64 = line.split(" = ").nth(1).unwrap().parse().unwrap();
            for dv in [-step, step] {
                let moved = text.replace(line, &format!("\"{name}\" = {}", v + dv));
                let slot = device.adjustments.get(name).and_then(|a| a.slot_mm);
                // a step past the slot's end is not a position
                if slot.is_some_and(|s| !(s[0] - 1e-9..=s[1] + 1e-9).contains(&(v + dv))) {
                    continue;
                }
                // a module may move only between the two lengths around the segment
                let segment = match name {
                    "AF" => Some(field(&text, "thigh_mm")),
                    "FM" => Some(field(&text, "shank_mm")),
                    _ => None,
                };
                if segment.is_some_and(|g| (v + dv - g).abs() >= 5.0) {
                    continue;
                }
                neighbours += 1;
                let r = rank(&moved, &path);
                assert!(
                    !better(r, found),
                    "{id}: {name} {} mm gives {r:?}, better than the settings' {found:?}",
                    v + dv
                );
            }
        }
    }
    assert!(neighbours >= 9, "{neighbours} neighbours checked");
}

/// A design file's `key = number`.
fn field(text: &str, key: &str) -> f64 {
    let prefix = format!("{key} = ");
    let line = text.lines().find(|l| l.starts_with(&prefix)).unwrap();
    line[prefix.len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// Bad positions: exit 2, naming the key and its line, and nothing written.
#[test]
fn bad_positions_are_refused_naming_the_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases: [(&str, &str, &str, &str); 6] = [
        (
            "AB = { travel_mm = 40.0, pitch_mm = 5.0 }",
            "AB = { travel_mm = 40.0, pitch_mm = 0.0 }",
            "adjustments.AB",
            "pitch_mm must be a number > 0",
        ),
        (
            "FG = { travel_mm = 40.0, positions_mm = [0.0, 10.0, 20.0, 30.0, 40.0] }",
            "FG = { travel_mm = 40.0, positions_mm = [0.0, 10.0, 45.0] }",
            "adjustments.FG",
            "position 45 mm is outside its range",
        ),
        (
            "D = { slot_deg = 90.0, travel_mm = 40.0, pitch_mm = 5.0 }",
            "D = { slot_deg = 90.0, travel_mm = 0.0, pitch_mm = 5.0 }",
            "adjustments.D",
            "a slot of zero length",
        ),
        (
            "AB = { travel_mm = 40.0, pitch_mm = 5.0 }",
            "XY = { travel_mm = 40.0, pitch_mm = 5.0 }",
            "adjustments.XY",
            "no such dimension",
        ),
        (
            "AF = { pitch_mm = 5.0 }",
            "AF = { positions_mm = [300.0, 400.0] }",
            "modules.AF",
            "outside its range",
        ),
        (
            "FM = { pitch_mm = 5.0 }",
            "BE = { pitch_mm = 5.0 }",
            "modules.BE",
            "not a module",
        ),
    ];
    for (good, bad, key, reason) in cases {
        let text = family_text("");
        assert!(text.contains(good), "{good}");
        let text = text.replace(good, bad);
        let line = text.lines().position(|l| l.starts_with(bad)).unwrap() + 1;
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, &text).unwrap();
        let o = exosynth(&[
            "family",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{bad}: {e}");
        assert!(
            e.contains(key) && e.contains(reason) && e.contains(&format!(":{line}")),
            "{bad}: want {key}, {reason} and line {line}: {e}"
        );
        assert!(!out.exists(), "{bad}: wrote {}", out.display());
    }
}

/// A turn: an angle of the Stephenson leg (the ankle's offset on the tibia, offset_M_deg)
/// clamped in holes every 2 deg of a 10 deg travel. Every patient's angle is on a hole
/// (computed here from device.toml's range and the pitch), device.toml keeps it in degrees,
/// `verify` passes and catches an angle moved 1 deg off its holes. The family also keeps a
/// workshop margin of 1 (deg or mm): every patient meets the problem's constraints made 1
/// stricter (checked here from settings.csv against the problem file's numbers), and
/// device.toml records those.
#[test]
fn a_turn_sets_an_angle_on_its_holes() {
    let dir = tempfile::tempdir().unwrap();
    let problem =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/stephenson-leg-synthesis.toml");
    let file = dir.path().join("turn.toml");
    std::fs::write(
        &file,
        format!(
            r#"name = "turn"
problem = "{}"
evaluations = 40000
[patients]
heights_mm = {{ from = 1650.0, to = 1850.0, step = 200.0 }}
[adjustments]
offset_M_deg = {{ travel_deg = 10.0, pitch_deg = 2.0 }}
[tolerance]
mm = 0.1
deg = 0.1
samples = 20
margin = 1.0
"#,
            problem.display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = exosynth(&[
        "family",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let folder = out.join("turn");
    let device = read_device_record(&folder.join("device.toml")).unwrap();
    let turn = &device.adjustments["offset_M_deg"];
    assert_eq!(
        (turn.kind.as_str(), turn.travel_deg, turn.travel_mm),
        ("turn", Some(10.0), None)
    );
    assert_eq!(
        turn.positions_deg.as_deref(),
        Some(&[0.0, 2.0, 4.0, 6.0, 8.0, 10.0][..])
    );
    let [low, high] = turn.range_deg.unwrap();
    assert!((high - low - 10.0).abs() < 1e-9);
    let centre = device.dimensions["offset_M_deg"];
    assert!((0.5 * (low + high) - centre).abs() < 1e-9);
    // stephenson-leg-synthesis.toml: ROM within 2 deg, transmission 30 deg, margin 1 mm,
    // knee -5..110 and hip -30..90 deg; each made 1 stricter
    let c = &device.constraints.leg;
    assert_eq!(
        (
            c.rom_tolerance_deg,
            c.min_transmission_deg,
            c.min_assembly_margin_mm
        ),
        (1.0, 31.0, 2.0)
    );
    assert_eq!(
        (c.knee_flexion_deg, c.hip_flexion_deg),
        ((-4.0, 109.0), (-29.0, 89.0))
    );
    let (h, rows) = table(&folder.join("settings.csv"));
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r[h.iter().position(|c| c == "feasible").unwrap()], "true");
        assert!(col(&h, r, "hip_rom_error_deg").abs() <= 1.0 + 1e-9);
        assert!(col(&h, r, "knee_rom_error_deg").abs() <= 1.0 + 1e-9);
        assert!(col(&h, r, "min_transmission_deg") >= 31.0 - 1e-9);
        assert!(col(&h, r, "assembly_margin_mm") >= 2.0 - 1e-9);
        assert!(col(&h, r, "knee_flexion_min_deg") >= -4.0 - 1e-9);
        assert!(col(&h, r, "hip_flexion_max_deg") <= 89.0 + 1e-9);
        let v = col(&h, r, "offset_M_deg");
        let i = on_pitch(v, low, 2.0).unwrap_or_else(|| panic!("offset_M_deg {v} off its holes"));
        assert_eq!(i as f64, col(&h, r, "offset_M_deg_position"));
    }
    let o = exosynth(&["verify", folder.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let design = folder.join("design-h1650.toml");
    let text = std::fs::read_to_string(&design).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("\"offset_M_deg\" = "))
        .unwrap();
    let v: f64 = line
        .trim_start_matches("\"offset_M_deg\" = ")
        .parse()
        .unwrap();
    std::fs::write(
        &design,
        text.replace(line, &format!("\"offset_M_deg\" = {}", v + 1.0)),
    )
    .unwrap();
    let o = exosynth(&["verify", folder.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        report.contains("adjustments.offset_M_deg.positions_deg"),
        "{report}"
    );
}

/// An angle's keys are in degrees and a length's in millimetres: either mixed up, or a
/// pitch of 0 deg, exits 2 naming the key and its line.
#[test]
fn bad_turns_are_refused_naming_the_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let problem =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/stephenson-leg-synthesis.toml");
    for (bad, reason) in [
        (
            "offset_M_deg = { travel_deg = 10.0, pitch_deg = 0.0 }",
            "pitch_deg must be a number > 0",
        ),
        (
            "offset_M_deg = { travel_mm = 10.0 }",
            "is an angle: give travel_deg",
        ),
        (
            "EC = { travel_deg = 10.0 }",
            "is not an angle: give travel_mm",
        ),
        (
            "offset_M_deg = { travel_deg = 0.0 }",
            "travel_deg must be a number > 0",
        ),
        (
            "offset_M_deg = { kind = \"slide\", travel_deg = 10.0 }",
            "its kind is \"turn\"",
        ),
    ] {
        let text = format!(
            "name = \"bad\"\nproblem = \"{}\"\n[patients]\nheights_mm = {{ from = 1700.0, to = 1700.0, step = 50.0 }}\n[adjustments]\n{bad}\n",
            problem.display()
        );
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, &text).unwrap();
        let o = exosynth(&[
            "family",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{bad}: {e}");
        let key = format!("adjustments.{}", bad.split(' ').next().unwrap());
        assert!(
            e.contains(&key) && e.contains(reason) && e.contains(":6"),
            "{bad}: {e}"
        );
        assert!(!out.exists(), "{bad}: wrote {}", out.display());
    }
    // a margin that would leave no room: the problem's ROM tolerance is 2 deg
    let text = format!(
        "name = \"bad\"\nproblem = \"{}\"\n[patients]\nheights_mm = {{ from = 1700.0, to = 1700.0, step = 50.0 }}\n[tolerance]\nmm = 0.1\nmargin = 2.0\n",
        problem.display()
    );
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, &text).unwrap();
    let o = exosynth(&[
        "family",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("tolerance.margin")
            && e.contains("below the problem's rom_tolerance_deg")
            && e.contains(":5"),
        "{e}"
    );
    assert!(!out.exists());
}

/// A device carried into a family on positions (as `family --plan` carries each step's
/// device, and its two frames the one-frame device) never ends worse: the carried device,
/// already on positions, is a candidate again after the continuous steps. Two searches of
/// the same family (another seed, 500 evaluations and no seed designs for the second) end
/// at different devices; the better one is carried into the other's search, which alone
/// ended worse.
#[test]
fn a_carried_device_on_positions_never_ends_worse() {
    use exosynth::optimise::{optimise_family, optimise_family_from};
    use exosynth::problem::parse_family;
    let file = Path::new("positions.toml");
    let family = parse_family(file, &family_text("")).unwrap();
    let first = optimise_family(&family, &Default::default()).unwrap();
    let mut other = family.clone();
    other.problem.budget.seed = 7;
    other.problem.budget.evaluations = 500;
    other.problem.seed_designs = None;
    let second = optimise_family(&other, &Default::default()).unwrap();
    assert_ne!(first.key, second.key, "the two searches must differ");
    let (better, searched, alone) = if second.key < first.key {
        (&second, &family, &first)
    } else {
        (&first, &other, &second)
    };
    assert!(alone.key > better.key);
    let again =
        optimise_family_from(searched, &Default::default(), better, &family.adjustments).unwrap();
    assert!(
        again.key <= better.key,
        "{:?} after carrying {:?} (alone {:?})",
        again.key,
        better.key,
        alone.key
    );
}
