//! The terminal side of exosynth: arguments, progress bars, printing, and the exit codes of
//! the README (0 done, 2 bad input, 3 a sweep with failed jobs, 1 anything else). Every
//! command reads its input, calls the library, commits the files through the store and prints
//! the library's tables.

/// Prints a line to stdout. A reader that closes the pipe early (`exosynth ... | head`) stops
/// the command with exit code 1 and one line on stderr instead of a panic; every command
/// commits its result files before it prints them, and a sweep's jobs are committed one by
/// one, so nothing committed is lost.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout().lock(), $($t)*).is_err() {
            stdout_closed();
        }
    }};
}

/// [`say!`] without the newline, for text that ends in its own.
macro_rules! say_raw {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if write!(std::io::stdout().lock(), $($t)*).is_err() {
            stdout_closed();
        }
    }};
}

/// Where [`say!`] goes when stdout is gone.
pub(super) fn stdout_closed() -> ! {
    eprintln!("exosynth: standard output was closed; stopping");
    std::process::exit(1)
}

mod args;
mod compare;
mod family;
mod fit;
mod gait;
mod progress;
mod simulate;

use args::{Cli, Command, DEFAULT_SWEEP, GaitCommand, PatientArgs, SweepAction};
use clap::Parser;
use exosynth::Error;
use exosynth::analysis::PatientOverrides;
use exosynth::gait::ThighReference;
use exosynth::problem::{ProblemError, read_text};
use exosynth::report::{self, Provenance, tables};
use exosynth::store::write_files;
use exosynth::sweep::{SweepOptions, parse_sweep, run_sweep};
use progress::{counted, progress_bar, shown};
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What a command ended with, beyond success: a sweep whose jobs partly failed.
enum Done {
    /// Everything asked was done.
    All,
    /// A sweep finished, and some of its jobs failed (exit 3).
    FailedJobs,
    /// `verify` found mismatches (exit 1, after printing them).
    Findings,
}

/// Parses the command line, runs the command, and maps the outcome to the README's exit code.
pub fn main() -> ExitCode {
    // a panic of the C3D reader is caught and reported as the file's refusal, not printed
    exosynth::gait::c3d::quiet_reader_panics();
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(Done::All) => ExitCode::SUCCESS,
        Ok(Done::FailedJobs) => ExitCode::from(3),
        Ok(Done::Findings) => ExitCode::from(1),
        Err(e) => {
            let code = e.exit_code();
            eprintln!("error: {:#}", anyhow::Error::from(e));
            ExitCode::from(code)
        }
    }
}

