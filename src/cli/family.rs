//! `exosynth family`: one frame for many patients, of any topology (with `--frames`, the
//! fewest frames).

use super::progress::{counted, follow, progress_bar, shown};
use super::{stdout_closed, tables};
use exosynth::Error;
use exosynth::optimise::{frames::fewest_frames, optimise_family};
use exosynth::problem::{Family, parse_family, read_text};
use exosynth::report::{self, Provenance, ResultFile};
use exosynth::store::write_files;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The command line that reproduces a family run, for its result files.
use exosynth::report::family_command as family_line;

/// `family FILE`: the search, its files and its table.
pub(super) fn family_command(
    file: &Path,
    evaluations: Option<u64>,
    out: &Path,
    quiet: bool,
    frames: bool,
) -> Result<(), Error> {
    let text = read_text(file)?;
    let mut family = parse_family(file, &text)?;
    if let Some(e) = evaluations {
        family.problem.budget.evaluations = e;
    }
    if frames {
        return frames_command(file, &text, &family, evaluations, out, quiet);
    }
    let started = Instant::now();
    let outcome = counted(
        family.problem.budget.evaluations,
        "family search",
        shown(quiet),
        |run| optimise_family(&family, run),
    )?;
    let provenance = Provenance::new(family_line(file, "", evaluations), text.as_bytes());
    let mut files = report::family_files(&family, &outcome, &provenance)?;
    files.push(ResultFile::new(
        "manifest.json",
        report::family_manifest(
            &family,
            &outcome,
            &provenance,
            started.elapsed().as_secs_f64(),
            rayon::current_num_threads(),
        ),
    ));
    let dir = out.join(&family.name);
    write_files(&dir, &files)?;
    if !quiet {
        say_raw!("{}", tables::family_table(&family, &outcome, &dir));
    }
    Ok(())
}

fn frames_command(
    file: &Path,
    text: &str,
    family: &Family,
    evaluations: Option<u64>,
    out: &Path,
    quiet: bool,
) -> Result<(), Error> {
    let started = Instant::now();
    let bar = shown(quiet).then(|| {
        let b = progress_bar(
            family.problem.budget.evaluations,
            "{spinner} {msg} [{bar:30}] {human_pos}/{human_len} evaluations, ETA {eta}",
        );
        b.set_message("try 1");
        b
    });
    let (frames, tries) = follow(bar.as_ref(), |run, base| {
        let mut count = 0;
        fewest_frames(family, run, |t| {
            count += 1;
            let line = tables::try_line(count, family, t);
            tell(bar.as_ref(), quiet, line, format!("try {}", count + 1));
            // the bar starts again at the next try
            base.store(run.evaluations(), Ordering::Relaxed);
        })
    })?;
    let provenance = Provenance::new(family_line(file, " --frames", evaluations), text.as_bytes());
    let mut files = report::frames_files(family, &frames, &tries, &provenance)?;
    files.push(ResultFile::new(
        "manifest.json",
        report::frames_manifest(
            family,
            frames.len(),
            tries.len(),
            &provenance,
            started.elapsed().as_secs_f64(),
            rayon::current_num_threads(),
        ),
    ));
    let dir = out.join(format!("{}-frames", family.name));
    write_files(&dir, &files)?;
    if !quiet {
        say_raw!(
            "{}",
            tables::frames_table(family, &frames, tries.len(), &dir)
        );
    }
    Ok(())
}

/// `family FILE --plan K`: the forward selection of adjustments, its frontier and each
/// point's family.
pub(super) fn plan_command(
    file: &Path,
    evaluations: Option<u64>,
    out: &Path,
    quiet: bool,
    k: usize,
) -> Result<(), Error> {
    let text = read_text(file)?;
    let mut family = parse_family(file, &text)?;
    if let Some(e) = evaluations {
        family.problem.budget.evaluations = e;
    }
    if family.plan_candidates.is_empty() {
        return Err(exosynth::problem::ProblemError::new(
            file,
            None,
            Some("plan"),
            "--plan chooses from the file's [plan] candidates: add [plan.candidates] or [plan] every = { travel_mm = ... }",
        )
        .into());
    }
    let started = Instant::now();
    // one family search per candidate left at each step, and the starting family
    let n = family.plan_candidates.len();
    // then each frontier point on two frames
    let searches: usize = 1 + (0..k.min(n)).map(|i| n - i).sum::<usize>() + 2 * (k.min(n) + 1);
    let bar = shown(quiet).then(|| {
        let b = progress_bar(
            family.problem.budget.evaluations,
            "{spinner} {msg} [{bar:30}] {human_pos}/{human_len} evaluations, ETA {eta}",
        );
        b.set_message(format!("search 1 of {searches}"));
        b
    });
    let plan = follow(bar.as_ref(), |run, base| {
        let mut count = 0;
        exosynth::optimise::plan(&family, k, run, |t| {
            count += 1;
            let line = format!("step {}: {}", t.step, report::plan_try_line(&family, t));
            tell(
                bar.as_ref(),
                quiet,
                line,
                format!("search {} of {searches}", count + 1),
            );
            base.store(run.evaluations(), Ordering::Relaxed);
        })
        .and_then(|plan| {
            let two = exosynth::optimise::two_frames(&family, &plan, run, |chosen, f| {
                count += 1;
                let line = format!(
                    "{chosen} adjustments, frame {}: worst {:.2} mm, {} of {} served",
                    f.label,
                    f.outcome.worst_mm(),
                    f.outcome.served(family.threshold_mm),
                    f.family.patients.len()
                );
                tell(
                    bar.as_ref(),
                    quiet,
                    line,
                    format!("search {} of {searches}", count + 1),
                );
                base.store(run.evaluations(), Ordering::Relaxed);
            })?;
            Ok((plan, two))
        })
    })?;
    let (plan, two) = plan;
    let provenance = Provenance::new(
        family_line(file, &format!(" --plan {k}"), evaluations),
        text.as_bytes(),
    );
    let mut files = report::plan_files(&family, &plan, &two, &provenance)?;
    files.push(ResultFile::new(
        "manifest.json",
        report::plan_manifest(
            &family,
            &plan,
            &provenance,
            started.elapsed().as_secs_f64(),
            rayon::current_num_threads(),
        ),
    ));
    let dir = out.join(format!("{}-plan", family.name));
    write_files(&dir, &files)?;
    if !quiet {
        say!("{}: adjustments chosen by forward selection", family.name);
        for (step, frames) in plan.frontier.iter().zip(&two) {
            say!("  {}", report::plan_try_line(&family, plan.kept(step)));
            if let Some(([short, tall], _)) = frames {
                say!(
                    "    on 2 frames ({} from {} mm): worst {:.2} mm, {} of {} served",
                    tall.label,
                    tall.family
                        .patients
                        .first()
                        .and_then(|p| p.height_mm)
                        .unwrap_or(0.0),
                    short.outcome.worst_mm().max(tall.outcome.worst_mm()),
                    short.outcome.served(family.threshold_mm)
                        + tall.outcome.served(family.threshold_mm),
                    family.patients.len()
                );
            }
        }
        say!("results: {}", dir.display());
    }
    Ok(())
}

/// One line of a long run's log: above the progress bar, with the bar's next message, or on
/// stderr when there is no bar (unless quiet).
fn tell(bar: Option<&indicatif::ProgressBar>, quiet: bool, line: String, next: String) {
    match bar {
        Some(b) => {
            b.println(line);
            b.set_message(next);
        }
        None if !quiet => eprintln!("{line}"),
        None => {}
    }
}
