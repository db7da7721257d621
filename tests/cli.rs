//! The command line, driven in temporary folders.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const PAPER: &str = include_str!("../problems/paper-leg.toml");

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
        "fig3-phi2-phi3.svg",
        "fig4-phi4-phi5.svg",
        "fig5-m-xy.svg",
        "fig8-m-path.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("# exosynth"));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 2 + 16 + 4 + 2);
    assert_eq!(&header[..4], ["t_s", "crank_deg", "A_x_mm", "A_y_mm"]);
    assert_eq!(
        &header[18..],
        [
            "phi2_deg",
            "phi3_deg",
            "phi4_deg",
            "phi5_deg",
            "hip_flexion_deg",
            "knee_flexion_deg"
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
            "m_extent_x_mm",
            "m_extent_y_mm",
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
    assert!((ext - w[0]["m_extent_x_mm"].as_f64().unwrap()).abs() < 1e-5);
}

#[test]
fn no_arguments_analyses_the_paper_leg() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("problems")).unwrap();
    std::fs::write(dir.path().join("problems/paper-leg.toml"), PAPER).unwrap();
    let o = exosynth(dir.path(), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("results/paper-leg/curves.csv").is_file());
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
    assert_eq!(first.len(), 5);
}

/// Runs `analyse` on a broken file and checks: exit code 2, one message naming the file and
/// every expected fragment, and no result written at all.
fn refuses(text: &str, expected: &[&str]) {
    let (dir, _) = with_problem(text);
    let o = exosynth(dir.path(), &["analyse", "problem.toml"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.contains("problem.toml"),
        "message does not name the file: {err}"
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
    std::fs::create_dir(dir.path().join("problems")).unwrap();
    std::fs::write(dir.path().join("problems/paper-leg.toml"), PAPER).unwrap();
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
