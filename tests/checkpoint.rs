//! A simulation stopped at a checkpoint and restored goes on bit for bit as the one never
//! stopped: the same series samples and the same final state (every stage's, compared as the
//! checkpoint bytes of both), with a neighbour-list rebuild and a pore-network rebuild between
//! the checkpoint and the end, saved and restored on 1 and 2 threads.

use sandquake::case::{IntegratorName, NormalLaw, PoreSolverName};
use sandquake::generated_scene;
use sandquake::scene::SceneSpec;
use sandquake::Simulation;

/// The series interval, steps.
const EVERY: u64 = 100;

/// The series samples of the steps after the current one to `total`, every [`EVERY`], as text
/// (Rust prints a float with the shortest digits that read back to the same bits: equal text
/// is equal bits).
fn go_on(sim: &mut Simulation, total: u64) -> Vec<String> {
    let mut out = Vec::new();
    while sim.steps() < total {
        sim.step(EVERY).unwrap();
        out.push(format!("{:?} {:?}", sim.sample(), sim.energy()));
    }
    out
}

/// What a variant's rebuilds were between the checkpoint and the end: (neighbour list, pores).
fn rebuilds(sim: &Simulation) -> (u64, u64) {
    (sim.world().monitor.rebuilds, sim.pores().map_or(0, |p| p.rebuilds))
}

/// Runs `spec` to `total` steps straight, and with a checkpoint at `at`; a saturated scene's
/// water slows the grains, so it runs longer to see both rebuilds after the checkpoint.
fn check(name: &str, spec: SceneSpec, saturated: bool, at: u64, total: u64) {
    let packing = generated_scene::deposit(300, 7);
    let mut reference = Simulation::new(&packing, spec.clone(), 1).unwrap();
    reference.step(at).unwrap();
    let at_checkpoint = rebuilds(&reference);
    let expected = go_on(&mut reference, total);
    let end = rebuilds(&reference);
    assert!(end.0 > at_checkpoint.0, "{name}: no neighbour rebuild between the checkpoint and the end: {at_checkpoint:?} -> {end:?}");
    if saturated {
        assert!(end.1 > at_checkpoint.1, "{name}: no pore rebuild between the checkpoint and the end: {at_checkpoint:?} -> {end:?}");
    }
    let expected_state = reference.checkpoint().unwrap();
    for (saved_on, resumed_on) in [(1, 2), (2, 1)] {
        let mut first = Simulation::new(&packing, spec.clone(), saved_on).unwrap();
        first.step(at).unwrap();
        let bytes = first.checkpoint().unwrap();
        drop(first);
        let mut resumed = Simulation::restore(&bytes, resumed_on).unwrap();
        assert_eq!(resumed.steps(), at);
        assert_eq!(resumed.info().stages, reference.info().stages, "{name}");
        let got = go_on(&mut resumed, total);
        assert_eq!(got.len(), expected.len());
        for (k, (a, b)) in got.iter().zip(&expected).enumerate() {
            assert_eq!(a, b, "{name}, saved on {saved_on} and resumed on {resumed_on} threads: sample {k} after the checkpoint differs");
        }
        assert!(resumed.checkpoint().unwrap() == expected_state, "{name}, saved on {saved_on}, resumed on {resumed_on} threads: the final states differ");
    }
}

#[test]
fn a_restored_dry_run_goes_on_bit_for_bit() {
    check("dry, shaken", generated_scene::spec(true), false, 1200, 3000);
}

#[test]
fn a_restored_saturated_run_goes_on_bit_for_bit() {
    let mut spec = generated_scene::saturated_spec(true);
    // the water holds the grains almost still against each other: a skin of a tenth of the
    // default (1e-5 m, 1 % of a radius) has the neighbour list rebuilt within the run
    spec.broad_phase.skin = 1.0e-5;
    check("saturated, shaken", spec, true, 4000, 12000);
}

#[test]
fn a_restored_run_with_every_kept_state_goes_on_bit_for_bit() {
    // the states the plain scenes do not have: the hysteretic spring's plastic overlap, the
    // predicted integrator's kept velocities, the implicit flow's statistics
    let mut spec = generated_scene::saturated_spec(true);
    spec.contact.normal = NormalLaw::Hysteretic { stiffness: 1.4e5, unloading_ratio: 2.0 };
    spec.integrator = IntegratorName::VelocityVerletPredicted;
    spec.set_dt(5.0e-7);
    spec.broad_phase.skin = 1.0e-5;
    if spec.water.is_some() {
        spec.set_pore_solver(PoreSolverName::Implicit);
    }
    check("hysteretic, predicted, implicit flow", spec, true, 8000, 24000);
}

