//! The energy ledger (kinetic + potential + dissipated against the work input) on small scenes
//! where every term is known: it must close to the time-integration error.

mod common;
use common::*;
use sandquake::packing::Role;
use sandquake::simulation::Start;
use sandquake::{Simulation, Vec2};

/// Two equal free disks approaching head-on at `v0` each; runs `steps` steps.
fn head_on(spec: sandquake::scene::SceneSpec, v0: f64, steps: u64) -> Simulation {
    let r = 1.0e-3;
    let gap = 1.0e-6;
    let mut st = state(vec![Vec2::new(-r - gap, 0.0), Vec2::new(r + gap, 0.0)], vec![r, r], vec![Role::Free, Role::Free]);
    st.velocity = vec![Vec2::new(v0, 0.0), Vec2::new(-v0, 0.0)];
    let mut sim = Simulation::new(&st, spec, 1).unwrap();
    sim.step(steps).unwrap();
    sim
}

fn report(label: &str, sim: &Simulation) {
    let e = sim.energy();
    eprintln!(
        "{label}: kinetic {:.6e} potential {:.6e} dissipated {:.6e} work {:.6e} residual {:.3e} ({:.3e})",
        e.kinetic,
        e.potential,
        e.dissipated,
        e.work_input,
        sim.energy_residual(),
        sim.energy_residual_relative()
    );
}

#[test]
fn energy_ledger_closes_for_an_elastic_collision() {
    let sim = head_on(spec(linear(1.4e5), frictionless(), undamped(), 0.0, 1e-7), 0.1, 20_000);
    report("elastic", &sim);
    let e = sim.energy();
    let e0 = 2.0 * 0.5 * sandquake::particles::MassModel::Sphere.mass_inertia(2700.0, 1e-3).0 * 0.01;
    // velocity Verlet through a contact that switches on and off: 5.5e-5 relative at this dt
    assert!((e.kinetic - e0).abs() < 2e-4 * e0, "the disks separate with their energy");
    // nothing dissipated: the residual is exactly the kinetic energy error
    assert!((sim.energy_residual() - (e.kinetic - e0)).abs() < 1e-9 * e0);
}

#[test]
fn energy_ledger_books_the_dashpot_loss_at_the_full_step_velocity() {
    // The dashpot acts at the velocity of the force evaluation (the half-kicked one), but the
    // integrator changes the kinetic energy by its force times the full-step velocity; booked at
    // the latter, the dashpot's loss is the integrator's own and the residual is only the
    // springs' bounded second-order error: it falls four times per halving of dt.
    let e0 = 2.0 * 0.5 * sandquake::particles::MassModel::Sphere.mass_inertia(2700.0, 1e-3).0 * 0.01;
    let residual = |dt: f64| {
        let sim = head_on(spec(linear(1.4e5), frictionless(), dashpot(0.5, 0.0), 0.0, dt), 0.1, (2e-3 / dt) as u64);
        report(&format!("dashpot dt {dt:e}"), &sim);
        assert!(sim.energy().dissipated > 0.5 * e0, "a lossy collision");
        sim.energy_residual() / e0
    };
    let (coarse, fine) = (residual(1e-7), residual(5e-8));
    assert!(coarse.abs() < 5e-5, "{coarse}");
    let ratio = coarse / fine;
    assert!((3.0..5.5).contains(&ratio), "second order: {ratio}");
}

#[test]
fn energy_ledger_books_the_plastic_loss() {
    let sim = head_on(spec(hysteretic(1.4e5, 4.0), frictionless(), undamped(), 0.0, 1e-7), 0.1, 20_000);
    report("hysteretic", &sim);
    let e = sim.energy();
    let e0 = 2.0 * 0.5 * sandquake::particles::MassModel::Sphere.mass_inertia(2700.0, 1e-3).0 * 0.01;
    // restitution sqrt(k1/k2) = 1/2: three quarters of the energy is lost
    assert!((e.dissipated - 0.75 * e0).abs() < 1e-3 * e0);
    assert!(sim.energy_residual().abs() < 1e-3 * e0);
}

