//! The exosynth command line: parse, load, call the library, print, map errors to exit codes.

use clap::{Args, Parser, Subcommand, ValueEnum};
use exosynth::analysis::{PatientOverrides, analyse_leg};
use exosynth::gait::ThighReference;
use exosynth::gait::recording::{Recording, average};
use exosynth::problem::{parse_leg_problem, parse_synthesis_problem, read_text};
use exosynth::report::{self, Provenance};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The sweep `cargo run --release` runs when given no command.
const DEFAULT_SWEEP: &str = "problems/default-sweep.toml";

#[derive(Parser)]
#[command(
    name = "exosynth",
    version,
    about = "Dimensional synthesis of a single-actuator leg exoskeleton (a 5-link, 7-joint \
             closed chain driven by one crank).",
    long_about = "Dimensional synthesis of a single-actuator leg exoskeleton: the closed 5-link, \
                  7-joint chain of \"Kinematics and Design of a New Leg Exoskeleton for Human \
                  Motion Assistance\", driven by one crank.\n\nWith no command it runs \
                  problems/default-sweep.toml: the paper's topology synthesised for patients of \
                  1500 to 1900 mm.\n\n\
                  Exit codes: 0 done, 2 bad input (the message names the file, the key and the \
                  reason; nothing is written), 3 a sweep finished with failed jobs, 1 any other \
                  failure."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a leg design over a full crank turn in all four assembly modes, and fit it to a
    /// patient.
    ///
    /// Prints a table per mode (hip and knee ranges, M's extent, the smallest transmission
    /// angle, full-turn assembly; the wearable mode is marked) and writes results/<name>/ for
    /// the chosen mode (the file's own modes, else the wearable one): curves.csv and SVG
    /// figures that redo the paper's Figs. 3, 4, 5 and 8. With a patient (the file's [patient]
    /// section or the flags below) it adds the fit: path_rms_mm, path_max_mm, shape_mm, the
    /// ranges against the target's, hip_rms_deg, knee_rms_deg, min_transmission_deg,
    /// assembly_margin_mm, phase_offset_deg and direction, and draws fit-path.svg and
    /// fit-angles.svg.
    Analyse {
        /// The design file (TOML with the paper's joint pairs as keys, see README).
        file: PathBuf,
        /// Print the table as JSON instead.
        #[arg(long)]
        json: bool,
        /// Crank angles per turn for the curves and the mode table.
        #[arg(long, default_value_t = 360, value_parser = clap::value_parser!(u32).range(8..=1_000_000))]
        samples: u32,
        /// Folder that receives the result folder <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        #[command(flatten)]
        patient: PatientArgs,
    },
    /// Search a synthesis problem's link lengths for the patient: a ranked list of designs.
    ///
    /// Runs many short differential-evolution restarts per assembly mode and crank direction
    /// (most of them for the most promising, on all cores, deterministic for a given seed),
    /// starting also from the problem's seed designs scaled to the patient, under the
    /// problem's constraints; re-checks the best designs with the full metrics, refines them
    /// by SQP, and writes results/<name>/: designs.csv (the top K
    /// distinct designs), design-<rank>.toml (each a file `analyse` accepts), manifest.json
    /// (version, problem sha256, seed, settings, evaluations, wall time, why each start
    /// stopped) and SVG plots of the best design and of convergence.
    Optimise {
        /// The synthesis problem (TOML, see problems/leg-synthesis.toml).
        file: PathBuf,
        /// Print the ranked summary as JSON.
        #[arg(long)]
        json: bool,
        /// Override the problem's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the problem's evaluation budget.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        evaluations: Option<u64>,
        /// Folder that receives the result folder <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
    /// Run a synthesis problem for many patients (and variants and seeds), overnight-safe.
    ///
    /// Writes results/<sweep>/<patient>/<variant>/ for every job (as `optimise` does, each job
    /// committed atomically: a killed run leaves no half-written job), summary.csv with one row
    /// per job, SVG plots across sizes, and manifest.json (version, git commit, sha256 of every
    /// input, seeds, settings, threads, start and end time). Exit code 3 when some jobs failed
    /// (they are recorded with their reason and the sweep goes on).
    Sweep {
        /// The sweep file (TOML, see problems/default-sweep.toml).
        file: PathBuf,
        /// Keep the jobs already committed in the results folder and run the rest.
        #[arg(long)]
        resume: bool,
        /// With --resume: accept a folder made by a different sweep file.
        #[arg(long)]
        force: bool,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Folder that receives the sweep folder <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Run only the i-th of n deterministic slices of the jobs (job k is in slice
        /// k mod n + 1), for a cluster's job array; `exosynth merge` combines the slices.
        #[arg(long, value_name = "I/N", value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
    },
    /// Design one frame for many patients: shared links; per patient the femur and tibia
    /// modules are set to the thigh and shank, and any adjustments the file declares (AB or FG
    /// sliding on their module, the crank pivot D on a slot) by an inner optimisation.
    ///
    /// Writes results/<name>/: device.toml (the shared dimensions and each adjustment's
    /// range), settings.csv (one row per patient: its weight, the module lengths and
    /// adjustments to set, the metrics, whether it is served), design-<patient>.toml (each a
    /// file `analyse` accepts), coverage.svg (path RMS, range errors and settings against
    /// height, with the thresholds) and manifest.json. Prints the share of the (weighted)
    /// patient range served. See problems/family-1500-1900-adjustable.toml for every key.
    Family {
        /// The family file (TOML, see problems/family-1500-1900.toml).
        file: PathBuf,
        /// Override the evaluation budget.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        evaluations: Option<u64>,
        /// Folder that receives <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Find the fewest frame sizes (S/M/L...) that keep every patient within
        /// path_rms_threshold_mm: frames grow from the shortest patient while one device
        /// still serves them all, each try a full family search. Writes <out>/<name>-frames/.
        #[arg(long)]
        frames: bool,
    },
    /// Combine the folders of a sweep's shards into the folder one run would have written.
    Merge {
        /// The shard folders (each a results/<sweep> folder).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged sweep folder to write.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Re-evaluate every design in a results folder from its own files and check every
    /// metric to 1e-9 against designs.csv or a family's settings.csv (and a family's shared
    /// dimensions against device.toml); report mismatches and missing or extra design files.
    /// Exit code 1 if anything is found.
    Verify {
        /// A results folder (of `optimise` or `sweep`).
        dir: PathBuf,
    },
    /// Gait data: turn recordings into gait tables.
    Gait {
        #[command(subcommand)]
        command: GaitCommand,
    },
}

#[derive(Subcommand)]
enum GaitCommand {
    /// Average a raw recording of many strides into a mean cycle with an SD band.
    ///
    /// The recording is a CSV time series with columns time_s, hip_deg and knee_deg (blank or
    /// NaN cells are missing samples). Cycles are detected from the hip, each is normalised to
    /// 0-100 %, and their mean and SD are written as a gait table that `analyse --gait`
    /// accepts, with an SVG of every cycle and the mean beside it (MEAN.svg).
    Average {
        /// The recording.
        recording: PathBuf,
        /// The gait table to write.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Samples per cycle in the table (phases k/N, 0 to (N-1)/N).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(8..=10_000))]
        samples: u32,
    },
}

#[derive(Args)]
struct PatientArgs {
    /// Patient height in mm (thigh = 0.245 H, shank = 0.246 H). Any size flag replaces all
    /// of the file's patient sizes.
    #[arg(long, value_name = "H")]
    height_mm: Option<f64>,
    /// Measured thigh (hip joint to knee joint), mm.
    #[arg(long, value_name = "T")]
    thigh_mm: Option<f64>,
    /// Measured shank (knee joint to ankle joint), mm.
    #[arg(long, value_name = "S")]
    shank_mm: Option<f64>,
    /// The patient's gait table (CSV; see problems/gait/README.md). Default: the file's, else
    /// the built-in normative table.
    #[arg(long, value_name = "FILE")]
    gait: Option<PathBuf>,
    /// What the table's hip flexion is measured against; "vertical" subtracts the table's
    /// pelvic tilt.
    #[arg(long, value_enum)]
    thigh_reference: Option<Reference>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Reference {
    Pelvis,
    Vertical,
}

impl PatientArgs {
    fn overrides(&self) -> PatientOverrides {
        PatientOverrides {
            height_mm: self.height_mm,
            thigh_mm: self.thigh_mm,
            shank_mm: self.shank_mm,
            gait: self.gait.clone(),
            reference: self.thigh_reference.map(|r| match r {
                Reference::Pelvis => ThighReference::Pelvis,
                Reference::Vertical => ThighReference::Vertical,
            }),
        }
    }
}

/// Parses `--shard i/n` (1 <= i <= n).
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or("write it as i/n, for example 2/3")?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .map_err(|_| format!("{i:?} is not a whole number"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("{n:?} is not a whole number"))?,
    );
    if n == 0 || i == 0 || i > n {
        return Err(format!("needs 1 <= i <= n, got {i}/{n}"));
    }
    Ok((i, n))
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn analyse(
    file: &Path,
    json: bool,
    samples: usize,
    out: &Path,
    overrides: &PatientOverrides,
) -> Result<(), exosynth::Error> {
    let text = read_text(file)?;
    let problem = parse_leg_problem(file, &text)?;
    let name = problem.name.clone();
    let analysis = analyse_leg(file, problem, samples, overrides)?;
    let mut command = format!("exosynth analyse {} --samples {samples}", file_name(file));
    for (flag, v) in [
        ("--height-mm", overrides.height_mm),
        ("--thigh-mm", overrides.thigh_mm),
        ("--shank-mm", overrides.shank_mm),
    ] {
        if let Some(v) = v {
            command.push_str(&format!(" {flag} {v}"));
        }
    }
    if let Some(g) = &overrides.gait {
        command.push_str(&format!(" --gait {}", file_name(g)));
    }
    if let Some(r) = overrides.reference {
        let r = if r == ThighReference::Vertical {
            "vertical"
        } else {
            "pelvis"
        };
        command.push_str(&format!(" --thigh-reference {r}"));
    }
    let provenance = Provenance::new(command, text.as_bytes());
    let files = report::leg_result_files(&analysis, &provenance)?;
    let dir = out.join(&name);
    report::write_result_files(&dir, &files)?;
    if json {
        println!("{}", report::analysis_json(&analysis));
    } else {
        print!("{}", report::analysis_table(&analysis));
        println!("results: {}", dir.display());
    }
    Ok(())
}

fn optimise_command(
    file: &Path,
    json: bool,
    seed: Option<u64>,
    evaluations: Option<u64>,
    out: &Path,
    quiet: bool,
) -> Result<(), exosynth::Error> {
    use std::io::IsTerminal;
    let text = read_text(file)?;
    let mut problem = parse_synthesis_problem(file, &text)?;
    if let Some(s) = seed {
        problem.budget.seed = s;
    }
    if let Some(e) = evaluations {
        problem.budget.evaluations = e;
    }
    let target = problem.patient.target()?;
    let mut command = format!("exosynth optimise {}", file_name(file));
    if let Some(s) = seed {
        command.push_str(&format!(" --seed {s}"));
    }
    if let Some(e) = evaluations {
        command.push_str(&format!(" --evaluations {e}"));
    }
    let provenance = Provenance::new(command, text.as_bytes());
    let started = std::time::Instant::now();
    let show_bar = !quiet && std::io::stderr().is_terminal();
    let outcome = counted(
        problem.budget.evaluations,
        "global search",
        show_bar,
        |counter| exosynth::optimise::optimise(&problem, &target, counter),
    )?;
    let wall = started.elapsed().as_secs_f64();
    let mut files = report::synthesis_files(&problem, &target, &outcome, &provenance)?;
    files.push(report::ResultFile::new(
        "manifest.json",
        report::manifest_json(
            &problem,
            &file_name(file),
            &provenance,
            &outcome,
            wall,
            rayon::current_num_threads(),
        ),
    ));
    let dir = out.join(&problem.name);
    report::write_result_files(&dir, &files)?;
    if quiet {
        return Ok(());
    }
    if json {
        println!("{}", report::ranked_json(&outcome));
        return Ok(());
    }
    println!(
        "{}: {} evaluations in {:.1} s on {} threads",
        problem.name,
        outcome.evaluations,
        wall,
        rayon::current_num_threads()
    );
    for s in &outcome.stages {
        let best = if s.best < 1e6 {
            format!("best path RMS {:.2} mm", s.best)
        } else {
            format!("no feasible design (misses by {:.3})", s.best - 1e6)
        };
        println!(
            "  start {:<38} {:>8} evaluations  {best}  ({})",
            s.start.label(),
            s.evaluations,
            s.stopped
        );
    }
    for (start, r) in &outcome.refinements {
        let show = |k: f64| {
            if k < 1e6 {
                format!("{k:.3} mm")
            } else {
                format!("misses by {:.1e}", k - 1e6)
            }
        };
        println!(
            "  refine {:<37} {:>3} QPs, {:>2} steps kept  {} -> {}  KKT {:.1e}  ({})",
            start.label(),
            r.iterations,
            r.accepted,
            show(r.key_before),
            show(r.key_after),
            r.kkt_residual,
            r.stopped
        );
    }
    println!(
        "{:>4} {:>10} {:>8} {:>8} {:>9} {:>9} {:>8}  feasible",
        "rank", "path_rms", "shape", "min_tr", "hip_rom", "knee_rom", "modes"
    );
    for (i, d) in outcome.designs.iter().enumerate() {
        let m = &d.metrics;
        println!(
            "{:>4} {:>10.2} {:>8.2} {:>8.2} {:>+9.2} {:>+9.2} {:>+4}{:>+4}  {}",
            i + 1,
            m.path_rms_mm,
            m.shape_mm,
            m.min_transmission_deg,
            m.hip_rom_error_deg,
            m.knee_rom_error_deg,
            d.design.mode_b.as_int(),
            d.design.mode_g.as_int(),
            if d.feasible() {
                "yes".to_string()
            } else {
                format!("NO, misses by {:.1e}", d.violation)
            }
        );
    }
    println!("results: {}", dir.display());
    Ok(())
}

/// A progress bar on stderr with an indicatif template (the default style if it is malformed).
fn progress_bar(total: u64, template: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// Runs `work` with a progress bar on stderr (when `show`) that follows the evaluations
/// `work` counts, up to `total`.
fn counted<T>(
    total: u64,
    label: &str,
    show: bool,
    work: impl FnOnce(&std::sync::atomic::AtomicU64) -> T,
) -> T {
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let counter = AtomicU64::new(0);
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        if show {
            scope.spawn(|| {
                let bar = progress_bar(
                    total,
                    &format!(
                        "{{spinner}} {label} [{{bar:40}}] {{human_pos}}/{{human_len}} evaluations, {{per_sec}}, ETA {{eta}}"
                    ),
                );
                while !done.load(Ordering::Relaxed) {
                    bar.set_position(counter.load(Ordering::Relaxed).min(total));
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
                bar.finish_and_clear();
            });
        }
        let result = work(&counter);
        done.store(true, Ordering::Relaxed);
        result
    })
}

fn sweep_command(
    file: &Path,
    resume: bool,
    force: bool,
    quiet: bool,
    out: &Path,
    shard: Option<(usize, usize)>,
) -> Result<bool, exosynth::Error> {
    use std::io::IsTerminal;
    let text = read_text(file)?;
    let sweep = exosynth::sweep::parse_sweep(file, &text)?;
    let total = sweep.jobs().len() as u64;
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = progress_bar(
            total,
            "{spinner} sweep [{bar:30}] {pos}/{len} jobs, ETA {eta}  {msg}",
        );
        b.enable_steady_tick(std::time::Duration::from_millis(200));
        b
    });
    let jobs = sweep.jobs();
    if let (Some(b), Some(first)) = (&bar, jobs.first()) {
        b.set_message(format!("running {}", sweep.job_dir(first).display()));
    }
    // Ctrl-C: finish the running job, commit it, write the summary, and stop.
    static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let _ = ctrlc::set_handler(|| STOP.store(true, std::sync::atomic::Ordering::Relaxed));
    let report = exosynth::sweep::run_sweep(
        &sweep,
        file,
        out,
        resume,
        force,
        shard,
        &STOP,
        |done: usize, total: usize, r: &exosynth::sweep::JobRecord, skipped: bool| {
            let what = if skipped {
                "already committed".to_string()
            } else if r.status == "done" {
                let rms = r
                    .best
                    .as_ref()
                    .and_then(|b| b["path_rms_mm"].as_f64())
                    .unwrap_or(f64::NAN);
                format!(
                    "path RMS {rms:.2} mm{}",
                    if r.feasible == Some(false) {
                        " (misses the constraints)"
                    } else {
                        ""
                    }
                )
            } else {
                format!("FAILED: {}", r.reason.as_deref().unwrap_or("?"))
            };
            match &bar {
                Some(b) => {
                    b.set_position(done as u64);
                    if let Some(next) = jobs.get(done) {
                        b.set_message(format!("running {}", sweep.job_dir(next).display()));
                    }
                    b.println(format!("{}: {what}", r.dir));
                }
                None if !quiet => println!("job {done}/{total} {}: {what}", r.dir),
                None => {}
            }
        },
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if !quiet {
        println!(
            "{}: {} jobs, {} failed, {} kept from an earlier run",
            sweep.name,
            report.records.len(),
            report.failed(),
            report.skipped
        );
        println!("best design per patient:");
        for r in &report.records {
            let b = r.best.as_ref();
            let num = |k: &str| {
                b.and_then(|b| b[k].as_f64())
                    .map(|v| format!("{v:.2}"))
                    .unwrap_or_else(|| "-".into())
            };
            println!(
                "  {:<8} {:<16} path_rms {:>7} mm  transmission {:>6} deg  hip/knee range error {:>6}/{:>6} deg  {}",
                r.patient,
                r.variant,
                num("path_rms_mm"),
                num("min_transmission_deg"),
                num("hip_rom_error_deg"),
                num("knee_rom_error_deg"),
                if r.status != "done" {
                    "FAILED"
                } else if r.feasible == Some(true) {
                    "feasible"
                } else {
                    "misses"
                }
            );
        }
        println!("results: {}", report.root.display());
    }
    if STOP.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!(
            "stopped by Ctrl-C after {} of {total} jobs; run again with --resume to finish",
            report.records.len()
        );
        std::process::exit(130);
    }
    Ok(report.failed() == 0)
}

fn family_command(
    file: &Path,
    evaluations: Option<u64>,
    out: &Path,
    quiet: bool,
    frames: bool,
) -> Result<(), exosynth::Error> {
    use std::io::IsTerminal;
    let text = read_text(file)?;
    let mut family = exosynth::sweep::family::parse_family(file, &text)?;
    if let Some(e) = evaluations {
        family.problem.budget.evaluations = e;
    }
    if frames {
        return frames_command(file, &text, &family, evaluations, out, quiet);
    }
    let started = std::time::Instant::now();
    let show_bar = !quiet && std::io::stderr().is_terminal();
    let outcome = counted(
        family.problem.budget.evaluations,
        "family search",
        show_bar,
        |counter| exosynth::sweep::family::optimise_family(&family, counter),
    )?;
    let provenance = Provenance::new(family_line(file, "", evaluations), text.as_bytes());
    let mut files = report::family_files(&family, &outcome, &provenance)?;
    let served = outcome.served(family.threshold_mm);
    let share = outcome.served_share(family.threshold_mm);
    files.push(report::ResultFile::new(
        "manifest.json",
        serde_json::to_string_pretty(&serde_json::json!({
            "tool": "exosynth",
            "version": env!("CARGO_PKG_VERSION"),
            "family_sha256": provenance.problem_sha256,
            "problem": family.problem_file.display().to_string(),
            "seed_designs": family.problem.seed_designs.as_ref().map(|s| serde_json::json!({
                "file": s.file.display().to_string(),
                "sha256": s.sha256,
            })),
            "aggregate": format!("{:?}", family.aggregate),
            "adjustments": family.adjustments.iter().map(|a| format!("{a:?}")).collect::<Vec<_>>(),
            "patients": outcome.settings.len(),
            "served": served,
            "served_share": share,
            "evaluations": outcome.evaluations,
            "inner_evaluations": outcome.inner_evaluations,
            "wall_time_s": started.elapsed().as_secs_f64(),
            "threads": rayon::current_num_threads(),
            "reproducible": family.problem.budget.reproducible(),
        }))
        .unwrap_or_default(),
    ));
    let dir = out.join(&family.name);
    report::write_result_files(&dir, &files)?;
    if quiet {
        return Ok(());
    }
    println!(
        "{}: one frame for {} patients, {} evaluations ({} of them setting adjustments)",
        family.name,
        outcome.settings.len(),
        outcome.evaluations + outcome.inner_evaluations,
        outcome.inner_evaluations
    );
    let names: String = family
        .adjustments
        .iter()
        .map(|a| format!(" {:>8}", a.name()))
        .collect();
    println!(
        "{:<8} {:>7} {:>8} {:>8}{names} {:>9} {:>8} {:>8}  served",
        "patient", "height", "AF", "FM", "path_rms", "hip_rom", "knee_rom"
    );
    for st in &outcome.settings {
        let m = &st.metrics;
        let offsets: String = st
            .offsets_mm
            .iter()
            .map(|o| format!(" {o:>+8.2}"))
            .collect();
        println!(
            "{:<8} {:>7} {:>8.2} {:>8.2}{offsets} {:>9.2} {:>+8.2} {:>+8.2}  {}",
            st.patient.id,
            st.patient
                .height_mm
                .map(|h| format!("{h}"))
                .unwrap_or_default(),
            st.design.af,
            st.design.fm,
            m.path_rms_mm,
            m.hip_rom_error_deg,
            m.knee_rom_error_deg,
            if st.served(family.threshold_mm) {
                "yes"
            } else if st.violation > 0.0 {
                "no (misses the constraints)"
            } else {
                "no (over the threshold)"
            }
        );
    }
    if !family.adjustments.is_empty() {
        println!("(adjustments: offset from each slot's centre, mm; device.toml gives the slots)");
    }
    println!(
        "{served} of {} patients served ({:.0} % of the weighted range); results: {}",
        outcome.settings.len(),
        100.0 * share,
        dir.display()
    );
    Ok(())
}

/// The command line that reproduces a family run, for its result files.
fn family_line(file: &Path, flags: &str, evaluations: Option<u64>) -> String {
    let mut command = format!("exosynth family {}{flags}", file_name(file));
    if let Some(e) = evaluations {
        command.push_str(&format!(" --evaluations {e}"));
    }
    command
}

fn frames_command(
    file: &Path,
    text: &str,
    family: &exosynth::sweep::family::Family,
    evaluations: Option<u64>,
    out: &Path,
    quiet: bool,
) -> Result<(), exosynth::Error> {
    use std::io::IsTerminal;
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let started = std::time::Instant::now();
    let budget = family.problem.budget.evaluations;
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = progress_bar(
            budget,
            "{spinner} {msg} [{bar:30}] {human_pos}/{human_len} evaluations, ETA {eta}",
        );
        b.set_message("try 1");
        b
    });
    let (counter, base, done) = (AtomicU64::new(0), AtomicU64::new(0), AtomicBool::new(false));
    let (frames, tries) = std::thread::scope(|scope| {
        if let Some(b) = &bar {
            scope.spawn(|| {
                while !done.load(Ordering::Relaxed) {
                    let spent = counter.load(Ordering::Relaxed) - base.load(Ordering::Relaxed);
                    b.set_position(spent.min(budget));
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
                b.finish_and_clear();
            });
        }
        let mut count = 0;
        let result = exosynth::sweep::frames::fewest_frames(family, &counter, |t| {
            count += 1;
            let line = format!(
                "try {count}: {}..{} ({} patient{}): worst {:.2} mm, {} served{}",
                family.patients[t.first].id,
                family.patients[t.last].id,
                t.last - t.first + 1,
                if t.last == t.first { "" } else { "s" },
                t.worst_mm,
                t.served,
                if t.serves_all() {
                    ""
                } else {
                    " -- frame ends before"
                }
            );
            match &bar {
                Some(b) => {
                    b.println(line);
                    b.set_message(format!("try {}", count + 1));
                }
                None if !quiet => eprintln!("{line}"),
                None => {}
            }
            base.store(counter.load(Ordering::Relaxed), Ordering::Relaxed);
        });
        done.store(true, Ordering::Relaxed);
        result
    })?;
    let provenance = Provenance::new(family_line(file, " --frames", evaluations), text.as_bytes());
    let mut files = report::frames_files(family, &frames, &tries, &provenance)?;
    files.push(report::ResultFile::new(
        "manifest.json",
        serde_json::to_string_pretty(&serde_json::json!({
            "tool": "exosynth",
            "version": env!("CARGO_PKG_VERSION"),
            "family_sha256": provenance.problem_sha256,
            "problem": family.problem_file.display().to_string(),
            "frames": frames.len(),
            "tries": tries.len(),
            "evaluations_per_try": budget,
            "path_rms_threshold_mm": family.threshold_mm,
            "wall_time_s": started.elapsed().as_secs_f64(),
            "threads": rayon::current_num_threads(),
            "reproducible": family.problem.budget.reproducible(),
        }))
        .unwrap_or_default(),
    ));
    let dir = out.join(format!("{}-frames", family.name));
    report::write_result_files(&dir, &files)?;
    if quiet {
        return Ok(());
    }
    let all = frames
        .iter()
        .all(|f| f.outcome.served(family.threshold_mm) == f.outcome.settings.len());
    println!(
        "{}: {} frame sizes {} within {} mm ({} family searches)",
        family.name,
        frames.len(),
        if all {
            "serve every patient"
        } else {
            "are the fewest found; some patients are served by none"
        },
        family.threshold_mm.unwrap_or_default(),
        tries.len()
    );
    println!(
        "{:<9} {:>8} {:>8} {:>9} {:>8}",
        "frame", "from", "to", "worst", "served"
    );
    for f in &frames {
        let s = &f.outcome.settings;
        let h = |p: Option<&exosynth::sweep::SweepPatient>| {
            p.and_then(|p| p.height_mm)
                .map(|h| format!("{h}"))
                .unwrap_or_default()
        };
        println!(
            "{:<9} {:>8} {:>8} {:>9.2} {:>5}/{}",
            f.label,
            h(f.family.patients.first()),
            h(f.family.patients.last()),
            f.outcome.worst_mm(),
            f.outcome.served(family.threshold_mm),
            s.len()
        );
    }
    println!("results: {}", dir.display());
    Ok(())
}