fn run(command: Option<Command>) -> Result<Done, Error> {
    match command {
        Some(Command::Analyse {
            file,
            json,
            samples,
            out,
            patient,
            tolerance_mm,
            tolerance_deg,
            tolerance_samples,
            tolerance_seed,
        }) => {
            let tolerance = tolerance_mm.map(|mm| Tolerance {
                mm,
                deg: tolerance_deg.unwrap_or(0.0),
                samples: tolerance_samples as usize,
                seed: tolerance_seed,
            });
            analyse(&file, json, samples as usize, &out, &patient, tolerance).map(|()| Done::All)
        }
        Some(Command::Simulate(args)) => simulate::simulate_command(&args).map(|()| Done::All),
        Some(Command::Optimise {
            file,
            json,
            seed,
            evaluations,
            no_seeds,
            out,
            quiet,
            patient,
        }) => {
            let run = RunFlags {
                seed,
                evaluations,
                no_seeds,
                patient: patient.overrides(),
            };
            optimise_command(&file, json, &run, &out, quiet).map(|()| Done::All)
        }
        Some(Command::Sweep {
            action: Some(SweepAction::Status { dir }),
            ..
        }) => sweep_status_command(&dir),
        Some(Command::Sweep {
            action: None,
            file: Some(file),
            slurm: true,
            out,
            shards,
            partition,
            time,
            mem,
            cpus_per_task,
            parallel,
            submit,
            quiet,
            ..
        }) => {
            let options = exosynth::sweep::SlurmOptions {
                shards: shards.map(|n| n as usize),
                partition,
                time,
                mem,
                cpus_per_task,
                parallel: parallel.map(|k| k as usize),
            };
            slurm_command(&file, &out, &options, submit, quiet)
        }
        Some(Command::Sweep {
            action: None,
            file: Some(file),
            resume,
            force,
            quiet,
            out,
            shard,
            ..
        }) => sweep_command(&file, resume, force, quiet, &out, shard),
        Some(Command::Sweep { file: None, .. }) => {
            unreachable!("clap requires the sweep file without a subcommand")
        }
        Some(Command::Gait {
            command:
                GaitCommand::Average {
                    recording,
                    output,
                    samples,
                },
        }) => gait::gait_average(&recording, &output, samples as usize).map(|()| Done::All),
        Some(Command::Gait {
            command:
                GaitCommand::Import {
                    files,
                    output,
                    side,
                    knee_sign,
                    angle_labels,
                    samples,
                },
        }) => gait::gait_import(
            &files,
            &output,
            side,
            knee_sign,
            angle_labels,
            samples as usize,
        )
        .map(|()| Done::All),
        Some(Command::Family {
            file,
            evaluations,
            out,
            quiet,
            frames,
            plan,
        }) => match plan {
            Some(k) => family::plan_command(&file, evaluations, &out, quiet, k as usize),
            None => family::family_command(&file, evaluations, &out, quiet, frames),
        }
        .map(|()| Done::All),
        Some(Command::Topology { file, out }) => topology_command(&file, &out).map(|()| Done::All),
        Some(Command::Pareto {
            file,
            levels,
            seed,
            seeds,
            evaluations,
            out,
            quiet,
        }) => {
            let run = RunFlags {
                seed,
                evaluations,
                no_seeds: false,
                patient: PatientOverrides::default(),
            };
            pareto_command(
                &file,
                levels.as_deref(),
                seeds.as_deref(),
                &run,
                &out,
                quiet,
            )
            .map(|()| Done::All)
        }
        Some(Command::Fit {
            device,
            patient,
            id,
            seed,
            schedule_terms,
            speed_ratio,
            schedule_drive,
            out,
            quiet,
        }) => fit::fit_command(
            &device,
            &patient.overrides(),
            id.as_deref(),
            seed,
            (schedule_terms, &speed_ratio, &schedule_drive),
            &out,
            quiet,
        )
        .map(|()| Done::All),
        Some(Command::Compare {
            file,
            no_seeds,
            out,
            quiet,
        }) => compare::compare_command(&file, no_seeds, &out, quiet).map(|()| Done::All),
        Some(Command::Merge { dirs, output }) => {
            let r = exosynth::sweep::merge(&dirs, &output)?;
            say!(
                "merged {} folders: {} jobs ({} failed) into {}",
                dirs.len(),
                r.records.len(),
                r.failed(),
                r.root.display()
            );
            Ok(Done::All)
        }
        Some(Command::Verify { dir }) => {
            let (checked, findings) = exosynth::sweep::verify(&dir)?;
            for f in &findings {
                say!("{}: {}", f.file.display(), f.what);
            }
            say!("verified {checked} designs: {} findings", findings.len());
            Ok(if findings.is_empty() {
                Done::All
            } else {
                Done::Findings
            })
        }
        None => sweep_command(
            Path::new(DEFAULT_SWEEP),
            false,
            false,
            false,
            Path::new("results"),
            None,
        ),
    }
}

pub(super) use exosynth::report::file_name;

/// The command line that reproduces an `analyse` run, for its result files.
pub(super) fn analyse_line(file: &Path, samples: usize, overrides: &PatientOverrides) -> String {
    format!(
        "exosynth analyse {} --samples {samples}{}",
        file_name(file),
        patient_flags(overrides)
    )
}

/// The patient flags of a command line, as they were given.
pub(super) fn patient_flags(overrides: &PatientOverrides) -> String {
    let mut command = String::new();
    for (flag, v) in [
        ("--height-mm", overrides.height_mm),
        ("--thigh-mm", overrides.thigh_mm),
        ("--shank-mm", overrides.shank_mm),
    ] {
        if let Some(v) = v {
            command.push_str(&format!(" {flag} {v}"));
        }
    }
    for g in &overrides.gait {
        command.push_str(&format!(" --gait {}", file_name(g)));
    }
    if let Some(side) = overrides.side {
        let side = if side == exosynth::gait::opensim::Side::Left {
            "left"
        } else {
            "right"
        };
        command.push_str(&format!(" --side {side}"));
    }
    if let Some(labels) = &overrides.angle_labels {
        command.push_str(&format!(" --angle-labels '{}'", labels.template()));
    }
    if let Some(r) = overrides.reference {
        let r = if r == ThighReference::Vertical {
            "vertical"
        } else {
            "pelvis"
        };
        command.push_str(&format!(" --thigh-reference {r}"));
    }
    command
}

/// `analyse --tolerance-mm`: the bounds, samples and seed of a tolerance study.
struct Tolerance {
    mm: f64,
    deg: f64,
    samples: usize,
    seed: u64,
}

