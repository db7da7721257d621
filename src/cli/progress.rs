//! Progress on the terminal: a bar on stderr that follows a counter the library bumps, drawn
//! from a thread of its own so that the search never waits for the terminal.

use exosynth::optimise::RunContext;
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// A progress bar on stderr with an indicatif template (the default style if it is malformed).
pub(super) fn progress_bar(total: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// Whether progress goes to the terminal: not when quiet, nor when stderr is a file.
pub(super) fn shown(quiet: bool) -> bool {
    use std::io::IsTerminal;
    !quiet && std::io::stderr().is_terminal()
}

/// Runs `work` with `bar` (if any) following the evaluations `work` counts since the last
/// `base` it stored (a frame search restarts the bar at every try), up to the bar's length;
/// Ctrl-C sets the run's stop flag.
pub(super) fn follow<T>(
    bar: Option<&ProgressBar>,
    work: impl FnOnce(&RunContext, &AtomicU64) -> T,
) -> T {
    let (run, base, done) = (
        RunContext::default(),
        AtomicU64::new(0),
        AtomicBool::new(false),
    );
    let counter = &run.progress;
    // Ctrl-C asks the search to stop: it refines and writes what it found, and its manifest
    // says `termination: requested` (not reproducible). A second handler cannot be set in
    // one process, which no command needs.
    let flag = run.stop_flag();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    std::thread::scope(|scope| {
        if let Some(b) = bar {
            scope.spawn(|| {
                let total = b.length().unwrap_or(u64::MAX);
                while !done.load(Ordering::Relaxed) {
                    let spent = counter.load(Ordering::Relaxed) - base.load(Ordering::Relaxed);
                    b.set_position(spent.min(total));
                    std::thread::sleep(Duration::from_millis(100));
                }
                b.finish_and_clear();
            });
        }
        let result = work(&run, &base);
        done.store(true, Ordering::Relaxed);
        result
    })
}

/// Runs `work` with a bar labelled `label` (when `show`) over `total` evaluations.
pub(super) fn counted<T>(
    total: u64,
    label: &str,
    show: bool,
    work: impl FnOnce(&RunContext) -> T,
) -> T {
    let bar = show.then(|| {
        progress_bar(
            total,
            &format!(
                "{{spinner}} {label} [{{bar:40}}] {{human_pos}}/{{human_len}} evaluations, {{per_sec}}, ETA {{eta}}"
            ),
        )
    });
    follow(bar.as_ref(), |run, _| work(run))
}
