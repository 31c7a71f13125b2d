//! Invariants of whole scenes: energy, determinism across threads, the guard, stage selection.

mod common;
use common::*;
use sandquake::case::PackingFile;
use sandquake::packing::{initial_arrangement, Role};
use sandquake::simulation::Start;
use sandquake::{generated_scene, Error, Simulation, Vec2};

fn paper_packing_spec() -> PackingFile {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/paper/packing.toml");
    sandquake::case::parse_toml(&std::fs::read_to_string(path).unwrap(), path).unwrap()
}

#[test]
fn energy_is_conserved_without_damping_or_friction() {
    // The paper's loose initial rows falling into a rigid frame under gravity: hundreds of
    // collisions. Linear springs, no dashpots, no friction: kinetic + gravitational + spring
    // energy is conserved up to the O(dt^2) error of velocity Verlet.
    let st = initial_arrangement(&paper_packing_spec());
    let s = spec(linear(1.4e5), frictionless(), undamped(), 9.81, 2.0e-7);
    let mut sim = Simulation::new(&st, s, 1).unwrap();
    let e0 = sim.energy();
    let total0 = e0.kinetic + e0.potential;
    let mut ke_max = 0.0f64;
    let mut worst = 0.0f64;
    for _ in 0..250 {
        sim.step(1000).unwrap();
        let e = sim.energy();
        ke_max = ke_max.max(e.kinetic);
        worst = worst.max((e.kinetic + e.potential - total0).abs());
    }
    // 0.05 s: the grains have fallen and collided (kinetic energy is large)
    assert!(ke_max > 1e-6, "grains should have gained kinetic energy, got {ke_max}");
    // Bound: 1e-4 of the largest kinetic energy reached (measured: 3e-5).
    eprintln!("energy error {worst:e} J, peak kinetic energy {ke_max:e} J");
    assert!(worst < 1e-4 * ke_max, "energy error {worst:e} J against peak kinetic energy {ke_max:e} J");
}

#[test]
fn same_numbers_with_one_two_and_three_threads() {
    // 3,000 grains and the frame: several tiles of 1,024 particles for the contact pass, run in parallel, with
    // cross pairs between them; with both kernels of the contact stage (the predicted
    // integrator's carries the per-pair onset flag).
    use sandquake::case::IntegratorName::*;
    let st = generated_scene::deposit(3000, 7);
    for integrator in [VelocityVerlet, VelocityVerletPredicted] {
        let run = |threads| {
            let mut spec = generated_scene::spec(true);
            spec.integrator = integrator;
            if matches!(integrator, VelocityVerletPredicted) {
                spec.set_dt(5.0e-7); // half of its limit here, as `dt = "auto"` takes
            }
            let mut sim = Simulation::new(&st, spec, threads).unwrap();
            sim.step(400).unwrap();
            assert!(sim.contacts().pairs.len() > 4096);
            let p = &sim.world().particles;
            (p.position.clone(), p.velocity.clone(), p.angular_velocity.clone(), sim.energy().dissipated)
        };
        let one = run(1);
        assert_eq!(one, run(2), "{integrator:?}: 2 threads differ from 1");
        assert_eq!(one, run(3), "{integrator:?}: 3 threads differ from 1");
    }
}