fn analyse(
    file: &Path,
    json: bool,
    samples: usize,
    out: &Path,
    patient: &PatientArgs,
    tolerance: Option<Tolerance>,
) -> Result<(), Error> {
    let overrides = patient.overrides();
    if let Some(t) = &tolerance {
        for (flag, v) in [("--tolerance-mm", t.mm), ("--tolerance-deg", t.deg)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ProblemError::new(
                    "command line",
                    None,
                    Some(flag),
                    format!("a tolerance is a number >= 0, got {v}"),
                )
                .into());
            }
        }
    }
    let text = read_text(file)?;
    let design = exosynth::problem::parse_design(file, &text)?;
    let name = design.name.clone();
    let analysis = exosynth::analysis::analyse(design, samples, &overrides)?;
    let mut line = analyse_line(file, samples, &overrides);
    let study = match &tolerance {
        None => None,
        Some(t) => {
            line.push_str(&format!(
                " --tolerance-mm {} --tolerance-deg {} --tolerance-samples {} --tolerance-seed {}",
                t.mm, t.deg, t.samples, t.seed
            ));
            let (Some(p), Some(at)) = (
                &analysis.patient,
                analysis.design.mechanism.topology.aligned(),
            ) else {
                return Err(ProblemError::new(
                    file,
                    None,
                    Some("patient"),
                    "a tolerance study fits each built sample to a patient: the design has none (give --height-mm)",
                )
                .into());
            };
            exosynth::fit::tolerance_study(
                &analysis.design.mechanism,
                &p.target,
                at,
                &exosynth::fit::Constraints::default(),
                t.mm,
                t.deg,
                t.samples,
                t.seed,
            )
        }
    };
    let provenance = Provenance::new(line, text.as_bytes());
    let dir = out.join(&name);
    let mut files = report::analysis_files(&analysis, &provenance)?;
    if let Some(st) = &study {
        files.extend(report::tolerance_files(st, &provenance)?);
    }
    write_files(&dir, &files)?;
    if json {
        say!("{}", report::analysis_json(&analysis));
    } else {
        say_raw!("{}", report::analysis_table(&analysis));
        if let Some(st) = &study {
            say_raw!("{}", report::tolerance_table(st));
        }
        say!("results: {}", dir.display());
    }
    Ok(())
}

/// What the command line changes in a problem: its seed, its budget, its seed designs and its
/// patient.
struct RunFlags {
    seed: Option<u64>,
    evaluations: Option<u64>,
    no_seeds: bool,
    patient: PatientOverrides,
}

fn optimise_command(
    file: &Path,
    json: bool,
    run: &RunFlags,
    out: &Path,
    quiet: bool,
) -> Result<(), Error> {
    let text = read_text(file)?;
    search_command(file, &text, json, run, out, quiet)
}

/// The command that reproduces an `optimise` run, for its result files.
fn optimise_line(file: &Path, run: &RunFlags) -> String {
    let mut command = report::optimise_command(file, run.seed, run.evaluations, run.no_seeds);
    command.push_str(&patient_flags(&run.patient));
    command
}

/// A mechanism problem with the command line's seed and budget applied.
fn mechanism_problem(
    file: &Path,
    text: &str,
    seed: Option<u64>,
    evaluations: Option<u64>,
) -> Result<exosynth::problem::Problem, Error> {
    let mut problem = exosynth::problem::parse_problem(file, text)?;
    if let Some(s) = seed {
        problem.budget.seed = s;
    }
    if let Some(e) = evaluations {
        problem.budget.evaluations = e;
    }
    Ok(problem)
}

