//! The files of a mechanism search (`exosynth optimise` on a problem that names a topology):
//! designs.csv with the topology's own columns, design-<rank>.toml files that `analyse`
//! re-checks on their own (the topology and the gait are copied next to them, a point target
//! is written into each), manifest.json, and figures of the best design.

use super::plots::{self, PathSeries};
use super::records::{RefinementRecord, StartRecord};
use super::topology::mechanism_svg;
use super::{Provenance, ResultFile, copy_gait};
use crate::Error;
use crate::fit::{Metrics, Rank};
use crate::linkage::{CrankGrid, Mechanism};
use crate::optimise::{Outcome, RankedDesign, Score};
use crate::problem::{Goal, Problem, Timing};
use serde::Serialize;
use std::fmt::Write as _;

/// The name the topology file has in a result folder.
///
/// ```
/// assert!(std::path::Path::new("results/fourbar-arc-5").join(exosynth::report::TOPOLOGY_FILE).is_file());
/// ```
pub const TOPOLOGY_FILE: &str = "topology.toml";

/// designs.csv: rank, feasibility, the objective, every value under its topology's name
/// (angles in degrees), the modes, and for a leg every metric.
///
/// ```no_run
/// # use exosynth::{optimise::*, problem::*, report::*};
/// # let path = "problems/four-bar-leg-synthesis.toml";
/// # let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// # let t = match &p.goal { Goal::Leg { patient, .. } => patient.target().unwrap(), _ => unreachable!() };
/// let out = optimise(&p, Some(&t), &Default::default()).unwrap();
/// let csv = designs_csv(&p, &out, &Provenance::new("cmd", b""));
/// assert!(csv.lines().nth(1).unwrap().starts_with("rank,feasible,violation,DE,"));
/// ```
pub fn designs_csv(problem: &Problem, outcome: &Outcome, provenance: &Provenance) -> String {
    let t = &problem.topology;
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let leg = matches!(problem.goal, Goal::Leg { .. });
    // a leg's objective is its path RMS, among the metrics after the modes
    let mut header = vec!["rank", "feasible", "violation"];
    if !leg {
        header.extend(["sum_sq", "start_deg"]);
    }
    // a free timing's angles are searched: each point's is a column of its own
    let free = match &problem.goal {
        Goal::Points {
            timing: Timing::Free { .. },
            points,
            ..
        } => points.len(),
        _ => 0,
    };
    let angle_columns: Vec<String> = (1..=free).map(|i| format!("crank_deg_{i}")).collect();
    header.extend(angle_columns.iter().map(String::as_str));
    header.extend(t.dimension_names());
    header.extend(t.modes.iter().map(String::as_str));
    if leg {
        header.extend(Metrics::NAMES);
    }
    // the figures the force and walking limits bound, where the problem declares any
    let limited = !problem.limits.is_empty();
    if limited {
        header.extend(["shaft_peak_torque_nm", "hip_vertical_excursion_mm"]);
    }
    let _ = writeln!(s, "{}", header.join(","));
    for (i, d) in outcome.designs.iter().enumerate() {
        let mut row = vec![
            (i + 1).to_string(),
            d.feasible().to_string(),
            format!("{:?}", d.violation),
        ];
        if let Score::Points { crank_rad, .. } = &d.score {
            row.push(format!("{:?}", d.objective()));
            let first = crank_rad.first().copied().unwrap_or(0.0);
            row.push(format!("{:?}", first.to_degrees()));
            if free > 0 {
                row.extend(crank_rad.iter().map(|a| format!("{:?}", a.to_degrees())));
            }
        }
        row.extend(
            d.mechanism
                .named_values()
                .iter()
                .map(|(_, v)| format!("{v:?}")),
        );
        row.extend(d.mechanism.modes.iter().map(|m| m.as_int().to_string()));
        if let Score::Leg(m) = &d.score {
            row.extend(m.named().iter().map(|(_, v)| format!("{v:?}")));
        }
        if limited {
            let f = crate::optimise::design_forces(problem, d);
            let torque = f
                .as_ref()
                .map(|f| f.at_file_speed.shaft.peak_crank_torque_nm);
            let hip = f
                .as_ref()
                .and_then(|f| f.walking.as_ref())
                .map(|w| w.hip_vertical_excursion_mm);
            for v in [torque, hip] {
                row.push(v.map_or(String::new(), |v| format!("{v:?}")));
            }
        }
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

/// One design as a file `exosynth analyse` accepts: its topology (copied next to it as
/// topology.toml), values, modes, and its goal (the patient, or the points and their crank
/// angles).
pub(crate) fn design_toml(
    problem: &Problem,
    d: &RankedDesign,
    name: &str,
    gait_file: Option<&str>,
    provenance: &Provenance,
) -> String {
    let m = &d.mechanism;
    let mut s = String::new();
    let _ = writeln!(s, "# {name}: {}", provenance.line());
    let what = match &d.score {
        Score::Leg(x) => format!("path_rms_mm {:.3}", x.path_rms_mm),
        Score::Points { sum_sq, .. } => format!("sum of squares {sum_sq:.6e}"),
    };
    let _ = writeln!(s, "{}", shortfall_comment(&what, d.violation));
    let _ = writeln!(s, "name = \"{name}\"");
    let _ = writeln!(s, "topology = \"{TOPOLOGY_FILE}\"   # {}", m.topology.name);
    let _ = writeln!(s, "forward = \"{}\"", m.forward.as_str());
    let _ = writeln!(s, "omega_rad_s = {}", toml_float(m.omega_rad_s));
    let _ = writeln!(s, "\n[values]   # angles in degrees");
    for (k, v) in m.named_values() {
        let _ = writeln!(s, "\"{k}\" = {}", toml_float(v));
    }
    let _ = writeln!(s, "\n[modes]");
    for (k, v) in m.named_modes() {
        let _ = writeln!(s, "{k} = {v}");
    }
    match (&problem.goal, &d.score) {
        (Goal::Leg { patient, .. }, _) => {
            let _ = writeln!(s, "\n[patient]");
            if let Some(h) = patient.height_mm {
                let _ = writeln!(s, "height_mm = {}", toml_float(h));
            }
            if let Some(r) = &m.topology.roles {
                // the patient's own segments where given (a device's modules on positions
                // differ from them), else the modules, which a search set to them
                let thigh = patient.thigh_mm.unwrap_or(m.values[r.femur]);
                let shank = patient.shank_mm.unwrap_or(m.values[r.tibia]);
                let _ = writeln!(s, "thigh_mm = {}", toml_float(thigh));
                let _ = writeln!(s, "shank_mm = {}", toml_float(shank));
                if thigh != m.values[r.femur] || shank != m.values[r.tibia] {
                    let _ = writeln!(
                        s,
                        "modules = \"set\"   # {} and {} as [values] gives them, on the device's positions",
                        m.topology.dimensions[r.femur].0, m.topology.dimensions[r.tibia].0
                    );
                }
            }
            if let Some(f) = gait_file {
                let _ = writeln!(s, "gait = \"{f}\"");
            }
            let r = patient.reference.as_str();
            let _ = writeln!(s, "thigh_reference = \"{r}\"");
            if problem.dynamics.mass_kg != crate::dynamics::DynamicsSpec::default().mass_kg {
                let _ = writeln!(s, "mass_kg = {}", toml_float(problem.dynamics.mass_kg));
            }
        }
        (Goal::Points { points, .. }, Score::Points { crank_rad, .. }) => {
            let _ = writeln!(s, "\n[target]   # the points and the crank angle of each");
            let pts: Vec<String> = points
                .iter()
                .map(|p| format!("[{}, {}]", toml_float(p.x), toml_float(p.y)))
                .collect();
            let _ = writeln!(s, "points = [{}]", pts.join(", "));
            let angles: Vec<String> = crank_rad
                .iter()
                .map(|a| toml_float(a.to_degrees()))
                .collect();
            let _ = writeln!(s, "crank_deg = [{}]", angles.join(", "));
        }
        (Goal::Points { .. }, Score::Leg(_)) => {}
    }
    s.push_str(&schedule_toml(&m.schedule));
    s.push_str(&dynamics_toml(&problem.dynamics));
    s
}

/// A `[schedule]` section for a design file: the crank's harmonics, where it has any.
pub(crate) fn schedule_toml(schedule: &crate::gait::CrankSchedule) -> String {
    if schedule.terms() == 0 {
        return String::new();
    }
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| toml_float(*x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (lo, hi) = schedule.speed_ratio_range();
    format!(
        "\n[schedule]   # crank turn fraction u(p) = p + sum a_k cos(2 pi k p) + b_k sin(2 pi k p); speed ratio {lo:.3} to {hi:.3}\ncos = [{}]\nsin = [{}]\n",
        list(&schedule.cos),
        list(&schedule.sin)
    )
}

/// A `[dynamics]` section for a design file, where any number differs from its default
/// (`mass_kg` goes in `[patient]`).
fn dynamics_toml(d: &crate::dynamics::DynamicsSpec) -> String {
    let base = crate::dynamics::DynamicsSpec {
        mass_kg: d.mass_kg,
        ..Default::default()
    };
    if *d == base {
        return String::new();
    }
    let mut s = String::from("\n[dynamics]\n");
    for (k, v) in [
        ("link_kg_per_m", Some(d.link_kg_per_m)),
        ("gravity_m_s2", Some(d.gravity_m_s2)),
        ("stance_load_share", Some(d.stance_load_share)),
        ("reducer_ratio", d.reducer_ratio),
        ("reducer_efficiency", Some(d.reducer_efficiency)),
        ("cadence_strides_per_min", d.cadence_strides_per_min),
        ("contact_tol_mm", Some(d.contact_tol_mm)),
    ] {
        if let Some(v) = v {
            let _ = writeln!(s, "{k} = {}", toml_float(v));
        }
    }
    s
}

#[derive(Serialize)]
struct MechanismManifest<'a> {
    exosynth: &'a str,
    command: &'a str,
    problem_sha256: &'a str,
    topology: &'a str,
    topology_sha256: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    seed_designs: Option<super::records::InputFile>,
    seed: u64,
    evaluations_budget: u64,
    seconds_budget: Option<f64>,
    search: crate::problem::SearchSettings,
    termination: crate::optimise::Termination,
    reproducible: bool,
    evaluations: u64,
    wall_time_s: f64,
    threads: usize,
    starts: Vec<StartRecord>,
    refinements: Vec<RefinementRecord>,
}

/// manifest.json: how the run was made; the only file with a time in it.
fn manifest_json(
    problem: &Problem,
    outcome: &Outcome,
    provenance: &Provenance,
    wall_time_s: f64,
) -> String {
    let record = MechanismManifest {
        exosynth: env!("CARGO_PKG_VERSION"),
        command: &provenance.command,
        problem_sha256: &provenance.problem_sha256,
        topology: &problem.topology.name,
        topology_sha256: crate::store::sha256_hex(problem.topology_text.as_bytes()),
        seed_designs: super::records::InputFile::seeds(&problem.seed_designs),
        seed: problem.budget.seed,
        evaluations_budget: problem.budget.evaluations,
        seconds_budget: problem.budget.seconds,
        search: problem.settings,
        termination: outcome.termination,
        reproducible: problem.budget.reproducible() && outcome.termination.reproducible(),
        evaluations: outcome.evaluations,
        wall_time_s,
        threads: rayon::current_num_threads(),
        starts: outcome
            .stages
            .iter()
            .map(|s| StartRecord::of(s, &problem.topology.modes))
            .collect(),
        refinements: outcome
            .refinements
            .iter()
            .map(|r| RefinementRecord {
                start: r.start.label(&problem.topology.modes),
                iterations: r.iterations,
                steps_kept: r.accepted,
                kkt_residual: r.kkt_residual,
                stopped: r.stopped.clone(),
                before: r.key_before,
                after: r.key_after,
            })
            .collect(),
    };
    super::records::to_json(&record)
}

/// The best design drawn: the mechanism at 8 crank angles over its traced path, and the
/// path against the target (the ankle's, or the points).
fn best_plots(
    problem: &Problem,
    best: &RankedDesign,
    target: Option<&crate::gait::Target>,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let m: &Mechanism = &best.mechanism;
    let t = &m.topology;
    let linkage = m
        .linkage()
        .map_err(|e| Error::Solver(format!("the best design does not build: {e}")))?;
    let cycle = linkage.simulate(&CrankGrid::uniform(360));
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    let plot_err = |name: &str| {
        let name = name.to_string();
        move |reason| Error::Plot { name, reason }
    };
    let caption = format!(
        "{}: the best design at 8 crank angles, {} traced",
        t.name, names[t.trace]
    );
    let mechanism = mechanism_svg(&caption, &linkage, t, "best-mechanism.svg", provenance)?;
    let to_human = |p: nalgebra::Point2<f64>| m.forward.to_human(p);
    let traced: Vec<(f64, f64)> = (0..cycle.len())
        .map(|i| {
            let p = to_human(cycle.joint(i, t.trace));
            (p.x, p.y)
        })
        .collect();
    let (target_series, caption) = match (&problem.goal, target, &best.score) {
        (Goal::Leg { .. }, Some(target), Score::Leg(metrics)) => (
            PathSeries {
                label: "patient's ankle".into(),
                points: target.ankle.iter().map(|p| (p.x, p.y)).collect(),
                closed: true,
                dots: true,
            },
            format!(
                "{}: ankle path against the patient's (path RMS {:.1} mm)",
                t.name, metrics.path_rms_mm
            ),
        ),
        (Goal::Points { points, .. }, _, _) => (
            PathSeries {
                label: "target points".into(),
                points: points.iter().map(|p| (p.x, p.y)).collect(),
                closed: false,
                dots: true,
            },
            format!(
                "{}: coupler curve through the points (sum of squares {:.3e})",
                t.name,
                best.objective()
            ),
        ),
        _ => return Ok(vec![ResultFile::new("best-mechanism.svg", mechanism)]),
    };
    let path = plots::path_overlay(
        &caption,
        "x",
        "y",
        &[
            PathSeries {
                label: format!("{} of the best design", names[t.trace]),
                points: traced,
                closed: true,
                dots: false,
            },
            target_series,
        ],
        &[],
        provenance,
    )
    .map_err(plot_err("best-path.svg"))?;
    let mut files = vec![
        ResultFile::new("best-mechanism.svg", mechanism),
        ResultFile::new("best-path.svg", path),
    ];
    if let (Some(target), Some(at)) = (target, t.aligned()) {
        let target = &*target.scheduled(&m.schedule);
        let fit = crate::fit::evaluate_aligned(&linkage, at, m.forward, target);
        let mut plots = super::fit_plots::fit_plots(
            &format!("{} design 1", problem.name),
            "design 1",
            ["best-fit-path.svg", "best-angles.svg"],
            target,
            &fit,
            provenance,
        )?;
        files.push(plots.remove(1));
    }
    Ok(files)
}

/// Every file of a mechanism search's result folder.
///
/// ```no_run
/// # use exosynth::{optimise::*, problem::*, report::*};
/// let path = "problems/fourbar-arc-5.toml";
/// let p = parse_problem(path, &std::fs::read_to_string(path).unwrap()).unwrap();
/// let out = optimise(&p, None, &Default::default()).unwrap();
/// let files = optimise_files(&p, &out, None, &Provenance::new("cmd", b""), 1.0).unwrap();
/// assert!(files.iter().any(|f| f.name == "design-1.toml"));
/// ```
pub fn optimise_files(
    problem: &Problem,
    outcome: &Outcome,
    target: Option<&crate::gait::Target>,
    provenance: &Provenance,
    wall_time_s: f64,
) -> Result<Vec<ResultFile>, Error> {
    let mut files = vec![
        ResultFile::new("designs.csv", designs_csv(problem, outcome, provenance)),
        ResultFile::new(TOPOLOGY_FILE, problem.topology_text.clone()),
        ResultFile::new(
            "manifest.json",
            manifest_json(problem, outcome, provenance, wall_time_s),
        ),
    ];
    let gait = match &problem.goal {
        Goal::Leg { patient, .. } => copy_gait(&patient.gait, &mut files)?,
        Goal::Points { .. } => None,
    };
    for (i, d) in outcome.designs.iter().enumerate() {
        let name = format!("{}-design-{}", problem.name, i + 1);
        files.push(ResultFile::new(
            format!("design-{}.toml", i + 1),
            design_toml(problem, d, &name, gait, provenance),
        ));
    }
    if let Some(best) = outcome.designs.first() {
        files.extend(best_plots(problem, best, target, provenance)?);
    }
    files.extend(convergence_plots(problem, outcome, provenance)?);
    Ok(files)
}

/// The search's convergence: convergence.svg (each start's best objective among the designs
/// that meet the stage's constraints, against its evaluations) and, for a leg,
/// convergence-refinement.svg (each refined candidate's path RMS per SQP iteration, from its
/// global-stage design).
fn convergence_plots(
    problem: &Problem,
    outcome: &Outcome,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let modes = &problem.topology.modes;
    let leg = matches!(problem.goal, Goal::Leg { .. });
    let lines: Vec<(String, Vec<(f64, f64)>)> = outcome
        .stages
        .iter()
        .map(|s| {
            (
                s.start.label(modes),
                s.history
                    .iter()
                    .filter(|h| Rank::from_key(h.1).feasible())
                    .map(|h| (h.0 as f64, h.1))
                    .collect::<Vec<_>>(),
            )
        })
        .filter(|(_, l)| !l.is_empty())
        .collect();
    let mut files = Vec::new();
    let chart =
        |name: &str, caption: String, x: &str, y: &str, lines: &[(String, Vec<(f64, f64)>)]| {
            let refs: Vec<(&str, Vec<(f64, f64)>)> =
                lines.iter().map(|(l, v)| (l.as_str(), v.clone())).collect();
            plots::line_chart(&caption, x, y, &refs, provenance)
                .map(|svg| ResultFile::new(name, svg))
                .map_err(|reason| Error::Plot {
                    name: name.into(),
                    reason,
                })
        };
    if !lines.is_empty() {
        files.push(chart(
            "convergence.svg",
            format!(
                "{}: global stage, each start's best feasible {}",
                problem.name,
                if leg { "path RMS" } else { "sum of squares" }
            ),
            "objective evaluations of that start",
            if leg {
                "best path RMS (mm)"
            } else {
                "best sum of squares"
            },
            &lines,
        )?);
    }
    let refined: Vec<(String, Vec<(f64, f64)>)> = outcome
        .refinements
        .iter()
        .map(|r| {
            let before = r.key_before.feasible_objective();
            let pts: Vec<(f64, f64)> = std::iter::once(r.key_before)
                .chain(r.history.iter().copied())
                .enumerate()
                .filter_map(|(i, k)| Some((i as f64, k.feasible_objective()? - before?)))
                .collect();
            (
                format!("{} (KKT {:.1e})", r.start.label(modes), r.kkt_residual),
                pts,
            )
        })
        .filter(|(_, p)| !p.is_empty())
        .collect();
    if !refined.is_empty() {
        files.push(chart(
            "convergence-refinement.svg",
            format!(
                "{}: SQP refinement of the candidates the global stage found feasible",
                problem.name
            ),
            "SQP iteration (0: the global stage's design)",
            "change of path RMS from the global stage's design (mm)",
            &refined,
        )?);
    }
    Ok(files)
}

#[derive(Serialize)]
struct DesignRow {
    rank: usize,
    feasible: bool,
    violation: f64,
    objective: f64,
    values: std::collections::BTreeMap<String, f64>,
    modes: std::collections::BTreeMap<String, i64>,
}

/// The ranked designs as JSON: rank, feasibility, shortfall, objective, values and modes.
///
/// ```
/// use exosynth::optimise::{Outcome, Termination};
/// let empty = Outcome { designs: vec![], stages: vec![], evaluations: 0, refinements: vec![], termination: Termination::Budget };
/// assert_eq!(exosynth::report::ranked_json(&empty).trim(), "[]");
/// ```
pub fn ranked_json(outcome: &Outcome) -> String {
    let rows: Vec<DesignRow> = outcome
        .designs
        .iter()
        .enumerate()
        .map(|(i, d)| DesignRow {
            rank: i + 1,
            feasible: d.feasible(),
            violation: d.violation,
            objective: d.objective(),
            values: d.mechanism.named_values().into_iter().collect(),
            modes: d
                .mechanism
                .named_modes()
                .into_iter()
                .map(|(k, v)| (k, i64::from(v)))
                .collect(),
        })
        .collect();
    super::records::to_json(&rows)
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