#[test]
fn guard_stops_a_too_fast_particle_with_a_diagnosis() {
    let r = 1.0e-3;
    let mut st = state(vec![Vec2::new(0.0, 0.0), Vec2::new(5.0e-3, 0.0)], vec![r, r], vec![Role::Free, Role::Free]);
    st.velocity[1] = Vec2::new(-2.0e3, 0.0); // 2 mm per microsecond step: twice the radius
    let mut sim = Simulation::new(&st, spec(linear(1.4e5), frictionless(), undamped(), 0.0, 1.0e-6), 1).unwrap();
    match sim.step(10) {
        Err(Error::BlowUp { step, particle, quantity, value, limit, .. }) => {
            assert_eq!(step, 1);
            assert_eq!(particle, 1);
            assert!(quantity.contains("displacement"), "{quantity}");
            assert!(value > limit);
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
}

#[test]
fn guard_catches_an_unstable_time_step_before_any_nan() {
    // dt 1.01 times the stability limit of a grain between two fixed disks (2 sqrt(m/k); the
    // pair limit `check` uses is sqrt(2) smaller), forced with allow_unstable: the oscillation
    // grows over many steps until the guard stops it, naming step and particle.
    let r = 1.0e-3;
    // A grain squeezed between two fixed disks, so it cannot escape the growing oscillation.
    let st = state(
        vec![Vec2::new(1.0e-6, 0.0), Vec2::new(-2.0 * r + 1.0e-6, 0.0), Vec2::new(2.0 * r - 1.0e-6, 0.0)],
        vec![r, r, r],
        vec![Role::Free, Role::Bottom, Role::Bottom],
    );
    let mut s = spec(linear(1.4e5), frictionless(), undamped(), 0.0, 1.0e-6);
    let m = sandquake::particles::MassModel::Sphere.mass_inertia(2700.0, r).0;
    let limit = 2.0 * (m / 1.4e5f64).sqrt();
    s.set_dt(1.01 * limit);
    let refused = Simulation::new(&st, s.clone(), 1);
    assert!(matches!(&refused, Err(Error::Unstable(msg)) if msg.contains("normal contact")), "{:?}", refused.err());
    s.allow_unstable();
    let mut sim = Simulation::new(&st, s, 1).unwrap();
    assert!(!sim.info().warnings.is_empty());
    let err = sim.step(100_000).unwrap_err();
    eprintln!("{err}");
    match &err {
        Error::BlowUp { quantity, value, step, particle, .. } => {
            assert!(*step > 5, "the instability needs some steps to grow, stopped at {step}");
            assert_eq!(*particle, 0);
            assert!(value.is_finite(), "caught before the values became non-finite");
            assert!(quantity.contains("overlap") || quantity.contains("displacement"), "{quantity}");
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
    assert!(err.to_string().contains("step"), "{err}");
}

#[test]
fn frictionless_scene_integrates_no_rotation_and_still_scene_has_no_motion_stage() {
    let st = initial_arrangement(&paper_packing_spec());
    let sim = Simulation::new(&st, spec(linear(1.4e5), frictionless(), undamped(), 9.81, 1.0e-6), 1).unwrap();
    let stages = &sim.info().stages;
    assert!(!stages.contains(&"ground_motion"), "{stages:?}");
    assert!(!stages.contains(&"wall_shear"), "rigid walls have no shear springs: {stages:?}");
    assert!(!sim.info().law.rotates);
    let mut sim = sim;
    sim.step(2000).unwrap();
    assert!(sim.world().particles.angular_velocity.iter().all(|w| *w == 0.0));
    assert!(sim.world().torque.iter().all(|t| *t == 0.0));
}

/// The predicted integrator is stable to its limit but accurate only well below it: a scene
/// set above 0.6 of the limit carries a warning (printed by `check` and `run`), one at half of it
/// none.
#[test]
fn predicted_integrator_near_its_limit_is_warned_about() {
    let (case, packing) = paper_case("case2");
    let warned = |dt: f64| {
        let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
        spec.integrator = sandquake::case::IntegratorName::VelocityVerletPredicted;
        spec.set_dt(dt);
        // the warning is the scene's, at its build: no equilibrium start (near its limit the
        // predicted integrator does not relax to 1e-3 within the case's 1 s)
        spec.start = None;
        let sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
        sim.info().warnings.iter().any(|w| w.contains("predicted integrator's limit"))
    };
    // the paper's dt is 0.95 of the predicted limit on this packing (1.05e-6 s)
    assert!(warned(1.0e-6));
    assert!(!warned(5.0e-7));
}

#[test]
fn saturated_numbers_do_not_depend_on_the_thread_count_through_rebuilds_and_implicit_solves() {
    // A saturated shaking scene of 6,000 grains, over 8192 internal pore faces (the parallel
    // contact tiles, integrator loops and face advance), through neighbour and pore rebuilds (every 100 steps) and
    // pressure remaps, with the explicit and the implicit pore solver: positions, velocities,
    // pressures and the ledger are the same bits with 1, 2 and 3 threads.
    // Both pore forces: Eq. 3's arcs with the gap work booked, and the energy gradient.
    use sandquake::case::{PoreForceName, PoreSolverName};
    let st = generated_scene::deposit(6000, 7);
    for (solver, pore_force) in
        [(PoreSolverName::Explicit, PoreForceName::Arcs), (PoreSolverName::Implicit, PoreForceName::Arcs), (PoreSolverName::Explicit, PoreForceName::Gradient)]
    {
        let run = |threads| {
            let mut spec = generated_scene::saturated_spec(true);
            spec.set_pore_solver(solver);
            let w = spec.pore_settings_mut().unwrap();
            w.gradient_force = pore_force == PoreForceName::Gradient;
            w.rebuild_interval = 100;
            let mut sim = Simulation::new(&st, spec, threads).unwrap();
            sim.step(300).unwrap();
            assert!(sim.contacts().pairs.len() > 4096);
            let pores = sim.pores().unwrap();
            assert!(pores.rebuilds >= 3, "{} pore rebuilds", pores.rebuilds);
            assert!(pores.internal_faces() > 8192, "{} internal faces", pores.internal_faces());
            let p = &sim.world().particles;
            let e = sim.energy();
            (p.position.clone(), p.velocity.clone(), pores.pressure().to_vec(), pores.water().to_vec(), e.dissipated, e.potential)
        };
        let one = run(1);
        assert_eq!(one, run(2), "{solver:?}, {pore_force:?}: 2 threads differ from 1");
        assert_eq!(one, run(3), "{solver:?}, {pore_force:?}: 3 threads differ from 1");
    }
}

#[test]
fn a_contact_error_leaves_the_same_pore_state_on_one_and_two_threads() {
    // On two threads a large pore network's geometry runs beside the contact stage, so when the
    // contacts fail it has already been brought to the step's positions: one thread must leave
    // the same state. A grain pushed onto its neighbour makes the next step's overlap too large.
    let st = generated_scene::deposit(6000, 7);
    let run = |threads| {
        let mut sim = Simulation::new(&st, generated_scene::saturated_spec(true), threads).unwrap();
        sim.step(20).unwrap();
        assert!(sim.pores().unwrap().is_large());
        {
            let (_, world) = sim.parts_mut();
            let [i, j] = world.neighbors.pairs[world.neighbors.pairs.len() / 2];
            let (i, j) = (i as usize, j as usize);
            world.particles.position[i] = world.particles.position[j] + Vec2::new(1.0e-5, 0.0);
        }
        let err = sim.step(1).expect_err("the overlap guard should stop the step");
        assert!(format!("{err}").contains("overlap"), "{err}");
        let pores = sim.pores().unwrap();
        (pores.area().to_vec(), pores.pressure().to_vec(), pores.water().to_vec(), pores.rebuilds)
    };
    let one = run(1);
    assert_eq!(one, run(2), "the pore state after a contact error differs between 1 and 2 threads");
}