#[test]
fn a_damaged_checkpoint_is_refused_by_name() {
    let mut sim = Simulation::new(&generated_scene::deposit(300, 7), generated_scene::saturated_spec(true), 1).unwrap();
    sim.step(10).unwrap();
    let bytes = sim.checkpoint().unwrap();
    let e = Simulation::restore(&bytes[..bytes.len() / 2], 1).err().expect("half a checkpoint is refused").to_string();
    assert!(e.contains("check sum"), "{e}");
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 3] ^= 0x10;
    let e = Simulation::restore(&flipped, 1).err().expect("a damaged checkpoint is refused").to_string();
    assert!(e.contains("check sum"), "{e}");
}

#[test]
fn a_restored_large_scene_goes_on_bit_for_bit_through_the_parallel_paths() {
    // 4,000 grains: several contact tiles, and a pore network large enough for its parallel
    // face loops and for running beside the contacts (the 300-grain scenes take the sequential
    // paths on any thread count)
    let packing = generated_scene::deposit(4000, 11);
    for (name, mut spec) in [("dry", generated_scene::spec(true)), ("saturated", generated_scene::saturated_spec(true))] {
        spec.broad_phase.skin = 1.0e-5;
        let (at, total) = (1000, 2000);
        let mut reference = Simulation::new(&packing, spec.clone(), 1).unwrap();
        if let Some(p) = reference.pores() {
            assert!(p.is_large(), "{name}: {} internal faces, not a large network", p.internal_faces());
        }
        reference.step(at).unwrap();
        let before = rebuilds(&reference);
        let expected = go_on(&mut reference, total);
        let after = rebuilds(&reference);
        assert!(
            after.0 > before.0 && (after.1 > before.1 || reference.pores().is_none()),
            "{name}: rebuilds (neighbour list, pores) {before:?} at the checkpoint, {after:?} at the end"
        );
        let mut first = Simulation::new(&packing, spec.clone(), 2).unwrap();
        first.step(at).unwrap();
        let bytes = first.checkpoint().unwrap();
        eprintln!(
            "{name}: checkpoint of {} particles: {} bytes, {:.0} a particle",
            packing.position.len(),
            bytes.len(),
            bytes.len() as f64 / packing.position.len() as f64
        );
        let mut resumed = Simulation::restore(&bytes, 2).unwrap();
        drop(first);
        assert_eq!(go_on(&mut resumed, total), expected, "{name}: the series after the checkpoint differ");
        assert!(resumed.checkpoint().unwrap() == reference.checkpoint().unwrap(), "{name}: the final states differ");
    }
}

#[test]
fn a_checkpoint_of_another_build_is_refused_by_name() {
    let sim = Simulation::new(&generated_scene::deposit(300, 7), generated_scene::spec(true), 1).unwrap();
    let bytes = sim.checkpoint().unwrap();
    // the head names the source hash: change one of its digits and seal it again
    let at = bytes.windows(16).position(|w| w == sandquake::SOURCE_HASH.as_bytes()).expect("the head names the source");
    let mut other = bytes[..bytes.len() - 8].to_vec();
    other[at] = if other[at] == b'0' { b'1' } else { b'0' };
    let other = sandquake::codec::finish(other);
    let e = Simulation::restore(&other, 1).err().expect("another build's checkpoint is refused").to_string();
    assert!(e.contains("resumes with the build that wrote it") && e.contains(sandquake::SOURCE_HASH), "{e}");
}

#[test]
fn an_implicit_run_restored_at_every_step_goes_on_bit_for_bit_through_its_refactorisations() {
    // The reconsolidating ground (the implicit solver with its warm start and lagged factor,
    // which after a load is rebuilt from its matrix only when used; its factor drifts as the
    // shaken gaps change: about one refactorisation in 50 steps): a run restored from its own
    // checkpoint before every step must be the run never stopped, whichever step it refactors at
    // (a resumed run decides it on the same counts).
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ground/small_loose_sine_reconsolidating.toml");
    let case = sandquake::case::Case::from_path_with(&path, &[]).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
    let steps = 300;
    let mut reference = sandquake_run::prepare::simulation(&case, &packing, 1).unwrap();
    let mut sim = Simulation::restore(&reference.checkpoint().unwrap(), 1).unwrap();
    reference.step(steps).unwrap();
    let pores = reference.pores().unwrap();
    let (solves, _, _) = pores.solver_stats();
    let (factorizations, refused) = pores.factor_stats();
    // (one factorisation after each network rebuild; the others are the drift's)
    eprintln!("{factorizations} factorisations in {solves} solves, {} network rebuilds", pores.rebuilds);
    assert!(
        !refused && factorizations >= pores.rebuilds + 3,
        "{factorizations} factorisations, {} rebuilds: too few refactorisations for drift",
        pores.rebuilds
    );
    for _ in 0..steps {
        sim = Simulation::restore(&sim.checkpoint().unwrap(), 1).unwrap();
        sim.step(1).unwrap();
    }
    assert_eq!(sim.pores().unwrap().factor_stats(), reference.pores().unwrap().factor_stats());
    assert_eq!(sim.pores().unwrap().solver_stats(), reference.pores().unwrap().solver_stats());
    assert!(sim.checkpoint().unwrap() == reference.checkpoint().unwrap(), "the restored run's state differs");
}
