//! Criterion benches of the full step on the generated dry shaking scene (the LAMMPS peer's
//! scene, see `sandquake::bench_scene`), at N = 239 (the paper's size), 2,000 and 20,000 grains,
//! on one thread. Throughput is in grain-steps per second.
//!
//! `cargo bench -p sandquake-benches` (or `sandquake bench --particles N --steps S` for one line).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sandquake::{bench_scene, Simulation};
use std::time::Duration;

fn settled(n: usize, settle_steps: u64) -> Simulation {
    let packing = bench_scene::deposit(n, 12345);
    let mut settle = Simulation::new(&packing, bench_scene::spec(false), 1).expect("settle scene");
    settle.step(settle_steps).expect("settling");
    let state = settle.packing_state(&packing.role);
    Simulation::new(&state, bench_scene::spec(true), 1).expect("shaking scene")
}

fn full_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("dry_step");
    group.sample_size(10).measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    for &(n, steps) in &[(239usize, 1000u64), (2000, 200), (20000, 20)] {
        let mut sim = settled(n, 10_000);
        group.throughput(Throughput::Elements(n as u64 * steps));
        group.bench_with_input(BenchmarkId::from_parameter(n), &steps, |b, &steps| b.iter(|| sim.step(steps).expect("step")));
    }
    group.finish();
}

criterion_group!(benches, full_step);
criterion_main!(benches);