#[test]
fn energy_ledger_books_friction_on_a_sliding_disk() {
    // a disk resting on two fixed disks (a ground), launched sideways: friction stops it
    let r = 1.0e-3;
    let x = [Vec2::new(0.0, 2.0 * r * 0.866), Vec2::new(-r, 0.0), Vec2::new(r, 0.0), Vec2::new(3.0 * r, 0.0), Vec2::new(5.0 * r, 0.0)];
    let mut st = state(x.to_vec(), vec![r; 5], vec![Role::Free, Role::Bottom, Role::Bottom, Role::Bottom, Role::Bottom]);
    st.velocity[0] = Vec2::new(0.05, 0.0);
    let mut sim = Simulation::new(&st, spec(linear(1.4e5), coulomb(3.5e4, 0.3), dashpot(0.5, 0.1), 9.81, 2e-7), 1).unwrap();
    // The disk starts in contact and approaching the right ground disk, so the first half kick
    // carries a dashpot force: the ledger, which starts after the force evaluation at t = 0,
    // books it at a whole step (a start-up term of order eta v^2 dt, here 5e-11 J, first order
    // in dt). A packing at rest has none. What the slide itself adds must be small: it is first
    // order in dt too (the slip's booking pairs the capped force with the full-step velocity
    // while the spring's energy follows the half-step slip), 2.3e-3 of the loss at this dt.
    sim.step(50).unwrap();
    let start_up = sim.energy_residual();
    sim.step(50_000 - 50).unwrap();
    report("friction", &sim);
    let e = sim.energy();
    assert!(e.dissipated > 0.0);
    eprintln!("start-up residual {start_up:.3e} J, added while sliding {:.3e} J", sim.energy_residual() - start_up);
    // the initial kinetic energy 1.4e-8 J goes to friction, the dashpots and the settling
    assert!((sim.energy_residual() - start_up).abs() < 5e-3 * e.dissipated, "{}", sim.energy_residual_relative());
    assert!(start_up.abs() < 1e-2 * e.dissipated);
}

/// A free grain in static water (no pore network), no gravity, in a shaken scene: the water
/// accelerates with the ground, and its buoyancy (the Froude-Krylov force) gives the grain
/// exactly (rho_w/rho) of the ground's velocity; the work booked for it is the grain's kinetic
/// energy. With `accelerates_with_ground = false` the grain stays at rest.
#[test]
fn shaken_static_water_carries_a_free_grain_with_its_displaced_mass() {
    let r = 1.0e-3;
    let st = state(vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, -0.05)], vec![r, r], vec![Role::Free, Role::Bottom]);
    let run = |accelerates: bool| {
        let mut s = spec(linear(1.4e5), frictionless(), undamped(), 0.0, 1e-6);
        s.water = Some(sandquake::case::Water { density: 1000.0, accelerates_with_ground: accelerates, initial_relaxation: 0.0, network: None });
        s.motion = sandquake::ground_motion::GroundMotion::sine(18.0, 50.0, 0.0, 0.2, 0.01);
        let mut sim = Simulation::new(&st, s, 1).unwrap();
        sim.step(13_000).unwrap(); // t = 13 ms: mid-cycle, the ground moving
        sim
    };
    let sim = run(true);
    let ground_velocity = sim.world().ground.velocity;
    let v = sim.world().particles.velocity[0];
    let fraction = 1000.0 / 2700.0;
    eprintln!("grain {:?}, ground {ground_velocity}", v);
    assert!(ground_velocity.abs() > 0.02, "the ground is moving");
    assert!((v.x - fraction * ground_velocity).abs() < 1e-6 * ground_velocity.abs(), "grain velocity {} vs {}", v.x, fraction * ground_velocity);
    assert_eq!(v.y, 0.0);
    let e = sim.energy();
    report("shaken water", &sim);
    assert!(e.kinetic > 0.0 && (e.work_input - e.kinetic).abs() < 1e-6 * e.kinetic, "work {} vs kinetic {}", e.work_input, e.kinetic);
    let still = run(false);
    assert_eq!(still.world().particles.velocity[0], Vec2::zeros());
}

