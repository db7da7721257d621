//! The optimiser's quality against the bar: plain random search, the global stage
//! alone, and global stage + local refinement on the same evaluation budget, and a larger
//! budget. Not a timing benchmark (wall times are printed for information): it prints a
//! Markdown table and writes convergence plots to target/quality/.
//!
//! Run: `cargo bench --bench quality`.

use exosynth::fit::Rank;
use exosynth::optimise::{Stages, optimise_with, random_search};
use exosynth::problem::parse_problem;
use exosynth::report::{Provenance, plots::line_chart};
use std::time::Instant;

fn key_text(k: Rank) -> String {
    match k.feasible_objective() {
        Some(rms) => format!("{rms:.2} mm"),
        None => format!("infeasible (misses by {:.3})", k.violation),
    }
}

fn main() {
    let out = std::path::Path::new("target/quality");
    let _ = std::fs::create_dir_all(out);
    println!("| problem | method | evaluations | best path RMS | wall s |");
    println!("| --- | --- | --- | --- | --- |");
    for file in [
        "problems/leg-synthesis.toml",
        "problems/leg-synthesis-offsets.toml",
    ] {
        let text = std::fs::read_to_string(file).expect("shipped problem");
        let problem = parse_problem(file, &text).expect("valid problem");
        let target = problem
            .patient_spec()
            .expect("a leg problem")
            .target()
            .expect("valid patient");
        let budget = problem.budget.evaluations;
        let t = Instant::now();
        let random =
            random_search(&problem, Some(&target), budget, problem.budget.seed).expect("runs");
        let random_wall = t.elapsed().as_secs_f64();
        let random_best = random
            .last()
            .map_or(Rank::UNEVALUATED, |h| Rank::from_key(h.1));
        println!(
            "| {} | random search | {budget} | {} | {random_wall:.1} |",
            problem.name,
            key_text(random_best)
        );
        let mut curves: Vec<(String, Vec<(f64, f64)>)> = vec![(
            "plain random search".into(),
            random
                .iter()
                .filter(|h| Rank::from_key(h.1).feasible())
                .map(|h| (h.0 as f64, h.1))
                .collect(),
        )];
        for (label, refine) in [
            ("global stage alone", false),
            ("global stage + refinement", true),
        ] {
            let t = Instant::now();
            let o = optimise_with(
                &problem,
                Some(&target),
                &Default::default(),
                Stages { refine },
            )
            .expect("runs");
            let wall = t.elapsed().as_secs_f64();
            let best = o.designs.first().map_or(Rank::UNEVALUATED, |d| d.rank());
            println!(
                "| {} | {label} | {} | {} | {wall:.1} |",
                problem.name,
                o.evaluations,
                key_text(best)
            );
            if !refine {
                // The start that ends best, against its own evaluations (its restarts end to
                // end); every other start spends budget too, so the x axis understates the
                // total by the number of starts sharing the budget.
                if let Some(best) = o.stages.iter().min_by_key(|s| s.best) {
                    let curve: Vec<(f64, f64)> = best
                        .history
                        .iter()
                        .filter(|h| Rank::from_key(h.1).feasible())
                        .map(|h| (h.0 as f64, h.1))
                        .collect();
                    curves.push(("differential evolution restarts, best start".into(), curve));
                }
            }
        }
        let mut large = problem.clone();
        large.budget.evaluations = 5 * budget;
        let t = Instant::now();
        let o = optimise_with(
            &large,
            Some(&target),
            &Default::default(),
            Stages::default(),
        )
        .expect("runs");
        let best = o.designs.first().map_or(Rank::UNEVALUATED, |d| d.rank());
        println!(
            "| {} | global + refinement, 5x budget | {} | {} | {:.1} |",
            problem.name,
            o.evaluations,
            key_text(best),
            t.elapsed().as_secs_f64()
        );
        let refs: Vec<(&str, Vec<(f64, f64)>)> = curves
            .iter()
            .map(|(l, c)| (l.as_str(), c.clone()))
            .collect();
        if let Ok(svg) = line_chart(
            &format!(
                "{}: best feasible path RMS against evaluations (same budget)",
                problem.name
            ),
            "objective evaluations, all starts",
            "best feasible path RMS (mm)",
            &refs,
            &Provenance::new("cargo bench --bench quality", text.as_bytes()),
        ) {
            let _ = std::fs::write(out.join(format!("{}-convergence.svg", problem.name)), svg);
        }
    }
}
