//! `exosynth family` on a topology file: one device for several patients, each patient's
//! modules set to its thigh and shank, every other dimension shared; its files re-checked by
//! `analyse` and `verify`; bad family files; and the shipped family regenerated bit for bit.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `exosynth` in `dir` on `threads` threads.
fn exosynth(dir: &Path, args: &[&str], threads: usize) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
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

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// A scratch folder with a copy of problems/ and a family file `f.toml` in it, and
/// `stephenson-quick.toml`: the Stephenson problem with a Nelder-Mead polish of 50 iterations
/// (400 by default), for the tests of a family's structure and determinism rather than its
/// quality. At a small budget the polish is most of a family's time (21.8 s against 7.3 s for
/// 3 patients at 30,000 evaluations).
fn with_family(family: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&repo().join("problems"), &dir.path().join("problems"));
    std::fs::write(dir.path().join("problems/f.toml"), family).unwrap();
    let problem =
        std::fs::read_to_string(repo().join("problems/stephenson-leg-synthesis.toml")).unwrap();
    assert!(!problem.contains("[search]"));
    std::fs::write(
        dir.path().join("problems/stephenson-quick.toml"),
        format!("{problem}\n[search]\npolish_iterations = 50\n"),
    )
    .unwrap();
    dir
}

/// A family of the quick Stephenson problem (see [`with_family`]).
fn quick_family_file(heights: &str, evaluations: u64) -> String {
    family_file(heights, evaluations).replace(
        "problem = \"stephenson-leg-synthesis.toml\"",
        "problem = \"stephenson-quick.toml\"",
    )
}

fn family_file(heights: &str, evaluations: u64) -> String {
    format!(
        "name = \"f\"\nproblem = \"stephenson-leg-synthesis.toml\"\naggregate = \"worst\"\nevaluations = {evaluations}\n[patients]\nheights_mm = {heights}\n"
    )
}

/// The rows of a CSV with a `#` provenance line, by column name.
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(r: &HashMap<String, String>, k: &str) -> f64 {
    r[k].parse()
        .unwrap_or_else(|_| panic!("{k}: {:?}", r.get(k)))
}

/// A design file's `[values]`, by name.
fn values(path: &Path) -> toml::Table {
    let t: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    t["values"].as_table().unwrap().clone()
}

/// A family of one patient finds what the search of that patient finds with the same budget:
/// the same basin, the path RMS within 0.1 %.
#[test]
fn a_topology_family_of_one_patient_matches_that_patients_search() {
    let dir = with_family(&family_file(
        "{ from = 1750.0, to = 1750.0, step = 50.0 }",
        20000,
    ));
    let d = dir.path();
    ok(&exosynth(d, &["family", "problems/f.toml", "--quiet"], 2));
    ok(&exosynth(
        d,
        &[
            "optimise",
            "problems/stephenson-leg-synthesis.toml",
            "--evaluations",
            "20000",
            "--quiet",
        ],
        2,
    ));
    let fam = rows(&d.join("results/f/settings.csv"));
    let opt = rows(&d.join("results/stephenson-leg-synthesis/designs.csv"));
    assert_eq!(fam.len(), 1);
    // The family refines its device by the device refinement and polishes it on the family's
    // rank, not by the single-patient SQP, so it lands in the same basin but not on the same
    // bits: within 0.1 % of the patient's own search, and both feasible.
    let (f, o) = (num(&fam[0], "path_rms_mm"), num(&opt[0], "path_rms_mm"));
    assert!((f - o).abs() <= 1e-3 * o, "family {f} mm, optimise {o} mm");
    assert_eq!(fam[0]["feasible"], "true");
    assert_eq!(opt[0]["feasible"], "true");
    let (a, b) = (
        values(&d.join("results/f/design-h1750.toml")),
        values(&d.join("results/stephenson-leg-synthesis/design-1.toml")),
    );
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, x) in &a {
        let (x, y) = (x.as_float().unwrap(), b[k].as_float().unwrap());
        // the same design up to the refinement's last steps (angles in deg, lengths in mm)
        assert!((x - y).abs() <= 2.0, "{k}: family {x}, optimise {y}");
    }
}

