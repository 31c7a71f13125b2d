//! The pore-water model's geometry and forces (Eqs. 1-3) against independent computations:
//! pore areas, the pressure force by brute-force integration, the energy-gradient force, the
//! gap work, buoyancy.

mod common;
use common::paper_case;
use common::pore::{exact_corner, hull, settings, world_of};
use sandquake::particles::Particles;
use sandquake::pore::network::OUTSIDE;
use sandquake::pore::PoreStage;
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::stage::ForceStage;
use sandquake::world::{Kept, World};
use sandquake::{generated_scene, Simulation, Vec2};
use std::f64::consts::PI;

#[test]
fn pore_areas_plus_sectors_equal_the_triangulated_area() {
    for seed in [1u64, 2, 3] {
        let packing = generated_scene::deposit(300, seed);
        let mut world = world_of(&packing);
        let stage = PoreStage::new(settings(1e3, 1e2, 0.0), &world.particles);
        let topo = stage.topology();
        let p = &world.particles;
        // (1) all triangles tile the convex hull: their areas sum to the hull's
        let h = hull(&p.position);
        let hull_area: f64 = (0..h.len()).map(|k| 0.5 * p.position[h[k]].perp(&p.position[h[(k + 1) % h.len()]])).sum();
        let (mut tri_area, mut sectors) = (0.0, 0.0);
        for v in &topo.triangles {
            let [a, b, c] = v.map(|i| p.position[i as usize]);
            tri_area += 0.5 * (b - a).perp(&(c - a));
            sectors += 0.5 * exact_corner(a, b, c) * p.radius[v[0] as usize].powi(2);
            sectors += 0.5 * exact_corner(b, c, a) * p.radius[v[1] as usize].powi(2);
            sectors += 0.5 * exact_corner(c, a, b) * p.radius[v[2] as usize].powi(2);
        }
        assert!((tri_area - hull_area).abs() < 1e-9 * hull_area, "seed {seed}: triangles {tri_area} vs hull {hull_area}");
        // (2) the sectors at each particle add up to its disk inside the hull: pi r^2 inside,
        // the hull's interior angle at a hull corner, half a disk on a hull edge
        let on_hull: std::collections::HashMap<usize, f64> = (0..h.len())
            .map(|k| {
                let (prev, cur, next) = (h[(k + h.len() - 1) % h.len()], h[k], h[(k + 1) % h.len()]);
                (cur, exact_corner(p.position[cur], p.position[next], p.position[prev]))
            })
            .collect();
        let expected: f64 = (0..p.len())
            .map(|i| {
                let r2 = p.radius[i].powi(2);
                let hull_edge = |x: Vec2| {
                    (0..h.len()).any(|k| {
                        let (a, b) = (p.position[h[k]], p.position[h[(k + 1) % h.len()]]);
                        ((b - a).perp(&(x - a))).abs() < 1e-12 * (b - a).norm_squared() && (x - a).dot(&(x - b)) < 0.0
                    })
                };
                match on_hull.get(&i) {
                    Some(theta) => 0.5 * theta * r2,
                    None if hull_edge(p.position[i]) => 0.5 * PI * r2,
                    None => PI * r2,
                }
            })
            .sum();
        assert!((sectors - expected).abs() < 1e-9 * expected, "seed {seed}: sectors {sectors} vs disks {expected}");
        // (3) the stage's pore areas (tracked angles) equal the exact void of the pore triangles,
        // also after the grains have moved for many steps without a rebuild
        let mut stage = stage;
        let mut rng = sandquake::rng::SplitMix64::new(seed);
        let moves: Vec<Vec2> = p.free().map(|_| Vec2::new(rng.normal(), rng.normal()) * 2e-9).collect();
        for _ in 0..2000 {
            for (i, m) in moves.iter().enumerate() {
                world.particles.position[i] += *m;
            }
            stage.add_forces(&mut world, &Kept::default()).unwrap();
        }
        let p = &world.particles;
        let topo = stage.topology();
        let mut exact = vec![0.0; topo.n_pores];
        for (t, v) in topo.triangles.iter().enumerate() {
            let k = topo.triangle_pore[t];
            if k == OUTSIDE {
                continue;
            }
            let [a, b, c] = v.map(|i| p.position[i as usize]);
            let r = v.map(|i| p.radius[i as usize].powi(2));
            exact[k as usize] +=
                0.5 * (b - a).perp(&(c - a)) - 0.5 * (exact_corner(a, b, c) * r[0] + exact_corner(b, c, a) * r[1] + exact_corner(c, a, b) * r[2]);
        }
        for (k, (a, e)) in stage.area().iter().zip(&exact).enumerate() {
            assert!((a - e).abs() < 1e-12 * e.abs().max(1e-8), "seed {seed} pore {k}: tracked {a} vs exact {e}");
        }
    }
}

