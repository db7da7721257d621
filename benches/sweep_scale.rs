//! A sweep of 1,000 patients with a small budget: jobs per minute, and resident memory after
//! every 100 jobs and at its peak (Linux /proc/self/status). A sweep holds no per-job state
//! after a job is committed, so memory must stay flat.
//!
//! Run: `cargo bench --bench sweep_scale` (set SWEEP_PATIENTS to change the count).

use std::fmt::Write as _;
use std::time::Instant;

fn status_kib(key: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn main() {
    let n: usize = std::env::var("SWEEP_PATIENTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let dir = tempfile::tempdir().expect("temporary folder");
    let problems = dir.path().join("problems");
    std::fs::create_dir_all(problems.join("gait")).expect("folder");
    std::fs::create_dir_all(problems.join("seeds")).expect("folder");
    for f in [
        "leg-synthesis.toml",
        "gait/normative.csv",
        "seeds/leg-designs.csv",
    ] {
        std::fs::copy(format!("problems/{f}"), problems.join(f)).expect("shipped problem");
    }
    let mut csv = String::from("id,height_mm\n");
    for i in 0..n {
        let _ = writeln!(
            csv,
            "p{i:04},{:.1}",
            1500.0 + 400.0 * (i as f64 + 0.5) / n as f64
        );
    }
    std::fs::write(problems.join("patients.csv"), csv).expect("write");
    let sweep_file = problems.join("scale.toml");
    std::fs::write(
        &sweep_file,
        "name = \"scale\"\nproblem = \"leg-synthesis.toml\"\nevaluations = 3000\n[patients]\ncsv = \"patients.csv\"\n",
    )
    .expect("write");
    let text = std::fs::read_to_string(&sweep_file).expect("read");
    let sweep = exosynth::sweep::parse_sweep(&sweep_file, &text).expect("valid sweep");
    let stop = std::sync::atomic::AtomicBool::new(false);
    let start = Instant::now();
    let mut samples = Vec::new();
    let results = dir.path().join("results");
    let report = exosynth::sweep::run_sweep(
        &sweep,
        &sweep_file,
        exosynth::sweep::SweepOptions::new(results.as_path(), &stop),
        |done, _, _, _| {
            if done % 100 == 0 {
                samples.push((done, status_kib("VmRSS:")));
            }
        },
    )
    .expect("sweep runs");
    let minutes = start.elapsed().as_secs_f64() / 60.0;
    println!(
        "patients: {n}, jobs: {}, failed: {}",
        report.records.len(),
        report.failed()
    );
    println!(
        "jobs per minute: {:.0}",
        report.records.len() as f64 / minutes
    );
    println!(
        "resident memory after every 100 jobs (MiB): {}",
        samples
            .iter()
            .map(|(d, k)| format!("{d}: {:.1}", *k as f64 / 1024.0))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "peak resident memory (MiB): {:.1}",
        status_kib("VmHWM:") as f64 / 1024.0
    );
}
