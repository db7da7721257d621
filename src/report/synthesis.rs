//! The report of `exosynth optimise`: the ranked designs (CSV), each as a design file that
//! `analyse` accepts, the manifest, and plots of the best design and of convergence.

use super::plots;
use super::records::{
    InputFile, RefinementRecord, SearchSettings, StageRecord, SynthesisManifest, Tool, to_json,
};
use super::{Provenance, ResultFile};
use crate::Error;
use crate::fit::{Metrics, Rank, evaluate};
use crate::gait::Target;
use crate::linkage::leg::LegDesign;
use crate::optimise::{Outcome, RankedDesign};
use crate::problem::SynthesisProblem;
use std::fmt::Write as _;

/// The metric columns of designs.csv, in order: the `--json` names of [`Metrics`].
pub const METRIC_COLUMNS: [&str; 19] = Metrics::NAMES;

fn metric_values(m: &Metrics) -> [f64; 19] {
    m.named().map(|(_, v)| v)
}

/// The design's parameters under their problem-file names.
pub(super) fn parameter_columns(d: &LegDesign) -> [(&'static str, f64); 13] {
    d.named_parameters()
}

/// designs.csv: one row per kept design, best first. Numbers are written in full (shortest
/// round-trip form) so a design file re-read gives the same design bit for bit.
///
/// ```
/// # use exosynth::{fit::evaluate, gait::*, linkage::leg::LegDesign, optimise::*};
/// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let metrics = evaluate(&LegDesign::paper(), &target).unwrap().metrics;
/// let design = RankedDesign { design: LegDesign::paper(), metrics, violation: 0.0 };
/// let o = Outcome { designs: vec![design], stages: vec![], evaluations: 0, refinements: vec![] };
/// let csv = exosynth::report::designs_csv(&o, &exosynth::report::Provenance::new("cmd", b""));
/// assert!(csv.lines().nth(1).unwrap().starts_with("rank,DE,AB,AF"));
/// let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
/// assert_eq!((row[0], row[2], row[row.len() - 1]), ("1", "100", "true")); // rank, AB, feasible
/// ```
pub fn designs_csv(outcome: &Outcome, provenance: &Provenance) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let mut header: Vec<&str> = vec!["rank"];
    header.extend(
        parameter_columns(&LegDesign::paper())
            .iter()
            .map(|(n, _)| *n),
    );
    header.extend(["mode_B", "mode_G"]);
    header.extend(METRIC_COLUMNS);
    header.extend(["violation", "feasible"]);
    let _ = writeln!(s, "{}", header.join(","));
    for (i, d) in outcome.designs.iter().enumerate() {
        let mut row = vec![(i + 1).to_string()];
        row.extend(
            parameter_columns(&d.design)
                .iter()
                .map(|(_, v)| format!("{v}")),
        );
        row.push(d.design.mode_b.as_int().to_string());
        row.push(d.design.mode_g.as_int().to_string());
        row.extend(metric_values(&d.metrics).iter().map(|v| format!("{v}")));
        row.push(format!("{}", d.violation));
        row.push(d.feasible().to_string());
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

/// One design as a file `exosynth analyse` accepts, with the problem's patient.
pub(crate) fn design_toml(
    problem: &SynthesisProblem,
    d: &RankedDesign,
    name: &str,
    height_mm: Option<f64>,
    gait_file: Option<&str>,
    provenance: &Provenance,
) -> String {
    let g = &d.design;
    let mut s = String::new();
    let _ = writeln!(s, "# {name}: {}", provenance.line());
    let what = format!("path_rms_mm {:.3}", d.metrics.path_rms_mm);
    let _ = writeln!(s, "{}", shortfall_comment(&what, d.violation));
    let _ = writeln!(s, "name = \"{name}\"");
    let _ = writeln!(
        s,
        "topology = \"{}\"   # built in: the paper's leg (problems/topologies/paper-second.toml)",
        crate::problem::BUILT_IN_LEG
    );
    let _ = writeln!(s, "forward = \"{}\"", g.forward.as_str());
    let _ = writeln!(s, "omega_rad_s = {}", g.omega_rad_s);
    for (key, v) in [
        ("DE", g.de),
        ("AB", g.ab),
        ("AF", g.af),
        ("BE", g.be),
        ("CE", g.ce),
        ("FG", g.fg),
        ("CG", g.cg),
        ("FM", g.fm),
    ] {
        let _ = writeln!(s, "{key} = {}", toml_float(v));
    }
    let _ = writeln!(s, "D = [{}, {}]", toml_float(g.d.x), toml_float(g.d.y));
    let _ = writeln!(s, "offset_B_deg = {}", toml_float(g.offset_b_deg));
    let _ = writeln!(s, "offset_C_deg = {}", toml_float(g.offset_c_deg));
    let _ = writeln!(s, "offset_G_deg = {}", toml_float(g.offset_g_deg));
    let _ = writeln!(s, "mode_B = {}", g.mode_b.as_int());
    let _ = writeln!(s, "mode_G = {}", g.mode_g.as_int());
    let _ = writeln!(s, "\n[patient]");
    if let Some(h) = height_mm {
        let _ = writeln!(s, "height_mm = {}", toml_float(h));
    }
    let _ = writeln!(s, "thigh_mm = {}", toml_float(g.af));
    let _ = writeln!(s, "shank_mm = {}", toml_float(g.fm));
    if let Some(f) = gait_file {
        let _ = writeln!(s, "gait = \"{f}\"");
    }
    let r = problem.patient.reference.as_str();
    let _ = writeln!(s, "thigh_reference = \"{r}\"");
    s
}

/// A design file's second line: its objective, and whether it meets the constraints (unit
/// test below).
pub(crate) fn shortfall_comment(what: &str, violation: f64) -> String {
    format!(
        "# {what}, {} (constraint shortfall {violation:.6})",
        if violation <= 0.0 {
            "meets every constraint"
        } else {
            "MISSES the constraints"
        }
    )
}

/// A float as TOML: always with a decimal point or exponent, shortest round-trip digits.
pub(crate) fn toml_float(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// manifest.json of an `optimise` run: how it was made. The only file with times in it.
pub fn manifest_json(
    problem: &SynthesisProblem,
    problem_file: &str,
    provenance: &Provenance,
    outcome: &Outcome,
    wall_s: f64,
    threads: usize,
) -> String {
    to_json(&SynthesisManifest {
        tool: Tool::this(),
        command: provenance.command.clone(),
        problem_file: problem_file.into(),
        problem_sha256: provenance.problem_sha256.clone(),
        seed: problem.budget.seed,
        seed_designs: InputFile::seeds(&problem.seed_designs),
        reproducible: problem.budget.reproducible(),
        settings: SearchSettings {
            budget: problem.budget,
            constraints: problem.constraints,
            global_stage: "differential evolution (current-to-pbest/1/bin, argmin Solver) in restarts of population 5 per dimension, each stopped on stagnation (0.01 over 30 generations) or at 1/16 of the budget; waves of 2 restarts of every start, then of the best 6, 4 and 3 starts until the budget is spent; seed designs in restarts of their own; the best 4 designs by the full metrics and the best 8 by the stage's key are refined".into(),
            starts: outcome.stages.len(),
            local_refinement: "SQP with Gauss-Newton Hessian, QPs by clarabel, elastic linearised constraints at their active crank angles, box trust region; forward-mode AD (num-dual)".into(),
        },
        evaluations: outcome.evaluations,
        wall_time_s: wall_s,
        threads,
        refinements: outcome
            .refinements
            .iter()
            .map(|(start, r)| RefinementRecord {
                start: start.label(),
                iterations: r.iterations,
                steps_kept: r.accepted,
                kkt_residual: r.kkt_residual,
                stopped: r.stopped.clone(),
                before: r.key_before,
                after: r.key_after,
            })
            .collect(),
        stages: outcome
            .stages
            .iter()
            .map(|s| StageRecord {
                start: s.start.label(),
                seed: s.start.seed,
                evaluations: s.evaluations,
                stopped: s.stopped.clone(),
                best: s.best,
            })
            .collect(),
    })
}

/// The ranked summary for `--json`.
///
/// ```
/// # use exosynth::{fit::evaluate, gait::*, linkage::leg::LegDesign, optimise::*};
/// # let table = GaitTable::from_path("problems/gait/normative.csv").unwrap();
/// # let target = Target::new(Patient::from_height("p", 1750.0).unwrap(), &table, ThighReference::Pelvis).unwrap();
/// let metrics = evaluate(&LegDesign::paper(), &target).unwrap().metrics;
/// let design = RankedDesign { design: LegDesign::paper(), metrics, violation: 0.0 };
/// let o = Outcome { designs: vec![design], stages: vec![], evaluations: 0, refinements: vec![] };
/// let v: serde_json::Value = serde_json::from_str(&exosynth::report::ranked_json(&o)).unwrap();
/// assert_eq!(v["designs"][0]["AB"], 100.0);
/// assert_eq!(v["designs"][0]["path_rms_mm"], metrics.path_rms_mm);
/// ```
pub fn ranked_json(outcome: &Outcome) -> String {
    let designs: Vec<serde_json::Value> = outcome
        .designs
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let mut obj = serde_json::Map::new();
            obj.insert("rank".into(), (i + 1).into());
            for (k, v) in parameter_columns(&d.design) {
                obj.insert(k.into(), v.into());
            }
            obj.insert("mode_B".into(), d.design.mode_b.as_int().into());
            obj.insert("mode_G".into(), d.design.mode_g.as_int().into());
            if let Ok(serde_json::Value::Object(m)) = serde_json::to_value(d.metrics) {
                obj.extend(m);
            }
            obj.insert("violation".into(), d.violation.into());
            obj.insert("feasible".into(), d.feasible().into());
            serde_json::Value::Object(obj)
        })
        .collect();
    serde_json::to_string_pretty(
        &serde_json::json!({ "evaluations": outcome.evaluations, "designs": designs }),
    )
    .unwrap_or_default()
}

/// Every result file of a run except the manifest: designs.csv, design-<rank>.toml, the gait
/// table they refer to (when it is not the built-in one), and SVG plots of the best design and
/// of convergence.
pub fn synthesis_files(
    problem: &SynthesisProblem,
    target: &Target,
    outcome: &Outcome,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let mut files = vec![ResultFile::new(
        "designs.csv",
        designs_csv(outcome, provenance),
    )];
    let gait_file = super::copy_gait(&problem.patient.gait, &mut files)?;
    for (i, d) in outcome.designs.iter().enumerate() {
        files.push(ResultFile::new(
            format!("design-{}.toml", i + 1),
            design_toml(
                problem,
                d,
                &format!("{}-design-{}", problem.name, i + 1),
                problem.patient.height_mm,
                gait_file,
                provenance,
            ),
        ));
    }
    if let Some(best) = outcome.designs.first() {
        let fit = evaluate(&best.design, target)
            .map_err(|e| Error::Solver(format!("re-evaluating the best design: {e}")))?;
        files.extend(super::fit_plots::fit_plots(
            &format!("{} design 1", problem.name),
            "design 1",
            ["best-path.svg", "best-angles.svg"],
            target,
            &fit,
            provenance,
        )?);
        let linkage = best
            .design
            .linkage()
            .map_err(|e| Error::Solver(format!("assembling the best design: {e}")))?;
        let cycle = linkage.simulate(&crate::linkage::CrankGrid::uniform(
            crate::fit::TURN_SAMPLES,
        ));
        let svg = plots::linkage_poses(
            &format!(
                "{} design 1 at 8 poses (walking towards {})",
                problem.name,
                best.design.forward.as_str()
            ),
            &cycle,
            &linkage
                .links()
                .iter()
                .map(Vec::as_slice)
                .collect::<Vec<_>>(),
            &crate::linkage::leg::joints::NAMES,
            crate::linkage::leg::joints::M,
            8,
            provenance,
        )
        .map_err(|reason| Error::Plot {
            name: "best-linkage.svg".into(),
            reason,
        })?;
        files.push(ResultFile::new("best-linkage.svg", svg));
    }
    // Convergence: each start's best feasible path RMS against evaluations.
    let lines: Vec<(String, Vec<(f64, f64)>)> = outcome
        .stages
        .iter()
        .map(|s| {
            (
                s.start.label(),
                s.history
                    .iter()
                    .filter(|h| Rank::from_key(h.1).feasible())
                    .map(|h| (h.0 as f64, h.1))
                    .collect::<Vec<_>>(),
            )
        })
        .filter(|(_, l)| !l.is_empty())
        .collect();
    let refs: Vec<(&str, Vec<(f64, f64)>)> =
        lines.iter().map(|(l, v)| (l.as_str(), v.clone())).collect();
    let svg = plots::line_chart(
        &format!(
            "{}: global stage, best feasible path RMS of each start",
            problem.name
        ),
        "objective evaluations of that start",
        "best path RMS (mm)",
        &refs,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "convergence.svg".into(),
        reason,
    })?;
    files.push(ResultFile::new("convergence.svg", svg));
    // The refinement stage: each refined design's ranking key per SQP iteration.
    let refined: Vec<(String, Vec<(f64, f64)>)> = outcome
        .refinements
        .iter()
        .map(|(start, r)| {
            let before = r.key_before.feasible_objective();
            let pts: Vec<(f64, f64)> = std::iter::once(r.key_before)
                .chain(r.history.iter().copied())
                .enumerate()
                .filter_map(|(i, k)| Some((i as f64, k.feasible_objective()? - before?)))
                .collect();
            (
                format!("{} (KKT {:.1e})", start.label(), r.kkt_residual),
                pts,
            )
        })
        .filter(|(_, p)| !p.is_empty())
        .collect();
    if !refined.is_empty() {
        let refs: Vec<(&str, Vec<(f64, f64)>)> = refined
            .iter()
            .map(|(l, v)| (l.as_str(), v.clone()))
            .collect();
        let svg = plots::line_chart(
            &format!(
                "{}: local refinement of the designs the global stage found feasible",
                problem.name
            ),
            "SQP iteration (0: the global stage's design)",
            "change of path RMS from the global stage's design (mm)",
            &refs,
            provenance,
        )
        .map_err(|reason| Error::Plot {
            name: "convergence-refinement.svg".into(),
            reason,
        })?;
        files.push(ResultFile::new("convergence-refinement.svg", svg));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_shortfall_comment_says_whether_the_design_meets_the_constraints() {
        assert_eq!(
            super::shortfall_comment("x 1", 0.0),
            "# x 1, meets every constraint (constraint shortfall 0.000000)"
        );
        assert!(
            super::shortfall_comment("x 1", 0.25)
                .contains("MISSES the constraints (constraint shortfall 0.250000)")
        );
    }
}