/// `pareto`: path RMS against the motor's peak torque, by a series of torque limits.
fn pareto_command(
    file: &Path,
    levels: Option<&[f64]>,
    seeds: Option<&[u64]>,
    run: &RunFlags,
    out: &Path,
    quiet: bool,
) -> Result<(), Error> {
    let (seed, evaluations) = (run.seed, run.evaluations);
    let text = read_text(file)?;
    let problem = mechanism_problem(file, &text, seed, evaluations)?;
    let exosynth::problem::Goal::Leg { patient, .. } = &problem.goal else {
        return Err(exosynth::problem::ProblemError::new(
            file,
            None,
            Some("target"),
            "pareto trades a leg's path against its motor: the problem needs a [patient], not a point [target]",
        )
        .into());
    };
    let target = patient.target()?;
    let runs = 1 + levels.map_or(exosynth::optimise::DEFAULT_LEVELS.len(), <[f64]>::len);
    let mut command = optimise_line(file, run).replacen("optimise", "pareto", 1);
    if let Some(list) = seeds {
        let list: Vec<String> = list.iter().map(u64::to_string).collect();
        command.push_str(&format!(" --seeds {}", list.join(",")));
    }
    if let Some(l) = levels {
        let l: Vec<String> = l.iter().map(|v| v.to_string()).collect();
        command.push_str(&format!(" --levels {}", l.join(",")));
    }
    let provenance = Provenance::new(command, text.as_bytes());
    let bar = shown(quiet).then(|| {
        progress_bar(
            runs as u64,
            "{spinner} pareto [{bar:40}] {pos}/{len} points, ETA {eta} {msg}",
        )
    });
    let started = Instant::now();
    let seeds = seeds.unwrap_or(&[]);
    let points =
        exosynth::optimise::pareto(&problem, &target, levels, seeds, &Default::default(), |p| {
            if let Some(b) = &bar {
                b.inc(1);
                b.set_message(match p.limit_nm {
                    Some(l) => format!("under {l:.3} N m: path RMS {:.2} mm", p.path_rms_mm),
                    None => format!(
                        "no limit: {:.3} N m, path RMS {:.2} mm",
                        p.peak_torque_nm, p.path_rms_mm
                    ),
                });
            }
        })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let wall = started.elapsed().as_secs_f64();
    let files = report::pareto_files(
        &problem,
        &points,
        &provenance,
        rayon::current_num_threads(),
        wall,
    )?;
    let dir = out.join(format!("{}-pareto", problem.name));
    write_files(&dir, &files)?;
    if !quiet {
        say_raw!("{}", report::pareto_table(&problem.name, &points));
        say!("results: {}", dir.display());
    }
    Ok(())
}

/// `optimise`: the one search, for a problem of any topology.
fn search_command(
    file: &Path,
    text: &str,
    json: bool,
    run: &RunFlags,
    out: &Path,
    quiet: bool,
) -> Result<(), Error> {
    let mut problem = mechanism_problem(file, text, run.seed, run.evaluations)?;
    if run.no_seeds {
        problem.seed_designs = None;
    }
    if let exosynth::problem::Goal::Leg {
        patient,
        femur_range_mm,
        tibia_range_mm,
        ..
    } = &mut problem.goal
        && !run.patient.is_empty()
        && let Some(spec) = run.patient.apply(Some(patient))?
    {
        let names = problem.topology.roles.map(|r| {
            (
                format!("modules.{}", problem.topology.dimensions[r.femur].0),
                format!("modules.{}", problem.topology.dimensions[r.tibia].0),
            )
        });
        let (f, t) = names.unwrap_or_default();
        exosynth::problem::modules_hold(&spec, (&f, *femur_range_mm), (&t, *tibia_range_mm))?;
        *patient = spec;
    }
    let target = match &problem.goal {
        exosynth::problem::Goal::Leg { patient, .. } => Some(patient.target()?),
        exosynth::problem::Goal::Points { .. } => None,
    };
    let provenance = Provenance::new(optimise_line(file, run), text.as_bytes());
    let started = Instant::now();
    let outcome = counted(
        problem.budget.evaluations,
        "global search",
        shown(quiet),
        |run| exosynth::optimise::optimise(&problem, target.as_ref(), run),
    )?;
    let wall = started.elapsed().as_secs_f64();
    let files = report::optimise_files(&problem, &outcome, target.as_ref(), &provenance, wall)?;
    let dir = out.join(&problem.name);
    write_files(&dir, &files)?;
    if quiet {
        return Ok(());
    }
    if json {
        say!("{}", report::ranked_json(&outcome));
    } else {
        say_raw!("{}", tables::ranked_table(&problem, &outcome, wall, &dir));
    }
    Ok(())
}

