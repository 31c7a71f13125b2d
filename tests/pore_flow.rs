//! The pore water's flow (Eqs. 8-12) against what it must conserve and how it must drain:
//! water kept in a closed box, a column's dissipation, the explicit limit refused and caught, the
//! implicit solver against the explicit one.

mod common;
use common::paper_case;
use common::pore::{settings, world_of};
use sandquake::frame::FrameGeometry;
use sandquake::packing::Role;
use sandquake::pore::{PoreStage, Preconditioner};
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::stage::ForceStage;
use sandquake::world::Kept;
use sandquake::{Simulation, Vec2};

#[test]
fn closed_box_keeps_its_water_through_shaking_and_rebuilds() {
    let (case, mut packing) = paper_case("case1");
    // a lid of frame particles above the wall tops closes the box
    let f = &case.packing.frame;
    let z_lid = (f.wall_particles + 1) as f64 * f.wall_spacing;
    for k in 0..f.bottom_particles {
        packing.position.push(Vec2::new(k as f64 * 2.0 * f.radius, z_lid));
        packing.velocity.push(Vec2::zeros());
        packing.angular_velocity.push(0.0);
        packing.radius.push(f.radius);
        packing.role.push(Role::Bottom);
    }
    let mut spec = SceneSpec::from_case(&case).unwrap();
    // a rigid box (laminar walls would shear away from the rigid lid and open its corners)
    spec.frame.walls = sandquake::case::WallModelName::Rigid;
    let w = spec.pore_settings_mut().unwrap();
    w.rebuild_interval = 150;
    if let sandquake::case::Conductance::Paper { frame, .. } = &mut w.conductance {
        *frame = 0.0;
    }
    let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
    assert!(sim.pores().unwrap().topology().is_closed(), "the lid closes the box");
    let w0 = sim.pores().unwrap().total_water();
    let r0 = sim.pores().unwrap().rebuilds;
    let mut worst = 0.0f64;
    for _ in 0..40 {
        sim.step(150).unwrap();
        let p = sim.pores().unwrap();
        worst = worst.max((p.total_water() - w0).abs() / w0);
        assert!(p.topology().is_closed());
    }
    let p = sim.pores().unwrap();
    assert!(p.rebuilds - r0 >= 40, "rebuilds {}", p.rebuilds - r0);
    eprintln!("closed box: {} rebuilds, worst relative water drift {worst:e}", p.rebuilds - r0);
    assert!(worst < 1e-12, "total water drifted by {worst:e} (relative)");
    assert_eq!(p.outflow(), 0.0);
    // and the grains did move: shaking at 18 m/s^2 for 6 ms
    let max_u = p.pressure().iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(max_u > 1e-3, "pressures respond to the shaking: {max_u}");
}

#[test]
fn saturated_column_dissipates_monotonically_top_first() {
    // Grains held still: the network alone. A uniform excess pressure drains through the free
    // surface only (walls and bottom impermeable).
    let (_, packing) = paper_case("case1");
    let mut world = world_of(&packing);
    world.dt = 1.0e-5; // the explicit flow limit is ~6e-4 s here
    let mut stage = PoreStage::new(settings(1e3, 1e2, 0.0), &world.particles);
    let n = stage.area().len();
    stage.set_pressure(&vec![1.0; n]).unwrap();
    let geometry = FrameGeometry::of(&world.particles);
    let region = sandquake::diagnostics::region(&world.particles, &geometry, 0.0);
    let still = world.particles.clone();
    let rows = |stage: &PoreStage| {
        let b = stage.block_pressure(&still, &region, Default::default());
        [(b[0] + b[1]) / 2.0, (b[2] + b[3]) / 2.0, (b[4] + b[5]) / 2.0] // bottom, middle, top
    };
    let mut last = rows(&stage);
    let total0 = stage.total_water();
    for k in 0..40 {
        for _ in 0..500 {
            world.force.fill(Vec2::zeros());
            stage.add_forces(&mut world, &Kept::default()).unwrap();
        }
        let now = rows(&stage);
        for r in 0..3 {
            assert!(now[r] <= last[r] + 1e-12, "sample {k}: row {r} rose from {} to {}", last[r], now[r]);
        }
        assert!(now[2] < now[1] && now[1] < now[0], "sample {k}: top drains first: {now:?}");
        last = now;
    }
    assert!(last[2] < 0.5 && last[0] > 0.0, "after 0.2 s: {last:?}");
    // every drop of water left through the surface
    assert!((total0 - stage.total_water() - stage.outflow()).abs() < 1e-12 * total0);
}