fn gait_average(recording: &Path, output: &Path, samples: usize) -> Result<(), exosynth::Error> {
    let text = read_text(recording)?;
    let rec = Recording::parse(recording, &text)?;
    let avg = average(&rec, samples)?;
    let command = format!(
        "exosynth gait average {} -o {} --samples {samples}",
        file_name(recording),
        file_name(output)
    );
    let (csv, svg) = report::gait_average_files(&avg, &Provenance::new(command, text.as_bytes()))?;
    let plot = output.with_extension("svg");
    report::write_atomic(output, csv.as_bytes())?;
    report::write_atomic(&plot, svg.as_bytes())?;
    println!(
        "averaged {} strides ({} rejected) into {} and {}",
        avg.strides.len(),
        avg.rejected,
        output.display(),
        plot.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Analyse {
            file,
            json,
            samples,
            out,
            patient,
        }) => analyse(&file, json, samples as usize, &out, &patient.overrides()),
        Some(Command::Optimise {
            file,
            json,
            seed,
            evaluations,
            out,
            quiet,
        }) => optimise_command(&file, json, seed, evaluations, &out, quiet),
        Some(Command::Sweep {
            file,
            resume,
            force,
            quiet,
            out,
            shard,
        }) => match sweep_command(&file, resume, force, quiet, &out, shard) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(3),
            Err(e) => Err(e),
        },
        Some(Command::Gait {
            command:
                GaitCommand::Average {
                    recording,
                    output,
                    samples,
                },
        }) => gait_average(&recording, &output, samples as usize),
        Some(Command::Family {
            file,
            evaluations,
            out,
            quiet,
            frames,
        }) => family_command(&file, evaluations, &out, quiet, frames),
        Some(Command::Merge { dirs, output }) => exosynth::sweep::merge(&dirs, &output).map(|r| {
            println!(
                "merged {} folders: {} jobs ({} failed) into {}",
                dirs.len(),
                r.records.len(),
                r.failed(),
                r.root.display()
            );
        }),
        Some(Command::Verify { dir }) => match exosynth::sweep::verify(&dir) {
            Ok((checked, findings)) => {
                for f in &findings {
                    println!("{}: {}", f.file.display(), f.what);
                }
                println!("verified {checked} designs: {} findings", findings.len());
                if !findings.is_empty() {
                    return ExitCode::from(1);
                }
                Ok(())
            }
            Err(e) => Err(e),
        },
        None => match sweep_command(
            Path::new(DEFAULT_SWEEP),
            false,
            false,
            false,
            Path::new("results"),
            None,
        ) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(3),
            Err(e) => Err(e),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if e.is_bad_input() { 2 } else { 1 };
            eprintln!("error: {:#}", anyhow::Error::from(e));
            ExitCode::from(code)
        }
    }
}