/// `sweep --slurm`: writes the job array's scripts and, with `submit`, submits them.
fn slurm_command(
    file: &Path,
    out: &Path,
    options: &exosynth::sweep::SlurmOptions,
    submit: bool,
    quiet: bool,
) -> Result<Done, Error> {
    let text = read_text(file)?;
    let sweep = parse_sweep(file, &text)?;
    let exe = std::env::current_exe().map_err(|source| Error::Read {
        path: std::path::PathBuf::from("the running exosynth binary"),
        source,
    })?;
    let s = exosynth::sweep::slurm_scripts(&sweep, file, out, &exe, options)?;
    if !quiet {
        say!(
            "wrote {} ({} jobs in {} array tasks): array.sbatch, merge.sbatch, submit.sh",
            s.dir.display(),
            sweep.jobs().len(),
            s.shards
        );
    }
    if !submit {
        if !quiet {
            say!("submit with: {}", s.submit.display());
        }
        return Ok(Done::All);
    }
    let o = std::process::Command::new("bash")
        .arg(&s.submit)
        .output()
        .map_err(|source| Error::Read {
            path: s.submit.clone(),
            source,
        })?;
    if !o.status.success() {
        return Err(Error::Solver(format!(
            "{} failed: {}",
            s.submit.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    say_raw!("{}", String::from_utf8_lossy(&o.stdout));
    Ok(Done::All)
}

/// `sweep status DIR`: each run's state, then what is missing (exit 4 while a job is).
fn sweep_status_command(dir: &Path) -> Result<Done, Error> {
    let s = exosynth::sweep::sweep_status(dir)?;
    for r in &s.runs {
        let shard = r
            .shard
            .map_or(String::new(), |(i, n)| format!("shard {i}/{n}: "));
        let state = if r.finished {
            "finished"
        } else {
            "not finished (running, or stopped)"
        };
        say!(
            "{shard}{} jobs done, {} failed, {state}: {}",
            r.done,
            r.failed,
            r.dir.display()
        );
    }
    let failed = s.committed.iter().filter(|r| !r.done()).count();
    say!(
        "{}: {} of {} jobs committed ({} failed), {} missing",
        s.name,
        s.committed.len(),
        s.jobs,
        failed,
        s.missing.len()
    );
    if s.missing.is_empty() {
        return Ok(Done::All);
    }
    Err(Error::Incomplete {
        path: dir.to_path_buf(),
        what: s.what_is_missing(),
    })
}

fn sweep_command(
    file: &Path,
    resume: bool,
    force: bool,
    quiet: bool,
    out: &Path,
    shard: Option<(usize, usize)>,
) -> Result<Done, Error> {
    let text = read_text(file)?;
    let sweep = parse_sweep(file, &text)?;
    let jobs = sweep.jobs();
    let bar = shown(quiet).then(|| {
        let b = progress_bar(
            jobs.len() as u64,
            "{spinner} sweep [{bar:30}] {pos}/{len} jobs, ETA {eta}  {msg}",
        );
        b.enable_steady_tick(std::time::Duration::from_millis(200));
        b
    });
    if let (Some(b), Some(first)) = (&bar, jobs.first()) {
        b.set_message(format!("running {}", sweep.job_dir(first).display()));
    }
    // Ctrl-C: finish the running job, commit it, write the summary, and stop.
    static STOP: AtomicBool = AtomicBool::new(false);
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    let options = SweepOptions {
        resume,
        force,
        shard,
        ..SweepOptions::new(out, &STOP)
    };
    let report = run_sweep(&sweep, file, options, |done, total, r, skipped| {
        let what = tables::job_outcome(r, skipped);
        match &bar {
            Some(b) => {
                b.set_position(done as u64);
                if let Some(next) = jobs.get(done) {
                    b.set_message(format!("running {}", sweep.job_dir(next).display()));
                }
                b.println(format!("{}: {what}", r.dir));
            }
            None if !quiet => say!("job {done}/{total} {}: {what}", r.dir),
            None => {}
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if !quiet {
        say_raw!(
            "{}",
            tables::sweep_table(&sweep.name, &report.records, report.skipped, &report.root)
        );
    }
    if STOP.load(Ordering::Relaxed) {
        eprintln!(
            "stopped by Ctrl-C after {} of {} jobs; run again with --resume to finish",
            report.records.len(),
            jobs.len()
        );
        std::process::exit(130);
    }
    Ok(if report.failed() == 0 {
        Done::All
    } else {
        Done::FailedJobs
    })
}

fn topology_command(file: &Path, out: &Path) -> Result<(), Error> {
    let text = read_text(file)?;
    let topology = exosynth::problem::parse_topology(file, &text)?;
    let Some(example) = &topology.example else {
        say_raw!("{}", tables::topology_table(&topology));
        return Ok(());
    };
    let names: Vec<&str> = topology.joints.iter().map(String::as_str).collect();
    let steps = topology.steps(&example.values, &example.modes);
    let linkage = exosynth::linkage::Linkage::from_steps(&names, &steps).map_err(|e| {
        exosynth::problem::ProblemError::new(
            file,
            None,
            Some("example"),
            format!("is not a valid linkage: {e}"),
        )
    })?;
    let provenance = Provenance::new(
        format!("exosynth topology {}", file_name(file)),
        text.as_bytes(),
    );
    let files = report::topology_files(&topology, example, &linkage, &provenance)?;
    let dir = out.join(format!("{}-topology", topology.name));
    write_files(&dir, &files)?;
    say_raw!("{}", tables::topology_table(&topology));
    say!("results: {}", dir.display());
    Ok(())
}