#[test]
fn an_unstable_pore_flow_is_refused_then_caught_with_a_diagnosis() {
    let (case, packing) = paper_case("case3");
    let mut spec = SceneSpec::from_case(&case).unwrap();
    spec.motion = sandquake::ground_motion::GroundMotion::still();
    // 30 steps of flow at once: 3e-5 s against the explicit limit of about 6e-6 s
    spec.pore_settings_mut().unwrap().flow_interval = 30;
    match Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec.clone(), 1)) {
        Err(sandquake::Error::Unstable(msg)) => assert!(msg.contains("pore-pressure update"), "{msg}"),
        other => panic!("expected a refusal, got {:?}", other.err()),
    }
    spec.allow_unstable();
    let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
    let n = sim.pores().unwrap().area().len();
    sim.set_pore_pressure(&vec![0.05; n]).unwrap();
    let err = sim.step(20_000).unwrap_err();
    eprintln!("{err}");
    match &err {
        sandquake::Error::BlowUp { quantity, step, .. } => {
            assert!(quantity.contains("water of pore"), "{quantity}");
            assert!(*step > 30, "grew over several flow updates before it was caught");
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
}

/// Block rows (bottom, middle, top) of a still network after `steps` flow steps from U = 1.
fn drain(solver: sandquake::pore::PoreSolver, k1: f64, dt: f64, steps: usize) -> Result<([f64; 3], f64, f64), sandquake::Error> {
    let (_, packing) = paper_case("case1");
    let mut world = world_of(&packing);
    world.dt = dt;
    let mut s = settings(k1, 0.1 * k1, 0.0);
    s.solver = solver;
    let mut stage = PoreStage::new(s, &world.particles);
    let n = stage.area().len();
    stage.set_pressure(&vec![1.0; n]).unwrap();
    let total0 = stage.total_water();
    for _ in 0..steps {
        world.force.fill(Vec2::zeros());
        stage.add_forces(&mut world, &Kept::default())?;
    }
    let geometry = FrameGeometry::of(&world.particles);
    let region = sandquake::diagnostics::region(&world.particles, &geometry, 0.0);
    let b = stage.block_pressure(&world.particles, &region, Default::default());
    let balance = (total0 - stage.total_water() - stage.outflow()).abs() / total0;
    Ok(([(b[0] + b[1]) / 2.0, (b[2] + b[3]) / 2.0, (b[4] + b[5]) / 2.0], balance, stage.pressure().iter().fold(0.0f64, |m, u| m.max(u.abs()))))
}

#[test]
fn implicit_pore_solver_matches_explicit_where_both_are_stable() {
    // 0.05 s of drainage at k1 = 1e3 1/s, dt = 2e-6 s (explicit limit ~6e-4 s)
    let (e, be, _) = drain(sandquake::pore::PoreSolver::Explicit, 1e3, 2e-6, 25_000).unwrap();
    assert!(e[2] < 0.6 && e[2] < e[1] && e[1] < e[0], "the top drained first: {e:?}");
    for preconditioner in [Preconditioner::Jacobi, Preconditioner::LaggedCholesky] {
        let implicit = sandquake::pore::PoreSolver::Implicit { tolerance: 1e-12, max_iterations: 500, preconditioner };
        let (i, bi, _) = drain(implicit, 1e3, 2e-6, 25_000).unwrap();
        eprintln!("explicit {e:?}, implicit ({preconditioner:?}) {i:?}");
        for r in 0..3 {
            // both first order in time; their difference is O(rate dt) ~ 3e-3 of the pressure
            // (measured 1e-5)
            assert!((e[r] - i[r]).abs() < 3e-3, "row {r}: explicit {} vs implicit {}", e[r], i[r]);
        }
        assert!(be < 1e-12 && bi < 1e-12, "water balance {be:e} {bi:e}");
    }
}

#[test]
fn implicit_pore_solver_is_stable_for_gravel_where_explicit_is_not() {
    // k1 = 1e8 1/s: the explicit limit is ~6e-9 s, 170 times below dt = 1e-6 s
    for preconditioner in [Preconditioner::Jacobi, Preconditioner::LaggedCholesky] {
        let implicit = sandquake::pore::PoreSolver::Implicit { tolerance: 1e-10, max_iterations: 2000, preconditioner };
        let (rows, balance, umax) = drain(implicit, 1e8, 1e-6, 2000).unwrap();
        eprintln!("gravel, implicit ({preconditioner:?}): rows {rows:?}, largest |U| {umax:e}, balance {balance:e}");
        assert!(umax < 1e-3, "drained almost at once: {umax}");
        assert!(balance < 1e-12);
    }
    // the explicit update on the same network is caught blowing up at once
    match drain(sandquake::pore::PoreSolver::Explicit, 1e8, 1e-6, 50) {
        Err(sandquake::Error::BlowUp { quantity, .. }) => assert!(quantity.contains("pore"), "{quantity}"),
        other => panic!("expected the explicit update to blow up, got {other:?}"),
    }
}