/// Three patients: each one's modules are its thigh and shank (0.245 H and 0.246 H), every
/// other value is device.toml's, the aggregate is the worst, each design file re-checks by
/// `analyse`'s code (`verify`, 0 findings), one and two threads give the same bytes, and a
/// changed shared value is found.
#[test]
fn a_topology_family_shares_all_but_the_modules_and_re_checks() {
    let dir = with_family(&quick_family_file(
        "{ from = 1700.0, to = 1800.0, step = 50.0 }",
        30000,
    ));
    let d = dir.path();
    let table = ok(&exosynth(d, &["family", "problems/f.toml"], 2));
    assert!(table.contains("patients served"), "{table}");
    let root = d.join("results/f");
    let settings = rows(&root.join("settings.csv"));
    assert_eq!(settings.len(), 3);
    let device: toml::Table = std::fs::read_to_string(root.join("device.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(device["topology_name"].as_str(), Some("stephenson-leg"));
    let shared = device["dimensions"].as_table().unwrap();
    assert!(!shared.contains_key("AF") && !shared.contains_key("FM"));
    for r in &settings {
        let h = num(r, "height_mm");
        assert!((num(r, "AF") - 0.245 * h).abs() < 1e-9, "{r:?}");
        assert!((num(r, "FM") - 0.246 * h).abs() < 1e-9, "{r:?}");
        let v = values(&root.join(format!("design-{}.toml", r["patient"])));
        assert_eq!(v.len(), shared.len() + 2);
        for (k, x) in shared {
            assert_eq!(v[k].as_float(), x.as_float(), "{k} of {}", r["patient"]);
        }
    }
    let check = ok(&exosynth(d, &["verify", "results/f"], 1));
    assert!(check.contains("verified 3 designs: 0 findings"), "{check}");
    // one thread, another folder: the same bytes but the manifest's time
    std::fs::rename(&root, d.join("results/two")).unwrap();
    ok(&exosynth(d, &["family", "problems/f.toml", "--quiet"], 1));
    for e in std::fs::read_dir(d.join("results/two")).unwrap() {
        let n = e.unwrap().file_name();
        if n != "manifest.json" {
            let a = std::fs::read(d.join("results/two").join(&n)).unwrap();
            let b = std::fs::read(root.join(&n)).unwrap();
            assert!(a == b, "{n:?} differs between 1 and 2 threads");
        }
    }
    let design = root.join("design-h1750.toml");
    let text = std::fs::read_to_string(&design).unwrap();
    let line = text.lines().find(|l| l.starts_with("\"DE\" = ")).unwrap();
    std::fs::write(&design, text.replace(line, "\"DE\" = 100.0")).unwrap();
    let o = exosynth(d, &["verify", "results/f"], 1);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("DE is 100 in the design file"), "{out}");
    assert!(out.contains("path_rms_mm: recomputed"), "{out}");
}

/// Bad topology family files exit 2, name the file and the key, and write nothing.
#[test]
fn bad_topology_family_files_exit_2() {
    let grid = "{ from = 1700.0, to = 1800.0, step = 100.0 }";
    let base = family_file(grid, 1000);
    let cases: Vec<(String, &str, &str)> = vec![
        // adjustments are by the topology's own dimension names
        (
            format!("{base}[adjustments]\nAB = {{ travel_mm = 20.0 }}\n"),
            "adjustments.AB",
            "no such dimension of stephenson-leg",
        ),
        (
            base.replace("stephenson-leg-synthesis.toml", "fourbar-arc-5.toml"),
            "problem",
            "target points",
        ),
        // (a patient with a gait of its own is served as on the paper's leg: one family code)
        (
            base.replace("stephenson-leg-synthesis.toml", "narrow.toml"),
            "modules",
            "cannot reach patient h1700",
        ),
    ];
    for (text, key, reason) in cases {
        let dir = with_family(&text);
        let p = dir.path().join("problems");
        std::fs::write(
            p.join("p.csv"),
            "id,height_mm,gait_file\na,1700,gait/normative.csv\n",
        )
        .unwrap();
        let narrow = std::fs::read_to_string(p.join("stephenson-leg-synthesis.toml"))
            .unwrap()
            .replace("AF = [350.0, 550.0]", "AF = [420.0, 550.0]");
        std::fs::write(p.join("narrow.toml"), narrow).unwrap();
        let o = exosynth(dir.path(), &["family", "problems/f.toml"], 1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(err.contains(key) && err.contains(reason), "{key}: {err}");
        assert!(err.contains(".toml"), "{err}");
        assert!(!dir.path().join("results").exists(), "{key}");
    }
    // --frames runs on any topology, but needs the threshold that says who is served
    let dir = with_family(&base);
    let o = exosynth(dir.path(), &["family", "problems/f.toml", "--frames"], 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("f.toml") && err.contains("path_rms_threshold_mm"),
        "{err}"
    );
    assert!(!dir.path().join("results").exists());
}

/// The shipped topology family regenerates bit for bit (the manifest's time aside), and
/// `verify` finds it consistent.
#[test]
fn the_shipped_topology_family_is_regenerated_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let name = "family-stephenson-1700-1800";
    ok(&exosynth(
        &repo(),
        &[
            "family",
            &format!("problems/{name}.toml"),
            "--out",
            out,
            "--quiet",
        ],
        2,
    ));
    let shipped = repo().join("results").join(name);
    let mut names: Vec<String> = std::fs::read_dir(&shipped)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "manifest.json")
        .collect();
    names.sort();
    assert!(names.iter().any(|n| n == "settings.csv"), "{names:?}");
    for n in &names {
        let a = std::fs::read(shipped.join(n)).unwrap();
        let b = std::fs::read(dir.path().join(name).join(n)).unwrap();
        assert!(a == b, "{name}/{n} is not what its family file gives");
    }
    let check = ok(&exosynth(
        &repo(),
        &["verify", shipped.to_str().unwrap()],
        1,
    ));
    assert!(check.contains("0 findings"), "{check}");
}

