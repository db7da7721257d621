//! `family --plan K`: which parts of a device should be adjustable, by forward selection.
//! Checked against its own table of every search (each step keeps the best try of that step,
//! by feasibility then worst path RMS), against the devices it writes (each frontier point
//! lists exactly the adjustments chosen, `verify` passes and `fit` takes it), and on bad
//! input.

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

fn family_text(plan: &str) -> String {
    format!(
        r#"name = "plan"
problem = "{}"
path_rms_threshold_mm = 70.0
evaluations = 10000
[patients]
heights_mm = {{ from = 1600.0, to = 1800.0, step = 100.0 }}
{plan}
"#,
        problem().display()
    )
}

const PLAN: &str = r#"[plan.candidates]
AB = { travel_mm = 20.0 }
D = { slot_deg = 90.0, travel_mm = 20.0 }
"#;

fn rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

#[test]
fn forward_selection_keeps_each_steps_best_and_writes_devices_fit_takes() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plan.toml");
    std::fs::write(&file, family_text(PLAN)).unwrap();
    let out = dir.path().join("out");
    let o = exosynth(&[
        "family",
        file.to_str().unwrap(),
        "--plan",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let folder = out.join("plan-plan");
    // every search: the start, then the 2 candidates
    let tries = rows(&folder.join("tries.csv"));
    assert_eq!(tries.len(), 1 + 2);
    let frontier = rows(&folder.join("frontier.csv"));
    assert_eq!(frontier.len(), 2);
    let mut checked = 0;
    for (step, f) in frontier.iter().enumerate().skip(1) {
        // a feasible try beats every infeasible one, and among the feasible the worst path
        // RMS decides (the family's aggregate); infeasible ones rank by their shortfall,
        // which the table does not hold
        let feasible: Vec<&Vec<String>> = tries
            .iter()
            .filter(|t| t[0] == (step - 1).to_string() && !t[1].is_empty() && t[7] == "true")
            .collect();
        if let Some(best) = feasible.iter().min_by(|a, b| {
            let w = |r: &Vec<String>| r[3].parse::<f64>().unwrap();
            w(a).total_cmp(&w(b))
        }) {
            assert_eq!(f[2], best[2], "step {step} kept {} not {}", f[2], best[2]);
            checked += 1;
        }
        // each step adds one adjustment to the last step's
        let last: Vec<&str> = frontier[step - 1][2]
            .split('+')
            .filter(|s| !s.is_empty())
            .collect();
        let now: Vec<&str> = f[2].split('+').collect();
        assert_eq!(now.len(), step);
        assert!(last.iter().all(|a| now.contains(a)), "{last:?} in {now:?}");
        // the device of this point lists exactly those adjustments
        let device =
            exosynth::problem::read_device_record(&folder.join(format!("k{step}/device.toml")))
                .unwrap();
        let mut listed: Vec<&str> = device.adjustments.keys().map(String::as_str).collect();
        let mut want = now.clone();
        listed.sort();
        want.sort();
        assert_eq!(listed, want);
    }
    assert!(checked >= 1, "no step had a feasible try to check");
    // each step carries the last one's device in: the frontier never rises
    for w in frontier.windows(2) {
        let (a, b): (f64, f64) = (w[0][3].parse().unwrap(), w[1][3].parse().unwrap());
        if w[0][7] == "true" {
            assert!(w[1][7] == "true" && b <= a, "{} then {}", w[0][2], w[1][2]);
        }
    }
    let k1 = folder.join("k1");
    let o = exosynth(&["verify", k1.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let o = exosynth(&[
        "fit",
        k1.to_str().unwrap(),
        "--height-mm",
        "1650",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(folder.join("frontier.svg").is_file());
    // Each point on two frames: patients 1600, 1700 | 1800 (the shorter frame takes the odd
    // one), each frame searched from the one-frame device, so neither is worse than it was on
    // those patients; the frames.csv of each point says the same, and `verify` passes on it.
    for (step, f) in frontier.iter().enumerate() {
        assert_eq!(f[8], "1800", "step {step}: split at {}", f[8]);
        let (one, two): (f64, f64) = (f[3].parse().unwrap(), f[9].parse().unwrap());
        if f[7] == "true" {
            assert!(
                two <= one + 1e-9,
                "step {step}: 2 frames {two} > 1 frame {one}"
            );
        }
        let frames = folder.join(format!("k{step}-frames"));
        let table = rows(&frames.join("frames.csv"));
        let spans: Vec<(&str, &str, &str)> = table
            .iter()
            .map(|r| (r[0].as_str(), r[3].as_str(), r[4].as_str()))
            .collect();
        assert_eq!(spans, [("S", "1600", "1700"), ("L", "1800", "1800")]);
        let worst = table
            .iter()
            .map(|r| r[6].parse::<f64>().unwrap())
            .fold(0.0, f64::max);
        assert_eq!(worst, two, "step {step}");
        let served: usize = table.iter().map(|r| r[7].parse::<usize>().unwrap()).sum();
        assert_eq!(served.to_string(), f[10]);
    }
    let o = exosynth(&["verify", folder.join("k1-frames").to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Bad input: exit 2, naming the key or flag, nothing written.
#[test]
fn bad_plans_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let file = dir.path().join("plan.toml");
    let run = |text: &str, k: &str| -> Output {
        std::fs::write(&file, text).unwrap();
        exosynth(&[
            "family",
            file.to_str().unwrap(),
            "--plan",
            k,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let cases: [(String, &str, &str); 4] = [
        (family_text(PLAN), "0", "--plan"),
        (family_text(""), "1", "plan"),
        (
            family_text(&format!(
                "[adjustments]\nAB = {{ travel_mm = 20.0 }}\n{PLAN}"
            )),
            "1",
            "plan.candidates.AB",
        ),
        (
            family_text("[plan.candidates]\nXY = { travel_mm = 20.0 }"),
            "1",
            "plan.candidates.XY",
        ),
    ];
    for (text, k, key) in cases {
        let o = run(&text, k);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", stderr(&o));
        assert!(stderr(&o).contains(key), "{key}: {}", stderr(&o));
        assert!(!out.exists());
    }
    // served needs the threshold
    let text =
        family_text(PLAN).replace("path_rms_threshold_mm = 70.0\n", "aggregate = \"served\"\n");
    let o = run(&text, "1");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("path_rms_threshold_mm"),
        "{}",
        stderr(&o)
    );
}
