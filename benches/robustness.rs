//! What a user gets from one run: every shipped synthesis problem at every height from 1500 to
//! 1900 mm (every 50 mm), 10 seeds each, at the problem's own budget, against the best design
//! known for the case. Not a timing benchmark: the wall time per run is printed next to the
//! success rate so that reliability is never bought silently with time.
//!
//! ```text
//! cargo bench --bench robustness                      # the problem's budget (2,000,000)
//! cargo bench --bench robustness -- --budget 300000   # the default sweep's per-job budget
//! cargo bench --bench robustness -- --reference       # recompute the best-known table
//! cargo bench --bench robustness -- --families        # the families over 5 seeds, each no worse
//! cargo bench --bench robustness -- --families --family clinic-1500-1900 --family-seeds 5
//! cargo bench --bench robustness -- --harvest RUNS.csv # a pass's runs into the table
//! cargo bench --bench robustness -- --limits          # the search under force limits
//! ```
//! `--limits`: paper-second and stephenson-leg synthesis (or `--problems`) at 1500, 1750 and
//! 1900 mm (or `--heights`), each under torque limits of 0.9, 0.7 and 0.6 times the unlimited
//! design's peak shaft torque and a hip-excursion limit of 0.8 times its excursion, `--seeds`
//! each; per cell the feasible runs, best, median and worst path RMS, worst/best and the wall
//! time against the unlimited run's (target/robustness/limits-<budget>.csv and .md).
//! Options: `--seeds N` (10), `--heights 1500,1600`, `--problems leg-synthesis`, `--out DIR`
//! (target/robustness), `--update` (write any run better than the stored best-known back into
//! benches/robustness/best-known.csv), `--no-seeds` (the search alone: the problems' seed
//! designs left out).
//!
//! The best-known table (benches/robustness/best-known.csv) is the best feasible design over
//! every benchmark run, long runs at 10x the budget, and designs scaled from the other heights'
//! best: the target scales with height exactly (thigh 0.245 H, shank 0.246 H, the same gait),
//! so a design scaled by H'/H is a candidate for H'. A scaled design counts only inside the
//! problem's bounds: it is clipped to them, re-evaluated, and also refined by the SQP. Every
//! row is re-evaluated from its own dimensions when the benchmark starts; a row whose path
//! RMS does not re-agree to 1e-6 mm, or that is infeasible, stops the benchmark.

use exosynth::fit::evaluate;
use exosynth::gait::Target;
use exosynth::linkage::{AssemblyMode, Mechanism};
use exosynth::optimise::{RankedDesign, Score, optimise};
use exosynth::problem::{Dimension, Problem, Seed, Seeds, parse_problem};
use exosynth::report::{Provenance, plots::points_chart};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const PROBLEMS: [&str; 2] = ["leg-synthesis", "leg-synthesis-offsets"];
const TABLE: &str = "benches/robustness/best-known.csv";
/// The paper leg's dimensions besides its modules, as the best-known table's columns name them.
const PARAMETERS: [&str; 11] = [
    "DE",
    "AB",
    "BE",
    "CE",
    "FG",
    "CG",
    "D.x",
    "D.y",
    "offset_B_deg",
    "offset_C_deg",
    "offset_G_deg",
];
/// Lengths among [`PARAMETERS`]: they scale with the patient; the angle offsets do not.
const LENGTHS: usize = 8;

/// A case: a problem at a height (mm).
type Case = (String, u32);
/// One run: seed, path RMS (infinite when infeasible), wall time (s).
type Run = (u64, f64, f64);

/// One known design of a case: its full parameter vector and modes.
#[derive(Clone, Debug)]
struct Known {
    rms: f64,
    found_by: String,
    all: [f64; 11],
    modes: (i8, i8),
}