/// The pressure force on particle `i` by brute-force integration of -U r n around its circle.
fn brute_force_pressure_force(stage: &PoreStage, p: &Particles, i: usize) -> Vec2 {
    let topo = stage.topology();
    let incident: Vec<usize> = (0..topo.triangles.len()).filter(|&t| topo.triangles[t].contains(&(i as u32))).collect();
    let n = 200_000;
    let mut f = Vec2::zeros();
    for k in 0..n {
        let th = (k as f64 + 0.5) * 2.0 * PI / n as f64;
        let normal = Vec2::new(th.cos(), th.sin());
        let q = p.position[i] + normal * p.radius[i];
        let inside = |t: usize| {
            let [a, b, c] = topo.triangles[t].map(|v| p.position[v as usize]);
            (b - a).perp(&(q - a)) >= 0.0 && (c - b).perp(&(q - b)) >= 0.0 && (a - c).perp(&(q - c)) >= 0.0
        };
        let t = incident.iter().copied().find(|&t| inside(t)).expect("the circle point lies in an incident triangle");
        let pore = topo.triangle_pore[t];
        let u = if pore == OUTSIDE { 0.0 } else { stage.pressure()[pore as usize] };
        f -= normal * (u * p.radius[i] * 2.0 * PI / n as f64);
    }
    f
}

#[test]
fn equal_pressure_gives_no_net_force_and_a_pressure_step_pushes_toward_the_low_side() {
    let packing = generated_scene::deposit(300, 5);
    let mut world = world_of(&packing);
    let mut stage = PoreStage::new(settings(0.0, 0.0, 0.0), &world.particles);
    // an interior grain: all its triangles are pores
    let topo = stage.topology().clone();
    let p = world.particles.clone();
    let i = p
        .free()
        .filter(|&i| p.position[i].y > 0.01 && p.position[i].y < 0.03)
        .find(|&i| (0..topo.triangles.len()).filter(|&t| topo.triangles[t].contains(&(i as u32))).all(|t| topo.triangle_pore[t] != OUTSIDE))
        .unwrap();
    let n = stage.area().len();
    stage.set_pressure(&vec![1.0; n]).unwrap();
    world.force.fill(Vec2::zeros());
    stage.add_forces(&mut world, &Kept::default()).unwrap();
    // zero to round-off against the scale U r of one arc's force
    assert!(world.force[i].norm() < 1e-10 * 1.0 * p.radius[i], "equal pressure all round: {:?}", world.force[i]);
    // high (2 N/m) on the pores right of the grain, low (0.5 N/m) on the left
    let c = stage.centroids(&p);
    let u: Vec<f64> = c.iter().map(|c| if c.x > p.position[i].x { 2.0 } else { 0.5 }).collect();
    stage.set_pressure(&u).unwrap();
    world.force.fill(Vec2::zeros());
    stage.add_forces(&mut world, &Kept::default()).unwrap();
    // the stage's pressures for the force are those just set (no flow: permeabilities 0)
    let f = world.force[i];
    let brute = brute_force_pressure_force(&stage, &p, i);
    eprintln!("pressure step: Eq. 3 {f:?}, integral {brute:?}");
    assert!(f.x < 0.0, "pushed toward the low side: {f:?}");
    assert!((f - brute).norm() < 1e-4 * brute.norm(), "Eq. 3 {f:?} vs integral {brute:?}");
    // magnitude scale: the step of 1.5 N/m across a diameter
    assert!(f.norm() > 0.5 * 1.5 * p.radius[i] && f.norm() < 4.0 * 1.5 * p.radius[i], "{f:?}");
}

/// Minus the derivative of the water's energy (W fixed) with respect to grain `i`'s position,
/// by central differences, N: what an energy-conserving pore force must be.
fn energy_gradient_force(mut world: World, stage: &mut PoreStage, i: usize, h: f64) -> Vec2 {
    let mut energy_at = |dx: Vec2| {
        let x0 = world.particles.position[i];
        world.particles.position[i] = x0 + dx;
        world.force.fill(Vec2::zeros());
        stage.add_forces(&mut world, &Kept::default()).unwrap();
        world.particles.position[i] = x0;
        stage.water_energy()
    };
    let ex = (energy_at(Vec2::new(h, 0.0)) - energy_at(Vec2::new(-h, 0.0))) / (2.0 * h);
    let ey = (energy_at(Vec2::new(0.0, h)) - energy_at(Vec2::new(0.0, -h))) / (2.0 * h);
    -Vec2::new(ex, ey)
}