/// The clinic's device regenerates bit for bit (the manifest's time aside), with the fit
/// folders of its shortest and tallest new patients; `verify` finds them consistent (the
/// positions included); and it is what the study says, measured here by `analyse` of each
/// design file, not by the family's table: all 9 patients within 20 mm with every constraint
/// of the problem met, each still meeting them in 95 % of its devices built with +-0.1 mm. The seed designs it starts from are what their own problem gives.
#[test]
fn the_clinic_device_and_its_fits_are_regenerated_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let name = "clinic-1500-1900";
    // 2 threads: a family's runs on one and two threads are compared by
    // tests/cli.rs, adjustments_stay_on_their_slots_and_runs_match_on_one_and_two_threads
    ok(&exosynth(
        &repo(),
        &[
            "family",
            &format!("problems/{name}.toml"),
            "--out",
            out,
            "--quiet",
        ],
        2,
    ));
    let same = |folder: &str| {
        let shipped = repo().join("results").join(folder);
        let mut names: Vec<String> = std::fs::read_dir(&shipped)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "manifest.json")
            .collect();
        names.sort();
        assert!(names.len() >= 5, "{names:?}");
        for n in &names {
            let a = std::fs::read(shipped.join(n)).unwrap();
            let b = std::fs::read(dir.path().join(folder).join(n)).unwrap();
            assert!(a == b, "{folder}/{n} is not what its file gives");
        }
        let check = ok(&exosynth(
            &repo(),
            &["verify", shipped.to_str().unwrap()],
            1,
        ));
        assert!(check.contains("0 findings"), "{check}");
    };
    same(name);
    // two of the four shipped fits: the ends of the range (the CI budget)
    for h in ["1525", "1825"] {
        ok(&exosynth(
            &repo(),
            &[
                "fit",
                &format!("results/{name}"),
                "--height-mm",
                h,
                "--out",
                out,
                "--quiet",
            ],
            2,
        ));
        same(&format!("{name}-fit-h{h}"));
    }
    // and the shipped fit with a crank schedule, which carries it and its schedule.csv
    ok(&exosynth(
        &repo(),
        &[
            "fit",
            &format!("results/{name}"),
            "--height-mm",
            "1725",
            "--id",
            "h1725-schedule",
            "--schedule-terms",
            "4",
            "--schedule-drive",
            "per-leg",
            "--out",
            out,
            "--quiet",
        ],
        2,
    ));
    same(&format!("{name}-fit-h1725-schedule"));
    let scheduled = std::fs::read_to_string(repo().join(format!(
        "results/{name}-fit-h1725-schedule/design-h1725-schedule.toml"
    )))
    .unwrap();
    assert!(scheduled.contains("\n[schedule]"), "{scheduled}");
    let table = |file: &str| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(repo().join("results").join(name).join(file)).unwrap();
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| l.split(',').map(String::from).collect())
            .collect()
    };
    let built = table("tolerance.csv");
    let mut served = 0;
    for (i, h) in (0..9).map(|i| (i, 1500 + 50 * i)) {
        let file = repo().join(format!("results/{name}/design-h{h}.toml"));
        let d = exosynth::problem::parse_design(&file, &std::fs::read_to_string(&file).unwrap())
            .unwrap();
        let a = exosynth::analysis::analyse(d, 360, &Default::default()).unwrap();
        let m = a.patient.unwrap().fit.metrics;
        let v = exosynth::fit::Constraints::default().violation(&m.constraint_values());
        if m.path_rms_mm < 20.0 && v <= 0.0 {
            served += 1;
            assert_eq!(built[i][0], format!("h{h}"));
            let share: f64 = built[i][6].parse().unwrap();
            assert!(share >= 0.95, "h{h}: {share} of the built devices feasible");
        }
    }
    assert_eq!(served, 9, "{served} of 9 served");
    // the family's own count, by constraints 0.5 stricter, is never more
    let settings = table("settings.csv");
    let strict = settings
        .iter()
        .filter(|r| r.last().unwrap() == "true")
        .count();
    assert!(strict <= served, "{strict} > {served}");
    // the seed designs: the ranked designs of stephenson-long-links.toml
    ok(&exosynth(
        &repo(),
        &[
            "optimise",
            "problems/stephenson-long-links.toml",
            "--out",
            out,
            "--quiet",
        ],
        2,
    ));
    let rows = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .map(String::from)
            .collect()
    };
    let made =
        std::fs::read_to_string(dir.path().join("stephenson-long-links/designs.csv")).unwrap();
    let seeds =
        std::fs::read_to_string(repo().join("problems/seeds/stephenson-long-links.csv")).unwrap();
    assert_eq!(rows(&made), rows(&seeds));
}