struct Options {
    budget: Option<u64>,
    seeds: u64,
    heights: Vec<f64>,
    problems: Vec<String>,
    out: PathBuf,
    reference: bool,
    update: bool,
    families: bool,
    family_seeds: u64,
    family: Option<String>,
    no_seeds: bool,
    harvest: Option<PathBuf>,
    limits: bool,
    heights_given: bool,
    problems_given: bool,
}

fn options() -> Options {
    let mut o = Options {
        budget: None,
        seeds: 10,
        heights: (0..9).map(|i| 1500.0 + 50.0 * i as f64).collect(),
        problems: PROBLEMS.iter().map(|s| s.to_string()).collect(),
        out: "target/robustness".into(),
        reference: false,
        update: false,
        families: false,
        family_seeds: 5,
        family: None,
        no_seeds: false,
        harvest: None,
        limits: false,
        heights_given: false,
        problems_given: false,
    };
    let args: Vec<String> = std::env::args().collect();
    let value = |i: usize| args.get(i + 1).cloned().unwrap_or_default();
    for (i, a) in args.iter().enumerate() {
        match a.as_str() {
            "--budget" => o.budget = value(i).parse().ok(),
            "--seeds" => o.seeds = value(i).parse().unwrap_or(10),
            "--heights" => {
                o.heights = value(i).split(',').filter_map(|s| s.parse().ok()).collect();
                o.heights_given = true;
            }
            "--problems" => {
                o.problems = value(i).split(',').map(String::from).collect();
                o.problems_given = true;
            }
            "--limits" => o.limits = true,
            "--out" => o.out = value(i).into(),
            "--reference" => o.reference = true,
            "--update" => o.update = true,
            "--families" => o.families = true,
            "--family-seeds" => o.family_seeds = value(i).parse().unwrap_or(5),
            "--family" => o.family = Some(value(i)),
            "--no-seeds" => o.no_seeds = true,
            "--harvest" => o.harvest = Some(value(i).into()),
            _ => {}
        }
    }
    o
}

fn load(name: &str) -> (Problem, String) {
    let file = format!("problems/{name}.toml");
    let text = std::fs::read_to_string(&file).expect("a shipped problem");
    (parse_problem(&file, &text).expect("a valid problem"), text)
}

fn at_height(base: &Problem, h: f64) -> (Problem, Target) {
    let mut p = base.clone();
    let patient = p.patient_mut().expect("a leg problem");
    patient.height_mm = Some(h);
    patient.thigh_mm = None;
    patient.shank_mm = None;
    let t = patient.target().expect("a plausible height");
    (p, t)
}

/// Where each of [`PARAMETERS`] sits among the topology's dimensions.
fn indices(p: &Problem) -> [usize; 11] {
    PARAMETERS.map(|n| {
        p.topology
            .dimensions
            .iter()
            .position(|(k, _)| k == n)
            .expect("a paper-leg dimension")
    })
}

/// A design's dimensions in [`PARAMETERS`] order.
fn parameters_of(p: &Problem, m: &Mechanism) -> [f64; 11] {
    indices(p).map(|i| m.values[i])
}

fn mode(i: i8) -> AssemblyMode {
    AssemblyMode::from_sign(i64::from(i)).expect("+1 or -1")
}

/// The design of a parameter vector for the problem's patient (its modules set to the thigh
/// and shank).
fn mechanism(p: &Problem, all: &[f64; 11], modes: (i8, i8)) -> Mechanism {
    let sizes = p.patient_spec().expect("a leg").patient().expect("valid");
    let mut values = vec![0.0; p.topology.dimensions.len()];
    for (i, v) in indices(p).into_iter().zip(all) {
        values[i] = *v;
    }
    let roles = p.topology.roles.as_ref().expect("a leg");
    values[roles.femur] = sizes.thigh_mm;
    values[roles.tibia] = sizes.shank_mm;
    Mechanism {
        topology: p.topology.clone(),
        values,
        modes: vec![mode(modes.0), mode(modes.1)],
        forward: p.forward,
        omega_rad_s: p.omega_rad_s,
        schedule: Default::default(),
    }
}