#[test]
fn the_gradient_pore_force_is_minus_the_gradient_of_the_water_energy_and_eq3_is_not() {
    let packing = generated_scene::deposit(300, 5);
    let world = world_of(&packing);
    let p = world.particles.clone();
    for gradient in [true, false] {
        let mut s = settings(0.0, 0.0, 0.0); // no flow: the water W stays put
        s.gradient_force = gradient;
        s.ledger_gap_work = false;
        let mut stage = PoreStage::new(s, &world.particles);
        let c = stage.centroids(&p);
        // a pressure field with differences across every face
        let u: Vec<f64> = c.iter().map(|c| 0.5 + 40.0 * c.x + 25.0 * c.y + 10.0 * (c.x * 900.0).sin()).collect();
        stage.set_pressure(&u).unwrap();
        let water = stage.water().to_vec();
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for i in p.free().filter(|&i| p.position[i].y > 0.008 && p.position[i].y < 0.02).take(12) {
            let mut w = world_of(&packing);
            w.force.fill(Vec2::zeros());
            stage.set_water(&water).unwrap();
            stage.add_forces(&mut w, &Kept::default()).unwrap();
            let f = w.force[i];
            stage.set_water(&water).unwrap();
            let g = energy_gradient_force(world_of(&packing), &mut stage, i, 1e-9);
            worst = worst.max((f - g).norm());
            scale = scale.max(g.norm());
        }
        eprintln!("gradient force {gradient}: largest |F - (-dE/dx)| {worst:.3e} N against |dE/dx| up to {scale:.3e} N");
        if gradient {
            assert!(worst < 1e-5 * scale, "the gradient force is -dE/dx: {worst:e} against {scale:e}");
        } else {
            assert!(worst > 1e-3 * scale, "Eq. 3 misses the gap segments: {worst:e} against {scale:e}");
        }
    }
}

/// The energy ledger's gap work (Eq. 3's force with `ledger_gap_work`): booked at the step's
/// end, it is the power of what the gradient force adds to Eq. 3's (the gap segments' share)
/// at the particles' velocities then, by the trapezoidal rule from zero power at the start.
#[test]
fn gap_work_is_the_power_of_the_gradient_forces_gap_share_at_the_step_end() {
    let packing = generated_scene::deposit(300, 5);
    let world = world_of(&packing);
    let forces = |gradient: bool| {
        let mut s = settings(0.0, 0.0, 0.0);
        s.gradient_force = gradient;
        s.ledger_gap_work = !gradient;
        let mut stage = PoreStage::new(s, &world.particles);
        let c = stage.centroids(&world.particles);
        let u: Vec<f64> = c.iter().map(|c| 0.5 + 40.0 * c.x + 25.0 * c.y + 10.0 * (c.x * 900.0).sin()).collect();
        stage.set_pressure(&u).unwrap();
        let mut w = world_of(&packing);
        w.force.fill(Vec2::zeros());
        stage.add_forces(&mut w, &Kept::default()).unwrap();
        (stage, w)
    };
    let (_, gradient) = forces(true);
    let (mut arcs, mut w) = forces(false);
    // velocities that differ from particle to particle, the ground's included
    let n = w.particles.len();
    for i in 0..n {
        w.particles.velocity[i] = Vec2::new((i as f64 * 1.7).sin(), (i as f64 * 0.3).cos()) * 1e-2;
    }
    let share_power: f64 = (0..n).map(|i| (gradient.force[i] - w.force[i]).dot(&w.particles.velocity[i])).sum();
    assert_eq!(arcs.gap_work(), 0.0, "nothing booked inside the step");
    arcs.end_step(&w);
    let booked = arcs.gap_work();
    let expected = 0.5 * w.dt * share_power;
    eprintln!("gap work booked {booked:e} J against {expected:e}");
    assert!(share_power.abs() > 0.0 && (booked - expected).abs() < 1e-9 * expected.abs(), "{booked:e} vs {expected:e}");
    // a second step end at the same power books its whole step: 1/2 + 1 = 3/2 of it
    arcs.end_step(&w);
    assert!((arcs.gap_work() - 3.0 * expected).abs() < 1e-9 * expected.abs());
}

#[test]
fn buoyancy_reduces_contact_forces_by_the_density_ratio() {
    let (dry_case, packing) = paper_case("case2");
    let (wet_case, _) = paper_case("case3");
    let mut dry = SceneSpec::from_case(&dry_case).unwrap();
    dry.motion = sandquake::ground_motion::GroundMotion::still();
    let mut wet = SceneSpec::from_case(&wet_case).unwrap();
    wet.motion = sandquake::ground_motion::GroundMotion::still();
    // no relaxation under static water: the pores close on the dry state and the water must
    // drain in for the grains to unload; both from the packing as settled (no equilibrium
    // start, which would relax each under its own weight first)
    wet.water.as_mut().unwrap().initial_relaxation = 0.0;
    dry.start = None;
    wet.start = None;
    let mean_force = |spec: SceneSpec| {
        let mut sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
        sim.step(100_000).unwrap();
        sim.sample().mean_normal_force
    };
    let (f_dry, f_wet) = (mean_force(dry), mean_force(wet));
    let ratio = f_wet / f_dry;
    let expected = (2700.0 - 1000.0) / 2700.0;
    eprintln!("buoyancy: mean normal force dry {f_dry:e} N, saturated {f_wet:e} N, ratio {ratio:.4} (expected {expected:.4})");
    assert!((ratio - expected).abs() < 0.03 * expected, "contact forces wet/dry {ratio:.4} vs {expected:.4}");
}