/// A scratch copy of the shipped topology family's folder.
fn shipped_device() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_tree(
        &repo().join("results/family-stephenson-1700-1800"),
        &dir.path().join("device"),
    );
    dir
}

/// `fit` on a topology device: the family's own patients get their settings.csv rows back
/// byte for byte; a new patient's modules are the hand rule's (0.245 H and 0.246 H) and every
/// other value is device.toml's; `analyse` and `verify` agree with the folder; 1 and 2
/// threads give the same bytes.
#[test]
fn fit_on_a_topology_device_sets_the_modules_and_nothing_else() {
    let dir = shipped_device();
    let d = dir.path();
    let family = std::fs::read_to_string(d.join("device/settings.csv")).unwrap();
    for h in ["1700", "1750", "1800"] {
        ok(&exosynth(
            d,
            &["fit", "device", "--height-mm", h, "--quiet"],
            2,
        ));
        let fitted = std::fs::read_to_string(d.join(format!(
            "results/family-stephenson-1700-1800-fit-h{h}/settings.csv"
        )))
        .unwrap();
        let row = fitted.lines().nth(2).unwrap();
        assert!(
            family.lines().any(|l| l == row),
            "h{h}: {row} is not a row of the family's settings.csv"
        );
    }
    let out = ok(&exosynth(d, &["fit", "device", "--height-mm", "1725"], 2));
    assert!(
        out.lines().any(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            w.starts_with(&["AF", "femur", "module", "422.62", "mm"])
        }) && out.contains("served"),
        "{out}"
    );
    let folder = d.join("results/family-stephenson-1700-1800-fit-h1725");
    let row = &rows(&folder.join("settings.csv"))[0];
    assert!((num(row, "AF") - 0.245 * 1725.0).abs() < 1e-9);
    assert!((num(row, "FM") - 0.246 * 1725.0).abs() < 1e-9);
    let device: toml::Table =
        toml::from_str(&std::fs::read_to_string(d.join("device/device.toml")).unwrap()).unwrap();
    let values = values(&folder.join("design-h1725.toml"));
    let shared = device["dimensions"].as_table().unwrap();
    assert_eq!(values.len(), shared.len() + 2);
    for (k, v) in shared {
        assert_eq!(values[k].as_float(), v.as_float(), "{k}");
    }
    let check = ok(&exosynth(d, &["verify", folder.to_str().unwrap()], 1));
    assert!(check.contains("verified 1 designs: 0 findings"), "{check}");
    let a = ok(&exosynth(
        d,
        &[
            "analyse",
            folder.join("design-h1725.toml").to_str().unwrap(),
            "--out",
            "analysed",
            "--json",
        ],
        1,
    ));
    let v: serde_json::Value = serde_json::from_str(&a).unwrap();
    let (got, want) = (
        v["fit"]["path_rms_mm"].as_f64().unwrap(),
        num(row, "path_rms_mm"),
    );
    assert!(
        (got - want).abs() <= 1e-9 * want,
        "analyse gives {got} mm, settings.csv {want}"
    );
    let two = std::fs::read_dir(&folder).unwrap();
    std::fs::rename(&folder, d.join("first")).unwrap();
    ok(&exosynth(
        d,
        &["fit", "device", "--height-mm", "1725", "--quiet"],
        1,
    ));
    for e in two {
        let n = e.unwrap().file_name();
        if n != "manifest.json" {
            let a = std::fs::read(d.join("first").join(&n)).unwrap();
            let b = std::fs::read(folder.join(&n)).unwrap();
            assert!(a == b, "{n:?} differs between 1 and 2 threads");
        }
    }
    // a thigh the femur module cannot reach: refused by the range's key, nothing written
    let o = exosynth(
        d,
        &["fit", "device", "--thigh-mm", "555", "--shank-mm", "480"],
        1,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("device.toml") && err.contains("modules.AF.range_mm"),
        "{err}"
    );
    assert!(
        !d.join("results/family-stephenson-1700-1800-fit-t555-s480")
            .exists()
    );
}