/// The full metrics of a full parameter vector: (path RMS, violation, phase deg, direction).
fn score(p: &Problem, t: &Target, all: &[f64; 11], modes: (i8, i8)) -> Option<(f64, f64, f64, i8)> {
    let m = evaluate(&mechanism(p, all, modes), t).ok()?.metrics;
    let v = p.constraints().violation(&m.constraint_values());
    Some((m.path_rms_mm, v, m.phase_offset_deg, m.direction))
}

/// A full vector's free dimensions clipped to the bounds, fixed ones set as the problem says.
fn clip(p: &Problem, all: &[f64; 11]) -> [f64; 11] {
    let mut out = *all;
    for (v, i) in out.iter_mut().zip(indices(p)) {
        *v = match p.dimensions[i] {
            Dimension::Free { lo, hi } => v.clamp(lo, hi),
            Dimension::Fixed(f) => f,
        };
    }
    out
}

/// The path RMS of a kept design (infinite when infeasible), its parameters and modes.
fn kept(p: &Problem, best: &RankedDesign) -> (f64, [f64; 11], (i8, i8)) {
    let rms = match (&best.score, best.feasible()) {
        (Score::Leg(m), true) => m.path_rms_mm,
        _ => f64::INFINITY,
    };
    let m = &best.mechanism;
    (
        rms,
        parameters_of(p, m),
        (m.modes[0].as_int(), m.modes[1].as_int()),
    )
}

fn read_table() -> BTreeMap<(String, u32), Known> {
    let mut out = BTreeMap::new();
    let Ok(mut r) = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(TABLE)
    else {
        return out;
    };
    for row in r.records() {
        let row = row.expect("a readable best-known table");
        let f = |i: usize| row[i].parse::<f64>().expect("a number");
        let mut all = [0.0; 11];
        for (k, v) in all.iter_mut().enumerate() {
            *v = f(4 + k);
        }
        out.insert(
            (row[0].to_string(), f(1) as u32),
            Known {
                rms: f(2),
                found_by: row[3].to_string(),
                all,
                modes: (f(15) as i8, f(16) as i8),
            },
        );
    }
    out
}

fn write_table(table: &BTreeMap<(String, u32), Known>) {
    let mut s = String::from(
        "# best feasible design known per case; made by: cargo bench --bench robustness -- --reference\n",
    );
    s += "problem,height_mm,path_rms_mm,found_by";
    for n in PARAMETERS {
        s += &format!(",{n}");
    }
    s += ",mode_B,mode_G\n";
    for ((p, h), k) in table {
        // found_by may hold commas: quoted, as CSV wants.
        s += &format!("{p},{h},{},\"{}\"", k.rms, k.found_by.replace('"', "'"));
        for v in k.all {
            s += &format!(",{v}");
        }
        s += &format!(",{},{}\n", k.modes.0, k.modes.1);
    }
    std::fs::write(TABLE, s).expect("the best-known table is writable");
}

/// Offers a design for a case: kept when feasible and better than the known one.
fn offer(table: &mut BTreeMap<(String, u32), Known>, key: (String, u32), cand: Known) -> bool {
    let better = table.get(&key).is_none_or(|k| cand.rms < k.rms - 1e-9);
    if better {
        table.insert(key, cand);
    }
    better
}

