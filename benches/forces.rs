//! What the force and walking limits cost the search. The global stage's objective (retune +
//! quick score, 50 samples) runs unchanged when a problem declares no `max_peak_torque_nm` or
//! `max_hip_vertical_excursion_mm`; when it declares one, every design that already meets the
//! kinematic constraints also gets its forces at `[search] force_search_samples` crank angles (torque
//! in second-order duals, walking in f64), and the full score at `force_samples` (their defaults here).
//!
//! Run: `cargo bench --bench forces`.

use criterion::{Criterion, criterion_group, criterion_main};
use exosynth::dynamics::{Drive, DynamicsSpec, analyse_forces, bodies, crank_torque};
use exosynth::gait::{GaitTable, Patient, Target, ThighReference};
use exosynth::linkage::CrankGrid;
use exosynth::problem::SearchSettings;
use std::hint::black_box;

fn forces(c: &mut Criterion) {
    let settings = SearchSettings::default();
    let (search_samples, full_samples) = (settings.force_search_samples, settings.force_samples);
    let table = GaitTable::from_path("problems/gait/normative.csv").expect("shipped table");
    let patient = Patient::new("bench", None, Some(450.0), Some(440.0)).expect("plausible");
    let target = Target::new(patient, &table, ThighReference::Pelvis).expect("target");
    let design = exosynth::problem::paper_leg();
    let linkage = design.linkage().expect("valid");
    let at = design
        .topology
        .aligned()
        .expect("the paper's leg has a hip, knee and ankle");
    let quick = exosynth::fit::QuickFit::new(&target, exosynth::fit::Constraints::default());
    c.bench_function("quick score alone (50 samples), the baseline", |b| {
        b.iter(|| black_box(quick.score_aligned(&linkage, at, design.forward, black_box(1.0), 1)))
    });
    let spec = DynamicsSpec::default();
    let drive = Drive {
        forward: design.forward,
        omega_rad_s: design.omega_rad_s,
        direction: 1,
    };
    for samples in [search_samples, full_samples] {
        c.bench_function(
            &format!("forces and walking, {samples} crank angles (a limit declared)"),
            |b| {
                b.iter(|| {
                    black_box(analyse_forces(
                        black_box(&linkage),
                        Some(at),
                        drive,
                        &spec,
                        None,
                        samples,
                    ))
                })
            },
        );
    }
    let limit = exosynth::dynamics::Limits {
        max_peak_torque_nm: Some(1.0),
        max_hip_vertical_excursion_mm: None,
    };
    c.bench_function(
        &format!("torque limit check as the search does it, {search_samples} crank angles"),
        |b| {
            b.iter(|| {
                black_box(exosynth::dynamics::limit_violation(
                    black_box(&linkage),
                    at,
                    drive,
                    &spec,
                    &limit,
                    search_samples,
                ))
            })
        },
    );
    let b = bodies(&linkage, Some(at), &spec);
    let grid = CrankGrid::uniform(search_samples);
    c.bench_function(
        &format!("crank torque alone, {search_samples} crank angles"),
        |bench| {
            bench.iter(|| {
                black_box(crank_torque(
                    black_box(&linkage),
                    &b,
                    &grid,
                    3.0,
                    9.81,
                    None,
                ))
            })
        },
    );
}

criterion_group!(benches, forces);
criterion_main!(benches);