/// Case 1 for 0.02 s, with and without booking the water's work on the pores' open-gap
/// segments (the straight part of a pore boundary between two grains not touching, which
/// Eq. 3's force leaves out).
#[test]
fn saturated_ledger_closes_once_the_gap_segments_work_is_booked() {
    let (case, packing) = paper_case("case1");
    let run = |book: bool| {
        let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
        spec.pore_settings_mut().unwrap().ledger_gap_work = book;
        let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
        sim.step(20_000).unwrap();
        report(if book { "case 1, gap work booked" } else { "case 1, gap work not booked" }, &sim);
        (sim.energy_residual_relative(), sim.pores().unwrap().gap_work(), sim.energy().work_input)
    };
    let (booked, gap_work, work_input) = run(true);
    let (unbooked, unbooked_gap_work, _) = run(false);
    assert_eq!(unbooked_gap_work, 0.0);
    // booked, the balance closes to the integration error (measured 1.1e-6 here); the booking
    // does not change the dynamics, so without it the residual is the gap work itself: Eq. 3
    // puts energy into the grains that the water did not give up
    assert!(booked.abs() < 1e-4, "booked: {booked:e}");
    assert!(unbooked.abs() > 30.0 * booked.abs(), "unbooked {unbooked:e} against booked {booked:e}");
    assert!(gap_work < 0.0 && gap_work.abs() > 0.05 * work_input.abs(), "gap work {gap_work:e} J/m against work input {work_input:e}");
    // with the energy-conserving pore force (minus the water energy's gradient) there is no gap
    // work to book, and the balance closes by itself
    let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
    let w = spec.pore_settings_mut().unwrap();
    w.gradient_force = true;
    w.ledger_gap_work = false;
    let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
    sim.step(20_000).unwrap();
    report("case 1, gradient pore force", &sim);
    assert_eq!(sim.pores().unwrap().gap_work(), 0.0);
    assert!(sim.energy_residual_relative().abs() < 1e-4, "gradient force: {:e}", sim.energy_residual_relative());
}

/// Case 1's ledger over 0.02 s of shaking at dt and dt / 4, velocity Verlet: second order,
/// the residual 16 times smaller (a first-order term would make it 4). Two first-order terms
/// appeared only while the frame moved, and this guards both: the ground particles' velocity in
/// the force stages was the step end's, half a step ahead of the grains' drift velocities (seen
/// alone with the energy-conserving pore force, sealed pores and no gap work); and the water's
/// work on the gap segments was booked at the drift velocities, half a step behind the
/// positions and pressures (Eq. 3's force, as the case file has it).
#[test]
fn saturated_ledger_is_second_order_while_the_frame_moves() {
    let (case, packing) = paper_case("case1");
    let residual = |dt: f64, sealed_gradient: bool| {
        let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
        spec.set_dt(dt);
        if sealed_gradient {
            let w = spec.pore_settings_mut().unwrap();
            w.gradient_force = true;
            w.ledger_gap_work = false;
            w.conductance = sandquake::case::Conductance::Paper { open: 0.0, contact: 0.0, frame: 0.0 };
        }
        let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
        sim.step((0.02 / dt).round() as u64).unwrap();
        sim.energy_residual_relative()
    };
    for sealed_gradient in [false, true] {
        let (coarse, fine) = (residual(1.0e-6, sealed_gradient), residual(2.5e-7, sealed_gradient));
        eprintln!("case 1 (sealed, gradient force: {sealed_gradient}): residual {coarse:e} at 1e-6 s, {fine:e} at 2.5e-7 s");
        // measured: 1.1e-6 and 3.6e-8 (Eq. 3); 1.4e-6 and 6.8e-8 (sealed, gradient force).
        // Before the two fixes 2.0e-5 and 5.4e-6 (Eq. 3); with the gap work's fixed but not the
        // ground's velocity, 1.5e-5 and 4.2e-6
        assert!(coarse.abs() < 5e-6, "residual {coarse:e} at 1e-6 s");
        assert!(coarse.abs() > 8.0 * fine.abs(), "falls {} times for a quarter of the step", coarse.abs() / fine.abs());
    }
}

