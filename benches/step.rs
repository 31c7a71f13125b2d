//! Criterion benches of the full step on the generated shaking scene (the LAMMPS peer's scene,
//! see `sandquake::generated_scene`), at N = 239 (the paper's size), 2,000 and 20,000 grains, on one
//! thread: dry, and (239 and 20,000) saturated with the paper's undrained pore water on the same
//! settled packing. Throughput is in grain-steps per second.
//!
//! The `paper` group times the paper's own scenes on the shared settled packing: case 2 (dry)
//! against case 1 (saturated, undrained), the same 239 grains and the same sine, 1,000 steps each
//! from the start of the shaking (case 1 after its initial relaxation): the fair "same packing"
//! comparison, where both keep the packing's contacts (the generated bench scene's dry variant
//! flies apart under 1.8 g and keeps half the contacts of the saturated one).
//!
//! The `stage` group times single stages on the settled saturated scene at N = 239 and 20,000:
//! the contact forces, the neighbour-list rebuild, the pore stage with the explicit and with
//! the implicit flow (areas, pressures, forces, Darcy flow; no rebuild), and the pore network's
//! rebuild (triangulation, faces, pressure remap).
//!
//! The `simd` group times the contact stage on the settled saturated scene at N = 20,000 with
//! each pair kernel this processor runs (scalar, SSE2, AVX2; the same bits,
//! `tests/simd_identity.rs`), side by side in one sitting.
//!
//! `cargo bench -p sandquake-benches` (or `sandquake bench --particles N --steps S [--saturated]
//! [--timings]` for one line).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sandquake::packing::PackingState;
use sandquake::{generated_scene, Simulation};
use std::time::Duration;

fn settled(n: usize, settle_steps: u64) -> PackingState {
    let packing = generated_scene::deposit(n, 12345);
    let mut settle = Simulation::new(&packing, generated_scene::spec(false), 1).expect("settle scene");
    settle.step(settle_steps).expect("settling");
    settle.packing_state()
}

fn full_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(10).measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    for &(n, steps, saturated) in &[(239usize, 1000u64, true), (2000, 200, false), (20000, 20, true)] {
        let state = settled(n, 10_000);
        group.throughput(Throughput::Elements(n as u64 * steps));
        let mut dry = Simulation::new(&state, generated_scene::spec(true), 1).expect("dry scene");
        group.bench_with_input(BenchmarkId::new("dry", n), &steps, |b, &steps| b.iter(|| dry.step(steps).expect("step")));
        if saturated {
            let mut wet = Simulation::new(&state, generated_scene::saturated_spec(true), 1).expect("saturated scene");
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
        let mut sim = sandquake_run::prepare::simulation(&case, &packing, 1).expect("paper scene");
        group.bench_with_input(BenchmarkId::new(name, 239), &steps, |b, &steps| b.iter(|| sim.step(steps).expect("step")));
    }
    group.finish();
}

fn stages(c: &mut Criterion) {
    use sandquake::case::PoreSolverName;
    use sandquake::stage::ForceStage;
    let mut group = c.benchmark_group("stage");
    group.sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    for n in [239usize, 20000] {
        let state = settled(n, 10_000);
        group.throughput(Throughput::Elements(n as u64));
        for solver in [PoreSolverName::Explicit, PoreSolverName::Implicit] {
            let mut spec = generated_scene::saturated_spec(true);
            spec.set_pore_solver(solver);
            let w = spec.pore_settings_mut().expect("saturated");
            w.rebuild_interval = u64::MAX; // time the stage, not its rebuilds
            w.rebuild_displacement = f64::INFINITY;
            let mut sim = Simulation::new(&state, spec, 1).expect("saturated scene");
            sim.step(10).expect("step");
            let (step, world) = sim.parts_mut();
            let kept = step.integrator.kept().clone();
            let name = match solver {
                PoreSolverName::Explicit => "pores_explicit",
                PoreSolverName::Implicit => "pores_implicit",
            };
            let pores = step.pores.as_mut().expect("pore stage");
            group.bench_with_input(BenchmarkId::new(name, n), &(), |b, _| b.iter(|| pores.add_forces(world, &kept).expect("pores")));
            if solver == PoreSolverName::Explicit {
                group.bench_with_input(BenchmarkId::new("pore_rebuild", n), &(), |b, _| b.iter(|| pores.rebuild(&world.particles, world.ground.displacement)));
                group.bench_with_input(BenchmarkId::new("contacts", n), &(), |b, _| b.iter(|| step.contacts.add_forces(world, &kept).expect("contacts")));
                group.bench_with_input(BenchmarkId::new("neighbor_rebuild", n), &(), |b, _| b.iter(|| step.broad_phase.rebuild(world)));
            }
        }
    }
    group.finish();
}

fn simd_choices(c: &mut Criterion) {
    use sandquake::contact::{set_simd, Simd};
    let mut group = c.benchmark_group("simd");
    group.sample_size(20).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    let n = 20000usize;
    let state = settled(n, 10_000);
    group.throughput(Throughput::Elements(n as u64));
    let mut spec = generated_scene::saturated_spec(true);
    let w = spec.pore_settings_mut().expect("saturated");
    w.rebuild_interval = u64::MAX; // time the contacts, not the network's rebuilds
    w.rebuild_displacement = f64::INFINITY;
    let mut sim = Simulation::new(&state, spec, 1).expect("saturated scene");
    sim.step(10).expect("step");
    let (step, world) = sim.parts_mut();
    let kept = step.integrator.kept().clone();
    for simd in Simd::ALL.into_iter().filter(|s| s.available()) {
        set_simd(simd).expect("available");
        group.bench_with_input(BenchmarkId::new(format!("contacts_{}", simd.name()), n), &(), |b, _| {
            b.iter(|| step.contacts.add_forces(world, &kept).expect("contacts"))
        });
    }
    group.finish();
}

criterion_group!(benches, full_step, paper_cases, stages, simd_choices);
criterion_main!(benches);