/// Bad topology devices exit 2, naming device.toml, the key and (where the key is there) the
/// line, and write nothing.
#[test]
fn bad_topology_devices_exit_2() {
    let text =
        std::fs::read_to_string(repo().join("results/family-stephenson-1700-1800/device.toml"))
            .unwrap();
    let de = text.lines().find(|l| l.starts_with("DE = ")).unwrap();
    // the line of the mode, counted here: the refusal must name it
    let mode_line = format!(
        "device.toml:{}:",
        1 + text
            .lines()
            .position(|l| l.starts_with("mode_B = "))
            .unwrap()
    );
    let cases: Vec<(String, &str, &str)> = vec![
        (
            text.replacen("mode_B = ", "mode_B = 2 # ", 1),
            "modes.mode_B",
            mode_line.as_str(),
        ),
        (
            text.replace("direction = -1", "direction = 0"),
            "direction",
            "+1 or -1",
        ),
        (text.replace(de, ""), "dimensions.DE", "missing"),
        (
            text.replace(de, &format!("{de}\nZZ = 1.0")),
            "dimensions.ZZ",
            "no such dimension",
        ),
        (
            text.replace(de, &format!("{de}\nAF = 400.0")),
            "dimensions.AF",
            "set per patient",
        ),
        (text.replace(de, "DE = -5.0"), "dimensions.DE", ">= 0"),
        (
            text.replace(
                "topology_name = \"stephenson-leg\"",
                "topology_name = \"four-bar\"",
            ),
            "topology_name",
            "stephenson-leg",
        ),
        (
            text.replacen("range_mm = [350.0, 550.0]", "range_mm = [600.0, 500.0]", 1),
            "modules.AF.range_mm",
            "0 < lo <= hi",
        ),
        (
            text.replace("min_transmission_deg = 30.0", "min_transmission_deg = nan"),
            "constraints.min_transmission_deg",
            "finite",
        ),
        (
            text.replace("topology = \"topology.toml\"", "topology = \"none.toml\""),
            "topology",
            "cannot read",
        ),
        (
            text.replace("thigh_reference = \"pelvis\"", "thigh_reference = \"up\""),
            "thigh_reference",
            "pelvis",
        ),
    ];
    for (bad, key, reason) in cases {
        assert_ne!(bad, text, "{key}: the edit did not apply");
        let dir = shipped_device();
        std::fs::write(dir.path().join("device/device.toml"), bad).unwrap();
        let o = exosynth(dir.path(), &["fit", "device", "--height-mm", "1725"], 1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {err}");
        assert!(
            err.contains("device.toml")
                && err.contains(&format!("`{key}`"))
                && err.contains(reason),
            "{key}: {err}"
        );
        assert!(!dir.path().join("results").exists(), "{key}");
    }
}

/// Adjustments are data on any topology: a Stephenson family with a telescoping link (EB), a
/// pivot sliding along its link (HB) and a frame pivot in a slot (H, vertical). Each patient's
/// settings stay within their travel, the design files hold exactly the device plus the
/// settings, `verify` finds nothing, and `--frames` and `fit` run on the same family.
#[test]
fn a_stephenson_family_takes_adjustments_frames_and_fit() {
    let grid = "{ from = 1600.0, to = 1800.0, step = 100.0 }";
    // the threshold is a top-level key, so it goes before [patients]; the adjustments after
    let family = format!(
        "{}[adjustments]\nEB = {{ kind = \"telescope\", travel_mm = 30.0 }}\nHB = {{ kind = \"slide\", travel_mm = 20.0 }}\nH = {{ slot_deg = 90.0, travel_mm = 20.0 }}\n",
        quick_family_file(grid, 20000).replacen(
            "[patients]",
            "path_rms_threshold_mm = 200.0\n[patients]",
            1
        )
    );
    let dir = with_family(&family);
    let d = dir.path();
    let table = ok(&exosynth(d, &["family", "problems/f.toml"], 2));
    assert!(table.contains("patients served"), "{table}");
    let root = d.join("results/f");
    let device: toml::Table = std::fs::read_to_string(root.join("device.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let shared = device["dimensions"].as_table().unwrap();
    // the problem's own search settings go with the device, and `fit` below reads them (it
    // refused the key before)
    assert_eq!(device["search"]["polish_iterations"].as_integer(), Some(50));
    let adjustments = device["adjustments"].as_table().unwrap();
    assert_eq!(
        adjustments.keys().collect::<Vec<_>>(),
        ["EB", "H", "HB"],
        "{adjustments:?}"
    );
    let settings = rows(&root.join("settings.csv"));
    assert_eq!(settings.len(), 3);
    for r in &settings {
        let v = values(&root.join(format!("design-{}.toml", r["patient"])));
        let x = |k: &str| v[k].as_float().unwrap();
        let centre = |k: &str| shared[k].as_float().unwrap();
        // each length within half its travel of the device's centre, and the settings.csv value
        for (k, travel) in [("EB", 30.0), ("HB", 20.0)] {
            assert!(
                (x(k) - centre(k)).abs() <= travel / 2.0 + 1e-9,
                "{k}: {r:?}"
            );
            assert!((x(k) - num(r, k)).abs() < 1e-9, "{k}: {r:?}");
        }
        // H moves along its vertical slot only
        assert_eq!(x("H.x"), centre("H.x"));
        assert!((x("H.y") - centre("H.y")).abs() <= 10.0 + 1e-9, "{r:?}");
        // everything else is the device's, bit for bit
        for k in [
            "DE",
            "EC",
            "CF",
            "D.x",
            "D.y",
            "offset_C_deg",
            "offset_M_deg",
        ] {
            assert_eq!(x(k), centre(k), "{k} of {}", r["patient"]);
        }
    }
    let check = ok(&exosynth(d, &["verify", "results/f"], 1));
    assert!(check.contains("verified 3 designs: 0 findings"), "{check}");
    // a new patient on the device: settings within their travel, verified
    ok(&exosynth(
        d,
        &["fit", "results/f", "--height-mm", "1650", "--quiet"],
        1,
    ));
    let fitted = d.join("results/f-fit-h1650");
    let check = ok(&exosynth(d, &["verify", fitted.to_str().unwrap()], 1));
    assert!(check.contains("0 findings"), "{check}");
    // frame sizes of the same family
    ok(&exosynth(
        d,
        &["family", "problems/f.toml", "--frames", "--quiet"],
        2,
    ));
    let frames = std::fs::read_to_string(d.join("results/f-frames/frames.csv")).unwrap();
    assert!(
        frames.lines().filter(|l| !l.starts_with('#')).count() >= 2,
        "{frames}"
    );
}
