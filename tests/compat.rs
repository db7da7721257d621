//! Files written before the one stack still read, and mean what they meant: the copies in
//! tests/data/e2c2e12/ (results and problems of commit e2c2e12) through the compat layer.
//! Each is checked against numbers that commit wrote itself (its designs.csv, its
//! settings.csv), not against the code under test.

use exosynth::optimise::fit_frames;
use exosynth::problem::{SweepPatient, parse_design, parse_family, read_devices};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/e2c2e12")
        .join(p)
}

/// A CSV's rows (comment lines skipped), every column by name.
fn rows(path: &Path) -> Vec<BTreeMap<String, String>> {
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

/// A leg design file of the earlier flat form analyses to the path RMS its designs.csv gave.
#[test]
fn a_flat_leg_design_file_analyses_to_its_recorded_path_rms() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        data("leg-synthesis-design-1.toml"),
        dir.path().join("design-1.toml"),
    )
    .unwrap();
    // the gait it names: the normative table, as that commit copied it beside its designs
    std::fs::copy(
        data("family-1500-1900/gait.csv"),
        dir.path().join("gait.csv"),
    )
    .unwrap();
    let file = dir.path().join("design-1.toml");
    let d = parse_design(&file, &std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(d.mechanism.topology.name, "paper-second");
    assert!(d.modes_given);
    let a = exosynth::analysis::analyse(d, 360, &Default::default()).unwrap();
    let rms = a.patient.unwrap().fit.metrics.path_rms_mm;
    let recorded: f64 = rows(&data("leg-synthesis-designs.csv"))[0]["path_rms_mm"]
        .parse()
        .unwrap();
    assert!((rms - recorded).abs() <= 1e-9, "{rms} vs {recorded}");
}

/// A family file of the paper's leg with AB, FG and D as its adjustments reads as the one
/// form: slides on the two lengths and a slot on the point, in the topology's order.
#[test]
fn a_leg_family_file_reads_its_adjustments_by_dimension_name() {
    let dir = tempfile::tempdir().unwrap();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    for f in [
        "leg-synthesis.toml",
        "seeds/leg-designs.csv",
        "gait/normative.csv",
    ] {
        let to = dir.path().join(f);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(repo.join(f), to).unwrap();
    }
    let file = dir.path().join("family.toml");
    std::fs::copy(data("family-1500-1900-adjustable.toml"), &file).unwrap();
    let f = parse_family(&file, &std::fs::read_to_string(&file).unwrap()).unwrap();
    let kinds: Vec<(&str, &str, f64)> = f
        .adjustments
        .iter()
        .map(|a| (a.name.as_str(), a.kind.name(), a.travel))
        .collect();
    assert_eq!(
        kinds,
        [
            ("AB", "slide", 40.0),
            ("FG", "slide", 40.0),
            ("D", "slot", 40.0)
        ]
    );
    assert_eq!(f.patients.len(), 9);
}

/// A device.toml of that commit, fitted to each of its family's patients, gives that family's
/// settings.csv row back to 1e-9 (a device with adjustments: or settings fit's refinement
/// found better): the paper leg's modules-only device, its device with three adjustments, and
/// a Stephenson device of the topology form.
#[test]
fn an_old_device_fitted_to_its_own_patients_gives_their_settings_back() {
    for family in [
        "family-1500-1900",
        "family-1500-1900-adjustable",
        "family-stephenson-1700-1800",
    ] {
        let frames = read_devices(&data(family)).unwrap();
        let device = &frames[0].device;
        for row in rows(&data(family).join("settings.csv")) {
            let h: f64 = row["height_mm"].parse().unwrap();
            let who = SweepPatient {
                id: row["patient"].clone(),
                height_mm: Some(h),
                thigh_mm: None,
                shank_mm: None,
                gait: None,
            };
            let spec = device.patient_spec(Some(h), None, None);
            let choice = fit_frames(&frames, &who, &spec, 1).unwrap();
            let s = &choice.best().setting;
            let mut fresh: BTreeMap<String, f64> = s.mechanism.named_values().into_iter().collect();
            fresh.extend(s.metrics.named().iter().map(|(k, v)| (k.to_string(), *v)));
            fresh.insert("violation".into(), s.violation);
            for (j, a) in device.adjustments.iter().enumerate() {
                fresh.insert(format!("{}_slot_offset_mm", a.name), s.offsets_mm[j]);
            }
            // fit runs the family's own last step, then refines the settings further and
            // keeps only improvements: with adjustments it may end better than the row, never
            // worse (by shortfall, then path RMS); without, it is the row
            let stored = (
                row["violation"].parse::<f64>().unwrap(),
                row["path_rms_mm"].parse::<f64>().unwrap(),
            );
            let better = s.violation < stored.0
                || (s.violation == stored.0 && s.metrics.path_rms_mm < stored.1);
            if !device.adjustments.is_empty() && better {
                continue;
            }
            let mut compared = 0;
            for (k, stored) in &row {
                let (Ok(stored), Some(v)) = (stored.parse::<f64>(), fresh.get(k)) else {
                    continue;
                };
                if k == "height_mm" || k == "weight" {
                    continue;
                }
                assert!(
                    (stored - v).abs() <= 1e-9 * (1.0 + stored.abs()),
                    "{family} {}: {k} was {stored}, now {v}",
                    row["patient"]
                );
                compared += 1;
            }
            assert!(compared >= 10, "{family}: only {compared} columns compared");
        }
    }
}
