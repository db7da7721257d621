//! One full cycle of the paper's leg: every joint at N crank angles, and the full-turn check.
//!
//! Run: `cargo bench --bench cycle`. Setup (building the linkage, the angle table and the
//! buffers) is outside the timed part; the timed part allocates nothing.

use criterion::{Criterion, criterion_group, criterion_main};
use exosynth::linkage::{CrankGrid, Cycle};
use std::hint::black_box;

fn cycle(c: &mut Criterion) {
    let leg = exosynth::problem::paper_leg()
        .linkage()
        .expect("the paper's leg is valid");
    for n in [50usize, 360] {
        let grid = CrankGrid::uniform(n);
        let mut buf = Cycle::default();
        leg.simulate_into(&grid, &mut buf);
        c.bench_function(&format!("leg cycle, {n} crank angles"), |b| {
            b.iter(|| {
                leg.simulate_into(black_box(&grid), &mut buf);
                black_box(buf.joint(n - 1, 7))
            })
        });
        c.bench_function(
            &format!("leg cycle + full-turn check, {n} crank angles"),
            |b| {
                b.iter(|| {
                    leg.simulate_into(black_box(&grid), &mut buf);
                    black_box(leg.check_turn(&grid, &buf))
                })
            },
        );
    }
}

criterion_group!(benches, cycle);
criterion_main!(benches);