/// The oblique impact of [`oblique_impact_scene`] at `ratio` times its normal speed of slip,
/// with a Coulomb spring (mu 0.5), a tangential dashpot of 0.2 N s/m and the predicted
/// integrator, touching at `phase` of a step (0.37: the first step's dashpot share is then about
/// 1.13 of its force; 0.8: about 0.7): the ledger's residual, relative to the energy turned over,
/// once the disk has left the floor.
fn oblique_impact_residual(dt: f64, ratio: f64, phase: f64) -> f64 {
    oblique_impact_residual_with(dt, ratio, phase, coulomb(3.5e4, 0.5), 0.2, sandquake::case::IntegratorName::VelocityVerletPredicted)
}

/// [`oblique_impact_residual`] with a given tangential law, tangential dashpot (N s/m) and
/// integrator.
fn oblique_impact_residual_with(
    dt: f64,
    ratio: f64,
    phase: f64,
    tangential: sandquake::case::TangentialLaw,
    eta_t: f64,
    integrator: sandquake::case::IntegratorName,
) -> f64 {
    let mut sim = oblique_impact_scene(dt, ratio, phase, tangential, eta_t, integrator);
    // until the disk has left the floor (the last of the contact's spring energy goes as the
    // overlap closes at zero force, after the no-tension clamp)
    let mut touched = false;
    for _ in 0..10_000_000 {
        sim.step(1).unwrap();
        let p = &sim.world().particles;
        let overlapping = (p.position[0] - p.position[1]).norm() < p.radius[0] + p.radius[1];
        if overlapping {
            touched = true;
        } else if touched {
            break;
        }
    }
    report(&format!("oblique impact at {ratio} vn, dt {dt:e}, touch at {phase} of a step"), &sim);
    sim.energy_residual_relative()
}

#[test]
fn predicted_integrators_ledger_closes_on_contacts_that_slip_as_they_close() {
    // Slipping at first touch and on to the end (3 and 5 vn), the contact's work is booked as
    // the predicted integrator's kicks do it, the first step's share included, wherever in the
    // step it touches: the residual falls four times per halving, as velocity Verlet's does.
    // (A spring that took its reset at the touch books only what it worked in the first step
    // beyond the kicks while the contact sticks: with the slip booked on top, the residual was
    // first order, 2.6e-4 and 1.3e-4 at 5 vn.)
    for ratio in [3.0, 5.0] {
        for phase in [0.37, 0.8] {
            let (coarse, fine) = (oblique_impact_residual(8.0e-8, ratio, phase), oblique_impact_residual(4.0e-8, ratio, phase));
            assert!(coarse.abs() < 1.0e-5 && fine.abs() < 0.35 * coarse.abs(), "{ratio} vn at {phase}: {coarse:e}, {fine:e}");
        }
    }
}

