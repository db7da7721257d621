//! The command line, driven in temporary folders.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const PAPER: &str = include_str!("../problems/paper-leg.toml");
const NORMATIVE: &str = include_str!("../problems/gait/normative.csv");
const SEEDS: &str = include_str!("../problems/seeds/leg-designs.csv");

/// Lays out `dir` like the repository: problems/paper-leg.toml, its gait table and the seed
/// designs the synthesis problems name.
fn repo_like(dir: &Path) {
    std::fs::create_dir_all(dir.join("problems/gait")).unwrap();
    std::fs::create_dir_all(dir.join("problems/seeds")).unwrap();
    std::fs::write(dir.join("problems/paper-leg.toml"), PAPER).unwrap();
    std::fs::write(dir.join("problems/gait/normative.csv"), NORMATIVE).unwrap();
    std::fs::write(dir.join("problems/seeds/leg-designs.csv"), SEEDS).unwrap();
}

fn exosynth(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run exosynth")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A temporary folder holding `problem.toml` with the given text.
fn with_problem(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.toml");
    std::fs::write(&path, text).unwrap();
    // the paper file's patient walks by gait/normative.csv, next to it
    std::fs::create_dir_all(dir.path().join("gait")).unwrap();
    std::fs::write(dir.path().join("gait/normative.csv"), NORMATIVE).unwrap();
    (dir, path)
}

/// Every file below `dir`, as relative paths.
fn files_below(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(files_below(&p));
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn analyse_writes_curves_and_four_figures() {
    let (dir, _) = with_problem(PAPER);
    let o = exosynth(dir.path(), &["analyse", "problem.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("results/problem");
    for f in [
        "curves.csv",
        "angles.svg",   // the paper's Figs. 3 and 4: link angles against time
        "trace-xy.svg", // Fig. 5: M's x and y against time
        "mechanism.svg",
        "torque.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("# exosynth"));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 2 + 16 + 4 + 2 + 5);
    assert_eq!(&header[..4], ["t_s", "crank_deg", "A_x_mm", "A_y_mm"]);
    assert_eq!(
        &header[18..],
        [
            "phi2_deg",
            "phi3_deg",
            "phi4_deg",
            "phi5_deg",
            "hip_flexion_deg",
            "knee_flexion_deg",
            "crank_torque_nm",
            "gravity_torque_nm",
            "inertia_torque_nm",
            "load_torque_nm",
            "shaft_torque_nm"
        ]
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 360);
    // one turn at 3 rad/s lasts 2 pi / 3 s
    assert!((rows[359][0] - 359.0 / 360.0 * std::f64::consts::TAU / 3.0).abs() < 1e-6);
    // hip A stays at the origin and D at the published pivot
    assert!(
        rows.iter()
            .all(|r| r[2] == 0.0 && r[3] == 0.0 && r[4] == 71.0 && r[5] == -252.0)
    );
    // the table marks the wearable mode
    let table = stdout(&o);
    let wearable: Vec<&str> = table.lines().filter(|l| l.contains("wearable")).collect();
    assert_eq!(wearable.len(), 1);
    assert!(
        wearable[0].trim_start().starts_with("-1     -1"),
        "{}",
        wearable[0]
    );
}

#[test]
fn analyse_json_has_the_documented_keys() {
    let (dir, _) = with_problem(PAPER);
    let o = exosynth(dir.path(), &["analyse", "problem.toml", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    for m in modes {
        for key in [
            "mode_B",
            "mode_G",
            "wearable",
            "hip_rom_deg",
            "knee_rom_deg",
            "trace_extent_x_mm",
            "trace_extent_y_mm",
            "min_transmission_deg",
            "assembles",
        ] {
            assert!(!m[key].is_null(), "key {key} missing");
        }
    }
    let w: Vec<_> = modes.iter().filter(|m| m["wearable"] == true).collect();
    assert_eq!(w.len(), 1);
    assert_eq!(
        (w[0]["mode_B"].as_i64(), w[0]["mode_G"].as_i64()),
        (Some(-1), Some(-1))
    );
    // M's extents agree with the curves file written by the same run
    let csv = std::fs::read_to_string(dir.path().join("results/problem/curves.csv")).unwrap();
    let mx: Vec<f64> = csv
        .lines()
        .skip(2)
        .map(|l| l.split(',').nth(16).unwrap().parse().unwrap())
        .collect();
    let ext = mx.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - mx.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!((ext - w[0]["trace_extent_x_mm"].as_f64().unwrap()).abs() < 1e-5);
}

#[test]
fn no_arguments_runs_the_default_sweep_and_reproduces_its_shipped_results() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    repo_like(dir.path());
    std::fs::create_dir_all(dir.path().join("problems/topologies")).unwrap();
    for f in [
        "leg-synthesis.toml",
        "stephenson-leg-synthesis.toml",
        "default-sweep.toml",
        "seeds/stephenson-leg.csv",
        "topologies/stephenson-leg.toml",
    ] {
        std::fs::copy(
            repo.join("problems").join(f),
            dir.path().join("problems").join(f),
        )
        .unwrap();
    }
    let o = exosynth(dir.path(), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("results: results/default-sweep"), "{out}");
    for variant in ["paper-leg", "stephenson-leg"] {
        let rows = out
            .lines()
            .filter(|l| l.contains(variant) && l.contains("path_rms"))
            .count();
        assert_eq!(rows, 5, "{variant}: {out}");
    }
    let made = sweep_files(&dir.path().join("results/default-sweep"));
    let shipped = sweep_files(&repo.join("results/default-sweep"));
    assert_eq!(
        made.iter().map(|f| &f.0).collect::<Vec<_>>(),
        shipped.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, a), (_, b)) in made.iter().zip(&shipped) {
        assert!(a == b, "{name} differs from the shipped results");
    }
}

#[test]
fn results_are_byte_identical_across_runs() {
    let (dir, _) = with_problem(PAPER);
    let read_all = |dir: &Path| -> Vec<(PathBuf, Vec<u8>)> {
        files_below(&dir.join("results"))
            .into_iter()
            .map(|p| (p.clone(), std::fs::read(&p).unwrap()))
            .collect()
    };
    assert!(
        exosynth(dir.path(), &["analyse", "problem.toml"])
            .status
            .success()
    );
    let first = read_all(dir.path());
    assert!(
        exosynth(dir.path(), &["analyse", "problem.toml"])
            .status
            .success()
    );
    assert_eq!(first, read_all(dir.path()));
    assert_eq!(first.len(), 10); // curves, 4 figures, 2 fit plots, torque, walking, animation
}

/// Runs `analyse` on a broken file and checks: exit code 2, one message naming the file and
/// every expected fragment, and no result written at all.
fn refuses(text: &str, expected: &[&str]) {
    refuses_with(text, &[], "problem.toml", expected)
}

/// As [`refuses`], with extra arguments, and the file the message must name.
fn refuses_with(text: &str, args: &[&str], file: &str, expected: &[&str]) {
    let (dir, _) = with_problem(text);
    let mut all = vec!["analyse", "problem.toml"];
    all.extend_from_slice(args);
    let o = exosynth(dir.path(), &all);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.contains(file),
        "message does not name the file {file}: {err}"
    );
    for e in expected {
        assert!(err.contains(e), "message lacks {e:?}: {err}");
    }
    assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
    assert!(!err.contains("panicked"));
    assert!(
        files_below(&dir.path().join("results")).is_empty(),
        "a result was written"
    );
    assert!(stdout(&o).is_empty());
}

fn replace_line(key: &str, with: &str) -> String {
    PAPER
        .lines()
        .map(|l| {
            if l.starts_with(&format!("{key} =")) {
                with.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The 1-based line of `key` in the paper file.
fn line_of(key: &str) -> usize {
    PAPER
        .lines()
        .position(|l| l.starts_with(&format!("{key} =")))
        .unwrap()
        + 1
}

#[test]
fn missing_key_is_refused() {
    refuses(&replace_line("AB", ""), &["missing field", "AB"]);
    let (dir, _) = with_problem(&replace_line("AB", ""));
    let err = stderr(&exosynth(dir.path(), &["analyse", "problem.toml"]));
    assert!(
        err.starts_with("error: problem.toml: "),
        "no made-up line number: {err}"
    );
}

#[test]
fn unknown_key_is_refused_with_its_line() {
    let text = format!("{PAPER}\nXY = 3.0\n");
    let line = text.lines().count();
    refuses(&text, &["unknown field", "XY", &format!(":{line}")]);
}

#[test]
fn zero_length_is_refused() {
    refuses(
        &replace_line("FG", "FG = 0"),
        &["`FG`", "> 0", &format!(":{}", line_of("FG"))],
    );
}

#[test]
fn negative_length_is_refused() {
    refuses(
        &replace_line("CG", "CG = -290.0"),
        &["`CG`", "-290", &format!(":{}", line_of("CG"))],
    );
}

#[test]
fn nan_length_is_refused() {
    refuses(
        &replace_line("AF", "AF = nan"),
        &["`AF`", "NaN", &format!(":{}", line_of("AF"))],
    );
}

#[test]
fn negative_ce_is_refused_but_zero_is_a_point_on_e() {
    refuses(&replace_line("CE", "CE = -1"), &["`CE`", ">= 0"]);
    let (dir, _) = with_problem(&replace_line("CE", "CE = 0"));
    let o = exosynth(dir.path(), &["analyse", "problem.toml"]);
    // C on E may or may not assemble, but it is never a bad length
    assert!(!stderr(&o).contains("`CE`"), "{}", stderr(&o));
}

#[test]
fn assembly_mode_other_than_plus_minus_one_is_refused() {
    refuses(
        &replace_line("mode_B", "mode_B = 2"),
        &["`mode_B`", "+1 or -1", &format!(":{}", line_of("mode_B"))],
    );
    refuses(
        &replace_line("mode_G", "mode_G = 0"),
        &["`mode_G`", "+1 or -1"],
    );
}

#[test]
fn design_that_assembles_in_no_mode_is_refused_saying_where_each_locks() {
    let err_text = replace_line("DE", "DE = 200.0");
    refuses(
        &err_text,
        &[
            "assembles in no mode",
            "mode_B +1 mode_G +1 locks (worst at crank",
            "mode_B -1 mode_G -1 locks (worst at crank",
            "misses by",
        ],
    );
}

#[test]
fn malformed_toml_is_refused_with_its_line() {
    let text = PAPER.replace("AB = 100.0", "AB = = 100.0");
    refuses(&text, &[&format!(":{}", line_of("AB"))]);
}

#[test]
fn unreadable_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = exosynth(dir.path(), &["analyse", "nope.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope.toml: cannot read"));
}

#[test]
fn help_explains_the_commands() {
    let dir = tempfile::tempdir().unwrap();
    let o = exosynth(dir.path(), &["analyse", "--help"]);
    assert!(o.status.success());
    let help = stdout(&o);
    for word in ["wearable", "--json", "--samples", "curves.csv"] {
        assert!(help.contains(word), "help lacks {word}");
    }
}

#[test]
fn shipped_results_are_regenerated_bit_for_bit() {
    // results/paper-leg/ in the repository must be exactly what the tool writes today.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    repo_like(dir.path());
    let o = exosynth(dir.path(), &["analyse", "problems/paper-leg.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let made = files_below(&dir.path().join("results/paper-leg"));
    let shipped = files_below(&repo.join("results/paper-leg"));
    assert_eq!(made.len(), shipped.len());
    for (m, s) in made.iter().zip(&shipped) {
        assert_eq!(m.file_name(), s.file_name());
        assert!(
            std::fs::read(m).unwrap() == std::fs::read(s).unwrap(),
            "{} differs",
            s.display()
        );
    }
}

// ---------------------------------------------------------------------------------------
// Patients and the fit.
// ---------------------------------------------------------------------------------------

#[test]
fn analyse_json_has_the_fit_keys_and_flags_override_the_file() {
    let (dir, _) = with_problem(PAPER);
    let o = exosynth(dir.path(), &["analyse", "problem.toml", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let fit = &v["fit"];
    for key in [
        "path_rms_mm",
        "path_max_mm",
        "shape_mm",
        "hip_rom_deg",
        "knee_rom_deg",
        "target_hip_rom_deg",
        "target_knee_rom_deg",
        "hip_rms_deg",
        "knee_rms_deg",
        "min_transmission_deg",
        "assembly_margin_mm",
        "phase_offset_deg",
        "direction",
    ] {
        assert!(fit[key].is_number(), "fit key {key} missing: {fit}");
    }
    assert_eq!(fit["patient"]["thigh_mm"], 450.0);
    // the normative table's own ranges
    assert!((fit["target_hip_rom_deg"].as_f64().unwrap() - 44.152).abs() < 1e-9);
    for f in ["fit-path.svg", "fit-angles.svg"] {
        assert!(dir.path().join("results/problem").join(f).is_file());
    }
    // a height flag replaces the file's measured sizes
    let o = exosynth(
        dir.path(),
        &["analyse", "problem.toml", "--json", "--height-mm", "1600"],
    );
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!((v["fit"]["patient"]["thigh_mm"].as_f64().unwrap() - 0.245 * 1600.0).abs() < 1e-9);
    // without a patient there is no fit
    let bare: String = PAPER.split("[patient]").next().unwrap().to_string();
    let (dir, _) = with_problem(&bare);
    let o = exosynth(dir.path(), &["analyse", "problem.toml", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["fit"].is_null());
    assert!(!dir.path().join("results/problem/fit-path.svg").exists());
}

#[test]
fn implausible_patients_are_refused() {
    refuses_with(
        PAPER,
        &["--height-mm", "17500"],
        "command line",
        &["--height-mm", "[1200, 2200]"],
    );
    refuses_with(
        PAPER,
        &["--thigh-mm", "450"],
        "command line",
        &["--shank-mm", "height_mm"],
    );
    let bad_ratio = PAPER.replace("shank_mm = 440.0", "shank_mm = 300.0");
    refuses(
        &bad_ratio,
        &["thigh-to-shank ratio", "[0.8, 1.25]", "patient.thigh_mm"],
    );
    let tiny = PAPER.replace("thigh_mm = 450.0", "thigh_mm = 45.0");
    let line = tiny
        .lines()
        .position(|l| l.starts_with("thigh_mm"))
        .unwrap()
        + 1;
    refuses(
        &tiny,
        &["patient.thigh_mm", "[260, 600]", &format!(":{line}")],
    );
    let unknown = PAPER.replace("thigh_mm = 450.0", "thigh = 450.0");
    refuses(&unknown, &["unknown field", "thigh"]);
    let reference = PAPER.replace("thigh_reference = \"pelvis\"", "thigh_reference = \"sky\"");
    refuses(
        &reference,
        &["thigh_reference", "\"pelvis\" or \"vertical\""],
    );
}

#[test]
fn bad_gait_tables_are_refused() {
    // missing gait file
    let missing = PAPER.replace("gait = \"gait/normative.csv\"", "gait = \"gait/nope.csv\"");
    refuses_with(&missing, &[], "nope.csv", &["cannot read"]);
    // a table without pelvic tilt cannot give thigh angles relative to the vertical
    let (dir, _) = with_problem(PAPER);
    std::fs::write(
        dir.path().join("g.csv"),
        "phase_pct,hip_deg,knee_deg\n0,30,0\n25,10,10\n50,-10,5\n75,20,60\n",
    )
    .unwrap();
    let o = exosynth(
        dir.path(),
        &[
            "analyse",
            "problem.toml",
            "--gait",
            "g.csv",
            "--thigh-reference",
            "vertical",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("g.csv") && stderr(&o).contains("pelvic_tilt_deg"),
        "{}",
        stderr(&o)
    );
    assert!(files_below(&dir.path().join("results")).is_empty());
    // phases that do not increase, named by line and column
    std::fs::write(
        dir.path().join("g.csv"),
        "phase_pct,hip_deg,knee_deg\n0,30,0\n25,10,10\n20,-10,5\n75,20,60\n",
    )
    .unwrap();
    let o = exosynth(dir.path(), &["analyse", "problem.toml", "--gait", "g.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("g.csv:4: `phase_pct`: phase 20 does not increase"),
        "{}",
        stderr(&o)
    );
    // a cell that is not a number
    std::fs::write(
        dir.path().join("g.csv"),
        "phase_pct,hip_deg,knee_deg\n0,30,0\n25,ten,10\n50,-10,5\n75,20,60\n",
    )
    .unwrap();
    let o = exosynth(dir.path(), &["analyse", "problem.toml", "--gait", "g.csv"]);
    assert!(
        stderr(&o).contains("g.csv:3: `hip_deg`: not a number"),
        "{}",
        stderr(&o)
    );
    assert!(files_below(&dir.path().join("results")).is_empty());
}

/// A clean recording: `strides` strides of 1 s of a hip and knee cycle at 100 Hz.
fn recording(strides: usize) -> String {
    let mut s = String::from("time_s,hip_deg,knee_deg\n");
    for i in 0..strides * 100 {
        let t = i as f64 * 0.01;
        let w = std::f64::consts::TAU * t;
        s += &format!(
            "{t:.2},{:.4},{:.4}\n",
            12.0 + 22.0 * w.sin(),
            30.0 - 30.0 * (w + 0.5).cos()
        );
    }
    s
}

#[test]
fn gait_average_writes_a_table_that_analyse_accepts() {
    let (dir, _) = with_problem(PAPER);
    std::fs::write(dir.path().join("rec.csv"), recording(8)).unwrap();
    let o = exosynth(
        dir.path(),
        &["gait", "average", "rec.csv", "-o", "mean.csv"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // 8 s of strides starting at a cut: 7 cuts inside, 6 whole cycles between them
    assert!(stdout(&o).contains("averaged 6 strides"), "{}", stdout(&o));
    let mean = std::fs::read_to_string(dir.path().join("mean.csv")).unwrap();
    assert!(mean.starts_with("# exosynth"));
    assert!(dir.path().join("mean.svg").is_file());
    // 50 samples, hip within the generated range
    let rows: Vec<&str> = mean
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 50);
    let o = exosynth(
        dir.path(),
        &["analyse", "problem.toml", "--json", "--gait", "mean.csv"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(
        v["fit"]["patient"]["gait"]
            .as_str()
            .unwrap()
            .ends_with("mean.csv")
    );
    // the sine's range of motion survives averaging (44 deg)
    assert!((v["fit"]["target_hip_rom_deg"].as_f64().unwrap() - 44.0).abs() < 0.2);
}

/// Runs `gait average` on a broken recording: exit 2, the message names the recording and
/// the reason, and neither output file is written.
fn average_refuses(text: &str, expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rec.csv"), text).unwrap();
    let o = exosynth(
        dir.path(),
        &["gait", "average", "rec.csv", "-o", "mean.csv"],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("rec.csv"), "{err}");
    for e in expected {
        assert!(err.contains(e), "message lacks {e:?}: {err}");
    }
    assert!(!dir.path().join("mean.csv").exists() && !dir.path().join("mean.svg").exists());
}

#[test]
fn gait_average_refuses_bad_recordings() {
    average_refuses(&recording(2), &["at least 3"]);
    let mut unsorted: Vec<String> = recording(8).lines().map(str::to_string).collect();
    unsorted.swap(100, 101);
    average_refuses(&unsorted.join("\n"), &["rec.csv:102", "not sorted in time"]);
    average_refuses(
        &recording(8).replace("knee_deg", "ankle_deg"),
        &["no knee_deg column"],
    );
    average_refuses(
        &recording(8).replace("time_s", "clock"),
        &["no time_s column"],
    );
}

// ---------------------------------------------------------------------------------------
// The optimiser.
// ---------------------------------------------------------------------------------------

const SYNTHESIS: &str = include_str!("../problems/leg-synthesis.toml");

/// A folder with problems/leg-synthesis.toml (as given) and its gait table.
fn synthesis_dir(text: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    repo_like(dir.path());
    std::fs::write(dir.path().join("problems/leg-synthesis.toml"), text).unwrap();
    dir
}

fn optimise_with_threads(dir: &Path, threads: &str, evaluations: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args([
            "optimise",
            "problems/leg-synthesis.toml",
            "--evaluations",
            evaluations,
        ])
        .env("RAYON_NUM_THREADS", threads)
        .current_dir(dir)
        .output()
        .expect("run exosynth")
}

#[test]
fn optimise_is_byte_identical_on_one_and_two_threads() {
    let one = synthesis_dir(SYNTHESIS);
    let two = synthesis_dir(SYNTHESIS);
    let o1 = optimise_with_threads(one.path(), "1", "40000");
    assert!(o1.status.success(), "{}", stderr(&o1));
    let o2 = optimise_with_threads(two.path(), "2", "40000");
    assert!(o2.status.success(), "{}", stderr(&o2));
    let files = |d: &Path| -> Vec<(String, Vec<u8>)> {
        files_below(&d.join("results/leg-synthesis"))
            .into_iter()
            .filter(|p| p.file_name().is_some_and(|n| n != "manifest.json"))
            .map(|p| {
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect()
    };
    let (a, b) = (files(one.path()), files(two.path()));
    assert!(
        a.len() >= 6,
        "{:?}",
        a.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert_eq!(a.len(), b.len());
    for ((na, ba), (nb, bb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between 1 and 2 threads");
    }
    // the manifest says how it was made
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(two.path().join("results/leg-synthesis/manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(m["threads"], 2);
    assert_eq!(m["reproducible"], true);
    assert_eq!(m["problem_sha256"].as_str().unwrap().len(), 64);
    assert_eq!(m["termination"], "budget");
    // each start says how its restarts stopped, as counts that add up to its restarts
    for s in m["starts"].as_array().unwrap() {
        let stop = &s["stopped"];
        let n = |k: &str| stop[k].as_u64().unwrap();
        assert_eq!(
            n("restarts"),
            n("stagnated") + n("at_cap") + n("at_deadline"),
            "{s}"
        );
    }
}

#[test]
fn every_kept_design_is_a_file_analyse_accepts_with_the_same_metrics() {
    let dir = synthesis_dir(SYNTHESIS);
    let o = optimise_with_threads(dir.path(), "2", "40000");
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("results/leg-synthesis");
    let csv = std::fs::read_to_string(out.join("designs.csv")).unwrap();
    let mut lines = csv.lines().skip(1);
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for row in lines {
        let cells: Vec<&str> = row.split(',').collect();
        let rank = cells[0];
        let a = exosynth(
            &out,
            &[
                "analyse",
                &format!("design-{rank}.toml"),
                "--json",
                "--out",
                "check",
            ],
        );
        assert!(a.status.success(), "design {rank}: {}", stderr(&a));
        let v: serde_json::Value = serde_json::from_str(&stdout(&a)).unwrap();
        for key in [
            "path_rms_mm",
            "shape_mm",
            "min_transmission_deg",
            "assembly_margin_mm",
            "knee_flexion_min_deg",
        ] {
            let want: f64 = cells[col(key)].parse().unwrap();
            let got = v["fit"][key].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-9,
                "design {rank} {key}: {got} vs {want}"
            );
        }
    }
}

/// `optimise` on a broken problem: exit 2, the message names the key and the reason, no
/// results.
fn optimise_refuses(text: &str, expected: &[&str]) {
    let dir = synthesis_dir(text);
    let o = optimise_with_threads(dir.path(), "1", "1000");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("leg-synthesis.toml"), "{err}");
    for e in expected {
        assert!(err.contains(e), "message lacks {e:?}: {err}");
    }
    assert!(files_below(&dir.path().join("results")).is_empty());
}

#[test]
fn bad_synthesis_problems_are_refused() {
    optimise_refuses(
        &SYNTHESIS.replace("AB = [30.0, 300.0]", "AB = [300.0, 30.0]"),
        &["`free.AB`", "lo > hi"],
    );
    optimise_refuses(
        &SYNTHESIS.replace("AB = [30.0, 300.0]", "AX = [30.0, 300.0]"),
        &["`free.AX`", "no such dimension"],
    );
    optimise_refuses(
        &SYNTHESIS.replace("AF = [350.0, 550.0]", "AF = [350.0, 400.0]"),
        &[
            "`modules.AF`",
            "cannot hold the patient's thigh of 428.75 mm",
        ],
    );
    optimise_refuses(
        &SYNTHESIS.replace("evaluations = 2000000", "evaluations = 0"),
        &["`budget.evaluations`", "> 0"],
    );
    optimise_refuses(
        &SYNTHESIS.replace("offset_C_deg = 0.0\n", ""),
        &["`offset_C_deg`", "neither free"],
    );
    optimise_refuses(
        &SYNTHESIS.replace("height_mm = 1750.0", "height_mm = 175.0"),
        &["patient.height_mm", "[1200, 2200]"],
    );
    optimise_refuses(
        &SYNTHESIS.replace("seeds/leg-designs.csv", "seeds/none.csv"),
        &["`seed_designs`", "no file", "none.csv"],
    );
}

#[test]
fn bad_search_settings_are_refused_naming_the_key() {
    let with = |table: &str| {
        SYNTHESIS.replace(
            "[constraints]",
            &format!("[search]\n{table}\n\n[constraints]"),
        )
    };
    optimise_refuses(
        &with("population_per_dimension = 0"),
        &["`search.population_per_dimension`"],
    );
    optimise_refuses(
        &with("force_samples = 91"),
        &["`search.force_samples`", "even"],
    );
    optimise_refuses(&with("sampling_slack = -1.0"), &["`search.sampling_slack`"]);
    optimise_refuses(
        &with("stagnation_tolerance = nan"),
        &["`search.stagnation_tolerance`"],
    );
    optimise_refuses(&with("populaton = 5"), &["unknown field `populaton`"]);
    // a good table is taken and recorded whole
    let dir = synthesis_dir(&with("polish_iterations = 10"));
    let o = optimise_with_threads(dir.path(), "1", "3000");
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("results/leg-synthesis/manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(m["search"]["polish_iterations"], 10);
    assert_eq!(m["search"]["population_per_dimension"], 5);
}

#[test]
fn bad_seed_design_files_are_refused() {
    // Each broken seed file: exit 2, the message names the file, the line and the column.
    let row = SEEDS.lines().last().unwrap();
    let line = SEEDS.lines().count();
    for (bad, expected) in [
        (row.replacen(",1,1,-1,", ",1,2,-1,", 1), "`mode_G`"),
        (row.replacen(",1,1,-1,", ",1,1,0,", 1), "`direction`"),
        (row.replacen("428.75", "NaN", 1), "`AF`"),
        (row.replacen(",39.43", ",-39.43", 1), "`DE`"),
        (row.replacen(",39.43", ",abc", 1), "not a number"),
    ] {
        let dir = synthesis_dir(SYNTHESIS);
        let text = SEEDS.replace(row, &bad);
        assert_ne!(text, SEEDS, "the fixture changed nothing");
        std::fs::write(dir.path().join("problems/seeds/leg-designs.csv"), text).unwrap();
        let o = optimise_with_threads(dir.path(), "1", "1000");
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        for e in [&format!("leg-designs.csv:{line}"), expected] {
            assert!(err.contains(e), "message lacks {e:?}: {err}");
        }
        assert!(files_below(&dir.path().join("results")).is_empty());
    }
}

#[test]
fn a_run_records_its_seed_designs_and_starts_from_them() {
    let dir = synthesis_dir(SYNTHESIS);
    let o = optimise_with_threads(dir.path(), "2", "20000");
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("results/leg-synthesis/manifest.json")).unwrap(),
    )
    .unwrap();
    // The sha256 of the shipped file, computed here independently of the tool.
    use sha2::Digest;
    let want: String = sha2::Sha256::digest(SEEDS.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(m["seed_designs"]["sha256"], want.as_str());
    // With a budget far too small to find it, the 1750 mm seed is still found: its path RMS
    // as the seed file's comment gives it.
    let designs =
        std::fs::read_to_string(dir.path().join("results/leg-synthesis/designs.csv")).unwrap();
    let mut rows = designs
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>());
    let header = rows.next().unwrap();
    let col = header.iter().position(|h| *h == "path_rms_mm").unwrap();
    let best: f64 = rows.next().unwrap()[col].parse().unwrap();
    // and not by luck of a tiny path: the seed's own figure is 55.0 mm
    assert!(best <= 55.019 + 1e-3 && best > 50.0, "{best}");
}

#[test]
fn shipped_synthesis_results_are_regenerated_bit_for_bit() {
    // results/leg-synthesis*/ in the repository must be what the tool writes today, with the
    // problems' default budgets (the manifest, with its wall time, excepted).
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["leg-synthesis", "leg-synthesis-offsets"] {
        let dir = tempfile::tempdir().unwrap();
        repo_like(dir.path());
        let problem = std::fs::read_to_string(repo.join(format!("problems/{name}.toml"))).unwrap();
        std::fs::write(dir.path().join(format!("problems/{name}.toml")), problem).unwrap();
        let o = exosynth(
            dir.path(),
            &["optimise", &format!("problems/{name}.toml"), "--quiet"],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let made = files_below(&dir.path().join("results").join(name));
        let shipped = files_below(&repo.join("results").join(name));
        assert_eq!(made.len(), shipped.len(), "{name}");
        for (m, s) in made.iter().zip(&shipped) {
            assert_eq!(m.file_name(), s.file_name());
            if m.file_name().is_some_and(|n| n == "manifest.json") {
                continue;
            }
            assert!(
                std::fs::read(m).unwrap() == std::fs::read(s).unwrap(),
                "{} differs",
                s.display()
            );
        }
    }
}

#[test]
fn a_time_budget_runs_and_is_marked_not_reproducible() {
    let text = SYNTHESIS.replace(
        "evaluations = 2000000",
        "evaluations = 100000000\nseconds = 0.4",
    );
    let dir = synthesis_dir(&text);
    let o = exosynth(
        dir.path(),
        &["optimise", "problems/leg-synthesis.toml", "--quiet"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "--quiet prints nothing");
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("results/leg-synthesis/manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(m["reproducible"], false);
    // The deadline, not the budget of 10^8 evaluations, ended the search.
    assert!(m["evaluations"].as_u64().unwrap() < 100_000_000);
    assert_eq!(m["termination"], "deadline");
    assert!(
        m["starts"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["stopped"]["at_deadline"].as_u64().unwrap() > 0),
        "{}",
        m["starts"]
    );
}

// ---------------------------------------------------------------------------------------
// Sweeps.
// ---------------------------------------------------------------------------------------

/// A folder with the synthesis problem and a sweep over three heights with a small budget.
fn sweep_dir(sweep: &str) -> tempfile::TempDir {
    let dir = synthesis_dir(SYNTHESIS);
    std::fs::write(dir.path().join("problems/s.toml"), sweep).unwrap();
    dir
}

const SMALL_SWEEP: &str = "name = \"s\"\nproblem = \"leg-synthesis.toml\"\nevaluations = 20000\n[patients]\nheights_mm = { from = 1600.0, to = 1800.0, step = 100.0 }\n[[variants]]\nname = \"v\"\n";

fn sweep_files(root: &Path) -> Vec<(String, Vec<u8>)> {
    files_below(root)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n != "manifest.json"))
        .map(|p| {
            (
                p.strip_prefix(root).unwrap().display().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

#[test]
fn sweep_writes_every_job_a_summary_and_a_manifest() {
    let dir = sweep_dir(SMALL_SWEEP);
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let root = dir.path().join("results/s");
    for h in ["h1600", "h1700", "h1800"] {
        assert!(root.join(h).join("v/designs.csv").is_file(), "{h}");
        assert!(root.join(h).join("v/job.json").is_file());
    }
    let summary = std::fs::read_to_string(root.join("summary.csv")).unwrap();
    let rows: Vec<&str> = summary.lines().skip(2).collect();
    assert_eq!(rows.len(), 3);
    assert!(
        rows[0].starts_with("h1600,1600,392,393.6,v,1,done,"),
        "{}",
        rows[0]
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["jobs"], 3);
    assert_eq!(m["jobs_done"], 3);
    assert!(
        m["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .all(|i| i["sha256"].as_str().unwrap().len() == 64)
    );
    assert!(m["finished_unix_s"].as_u64().unwrap() >= m["started_unix_s"].as_u64().unwrap());
    assert!(root.join("path-rms-by-height.svg").is_file());
    // times live only in the manifest
    for (name, bytes) in sweep_files(&root) {
        assert!(
            !String::from_utf8_lossy(&bytes).contains("unix_s"),
            "{name}"
        );
    }
}

#[test]
fn a_killed_sweep_resumed_gives_the_same_bytes_as_an_uninterrupted_one() {
    let sweep = SMALL_SWEEP.replace("evaluations = 20000", "evaluations = 200000");
    let whole = sweep_dir(&sweep);
    let o = exosynth(whole.path(), &["sweep", "problems/s.toml", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let killed = sweep_dir(&sweep);
    for delay_ms in [150u64, 900] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_exosynth"))
            .args(["sweep", "problems/s.toml", "--quiet", "--resume"])
            .current_dir(killed.path())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        child.kill().unwrap(); // SIGKILL
        let _ = child.wait();
    }
    let o = exosynth(killed.path(), &["sweep", "problems/s.toml", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (
        sweep_files(&whole.path().join("results/s")),
        sweep_files(&killed.path().join("results/s")),
    );
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs after kill and resume");
    }
}

#[test]
fn resume_skips_committed_jobs_and_refuses_a_folder_of_another_sweep() {
    let dir = sweep_dir(SMALL_SWEEP);
    assert!(
        exosynth(dir.path(), &["sweep", "problems/s.toml", "--quiet"])
            .status
            .success()
    );
    let before = sweep_files(&dir.path().join("results/s"));
    std::fs::remove_dir_all(dir.path().join("results/s/h1700")).unwrap();
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("2 kept from an earlier run"),
        "{}",
        stdout(&o)
    );
    assert_eq!(before, sweep_files(&dir.path().join("results/s")));
    // a different sweep file into the same folder
    std::fs::write(
        dir.path().join("problems/s.toml"),
        SMALL_SWEEP.replace("20000", "20001"),
    )
    .unwrap();
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("different sweep file") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    let o = exosynth(
        dir.path(),
        &["sweep", "problems/s.toml", "--resume", "--force", "--quiet"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A sweep of two patients, p1 and p2, whose p2 walks by a gait table that exists but cannot be
/// used (its phases do not increase).
fn sweep_with_a_bad_gait_table(evaluations: u64) -> tempfile::TempDir {
    let dir = sweep_dir(&format!(
        "name = \"s\"\nproblem = \"leg-synthesis.toml\"\nevaluations = {evaluations}\n[patients]\ncsv = \"patients.csv\"\n"
    ));
    std::fs::write(
        dir.path().join("problems/bad-gait.csv"),
        "phase_pct,hip_deg,knee_deg\n0,30,0\n50,10,10\n40,-10,5\n75,20,60\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("problems/patients.csv"),
        "id,height_mm,gait_file\np1,1700,\np2,1750,bad-gait.csv\n",
    )
    .unwrap();
    dir
}

#[test]
fn a_failed_job_is_recorded_and_the_sweep_goes_on() {
    let dir = sweep_with_a_bad_gait_table(20000);
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let summary = std::fs::read_to_string(dir.path().join("results/s/summary.csv")).unwrap();
    let p2 = summary.lines().find(|l| l.starts_with("p2,")).unwrap();
    assert!(
        p2.contains(",failed,") && p2.contains("does not increase"),
        "{p2}"
    );
    assert!(
        summary
            .lines()
            .any(|l| l.starts_with("p1,") && l.contains(",done,"))
    );
}

/// `sweep` with a broken patient list: exit 2, the row and reason named, nothing run.
fn sweep_refuses(csv: &str, expected: &[&str]) {
    let sweep = "name = \"s\"\nproblem = \"leg-synthesis.toml\"\nevaluations = 20000\n[patients]\ncsv = \"patients.csv\"\n";
    let dir = sweep_dir(sweep);
    std::fs::write(dir.path().join("problems/patients.csv"), csv).unwrap();
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for e in expected {
        assert!(err.contains(e), "message lacks {e:?}: {err}");
    }
    assert!(!dir.path().join("results/s").exists(), "a job started");
}

#[test]
fn bad_patient_lists_are_refused_before_any_job() {
    sweep_refuses(
        "id,height_mm\np1,1700\np2,tall\n",
        &["patients.csv:3", "`height_mm`", "not a number"],
    );
    sweep_refuses(
        "id,height_mm\np1,1700\np1,1750\n",
        &["patients.csv:3", "duplicate id"],
    );
    sweep_refuses(
        "id,height_mm\np1,1700\np2,2600\n",
        &["patients.csv:3", "[1200, 2200]"],
    );
    sweep_refuses(
        "id,height_mm,gait_file\np1,1700,nope.csv\n",
        &["patients.csv:2", "`gait_file`", "no such gait file"],
    );
    sweep_refuses(
        "id,thigh_mm,shank_mm\np1,450,300\n",
        &["patients.csv:2", "thigh-to-shank"],
    );
}

#[test]
fn three_shards_merged_equal_one_run() {
    let whole = sweep_dir(SMALL_SWEEP);
    assert!(
        exosynth(whole.path(), &["sweep", "problems/s.toml", "--quiet"])
            .status
            .success()
    );
    let sharded = sweep_dir(SMALL_SWEEP);
    let mut dirs = Vec::new();
    for i in 1..=3 {
        let out = format!("shard{i}");
        let o = exosynth(
            sharded.path(),
            &[
                "sweep",
                "problems/s.toml",
                "--quiet",
                "--shard",
                &format!("{i}/3"),
                "--out",
                &out,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        dirs.push(format!("{out}/s"));
    }
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["-o", "merged"]);
    let o = exosynth(sharded.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (
        sweep_files(&whole.path().join("results/s")),
        sweep_files(&sharded.path().join("merged")),
    );
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(
            x == y,
            "{name} differs between one run and three merged shards"
        );
    }
    // a shard of another sweep is refused
    let other = sweep_dir(&SMALL_SWEEP.replace("20000", "20001"));
    assert!(
        exosynth(
            other.path(),
            &["sweep", "problems/s.toml", "--quiet", "--shard", "1/3"]
        )
        .status
        .success()
    );
    let foreign = other.path().join("results/s");
    let o = exosynth(
        sharded.path(),
        &["merge", &dirs[0], foreign.to_str().unwrap(), "-o", "m2"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("different sweep"));
    // and a shard written as 0/3 or 4/3 is a usage error
    for bad in ["0/3", "4/3", "2", "a/b"] {
        let o = exosynth(
            sharded.path(),
            &["sweep", "problems/s.toml", "--shard", bad],
        );
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
}

#[test]
fn verify_rechecks_every_design_and_finds_tampering() {
    let dir = synthesis_dir(SYNTHESIS);
    assert!(
        optimise_with_threads(dir.path(), "2", "40000")
            .status
            .success()
    );
    let out = dir.path().join("results/leg-synthesis");
    let o = exosynth(dir.path(), &["verify", "results/leg-synthesis"]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains(": 0 findings"));
    // a metric changed in the table
    let csv = std::fs::read_to_string(out.join("designs.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let header: Vec<&str> = lines[1].split(',').collect();
    let col = header.iter().position(|h| *h == "shape_mm").unwrap();
    let mut cells: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    let v: f64 = cells[col].parse().unwrap();
    cells[col] = format!("{}", v + 1e-6);
    lines[2] = cells.join(",");
    std::fs::write(out.join("designs.csv"), lines.join("\n") + "\n").unwrap();
    // a design file removed, another added
    std::fs::remove_file(out.join("design-2.toml")).unwrap();
    std::fs::copy(out.join("design-1.toml"), out.join("design-99.toml")).unwrap();
    let o = exosynth(dir.path(), &["verify", "results/leg-synthesis"]);
    assert_eq!(o.status.code(), Some(1));
    let report = stdout(&o);
    assert!(
        report.contains("design-1.toml: shape_mm: recomputed"),
        "{report}"
    );
    assert!(report.contains("design-2.toml: missing"), "{report}");
    assert!(report.contains("design-99.toml: extra"), "{report}");
}

#[test]
fn verify_rechecks_a_family_against_its_settings_and_device() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fam");
    std::fs::create_dir(&out).unwrap();
    for f in files_below(&repo.join("results/family-1500-1900-adjustable")) {
        std::fs::copy(&f, out.join(f.file_name().unwrap())).unwrap();
    }
    let o = exosynth(dir.path(), &["verify", "fam"]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert!(
        stdout(&o).contains("verified 9 designs: 0 findings"),
        "{}",
        stdout(&o)
    );
    // a shared dimension changed in one patient's design, an adjustment in the table
    let design = std::fs::read_to_string(out.join("design-h1600.toml")).unwrap();
    let de = design
        .lines()
        .find(|l| l.starts_with("\"DE\" = "))
        .unwrap()
        .to_string();
    std::fs::write(
        out.join("design-h1600.toml"),
        design.replace(&de, "\"DE\" = 50.0"),
    )
    .unwrap();
    let settings = std::fs::read_to_string(out.join("settings.csv")).unwrap();
    let row = settings
        .lines()
        .find(|l| l.starts_with("h1700,"))
        .unwrap()
        .to_string();
    let header: Vec<&str> = settings.lines().nth(1).unwrap().split(',').collect();
    let ab = header.iter().position(|h| *h == "AB").unwrap();
    let mut cells: Vec<String> = row.split(',').map(str::to_string).collect();
    cells[ab] = format!("{}", cells[ab].parse::<f64>().unwrap() + 0.5);
    std::fs::write(
        out.join("settings.csv"),
        settings.replace(&row, &cells.join(",")),
    )
    .unwrap();
    std::fs::remove_file(out.join("design-h1900.toml")).unwrap();
    let o = exosynth(dir.path(), &["verify", "fam"]);
    assert_eq!(o.status.code(), Some(1));
    let report = stdout(&o);
    assert!(
        report.contains("design-h1600.toml: DE is 50 in the design file"),
        "{report}"
    );
    assert!(
        report.contains("design-h1700.toml: AB: recomputed"),
        "{report}"
    );
    assert!(
        report.contains("design-h1900.toml: missing: settings.csv lists h1900"),
        "{report}"
    );
}

/// `exosynth args` in `dir`, sent SIGINT (Ctrl-C) after `after_ms`, run to its end.
fn interrupted(dir: &Path, args: &[&str], after_ms: u64) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(after_ms));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait_with_output().unwrap()
}

/// Ctrl-C during `optimise`: the global stage stops, what it found is refined and written,
/// and the manifest says the run was stopped and cannot be reproduced from its seed.
#[test]
fn ctrl_c_stops_an_optimise_and_keeps_what_it_found() {
    let dir = synthesis_dir(SYNTHESIS);
    let out = interrupted(
        dir.path(),
        &[
            "optimise",
            "problems/leg-synthesis.toml",
            "--evaluations",
            "100000000",
            "--quiet",
        ],
        1500,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let root = dir.path().join("results/leg-synthesis");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["termination"], "requested");
    assert_eq!(m["reproducible"], false);
    // far short of its budget of 10^8, and the designs it found are there
    assert!(m["evaluations"].as_u64().unwrap() < 100_000_000);
    assert!(root.join("designs.csv").is_file() && root.join("design-1.toml").is_file());
}

#[test]
fn ctrl_c_stops_a_sweep_cleanly_and_resume_finishes_it() {
    let sweep = SMALL_SWEEP.replace("evaluations = 20000", "evaluations = 300000");
    let dir = sweep_dir(&sweep);
    let out = interrupted(dir.path(), &["sweep", "problems/s.toml", "--quiet"], 400);
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let root = dir.path().join("results/s");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["stopped_early"], true);
    // the job that was running was finished and committed; nothing half-written is left
    assert!(root.join("h1600/v/job.json").is_file());
    assert!(
        !files_below(&root)
            .iter()
            .any(|p| p.to_string_lossy().contains(".tmp-"))
    );
    let o = exosynth(
        dir.path(),
        &["sweep", "problems/s.toml", "--resume", "--quiet"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(root.join("summary.csv"))
            .unwrap()
            .lines()
            .count(),
        2 + 3
    );
}

/// The rows of a result CSV (comment lines skipped), each as header -> value.
fn csv_rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row[key].parse().unwrap()
}

const FAMILY: &str = "name = \"f\"\nproblem = \"leg-synthesis.toml\"\naggregate = \"worst\"\npath_rms_threshold_mm = 200.0\nevaluations = 30000\n[patients]\nheights_mm = { from = 1600.0, to = 1800.0, step = 100.0 }\n";

const ADJUSTABLE: &str = "[adjustments]\nAB = { travel_mm = 40.0 }\nFG = { travel_mm = 30.0 }\nD = { slot_deg = 90.0, travel_mm = 40.0 }\n";

/// Runs `exosynth family problems/f.toml` on `family` with a thread count.
fn family_run(family: &str, threads: &str) -> (tempfile::TempDir, String) {
    let dir = synthesis_dir(SYNTHESIS);
    std::fs::write(dir.path().join("problems/f.toml"), family).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(["family", "problems/f.toml"])
        .env("RAYON_NUM_THREADS", threads)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    (dir, stdout(&o))
}

/// Each patient's design file is accepted by analyse and has the settings table's path RMS.
fn designs_reanalyse(root: &Path, rows: &[std::collections::HashMap<String, String>]) {
    for r in rows {
        let d = exosynth(
            root,
            &[
                "analyse",
                &format!("design-{}.toml", r["patient"]),
                "--json",
                "--out",
                "check",
            ],
        );
        assert!(d.status.success(), "{}", stderr(&d));
        let v: serde_json::Value = serde_json::from_str(&stdout(&d)).unwrap();
        assert!((v["fit"]["path_rms_mm"].as_f64().unwrap() - num(r, "path_rms_mm")).abs() < 1e-9);
    }
}

#[test]
fn family_settings_stay_in_their_ranges_and_runs_are_deterministic() {
    let (a, out) = family_run(FAMILY, "2");
    assert!(out.contains("patients served"), "{out}");
    let root = a.path().join("results/f");
    let rows = csv_rows(&std::fs::read_to_string(root.join("settings.csv")).unwrap());
    assert_eq!(rows.len(), 3);
    for r in &rows {
        let (af, fm, h) = (num(r, "AF"), num(r, "FM"), num(r, "height_mm"));
        assert!(
            (350.0..=550.0).contains(&af) && (350.0..=550.0).contains(&fm),
            "{r:?}"
        );
        assert!((af - 0.245 * h).abs() < 1e-9 && (fm - 0.246 * h).abs() < 1e-9);
        assert_eq!(num(r, "weight"), 1.0);
    }
    designs_reanalyse(&root, &rows);
    let (b, _) = family_run(FAMILY, "2");
    same_family_results(&root, &b.path().join("results/f"));
}

/// A family patient with a gait of its own is fitted to it, and its design file names a copy
/// of that gait (not the family's): `analyse` and `verify` then agree with settings.csv.
#[test]
fn a_family_patients_own_gait_is_in_its_design_file() {
    let dir = synthesis_dir(SYNTHESIS);
    let p = dir.path().join("problems");
    // the normative table with the knee bent 8 deg further at every sample
    let normative = std::fs::read_to_string(p.join("gait/normative.csv")).unwrap();
    let mut lines = normative.lines();
    let mut own = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let mut cells: Vec<String> = l.split(',').map(String::from).collect();
        cells[3] = format!("{}", cells[3].parse::<f64>().unwrap() + 8.0);
        own.push_str(&format!("{}\n", cells.join(",")));
    }
    std::fs::write(p.join("bent.csv"), own).unwrap();
    std::fs::write(
        p.join("patients.csv"),
        "id,height_mm,gait_file\nplain,1700,\nbent,1750,bent.csv\n",
    )
    .unwrap();
    let family = FAMILY.replace(
        "heights_mm = { from = 1600.0, to = 1800.0, step = 100.0 }",
        "csv = \"patients.csv\"",
    );
    std::fs::write(p.join("f.toml"), family).unwrap();
    let o = exosynth(dir.path(), &["family", "problems/f.toml", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let root = dir.path().join("results/f");
    let design = std::fs::read_to_string(root.join("design-bent.toml")).unwrap();
    assert!(design.contains("gait = \"gait-bent.csv\""), "{design}");
    assert_eq!(
        std::fs::read_to_string(root.join("gait-bent.csv")).unwrap(),
        std::fs::read_to_string(p.join("bent.csv")).unwrap()
    );
    let plain = std::fs::read_to_string(root.join("design-plain.toml")).unwrap();
    assert!(plain.contains("gait = \"gait.csv\""), "{plain}");
    let rows = csv_rows(&std::fs::read_to_string(root.join("settings.csv")).unwrap());
    designs_reanalyse(&root, &rows);
    let v = exosynth(dir.path(), &["verify", "results/f"]);
    assert!(
        v.status.success() && stdout(&v).contains("verified 2 designs: 0 findings"),
        "{}{}",
        stdout(&v),
        stderr(&v)
    );
}

/// The two result folders hold the same files, byte for byte (the manifests and the `check`
/// folder analyse wrote aside).
fn same_family_results(a: &Path, b: &Path) {
    assert_eq!(
        sweep_files(a)
            .into_iter()
            .filter(|f| !f.0.starts_with("check"))
            .collect::<Vec<_>>(),
        sweep_files(b)
    );
}

#[test]
fn adjustments_stay_on_their_slots_and_runs_match_on_one_and_two_threads() {
    let family = format!("{FAMILY}{ADJUSTABLE}");
    let (a, out) = family_run(&family, "2");
    assert!(out.contains("adjustments: offset"), "{out}");
    let root = a.path().join("results/f");
    // the device read back through the record type verify and `fit` use
    let device = exosynth::problem::read_device_record(&root.join("device.toml")).unwrap();
    let f = |k: &str| device.dimensions[k];
    let slot = |name: &str| -> (f64, f64) {
        let s = device.adjustments[name].slot_mm.unwrap();
        (s[0], s[1])
    };
    // The device's slots: centred on its AB and FG, the travel wide, the centres within the
    // problem's bounds (AB [30, 300], FG [50, 400]).
    let (ab, fg) = (slot("AB"), slot("FG"));
    assert!(device.adjustments.contains_key("D") && device.shared("AB").is_none());
    assert!((ab.1 - ab.0 - 40.0).abs() < 1e-9 && (0.5 * (ab.0 + ab.1) - f("AB")).abs() < 1e-9);
    assert!((fg.1 - fg.0 - 30.0).abs() < 1e-9 && (0.5 * (fg.0 + fg.1) - f("FG")).abs() < 1e-9);
    assert!((30.0..=300.0).contains(&f("AB")) && (50.0..=400.0).contains(&f("FG")));
    assert!(ab.0 > 0.0 && fg.0 > 0.0);
    let rows = csv_rows(&std::fs::read_to_string(root.join("settings.csv")).unwrap());
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert!((ab.0 - 1e-9..=ab.1 + 1e-9).contains(&num(r, "AB")), "{r:?}");
        assert!((fg.0 - 1e-9..=fg.1 + 1e-9).contains(&num(r, "FG")), "{r:?}");
        // D moves along its vertical slot only, by the offset the table gives
        let off = num(r, "D_slot_offset_mm");
        assert!(off.abs() <= 20.0 + 1e-9);
        assert!((num(r, "D.x") - f("D.x")).abs() < 1e-9);
        assert!((num(r, "D.y") - f("D.y") - off).abs() < 1e-9);
        // every dimension that is not adjustable is the device's
        let design: toml::Value = toml::from_str(
            &std::fs::read_to_string(root.join(format!("design-{}.toml", r["patient"]))).unwrap(),
        )
        .unwrap();
        let values = &design["values"];
        for k in ["DE", "BE", "CE", "CG"] {
            assert_eq!(values[k].as_float().unwrap(), f(k), "{k}");
        }
        assert!((values["AB"].as_float().unwrap() - num(r, "AB")).abs() < 1e-9);
    }
    designs_reanalyse(&root, &rows);
    let (b, _) = family_run(&family, "1");
    same_family_results(&root, &b.path().join("results/f"));
}

#[test]
fn a_weighting_counts_in_the_settings_and_the_share_served() {
    let family = FAMILY.to_string() + "[weighting]\nnormal = { mean_mm = 1650.0, sd_mm = 100.0 }\n";
    let (a, out) = family_run(&family, "2");
    let root = a.path().join("results/f");
    let rows = csv_rows(&std::fs::read_to_string(root.join("settings.csv")).unwrap());
    // exp(-z^2 / 2) at z = -0.5, 0.5, 1.5
    let expect = [(-0.125f64).exp(), (-0.125f64).exp(), (-1.125f64).exp()];
    for (r, w) in rows.iter().zip(expect) {
        assert!((num(r, "weight") - w).abs() < 1e-12, "{r:?}");
    }
    let served: f64 = rows
        .iter()
        .filter(|r| r["served"] == "true")
        .map(|r| num(r, "weight"))
        .sum();
    let share = served / expect.iter().sum::<f64>();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("manifest.json")).unwrap())
            .unwrap();
    assert!((m["served_share"].as_f64().unwrap() - share).abs() < 1e-12);
    assert!(
        out.contains(&format!("({:.0} % of the weighted range)", 100.0 * share)),
        "{out}"
    );
}

#[test]
fn a_family_whose_modules_cannot_reach_a_patient_is_refused() {
    let dir = synthesis_dir(&SYNTHESIS.replace("AF = [350.0, 550.0]", "AF = [380.0, 550.0]"));
    std::fs::write(
        dir.path().join("problems/f.toml"),
        "problem = \"leg-synthesis.toml\"\n[patients]\nheights_mm = { from = 1500.0, to = 1900.0, step = 100.0 }\n",
    )
    .unwrap();
    let o = exosynth(dir.path(), &["family", "problems/f.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot reach patient h1500's thigh 367.50"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("results").exists());
}

#[test]
fn bad_adjustments_and_weightings_are_refused() {
    let base = FAMILY;
    let cases: [(String, &[&str]); 10] = [
        (
            format!("{base}[adjustments]\nAB = {{ travel_mm = 400.0 }}\n"),
            &[
                "`adjustments.AB`",
                "take AB from its lowest centre 30 mm to zero",
            ],
        ),
        (
            format!("{base}[adjustments]\nFG = {{ travel_mm = 0.0 }}\n"),
            &["`adjustments.FG`", "travel_mm must be a number > 0"],
        ),
        (
            format!("{base}[adjustments]\nD = {{ travel_mm = 20.0 }}\n"),
            &["f.toml", "slot_deg"],
        ),
        (
            format!("{base}[adjustments]\nCE = {{ travel_mm = 20.0 }}\n"),
            &["f.toml", "CE"],
        ),
        (
            format!("{base}[adjustments]\nD = {{ slot_deg = nan, travel_mm = 20.0 }}\n"),
            &["`adjustments.D`", "slot_deg must be a finite angle"],
        ),
        (
            format!("{base}[weighting]\nweights = [1.0, 2.0]\n"),
            &["`weighting.weights`", "3 patients, 2 weights"],
        ),
        (
            format!("{base}[weighting]\nweights = [1.0, -2.0, 1.0]\n"),
            &[
                "`weighting.weights`",
                "patient h1700's weight must be a number > 0",
            ],
        ),
        (
            format!("{base}[weighting]\nnormal = {{ mean_mm = 1700.0, sd_mm = 0.0 }}\n"),
            &["`weighting.normal`", "sd_mm > 0"],
        ),
        (
            format!("{base}[weighting]\nnormal = {{ mean_mm = 1700.0, sd_mm = 1.0 }}\n"),
            &["`weighting.normal`", "weight is 0"],
        ),
        (
            format!("{base}[weighting]\n"),
            &["`weighting`", "either normal"],
        ),
    ];
    for (text, expected) in cases {
        let dir = synthesis_dir(SYNTHESIS);
        std::fs::write(dir.path().join("problems/f.toml"), &text).unwrap();
        let o = exosynth(dir.path(), &["family", "problems/f.toml"]);
        assert_eq!(o.status.code(), Some(2), "{text}\n{}", stderr(&o));
        for e in expected {
            assert!(stderr(&o).contains(e), "{text}\nwants {e}\n{}", stderr(&o));
        }
        assert!(!stderr(&o).contains("panicked"));
        assert!(!dir.path().join("results").exists());
    }
}

#[test]
fn frames_split_the_patients_and_need_a_threshold() {
    // A 1 mm threshold serves nobody: each patient gets a frame of its own, after one try each.
    let family = FAMILY.replace("200.0", "1.0").replace("30000", "8000");
    let (dir, out) = {
        let dir = synthesis_dir(SYNTHESIS);
        std::fs::write(dir.path().join("problems/f.toml"), &family).unwrap();
        let o = exosynth(dir.path(), &["family", "problems/f.toml", "--frames"]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("try 3: h1800..h1800"), "{}", stderr(&o));
        (dir, stdout(&o))
    };
    assert!(out.contains("3 frame sizes are the fewest found"), "{out}");
    let root = dir.path().join("results/f-frames");
    let frames = csv_rows(&std::fs::read_to_string(root.join("frames.csv")).unwrap());
    let tries = csv_rows(&std::fs::read_to_string(root.join("tries.csv")).unwrap());
    assert_eq!(tries.len(), 3);
    assert!(tries.iter().all(|t| t["serves_all"] == "false"));
    for (f, (label, id)) in frames
        .iter()
        .zip([("S", "h1600"), ("M", "h1700"), ("L", "h1800")])
    {
        assert_eq!(
            (f["frame"].as_str(), f["first_patient"].as_str()),
            (label, id)
        );
        assert_eq!(f["served"], "0");
        let rows =
            csv_rows(&std::fs::read_to_string(root.join(label).join("settings.csv")).unwrap());
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0]["patient"], id);
        assert!(root.join(label).join(format!("design-{id}.toml")).is_file());
    }
    assert!(root.join("frames.svg").is_file());
    // without a threshold there is nothing to serve within
    let dir = synthesis_dir(SYNTHESIS);
    std::fs::write(
        dir.path().join("problems/f.toml"),
        FAMILY.replace("path_rms_threshold_mm = 200.0\n", ""),
    )
    .unwrap();
    let o = exosynth(dir.path(), &["family", "problems/f.toml", "--frames"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("f.toml: `path_rms_threshold_mm`"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("results").exists());
}

#[test]
fn frames_refuse_patients_they_cannot_order_by_height() {
    for (list, expected) in [
        (
            "id,height_mm\ntall,1800\nshort,1600\n",
            "needs the patients in order of height",
        ),
        (
            "id,thigh_mm,shank_mm\np1,400,410\np2,420,430\n",
            "patient p1 has no height",
        ),
    ] {
        let dir = synthesis_dir(SYNTHESIS);
        std::fs::write(dir.path().join("problems/list.csv"), list).unwrap();
        std::fs::write(
            dir.path().join("problems/f.toml"),
            "problem = \"leg-synthesis.toml\"\npath_rms_threshold_mm = 70.0\nevaluations = 5000\n[patients]\ncsv = \"list.csv\"\n",
        )
        .unwrap();
        let o = exosynth(dir.path(), &["family", "problems/f.toml", "--frames"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{}", stderr(&o));
        assert!(stderr(&o).contains("f.toml"), "{}", stderr(&o));
        assert!(!dir.path().join("results").exists());
    }
}

/// The paper leg's families (modules only, adjustable) and both frames folders are
/// re-checked by `verify`, not regenerated, to keep the CI run within its budget;
/// results/regenerate remakes them.
#[test]
fn shipped_family_and_frames_results_re_check() {
    // A family search is about 2 minutes on 2 cores at 1,000,000 evaluations, a frames search
    // several of them. A family's determinism is checked on a small budget by
    // family_settings_stay_in_their_ranges_and_runs_are_deterministic and, with adjustments,
    // on 1 and 2 threads by adjustments_stay_on_their_slots_and_runs_match_on_one_and_two_threads;
    // the clinic's device (tests/mechanism_family.rs) is regenerated. The frames search itself
    // is run by frames_split_the_patients_and_need_a_threshold and, on the Stephenson leg, by
    // a_stephenson_family_takes_adjustments_frames_and_fit (tests/mechanism_family.rs).
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in [
        "family-1500-1900",
        "family-1500-1900-adjustable",
        "family-1500-1900-frames",
        "family-1500-1900-adjustable-frames",
    ] {
        let folder = repo.join("results").join(name);
        let o = exosynth(repo, &["verify", folder.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", stdout(&o));
        assert!(stdout(&o).contains("0 findings"), "{name}: {}", stdout(&o));
    }
}

/// The README's table of exit codes, row by row: each code is reached by the case the table
/// gives it, and the message says which kind of failure it was.
#[test]
fn every_exit_code_the_readme_lists_is_reachable() {
    let readme = include_str!("../README.md");
    let codes: Vec<i32> = readme
        .lines()
        .skip_while(|l| !l.starts_with("| exit code"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.split('|').nth(1).unwrap().trim().parse().unwrap())
        .collect();
    assert_eq!(codes, [0, 1, 2, 3, 4], "the README's table changed");
    let dir = tempfile::tempdir().unwrap();
    repo_like(dir.path());
    // 0: done
    let o = exosynth(dir.path(), &["analyse", "problems/paper-leg.toml"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // 2: bad input, naming the file
    let o = exosynth(dir.path(), &["analyse", "problems/no-such.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("problems/no-such.toml: cannot read"));
    // 1: a result that cannot be written (the output folder is a file), nothing half-written
    std::fs::write(dir.path().join("blocked"), "").unwrap();
    let o = exosynth(
        dir.path(),
        &["analyse", "problems/paper-leg.toml", "--out", "blocked"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("blocked/paper-leg: cannot write"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(dir.path().join("blocked")).unwrap(), b"");
    // 1: a file the command needs cannot be read (a shard folder without its manifest)
    std::fs::create_dir(dir.path().join("shard")).unwrap();
    let o = exosynth(dir.path(), &["merge", "shard", "-o", "merged"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("shard/manifest.json: cannot read"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("merged").exists());
    // 4: a merge of shards that miss a job
    let shards = sweep_dir(SMALL_SWEEP);
    let o = exosynth(
        shards.path(),
        &[
            "sweep",
            "problems/s.toml",
            "--quiet",
            "--shard",
            "1/3",
            "--out",
            "one",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = exosynth(shards.path(), &["merge", "one/s", "-o", "merged"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("incomplete: 2 of 3 jobs missing"),
        "{}",
        stderr(&o)
    );
    // 3: a sweep whose second patient's gait table cannot be used
    let dir = sweep_with_a_bad_gait_table(2000);
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml", "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // the other job ran and was committed
    let summary = std::fs::read_to_string(dir.path().join("results/s/summary.csv")).unwrap();
    assert!(
        summary
            .lines()
            .any(|l| l.starts_with("p1,") && l.contains(",done,")),
        "{summary}"
    );
}

/// `[objective]` chose nothing (the search always minimises the path RMS): a file that still
/// has it is told so, with the line.
#[test]
fn an_objective_section_is_refused_with_its_line() {
    let text = SYNTHESIS.replace(
        "[constraints]",
        "[objective]\nminimise = \"path_rms_mm\"\n\n[constraints]",
    );
    let line = text
        .lines()
        .position(|l| l.starts_with("[objective]"))
        .unwrap();
    let dir = synthesis_dir(&text);
    let o = exosynth(dir.path(), &["optimise", "problems/leg-synthesis.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("`objective`") && err.contains("always minimises path_rms_mm"),
        "{err}"
    );
    // the section's header is the line named
    assert!(err.contains(&format!(":{}:", line + 1)), "{err}");
    assert!(!dir.path().join("results").exists());
}

const PAPER_SECOND: &str = include_str!("../problems/topologies/paper-second.toml");

/// A topology file changed by `edit`, checked by `exosynth topology`: exit 2, one message with
/// the file, the key and (where given) the line.
fn topology_refused(edit: impl Fn(&str) -> String, key: &str, line: Option<&str>, words: &str) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.toml"), edit(PAPER_SECOND)).unwrap();
    let o = exosynth(dir.path(), &["topology", "t.toml"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: t.toml:") || err.starts_with("error: t.toml: "),
        "{err}"
    );
    assert!(err.contains(&format!("`{key}`")), "{err}");
    if let Some(l) = line {
        assert!(err.contains(&format!("t.toml:{l}:")), "{err}");
    }
    assert!(err.contains(words), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// The line (1-based) of the first line of the shipped topology that starts with `prefix`.
fn topology_line(text: &str, prefix: &str) -> String {
    (text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1).to_string()
}

#[test]
fn the_shipped_topology_is_accepted_and_described() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.toml"), PAPER_SECOND).unwrap();
    let o = exosynth(dir.path(), &["topology", "t.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("mobility 1"));
    assert!(stdout(&o).contains("hip A, knee F, ankle M; femur module AF, tibia module FM"));
}

#[test]
fn a_joint_used_before_it_is_placed_is_refused() {
    // B's dyad names G, which a later step places
    let edit = |t: &str| t.replace("dyad = [\"A\", \"E\"]", "dyad = [\"A\", \"G\"]");
    let line = topology_line(&edit(PAPER_SECOND), "dyad = [\"A\", \"G\"]");
    topology_refused(
        edit,
        "joint[3].dyad",
        Some(&line),
        "joint `G` is used before any step places it",
    );
}

/// A second crank: the Grubler count over the chain is 2, and the message says where both
/// cranks are. (With one crank every chain of dyads and points has mobility 1: a crank about a
/// joint that a dyad on two fixed joints places turns about a fixed point, and the count says
/// so.)
#[test]
fn a_second_crank_gives_mobility_two_and_is_refused() {
    let edit = |t: &str| {
        t.replace(
            "name = \"C\"\non = [\"E\", \"B\"]\ndistance = \"CE\"",
            "name = \"C\"\ncrank = \"D\"\nlength = \"CE\"",
        )
        .replace(
            "angle = \"offset_C_deg + pi\"   # link 3 continues beyond E\n",
            "",
        )
    };
    assert_ne!(edit(PAPER_SECOND), PAPER_SECOND, "the edit applies");
    topology_refused(edit, "joint", None, "mobility is 2, not 1");
    topology_refused(edit, "joint", None, "two cranks (`E` at line");
    let triangle = |t: &str| {
        t.replace(
            "[[joint]]\nname = \"E\"\ncrank = \"D\"\nlength = \"DE\"\n\n[[joint]]\nname = \"B\"\ndyad = [\"A\", \"E\"]\nlengths = [\"AB\", \"BE\"]\nmode = \"mode_B\"",
            "[[joint]]\nname = \"B\"\ndyad = [\"A\", \"D\"]\nlengths = [\"AB\", \"BE\"]\nmode = \"mode_B\"\n\n[[joint]]\nname = \"E\"\ncrank = \"B\"\nlength = \"DE\"",
        )
    };
    assert_ne!(triangle(PAPER_SECOND), PAPER_SECOND, "the edit applies");
    let t = exosynth::problem::parse_topology("t.toml", &triangle(PAPER_SECOND)).unwrap();
    assert_eq!(t.mobility(), Some(1));
}

#[test]
fn a_missing_hip_knee_or_ankle_is_refused() {
    for role in ["hip", "knee", "ankle"] {
        let edit = |t: &str| {
            t.lines()
                .filter(|l| !l.starts_with(&format!("{role} = ")))
                .collect::<Vec<_>>()
                .join("\n")
        };
        topology_refused(
            edit,
            &format!("roles.{role}"),
            None,
            &format!("which joint is the {role}"),
        );
    }
    // a hip that is not a joint of the mechanism
    let edit = |t: &str| t.replace("hip = \"A\"", "hip = \"H\"");
    let line = topology_line(&edit(PAPER_SECOND), "hip = ");
    topology_refused(
        edit,
        "roles.hip",
        Some(&line),
        "`H` is not a joint of this topology",
    );
}

#[test]
fn a_module_that_is_not_the_femur_or_tibia_length_is_refused() {
    let edit = |t: &str| t.replace("femur = \"AF\"", "femur = \"AB\"");
    let line = topology_line(&edit(PAPER_SECOND), "femur = ");
    topology_refused(
        edit,
        "roles.femur",
        Some(&line),
        "the femur module is the length from `A` to `F`",
    );
    let edit = |t: &str| t.replace("tibia = \"FM\"", "tibia = \"FG\"");
    topology_refused(
        edit,
        "roles.tibia",
        None,
        "the tibia module is the length from `F` to `M`",
    );
}

#[test]
fn a_bad_expression_is_refused_with_its_line() {
    let edit = |t: &str| t.replace("angle = \"-offset_B_deg\"", "angle = \"-offset_Q_deg / 2\"");
    let line = topology_line(&edit(PAPER_SECOND), "angle = \"-offset_Q");
    topology_refused(edit, "joint[5].angle", Some(&line), "is not allowed");
}

/// `exosynth topology` draws a file's example and tables its dimensions, as the file gives
/// them; a wrong or missing example key is refused with exit 2, naming it.
#[test]
fn a_topology_example_is_drawn_and_tabled() {
    let text = include_str!("../problems/topologies/four-bar-leg.toml");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.toml"), text).unwrap();
    let o = exosynth(dir.path(), &["topology", "t.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let root = dir.path().join("results/four-bar-leg-topology");
    let svg = std::fs::read_to_string(root.join("mechanism.svg")).unwrap();
    for j in ["A", "D", "E", "F", "M"] {
        assert!(svg.contains(&format!("\n{j}\n")), "joint {j} is labelled");
    }
    let csv = std::fs::read_to_string(root.join("dimensions.csv")).unwrap();
    for row in [
        "DE,length,60",
        "D.y,point,-300",
        "offset_M_deg,angle_deg,20",
        "mode_F,mode,-1",
    ] {
        assert!(csv.lines().any(|l| l == row), "{row} in\n{csv}");
    }
    for (edit, key, words) in [
        (text.replace("FM = 380.0\n", ""), "example.FM", "missing"),
        (
            text.replace("mode_F = -1", "mode_F = 2"),
            "example.mode_F",
            "+1 or -1",
        ),
        (
            text.replace("mode_F = -1", "mode_F = -1\nAB = 3.0"),
            "example.AB",
            "is not a dimension",
        ),
    ] {
        std::fs::write(dir.path().join("t.toml"), edit).unwrap();
        let o = exosynth(dir.path(), &["topology", "t.toml", "--out", "other"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("t.toml:") && err.contains(&format!("`{key}`")) && err.contains(words),
            "{err}"
        );
        assert!(!dir.path().join("other").exists());
    }
}

/// A reader that closes the pipe before exosynth prints (`exosynth ... | head -0`) stops the
/// command with exit 1 and one line on stderr, its files already written: no panic.
#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("t.toml"),
        include_str!("../problems/topologies/four-bar-leg.toml"),
    )
    .unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_exosynth"))
        .args(["topology", "t.toml"])
        .current_dir(dir.path())
        .stdout(writer)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "exosynth: standard output was closed; stopping\n"
    );
    assert!(
        dir.path()
            .join("results/four-bar-leg-topology/mechanism.svg")
            .is_file()
    );
}

/// A merge of shards 1 and 3 of 3 refuses with exit code 4, names shard 2 and its job, and
/// writes nothing; `sweep status` of the cluster layout says the same, and once shard 2 has
/// run both are satisfied.
#[test]
fn a_merge_of_an_incomplete_set_exits_4_naming_the_missing_shard_and_job() {
    let dir = sweep_dir(SMALL_SWEEP);
    let run = |i: usize| {
        let out = format!("c/s/shards/{i}");
        let o = exosynth(
            dir.path(),
            &[
                "sweep",
                "problems/s.toml",
                "--quiet",
                "--shard",
                &format!("{i}/3"),
                "--out",
                &out,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    };
    run(1);
    run(3);
    let o = exosynth(
        dir.path(),
        &["merge", "c/s/shards/1/s", "c/s/shards/3/s", "-o", "merged"],
    );
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("merged: incomplete: 1 of 3 jobs missing"),
        "{err}"
    );
    assert!(
        err.contains("no folder for shard 2") && err.contains("h1700/v (job 2, shard 2)"),
        "{err}"
    );
    assert!(!dir.path().join("merged").exists());
    let o = exosynth(dir.path(), &["sweep", "status", "c/s"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("shard 1/3: 1 jobs done, 0 failed, finished"),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("s: 2 of 3 jobs committed (0 failed), 1 missing"),
        "{}",
        stdout(&o)
    );
    assert!(stderr(&o).contains("h1700/v"), "{}", stderr(&o));
    run(2);
    let o = exosynth(dir.path(), &["sweep", "status", "c/s"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // the merge into the cluster layout's own folder, which verify then re-checks once
    let o = exosynth(
        dir.path(),
        &[
            "merge",
            "c/s/shards/1/s",
            "c/s/shards/2/s",
            "c/s/shards/3/s",
            "-o",
            "c/s",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // 3 jobs of 10 designs each; the shards' copies below c/s/shards are not counted again
    let o = exosynth(dir.path(), &["verify", "c/s"]);
    assert!(
        stdout(&o).contains("verified 30 designs: 0 findings"),
        "{}",
        stdout(&o)
    );
}

/// A second run on a folder another run holds is refused at once (exit 1), before it
/// touches the folder; the lock goes with the run that held it.
#[test]
fn a_second_run_on_a_held_folder_is_refused() {
    let dir = sweep_dir(SMALL_SWEEP);
    std::fs::create_dir_all(dir.path().join("results")).unwrap();
    let held = exosynth::store::lock_folder(&dir.path().join("results/s")).unwrap();
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml", "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another exosynth run holds this folder"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("results/s/manifest.json").exists());
    drop(held);
    let o = exosynth(dir.path(), &["sweep", "problems/s.toml", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dir.path().join("results/.s.lock").exists());
}

/// `sweep --slurm` writes the array, the merge and the submit script with absolute paths, the
/// provenance line, the options and the sweep file's [slurm] lines; bash accepts each. Bad
/// cluster input exits 2 naming the flag or the key, and writes nothing.
#[test]
fn sweep_slurm_writes_an_array_a_merge_and_a_submit_script() {
    let dir = sweep_dir(&format!(
        "{SMALL_SWEEP}[slurm]\nsbatch = [\"--account=gait-lab\"]\n"
    ));
    let o = exosynth(
        dir.path(),
        &[
            "sweep",
            "problems/s.toml",
            "--slurm",
            "--shards",
            "2",
            "--parallel",
            "1",
            "--time",
            "0:30:00",
            "--cpus-per-task",
            "2",
            "--out",
            "c",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("3 jobs in 2 array tasks"),
        "{}",
        stdout(&o)
    );
    let slurm = dir.path().join("c/s/slurm");
    let read = |f: &str| std::fs::read_to_string(slurm.join(f)).unwrap();
    let (array, merge, submit) = (
        read("array.sbatch"),
        read("merge.sbatch"),
        read("submit.sh"),
    );
    let root = std::fs::canonicalize(dir.path().join("c"))
        .unwrap()
        .join("s");
    for line in [
        "#SBATCH --array=1-2%1",
        "#SBATCH --requeue",
        "#SBATCH --time=0:30:00",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --account=gait-lab",
        "--shard \"$SLURM_ARRAY_TASK_ID/2\" --resume",
        "--out \"$ROOT/shards/$SLURM_ARRAY_TASK_ID\"",
        "reproduce with: exosynth sweep s.toml --slurm --shards 2 --parallel 1",
    ] {
        assert!(array.contains(line), "{line}: {array}");
    }
    assert!(
        array.contains(&format!("ROOT='{}'", root.display())),
        "{array}"
    );
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_exosynth")).unwrap();
    assert!(
        array.contains(&format!("EXE='{}'", exe.display())),
        "{array}"
    );
    assert!(
        merge.contains("\"$EXE\" merge \"${dirs[@]}\" -o \"$ROOT\"")
            && merge.contains("\"$EXE\" verify \"$ROOT\""),
        "{merge}"
    );
    assert!(
        submit.contains("--dependency=afterany:\"$array\""),
        "{submit}"
    );
    for f in ["array.sbatch", "merge.sbatch", "submit.sh"] {
        let o = Command::new("bash")
            .arg("-n")
            .arg(slurm.join(f))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // a task on a node that sees another folder at the same path stops before writing
    std::fs::write(slurm.join("shared-folder"), "another").unwrap();
    let o = Command::new("bash")
        .arg(slurm.join("array.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("is not the folder these scripts were written in")
    );
    assert!(!dir.path().join("c/s/shards").exists());
    // bad input
    for (extra, sweep, what) in [
        (vec!["--shards", "4"], SMALL_SWEEP.to_string(), "`--shards`"),
        (
            vec!["--partition", "a\"b"],
            SMALL_SWEEP.to_string(),
            "`--partition`",
        ),
        (
            vec![],
            format!("{SMALL_SWEEP}[slurm]\nsbatch = [\"account=x\"]\n"),
            "`slurm.sbatch`",
        ),
        (
            vec![],
            SMALL_SWEEP.replace("name = \"v\"", "name = \"shards\""),
            "`variants.name`",
        ),
    ] {
        std::fs::write(dir.path().join("problems/s.toml"), &sweep).unwrap();
        let mut args = vec!["sweep", "problems/s.toml", "--slurm", "--out", "bad"];
        args.extend(extra);
        let o = exosynth(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        assert!(stderr(&o).contains(what), "{what}: {}", stderr(&o));
        assert!(!dir.path().join("bad").exists(), "{what}");
    }
}

/// leg-synthesis.toml with `section` put before its `[budget]`.
fn with_section(section: &str) -> String {
    assert!(SYNTHESIS.contains("\n[budget]"));
    SYNTHESIS.replace("\n[budget]", &format!("\n{section}\n\n[budget]"))
}

#[test]
fn bad_crank_schedules_are_refused() {
    optimise_refuses(
        &with_section("[schedule]\nterms = -2"),
        &["`schedule.terms`", "whole number of harmonics"],
    );
    optimise_refuses(
        &with_section("[schedule]\nterms = 40"),
        &["`schedule.terms`", "to 16"],
    );
    optimise_refuses(
        &SYNTHESIS.replace(
            "[constraints]\n",
            "[constraints]\nspeed_ratio = [1.2, 1.5]\n",
        ),
        &["`constraints.speed_ratio`", "excludes 1"],
    );
    optimise_refuses(
        &SYNTHESIS.replace(
            "[constraints]\n",
            "[constraints]\nspeed_ratio = [0.0, 1.5]\n",
        ),
        &["`constraints.speed_ratio`", "lo must be > 0"],
    );
    optimise_refuses(
        &SYNTHESIS.replace(
            "[constraints]\n",
            "[constraints]\nspeed_ratio = [-0.5, 1.5]\n",
        ),
        &["`constraints.speed_ratio`", "lo must be > 0"],
    );
    optimise_refuses(
        &with_section("[schedule]\nterms = 2\nharmonics = 3"),
        &["harmonics"],
    );
}

#[test]
fn a_schedule_on_a_point_goal_is_refused() {
    let text = include_str!("../problems/fourbar-arc-5.toml");
    assert!(text.contains("\n[budget]"));
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    std::fs::create_dir_all(problems.join("topologies")).unwrap();
    std::fs::write(
        problems.join("topologies/four-bar.toml"),
        include_str!("../problems/topologies/four-bar.toml"),
    )
    .unwrap();
    std::fs::create_dir_all(problems.join("fourbar")).unwrap();
    std::fs::write(
        problems.join("fourbar/arc-5-points.csv"),
        include_str!("../problems/fourbar/arc-5-points.csv"),
    )
    .unwrap();
    let bad = text.replace("\n[budget]", "\n[schedule]\nterms = 2\n\n[budget]");
    std::fs::write(problems.join("fourbar-arc-5.toml"), bad).unwrap();
    let o = exosynth(dir.path(), &["optimise", "problems/fourbar-arc-5.toml"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("fourbar-arc-5.toml") && err.contains("`schedule`"),
        "{err}"
    );
    assert!(err.contains("point goal"), "{err}");
    assert!(files_below(&dir.path().join("results")).is_empty());
}

#[test]
fn bad_design_schedules_are_refused() {
    let design = include_str!("../results/leg-synthesis/design-1.toml");
    let topology = include_str!("../results/leg-synthesis/topology.toml");
    let gait = include_str!("../results/leg-synthesis/gait.csv");
    let check = |schedule: &str, expected: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("topology.toml"), topology).unwrap();
        std::fs::write(dir.path().join("gait.csv"), gait).unwrap();
        std::fs::write(
            dir.path().join("design.toml"),
            format!("{design}\n[schedule]\n{schedule}\n"),
        )
        .unwrap();
        let o = exosynth(dir.path(), &["analyse", "design.toml"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{schedule}: {err}");
        assert!(
            err.contains("design.toml") && err.contains("`schedule`"),
            "{err}"
        );
        for e in expected {
            assert!(err.contains(e), "message lacks {e:?}: {err}");
        }
        assert!(files_below(&dir.path().join("results")).is_empty());
    };
    check(
        "cos = [0.01, 0.0]\nsin = [0.0]",
        &["as many sines as cosines"],
    );
    // speed ratio 1 - 2 pi * 0.2 < 0: the crank would turn back
    check("cos = [0.0]\nsin = [0.2]", &["turn back"]);
    check("cos = [nan]\nsin = [0.0]", &["finite"]);
}

#[test]
fn a_scheduled_search_writes_its_schedule_and_verify_rechecks_it() {
    let dir = synthesis_dir(&with_section("[schedule]\nterms = 1"));
    let o = optimise_with_threads(dir.path(), "2", "20000");
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("results/leg-synthesis");
    let design = std::fs::read_to_string(out.join("design-1.toml")).unwrap();
    // a shaft's schedule: the first harmonic is zero, the second carries the correction
    assert!(design.contains("\n[schedule]"), "{design}");
    let cos_line = design.lines().find(|l| l.starts_with("cos = ")).unwrap();
    assert!(cos_line.starts_with("cos = [0.0, "), "{cos_line}");
    let v = exosynth(dir.path(), &["verify", "results/leg-synthesis"]);
    assert!(v.status.success(), "{}{}", stdout(&v), stderr(&v));
    // a schedule changed after the fact no longer gives designs.csv's figures
    let tampered = design.replacen("\ncos = [0.0, ", "\ncos = [0.01, ", 1);
    std::fs::write(out.join("design-1.toml"), tampered).unwrap();
    let v = exosynth(dir.path(), &["verify", "results/leg-synthesis"]);
    assert!(!v.status.success());
    let said = format!("{}{}", stdout(&v), stderr(&v));
    assert!(said.contains("path_rms_mm"), "{said}");
}
