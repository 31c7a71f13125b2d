//! Criterion benches of the full step on the generated shaking scene (the LAMMPS peer's scene,
//! see `sandquake::bench_scene`), at N = 239 (the paper's size), 2,000 and 20,000 grains, on one
//! thread: dry, and (239 and 20,000) saturated with the paper's undrained pore water on the same
//! settled packing. Throughput is in grain-steps per second.
//!
//! The `paper` group times the paper's own scenes on the shared settled packing: case 2 (dry)
//! against case 1 (saturated, undrained), the same 239 grains and the same sine, 1,000 steps each
//! from the start of the shaking (case 1 after its initial relaxation): the fair "same packing"
//! comparison, where both keep the packing's contacts (the generated bench scene's dry variant
//! flies apart under 1.8 g and keeps half the contacts of the saturated one).
//!
//! `cargo bench -p sandquake-benches` (or `sandquake bench --particles N --steps S [--saturated]`
//! for one line).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sandquake::packing::PackingState;
use sandquake::{bench_scene, Simulation};
use std::time::Duration;

fn settled(n: usize, settle_steps: u64) -> PackingState {
    let packing = bench_scene::deposit(n, 12345);
    let mut settle = Simulation::new(&packing, bench_scene::spec(false), 1).expect("settle scene");
    settle.step(settle_steps).expect("settling");
    settle.packing_state(&packing.role)
}

fn full_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(10).measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    for &(n, steps, saturated) in &[(239usize, 1000u64, true), (2000, 200, false), (20000, 20, true)] {
        let state = settled(n, 10_000);
        group.throughput(Throughput::Elements(n as u64 * steps));
        let mut dry = Simulation::new(&state, bench_scene::spec(true), 1).expect("dry scene");
        group.bench_with_input(BenchmarkId::new("dry", n), &steps, |b, &steps| b.iter(|| dry.step(steps).expect("step")));
        if saturated {
            let mut wet = Simulation::new(&state, bench_scene::saturated_spec(true), 1).expect("saturated scene");
            group.bench_with_input(BenchmarkId::new("saturated", n), &steps, |b, &steps| b.iter(|| wet.step(steps).expect("step")));
        }
    }
    group.finish();
}

fn paper_cases(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper");
    group.sample_size(10).measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    let steps = 1000u64;
    group.throughput(Throughput::Elements(239 * steps));
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/paper");
    for (name, file) in [("case2_dry", "case2.toml"), ("case1_saturated", "case1.toml")] {
        let case = sandquake::case::Case::from_path(&root.join(file)).expect("paper case file");
        let (packing, _) = sandquake_io::packing_cache::load_or_settle(&case, 1, |_, _| {}).expect("settled packing");
        let mut sim = Simulation::from_case(&case, &packing, 1).expect("paper scene");
        group.bench_with_input(BenchmarkId::new(name, 239), &steps, |b, &steps| b.iter(|| sim.step(steps).expect("step")));
    }
    group.finish();
}

criterion_group!(benches, full_step, paper_cases);
criterion_main!(benches);