#[test]
fn ledger_books_the_ends_of_sticking_spells() {
    // A contact that sticks and slips in turn, or opens while its spring holds force: the
    // kicks give the grains half a step of the spring's work at each end of a sticking spell
    // that its stored energy does not show; booked at the switch, the residual is second order
    // (about -5.6e-6 and -1.2e-6 at dt 8e-8 and 4e-8 s; unbooked it would be first order, about
    // 5e-4 and 2.5e-4).
    use sandquake::case::IntegratorName::*;
    for (label, law, eta_t, integrator) in [
        ("Coulomb, no tangential dashpot", coulomb(3.5e4, 0.5), 0.0, VelocityVerlet),
        ("stick law", stick(3.5e4), 0.2, VelocityVerlet),
        ("slipping at touch, then sticking", coulomb(3.5e4, 0.5), 0.2, VelocityVerletPredicted),
    ] {
        for phase in [0.37, 0.8] {
            let residual = |dt| oblique_impact_residual_with(dt, 1.5, phase, law, eta_t, integrator);
            let (coarse, fine) = (residual(8.0e-8), residual(4.0e-8));
            eprintln!("{label}, touching {phase} into a step: {coarse:e}, {fine:e}");
            assert!(coarse.abs() < 1.0e-5 && fine.abs() < 0.35 * coarse.abs(), "{label} at {phase}: {coarse:e}, {fine:e}");
        }
    }
}

/// A motion given mid-run (`Simulation::set_ground_motion`, Python's `set_sine_motion`) goes on
/// from where the ground stands: no jump of the frame (which would be an overlap and a drift
/// velocity of jump / dt at every bottom contact). A still scene given a motion gains the ground's
/// work and, saturated, the shaken water's buoyancy, so the ledger still closes.
#[test]
fn a_ground_motion_given_mid_run_continues_the_frame_and_keeps_the_ledger_closed() {
    use sandquake::ground_motion::GroundMotion;
    // mid-shake: case 2 at 5 ms, the ground displaced
    let (case, packing) = paper_case("case2");
    let mut sim = sandquake_run::prepare::simulation(&case, &packing, 1).unwrap();
    sim.step(5000).unwrap();
    let ground: Vec<usize> = sim.world().particles.ground().collect();
    let before: Vec<f64> = ground.iter().map(|&i| sim.world().particles.position[i].x).collect();
    let d0 = sim.world().ground.displacement;
    sim.set_ground_motion(GroundMotion::sine(5.0, 50.0, sim.time(), 0.02, 0.0));
    sim.step(1).unwrap();
    let moved = ground.iter().zip(&before).map(|(&i, x)| (sim.world().particles.position[i].x - x).abs()).fold(0.0, f64::max);
    eprintln!("ground displaced {d0:e} m when the motion was replaced; moved {moved:e} m in the next step");
    assert!(d0.abs() > 1e-8, "the test needs a displaced ground: {d0:e}");
    // the new sine starts at rest: one step moves it by about its old velocity's dt at most
    assert!(moved < 1e-3 * d0.abs(), "the frame jumped by {moved:e} m");
    sim.step(20_000).unwrap();
    assert!(sim.energy_residual_relative().abs() < 2.5e-3, "{:e}", sim.energy_residual_relative());

    // still scenes, dry and saturated, shaken from 1 ms on
    for (file, stage) in [("case2", None), ("case1", Some("water_acceleration"))] {
        let (case, packing) = paper_case(file);
        let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
        spec.motion = GroundMotion::still();
        let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
        assert!(!sim.info().stages.contains(&"ground_work"));
        sim.step(1000).unwrap();
        sim.set_ground_motion(GroundMotion::sine(18.0, 50.0, sim.time(), 0.02, 0.005));
        let stages = &sim.info().stages;
        assert_eq!(stages.first(), Some(&"ground_motion"));
        assert_eq!(stages.last(), Some(&"ground_work"));
        if let Some(s) = stage {
            let at = stages.iter().position(|n| *n == s).expect("water acceleration stage");
            assert!(at < stages.iter().position(|n| *n == "contacts").unwrap());
        }
        sim.step(20_000).unwrap();
        report(&format!("{file} still, then shaken"), &sim);
        let e = sim.energy();
        assert!(e.work_input != 0.0, "the work input is booked: {:e}", e.work_input);
        assert!(sim.energy_residual_relative().abs() < 2.5e-3, "{file}: {:e}", sim.energy_residual_relative());
    }
}
