//! One simulated stride (a crank turn) of the paper's design walking on the ground, on one
//! core: the forward dynamics with contact of `exosynth simulate`. The target is under a
//! second. `cargo bench --bench ground`.

use criterion::{Criterion, criterion_group, criterion_main};
use exosynth::dynamics::ground::{GroundSpec, Pitch, simulate};
use exosynth::dynamics::{Drive, DynamicsSpec};
use std::hint::black_box;

fn stride(c: &mut Criterion) {
    let d = exosynth::problem::paper_leg();
    let (leg, at) = (d.linkage().unwrap(), d.topology.aligned().unwrap());
    let drive = Drive {
        forward: d.forward,
        omega_rad_s: 3.0,
        direction: 1,
    };
    let mut g = c.benchmark_group("ground");
    g.sample_size(10);
    // the pitch held: the walk completes its turn (with the pitch free it falls at 1.4 s)
    let spec = GroundSpec {
        turns: 1,
        settle_turns: 0,
        pitch: Pitch::Held,
        ..GroundSpec::default()
    };
    g.bench_function("paper design, one stride, pitch held", |b| {
        b.iter(|| {
            let sim = simulate(
                &leg,
                at,
                drive,
                &DynamicsSpec::default(),
                &spec,
                &mut |_| {},
            );
            black_box(sim.map(|s| s.figures.mean_advance_per_turn_mm).ok())
        })
    });
    g.finish();
}

criterion_group!(benches, stride);
criterion_main!(benches);
