//! The full metric set of one design against the shipped target (the paper's design and the
//! paper-leg patient: thigh 450 mm, shank 440 mm, normative gait), including the continuous
//! phase search, and its parts.
//!
//! And a patient's crank schedule fitted to a shipped design.
//!
//! Run: `cargo bench --bench fit`.

use criterion::{Criterion, criterion_group, criterion_main};
use exosynth::fit::{TURN_SAMPLES, best_phase, evaluate, shape_distance};
use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
use exosynth::linkage::CrankGrid;
use nalgebra::Point2;
use std::hint::black_box;

fn fit(c: &mut Criterion) {
    let table = GaitTable::from_path("problems/gait/normative.csv").expect("shipped table");
    let patient = Patient::new("bench", None, Some(450.0), Some(440.0)).expect("plausible");
    let target = Target::new(patient, &table, ThighReference::Pelvis).expect("target");
    // the paper's leg: the built-in paper-second topology at its published values
    let design = exosynth::problem::paper_leg();
    let at = design
        .topology
        .aligned()
        .expect("the paper's leg has a hip, knee and ankle");
    let ankle = at.ankle;
    c.bench_function("full metric set (evaluate)", |b| {
        b.iter(|| black_box(evaluate(black_box(&design), &target).expect("valid design")))
    });
    let linkage = design.linkage().expect("valid");
    let grid = CrankGrid::uniform(TURN_SAMPLES);
    let cycle = linkage.simulate(&grid);
    let path: Vec<Point2<f64>> = (0..cycle.len())
        .map(|i| design.forward.to_human(cycle.joint(i, ankle)))
        .collect();
    c.bench_function(
        "phase search alone (coarse + Brent, both directions)",
        |b| {
            b.iter(|| {
                black_box(best_phase(
                    &target.phase,
                    &target.ankle,
                    &path,
                    72,
                    |dirs, out| {
                        out.clear();
                        out.extend(
                            dirs.iter().map(|&d| {
                                design.forward.to_human(linkage.pose_at(d).joints[ankle])
                            }),
                        );
                    },
                ))
            })
        },
    );
    // The optimiser's inner loop: write a design into a reused linkage, score it at one timing.
    let quick = exosynth::fit::QuickFit::new(&target, exosynth::fit::Constraints::default());
    let mut reused = design.linkage().expect("valid");
    let mut variant = design.clone();
    c.bench_function(
        "global-stage objective: retune + quick score, 50 samples",
        |b| {
            b.iter(|| {
                variant.values[0] = black_box(12.5); // DE, the crank
                variant.retune(&mut reused);
                black_box(quick.score_aligned(&reused, at, design.forward, black_box(1.0), 1))
            })
        },
    );
    // The objective's parts, to say where its time goes (the score loop is the rest): the
    // retune, and the 50 poses of the samples solved one at a time and LANES at a time.
    c.bench_function("objective part: retune alone", |b| {
        b.iter(|| {
            variant.values[0] = black_box(12.5);
            variant.retune(&mut reused);
        })
    });
    let units = exosynth::fit::phase_units(&target.phase);
    let mut dirs = Vec::new();
    exosynth::fit::crank_dirs(&units, 1.0, 1, &mut dirs);
    c.bench_function("objective part: 50 poses one at a time", |b| {
        let mut joints = [Point2::origin(); exosynth::linkage::MAX_JOINTS];
        let mut dyads = [exosynth::linkage::DyadSolution::UNSOLVED; 2];
        b.iter(|| {
            for d in &dirs {
                reused.pose(*black_box(d), &mut joints, &mut dyads);
                black_box(&joints);
            }
        })
    });
    c.bench_function(
        &format!(
            "objective part: 50 poses, {} at a time",
            exosynth::linkage::LANES
        ),
        |b| {
            let mut out = Vec::new();
            b.iter(|| {
                reused.trace(black_box(&dirs), ankle, &mut out);
                black_box(&out);
            })
        },
    );
    // Every shipped leg topology at its file's example design (the crank's value rewritten
    // each time, as the search writes every candidate).
    for name in [
        "paper-second",
        "paper-first",
        "four-bar-leg",
        "stephenson-leg",
    ] {
        let file = format!("problems/topologies/{name}.toml");
        let text = std::fs::read_to_string(&file).expect("shipped");
        let topology = std::sync::Arc::new(
            exosynth::problem::parse_topology(&file, &text).expect("valid topology"),
        );
        let at = topology.aligned().expect("a leg");
        let mut mechanism = exosynth::linkage::Mechanism::example(topology).expect("an example");
        mechanism.forward = design.forward;
        let mut reused_t = mechanism.linkage().expect("valid");
        let first = mechanism.values[0];
        c.bench_function(
            &format!("global-stage objective via the topology file {name}: retune + quick score, 50 samples"),
            |b| {
                b.iter(|| {
                    mechanism.values[0] = black_box(first);
                    mechanism.retune(&mut reused_t);
                    black_box(quick.score_aligned(&reused_t, at, mechanism.forward, black_box(1.0), 1))
                })
            },
        );
    }
    let dense = target.dense_ankle_path(400);
    c.bench_function("shape metric alone (360 vs 400 points)", |b| {
        b.iter(|| black_box(shape_distance(black_box(&path), &dense)))
    });
    // a patient's crank schedule on a built design: the SQP over the harmonics, one harmonic
    // added at a time (what `fit --schedule-terms` adds to a new patient's fit)
    let stephenson = "results/stephenson-leg-synthesis/design-1.toml";
    let d = exosynth::problem::parse_design(
        stephenson,
        &std::fs::read_to_string(stephenson).expect("shipped design"),
    )
    .expect("valid design");
    let t = match &d.goal {
        exosynth::problem::DesignGoal::Patient(p) => p.target().expect("its target"),
        _ => unreachable!("a leg design has a patient"),
    };
    for (terms, drive) in [
        (2, exosynth::gait::ScheduleDrive::Shaft),
        (2, exosynth::gait::ScheduleDrive::PerLeg),
        (4, exosynth::gait::ScheduleDrive::PerLeg),
    ] {
        let spec = exosynth::gait::CrankScheduleSpec {
            terms,
            drive,
            ..Default::default()
        };
        c.bench_function(
            &format!("crank schedule fit, {} K={terms}", drive.as_str()),
            |b| {
                b.iter(|| {
                    black_box(exosynth::optimise::fit_schedule(
                        &d.mechanism,
                        &t,
                        &Default::default(),
                        spec,
                    ))
                })
            },
        );
    }
}

criterion_group!(benches, fit);
criterion_main!(benches);
