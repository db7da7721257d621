//! `exosynth compare`: every listed topology's problem for every height and seed, under one
//! search and one set of rules.

use super::progress::{progress_bar, shown};
use super::{file_name, stdout_closed};
use exosynth::Error;
use exosynth::problem::read_text;
use exosynth::report::{self, Provenance};
use exosynth::store::write_files;
use std::path::Path;

/// `compare`: every topology's problem for every height and seed, one table and one plot.
pub(super) fn compare_command(
    file: &Path,
    no_seeds: bool,
    out: &Path,
    quiet: bool,
) -> Result<(), Error> {
    let text = read_text(file)?;
    let mut c = exosynth::problem::parse_compare(file, &text)?;
    if no_seeds {
        for p in &mut c.problems {
            p.seed_designs = None;
        }
    }
    let total = (c.problems.len() * c.heights_mm.len() * c.seeds.len()) as u64;
    let bar = shown(quiet).then(|| {
        progress_bar(
            total,
            "{spinner} compare [{bar:40}] {pos}/{len} runs, ETA {eta} {msg}",
        )
    });
    let flag = if no_seeds { " --no-seeds" } else { "" };
    let provenance = Provenance::new(
        format!("exosynth compare {}{flag}", file_name(file)),
        text.as_bytes(),
    );
    let runs = exosynth::optimise::compare(&c, &Default::default(), |r| {
        if let Some(b) = &bar {
            b.inc(1);
            b.set_message(format!("{} {} mm seed {}", r.topology, r.height_mm, r.seed));
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let files = report::compare_files(&c, &runs, &provenance, rayon::current_num_threads())?;
    let dir = out.join(&c.name);
    write_files(&dir, &files)?;
    if !quiet {
        say_raw!("{}", report::compare_table(&c, &runs));
        say!("results: {}", dir.display());
    }
    Ok(())
}