/// Scaled, clipped and refined designs from every other height's best, until none improves.
fn scale_neighbours(table: &mut BTreeMap<(String, u32), Known>, o: &Options) {
    for name in &o.problems {
        let (base, _) = load(name);
        loop {
            let mut improved = false;
            for &h in &o.heights {
                let (p, t) = at_height(&base, h);
                for &h0 in &o.heights {
                    let Some(src) = table.get(&(name.clone(), h0 as u32)).cloned() else {
                        continue;
                    };
                    if h0 == h {
                        continue;
                    }
                    let s = h / h0;
                    let mut all = src.all;
                    for v in all.iter_mut().take(LENGTHS) {
                        *v *= s;
                    }
                    let all = clip(&p, &all);
                    let Some((rms, viol, phase, dir)) = score(&p, &t, &all, src.modes) else {
                        continue;
                    };
                    if viol <= 0.0 {
                        improved |= offer(
                            table,
                            (name.clone(), h as u32),
                            Known {
                                rms,
                                found_by: format!("scaled from {h0} mm, clipped"),
                                all,
                                modes: src.modes,
                            },
                        );
                    }
                    // The scaled design as the only seed of a short search: every seed is
                    // refined (SQP, then Nelder-Mead) whatever the budget.
                    let m = mechanism(&p, &all, src.modes);
                    let mut short = p.clone();
                    short.seed_designs = Some(Seeds {
                        file: "scaled".into(),
                        sha256: String::new(),
                        designs: vec![Seed {
                            values: m.values.clone(),
                            modes: m.modes.clone(),
                            direction: dir,
                            phase_offset_deg: phase,
                        }],
                    });
                    short.budget.evaluations = 20_000;
                    let out = optimise(&short, Some(&t), &Default::default()).expect("a run");
                    let (_, all, _) = kept(&p, &out.designs[0]);
                    let all = clip(&p, &all);
                    if let Some((rms, viol, _, _)) = score(&p, &t, &all, src.modes)
                        && viol <= 0.0
                    {
                        improved |= offer(
                            table,
                            (name.clone(), h as u32),
                            Known {
                                rms,
                                found_by: format!("scaled from {h0} mm, clipped, refined"),
                                all,
                                modes: src.modes,
                            },
                        );
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
}

/// Offers every feasible run of a runs file (as a pass writes it) to the table, then the
/// scaled designs, and writes the table.
fn harvest(file: &Path, o: &Options) {
    let mut table = read_table();
    let mut r = csv::Reader::from_path(file).expect("a runs file");
    let headers = r.headers().expect("a header").clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .expect("a runs column")
    };
    for row in r.records() {
        let row = row.expect("a row");
        if &row[col("feasible")] != "true" {
            continue;
        }
        let f = |name: &str| row[col(name)].parse::<f64>().expect("a number");
        let mut all = [0.0; 11];
        for (v, n) in all.iter_mut().zip(PARAMETERS) {
            *v = f(n);
        }
        let name = row[col("problem")].to_string();
        let (base, _) = load(&name);
        let (p, t) = at_height(&base, f("height_mm"));
        let modes = (f("mode_B") as i8, f("mode_G") as i8);
        // Re-evaluated here: the table holds what the metrics say, not what the file says.
        let Some((rms, viol, _, _)) = score(&p, &t, &all, modes) else {
            continue;
        };
        if viol <= 0.0 {
            offer(
                &mut table,
                (name, f("height_mm") as u32),
                Known {
                    rms,
                    found_by: format!(
                        "seed {} at {} evaluations",
                        &row[col("seed")],
                        &row[col("evaluations")]
                    ),
                    all,
                    modes,
                },
            );
        }
    }
    scale_neighbours(&mut table, o);
    write_table(&table);
    for ((p, h), k) in &table {
        println!("{p} {h} mm: {:.4} mm ({})", k.rms, k.found_by);
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The shipped families over `--family-seeds` seeds (5 by default): the distribution of the
/// worst patient's path RMS, its spread (worst over best) and the wall time. The paper leg's
/// three, each design space inside the next, must each end at or below the one before on every
/// seed; the clinic's device is the Stephenson leg with a telescoping coupler and two slots.
/// `--family NAME` runs one of them.
fn families(o: &Options, table: &BTreeMap<(String, u32), Known>) {
    use exosynth::{optimise::optimise_family, problem::parse_family};
    let mut md = String::from(
        "| family | design space | seeds | worst path RMS, best seed (mm) | median (mm) | worst seed (mm) | worst / best | patients served, fewest-most | all feasible | median wall s |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let nested = [
        ("family-1500-1900", "modules"),
        ("family-1500-1900-adjustable", "modules + AB, FG, D slots"),
        (
            "family-1500-1900-adjustable-offsets",
            "modules + slots + offsets of B and G",
        ),
        (
            "clinic-1500-1900",
            "long-link Stephenson: modules + EC telescope, D and H slots, 5 mm positions, margin 0.5",
        ),
    ];
    let mut previous: Vec<exosynth::fit::Rank> =
        vec![exosynth::fit::Rank::UNEVALUATED; o.family_seeds as usize];
    for (name, space) in nested {
        if o.family.as_ref().is_some_and(|f| f != name) {
            continue;
        }
        let file = PathBuf::from(format!("problems/{name}.toml"));
        let text = std::fs::read_to_string(&file).expect("a shipped family");
        let base = parse_family(&file, &text).expect("a valid family");
        let (mut worst, mut walls, mut feasible) = (Vec::new(), Vec::new(), true);
        let mut served = Vec::new();
        for seed in 1..=o.family_seeds {
            let mut family = base.clone();
            family.problem.budget.seed = seed;
            let clock = Instant::now();
            let out = optimise_family(&family, &Default::default()).expect("a family");
            walls.push(clock.elapsed().as_secs_f64());
            worst.push(out.worst_mm());
            served.push(out.served(base.threshold_mm));
            feasible &= out.feasible();
            let i = (seed - 1) as usize;
            if name.starts_with("family-") {
                assert!(
                    out.key <= previous[i],
                    "{name}, seed {seed}: a larger design space ended worse ({:?} > {:?})",
                    out.key,
                    previous[i]
                );
                previous[i] = out.key;
            }
            eprintln!(
                "{name} seed {seed}: worst {:.2} mm, {} served, in {:.0} s",
                worst[i], served[i], walls[i]
            );
        }
        let best = worst.iter().copied().fold(f64::INFINITY, f64::min);
        let bad = worst.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let _ = writeln!(
            md,
            "| {name} | {space} | {} | {best:.2} | {:.2} | {bad:.2} | {:.3} | {}-{} of {} | {} | {:.0} |",
            worst.len(),
            median(&mut worst.clone()),
            bad / best,
            served.iter().min().unwrap_or(&0),
            served.iter().max().unwrap_or(&0),
            base.patients.len(),
            if feasible { "yes" } else { "no" },
            median(&mut walls)
        );
    }
    for p in PROBLEMS {
        let per_size: Vec<f64> = o
            .heights
            .iter()
            .filter_map(|h| table.get(&(p.to_string(), *h as u32)).map(|k| k.rms))
            .collect();
        let _ = writeln!(
            md,
            "| one design per size, {p} | best known | | {:.2} | | | | | | |",
            per_size.iter().copied().fold(0.0, f64::max),
        );
    }
    std::fs::write(o.out.join("families.md"), &md).expect("writable");
    print!("{md}");
}

fn main() {
    let o = options();
    std::fs::create_dir_all(&o.out).expect("an output folder");
    if o.families {
        families(&o, &read_table());
        return;
    }
    if o.limits {
        limits(&o);
        return;
    }
    if let Some(file) = &o.harvest {
        harvest(file, &o);
        return;
    }
    let mut table = read_table();
    // The stored table is re-checked from its own dimensions before anything is measured.
    for ((name, h), k) in &table {
        if !o.problems.contains(name) {
            continue;
        }
        let (base, _) = load(name);
        let (p, t) = at_height(&base, *h as f64);
        let (rms, viol, _, _) = score(&p, &t, &k.all, k.modes).expect("evaluates");
        assert!(
            viol <= 0.0 && (rms - k.rms).abs() < 1e-6,
            "{TABLE}: {name} at {h} mm re-evaluates to {rms} mm (violation {viol}), not {}",
            k.rms
        );
    }
    let mut found: Vec<(String, u32, Known)> = Vec::new();
    let mut runs_csv =
        String::from("problem,height_mm,seed,evaluations,path_rms_mm,feasible,wall_s");
    for n in PARAMETERS {
        runs_csv += &format!(",{n}");
    }
    runs_csv += ",mode_B,mode_G\n";
    // (problem, height) -> (seed, rms or inf, wall)
    let mut results: BTreeMap<Case, Vec<Run>> = BTreeMap::new();
    let mut budget_used = 0;
    for name in &o.problems {
        let (base, _) = load(name);
        for &h in &o.heights {
            let (mut p, t) = at_height(&base, h);
            if let Some(b) = o.budget {
                p.budget.evaluations = b;
            }
            if o.no_seeds {
                p.seed_designs = None;
            }
            budget_used = p.budget.evaluations;
            for seed in 1..=o.seeds {
                p.budget.seed = seed;
                let clock = Instant::now();
                let out = optimise(&p, Some(&t), &Default::default()).expect("a run");
                let wall = clock.elapsed().as_secs_f64();
                let best = &out.designs[0];
                let (rms, all, modes) = kept(&p, best);
                let _ = write!(
                    runs_csv,
                    "{name},{h},{seed},{},{rms},{},{wall:.3}",
                    p.budget.evaluations,
                    best.feasible()
                );
                for v in all {
                    let _ = write!(runs_csv, ",{v}");
                }
                let _ = writeln!(runs_csv, ",{},{}", modes.0, modes.1);
                eprintln!("{name} {h} mm seed {seed}: {rms:.3} mm in {wall:.1} s");
                results
                    .entry((name.clone(), h as u32))
                    .or_default()
                    .push((seed, rms, wall));
                if best.feasible() {
                    found.push((
                        name.clone(),
                        h as u32,
                        Known {
                            rms,
                            found_by: format!(
                                "seed {seed} at {} evaluations",
                                p.budget.evaluations
                            ),
                            all,
                            modes,
                        },
                    ));
                }
            }
            if o.reference {
                let mut long = p.clone();
                long.budget.evaluations *= 10;
                long.budget.seed = 1;
                let out = optimise(&long, Some(&t), &Default::default()).expect("a run");
                let (rms, all, modes) = kept(&p, &out.designs[0]);
                if rms.is_finite() {
                    found.push((
                        name.clone(),
                        h as u32,
                        Known {
                            rms,
                            found_by: format!(
                                "seed 1 at {} evaluations (10x)",
                                long.budget.evaluations
                            ),
                            all,
                            modes,
                        },
                    ));
                }
                eprintln!("{name} {h} mm 10x budget: {rms:.3} mm");
            }
        }
    }
    let tag = format!("{budget_used}{}", if o.no_seeds { "-no-seeds" } else { "" });
    std::fs::write(o.out.join(format!("runs-{tag}.csv")), &runs_csv).expect("writable");
    let mut beaten = Vec::new();
    for (name, h, k) in found {
        let old = table.get(&(name.clone(), h)).map(|k| k.rms);
        if (o.reference || o.update) && offer(&mut table, (name.clone(), h), k.clone()) {
            beaten.push(format!(
                "{name} {h} mm: {:.4} -> {:.4} ({})",
                old.unwrap_or(f64::NAN),
                k.rms,
                k.found_by
            ));
        } else if old.is_none_or(|r| k.rms < r - 1e-9) {
            beaten.push(format!(
                "{name} {h} mm: a run beat the table: {:.4} < {:.4} ({}); rerun with --update",
                k.rms,
                old.unwrap_or(f64::NAN),
                k.found_by
            ));
        }
    }
    if o.reference {
        scale_neighbours(&mut table, &o);
    }
    if o.reference || o.update {
        write_table(&table);
    }
    for b in &beaten {
        println!("{b}");
    }
    // The report, per problem.
    let mut md = String::from(
        "| problem | budget | runs | within 1 % | heights with >= 9/10 | median ratio | worst ratio | median wall s | max wall s |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for name in &o.problems {
        let (_, text) = load(name);
        let mut ratios = Vec::new();
        let mut walls = Vec::new();
        let mut good_heights = 0;
        let mut points = Vec::new();
        for &h in &o.heights {
            let Some(known) = table.get(&(name.clone(), h as u32)) else {
                continue;
            };
            let Some(runs) = results.get(&(name.clone(), h as u32)) else {
                continue;
            };
            let ok = runs.iter().filter(|r| r.1 <= 1.01 * known.rms).count();
            if ok * 10 >= 9 * runs.len() {
                good_heights += 1;
            }
            for r in runs {
                let ratio = r.1 / known.rms;
                ratios.push(ratio);
                walls.push(r.2);
                points.push((h, 100.0 * (ratio - 1.0).min(1.0)));
            }
        }
        let n = ratios.len();
        let within = ratios.iter().filter(|r| **r <= 1.01).count();
        let worst = ratios.iter().copied().fold(0.0, f64::max);
        let max_wall = walls.iter().copied().fold(0.0, f64::max);
        let _ = writeln!(
            md,
            "| {name}{} | {budget_used} | {n} | {within} ({:.0} %) | {good_heights} of {} | {:.4} | {:.4} | {:.1} | {:.1} |",
            if o.no_seeds { " (no seed designs)" } else { "" },
            100.0 * within as f64 / n.max(1) as f64,
            o.heights.len(),
            median(&mut ratios.clone()),
            worst,
            median(&mut walls),
            max_wall,
        );
        let lo = o.heights.first().copied().unwrap_or(1500.0);
        let hi = o.heights.last().copied().unwrap_or(1900.0);
        let svg = points_chart(
            &format!(
                "{name}, {budget_used} evaluations{}: every seed against the best known",
                if o.no_seeds { ", no seed designs" } else { "" }
            ),
            "patient height (mm)",
            "path RMS above the best known (%, capped at 100)",
            &[("one run (seed)", points)],
            &[
                ("1 % (success)", vec![(lo, 1.0), (hi, 1.0)]),
                ("5 % (worst allowed)", vec![(lo, 5.0), (hi, 5.0)]),
            ],
            &Provenance::new(
                format!("cargo bench --bench robustness -- --budget {budget_used}"),
                text.as_bytes(),
            ),
        )
        .expect("a plot");
        std::fs::write(o.out.join(format!("{name}-{tag}.svg")), svg).expect("writable");
    }
    std::fs::write(o.out.join(format!("summary-{tag}.md")), &md).expect("writable");
    print!("{md}");
    let _ = Path::new(TABLE);
}

/// `--limits`: the search's distribution under force limits, per problem, height and limit.
fn limits(o: &Options) {
    use exosynth::dynamics::Limits;
    use exosynth::optimise::design_forces;
    let problems: Vec<String> = if o.problems_given {
        o.problems.clone()
    } else {
        vec![
            "paper-second-synthesis".into(),
            "stephenson-leg-synthesis".into(),
        ]
    };
    let heights = if o.heights_given {
        o.heights.clone()
    } else {
        vec![1500.0, 1750.0, 1900.0]
    };
    let mut csv = String::from(
        "problem,height_mm,limit,limit_value,seed,evaluations,path_rms_mm,feasible,peak_torque_nm,hip_excursion_mm,wall_s\n",
    );
    let mut md = String::from(
        "| problem | height mm | limit | feasible runs | best mm | median mm | worst mm | worst/best | median wall s (unlimited) |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let mut budget_used = 0;
    for name in &problems {
        let (base, _) = load(name);
        for &h in &heights {
            let (mut p, t) = at_height(&base, h);
            if let Some(b) = o.budget {
                p.budget.evaluations = b;
            }
            budget_used = p.budget.evaluations;
            p.budget.seed = 1;
            let clock = Instant::now();
            let free = optimise(&p, Some(&t), &Default::default()).expect("a run");
            let free_wall = clock.elapsed().as_secs_f64();
            let f = design_forces(&p, &free.designs[0]).expect("forces");
            let peak = f.at_file_speed.shaft.peak_crank_torque_nm;
            let hip = f
                .walking
                .as_ref()
                .map_or(f64::NAN, |w| w.hip_vertical_excursion_mm);
            eprintln!(
                "{name} {h} mm unlimited: {:.3} mm, {peak:.3} N m, hip {hip:.1} mm, {free_wall:.1} s",
                free.designs[0].objective()
            );
            let cells = [
                (
                    "torque 0.9",
                    Limits {
                        max_peak_torque_nm: Some(0.9 * peak),
                        ..Default::default()
                    },
                ),
                (
                    "torque 0.7",
                    Limits {
                        max_peak_torque_nm: Some(0.7 * peak),
                        ..Default::default()
                    },
                ),
                (
                    "torque 0.6",
                    Limits {
                        max_peak_torque_nm: Some(0.6 * peak),
                        ..Default::default()
                    },
                ),
                (
                    "hip 0.8",
                    Limits {
                        max_hip_vertical_excursion_mm: Some(0.8 * hip),
                        ..Default::default()
                    },
                ),
            ];
            for (label, limits) in cells {
                let value = limits
                    .max_peak_torque_nm
                    .or(limits.max_hip_vertical_excursion_mm)
                    .unwrap_or(f64::NAN);
                let mut rms = Vec::new();
                let mut walls = Vec::new();
                for seed in 1..=o.seeds {
                    let mut q = p.clone();
                    q.limits = limits;
                    q.budget.seed = seed;
                    let clock = Instant::now();
                    let out = optimise(&q, Some(&t), &Default::default()).expect("a run");
                    let wall = clock.elapsed().as_secs_f64();
                    let best = &out.designs[0];
                    // the limits re-checked by the forces of the kept design, not the search's word
                    let f = design_forces(&q, best).expect("forces");
                    let torque = f.at_file_speed.shaft.peak_crank_torque_nm;
                    let excursion = f
                        .walking
                        .as_ref()
                        .map_or(f64::NAN, |w| w.hip_vertical_excursion_mm);
                    let feasible = best.feasible() && f.violation(&limits) <= 0.0;
                    let r = if feasible {
                        best.objective()
                    } else {
                        f64::INFINITY
                    };
                    let _ = writeln!(
                        csv,
                        "{name},{h},{label},{value},{seed},{},{},{feasible},{torque},{excursion},{wall:.3}",
                        q.budget.evaluations,
                        best.objective()
                    );
                    eprintln!("{name} {h} mm {label} seed {seed}: {r:.3} mm in {wall:.1} s");
                    rms.push(r);
                    walls.push(wall);
                }
                let ok: Vec<f64> = rms.iter().copied().filter(|r| r.is_finite()).collect();
                let best = ok.iter().copied().fold(f64::INFINITY, f64::min);
                let worst = rms.iter().copied().fold(0.0, f64::max);
                let _ = writeln!(
                    md,
                    "| {name} | {h} | {label} ({value:.3}) | {} of {} | {best:.2} | {:.2} | {worst:.2} | {:.3} | {:.1} ({free_wall:.1}) |",
                    ok.len(),
                    rms.len(),
                    median(&mut rms.clone()),
                    worst / best,
                    median(&mut walls),
                );
            }
        }
    }
    std::fs::write(o.out.join(format!("limits-{budget_used}.csv")), &csv).expect("writable");
    std::fs::write(o.out.join(format!("limits-{budget_used}.md")), &md).expect("writable");
    print!("{md}");
}
