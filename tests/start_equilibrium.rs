//! The start of a run in equilibrium (`[start]`): the packing relaxed under the case's own law
//! before t = 0, its contact histories and the laminar walls' loaded springs carried into the
//! run, and the unbalanced force measured at t = 0.

mod common;

use sandquake::case::StartSection;
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::Simulation;

/// The scene of paper case `name` with a `[start]` section of the default bound.
fn with_start(name: &str) -> (sandquake::packing::PackingState, SceneSpec) {
    let (case, packing) = common::paper_case(name);
    let mut spec = SceneSpec::from_case(&case).unwrap();
    spec.start = Some(StartSection::default());
    (packing, spec)
}

/// Vertical force the frame's contacts push the grains up with, N/m, and the grains' weight
/// (buoyant when saturated), N/m.
fn frame_support_and_weight(sim: &Simulation, gravity: f64, buoyancy: f64) -> (f64, f64) {
    let p = &sim.world().particles;
    let n_free = p.free().end;
    let v = sim.contacts();
    let mut support = 0.0;
    for (k, &[i, j]) in v.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        if i < n_free && j >= n_free && (v.normal_force[k] != 0.0 || v.tangential_force[k] != 0.0) {
            // the grain i gets minus the pair's force on j
            support -= v.pair_force(p, k).1.y;
        }
    }
    let weight: f64 = p.free().map(|i| p.mass[i] * gravity * (1.0 - buoyancy)).sum();
    (support, weight)
}

#[test]
fn every_paper_case_with_a_start_section_begins_below_its_unbalanced_force_bound() {
    for c in 1..=7 {
        let name = format!("case{c}");
        let (packing, spec) = with_start(&name);
        let bound = spec.start.as_ref().unwrap().unbalanced_force;
        let sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap();
        let info = sim.info();
        assert!(info.relaxed_for > 0.0, "{name}: relaxed for {}", info.relaxed_for);
        assert!(info.start_unbalanced_force <= bound, "{name}: unbalanced force at t = 0 {:.3e} > {bound:e}", info.start_unbalanced_force);
        // the start the paper's settle gives is far from it
        let plain = Simulation::new(&packing, SceneSpec { start: None, ..sim_spec(&name) }, 1).unwrap();
        assert!(plain.unbalanced_force() > 100.0 * bound, "{name}: the settled packing is already balanced ({:.3e})", plain.unbalanced_force());
    }
}

fn sim_spec(name: &str) -> SceneSpec {
    with_start(name).1
}

#[test]
fn carried_contact_histories_keep_the_relaxed_forces() {
    // case 2: hysteretic normal springs (their plastic overlaps) and Coulomb tangential springs,
    // laminar walls. Rebuilt without the histories, the same positions carry other forces.
    let (packing, spec) = with_start("case2");
    let start = Start::prepare(&packing, &spec, 1).unwrap();
    let carried = start.carried.as_ref().unwrap();
    let with = Simulation::new(&Start { carried: Some(carried.clone()), ..Start::from(&start) }, spec.clone(), 1).unwrap();
    let without = Simulation::new(&*start.packing, spec, 1).unwrap();
    assert!(with.unbalanced_force() <= 1e-3, "{:.3e}", with.unbalanced_force());
    assert!(without.unbalanced_force() > 0.1, "{:.3e}", without.unbalanced_force());
    // the force of every pair is the relaxation's last, to a small fraction of the mean (the
    // new scene evaluates once more, at the full-step velocities)
    let v = with.contacts();
    let h = &carried.contacts;
    let touching: Vec<f64> = h.normal_force.iter().copied().filter(|f| *f != 0.0).collect();
    let mean = touching.iter().sum::<f64>() / touching.len() as f64;
    // by pair: the two neighbour lists, built at different moments, may differ by pairs within
    // the skin that do not touch
    let now: std::collections::HashMap<[u32; 2], (f64, f64)> =
        v.pairs.iter().enumerate().map(|(k, p)| (*p, (v.normal_force[k], v.tangential_force[k]))).collect();
    for k in 0..h.pairs.len() {
        if h.normal_force[k] == 0.0 && h.tangential_force[k] == 0.0 {
            continue;
        }
        let (fnorm, ft) = *now.get(&h.pairs[k]).unwrap_or_else(|| panic!("touching pair {:?} not listed", h.pairs[k]));
        assert!((fnorm - h.normal_force[k]).abs() < 1e-3 * mean, "pair {:?}: {} against {}", h.pairs[k], fnorm, h.normal_force[k]);
        assert!((ft - h.tangential_force[k]).abs() < 1e-3 * mean, "pair {:?}", h.pairs[k]);
    }
}

#[test]
fn a_balanced_start_rests_on_the_frame_with_the_grains_weight() {
    // dry case 2: the frame carries the grains' weight; saturated case 1: their buoyant weight
    // (the pores close at U = 0, so the water carries the rest). Each grain's net force is at
    // most about the bound times the mean contact force, so the sum is within a few 1e-3 of
    // the weight; 1 % is the tolerance. Without the start, case 1's frame carries about twice
    // the buoyant weight (the packing settled dry), which this would catch.
    for (name, buoyancy) in [("case2", 0.0), ("case1", 1000.0 / 2700.0)] {
        let (packing, spec) = with_start(name);
        let g = spec.material.gravity;
        let sim = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec.clone(), 1)).unwrap();
        let (support, weight) = frame_support_and_weight(&sim, g, buoyancy);
        eprintln!("{name}: frame support / weight {:.4} at unbalanced force {:.2e}", support / weight, sim.info().start_unbalanced_force);
        assert!((support / weight - 1.0).abs() < 0.01, "{name}: frame support {support:.5e} N/m against weight {weight:.5e} N/m");
        if buoyancy > 0.0 {
            let plain_spec = SceneSpec { start: None, ..spec };
            let plain = Start::prepare(&packing, &plain_spec, 1).and_then(|s| Simulation::new(s, plain_spec, 1)).unwrap();
            let (support, weight) = frame_support_and_weight(&plain, g, buoyancy);
            eprintln!("{name} without [start]: frame support / weight {:.4}", support / weight);
            assert!(support / weight > 1.1, "{name} without [start]: frame support {support:.5e} against {weight:.5e}");
        }
    }
}

#[test]
fn contact_histories_go_only_to_a_scene_of_the_same_law() {
    let (packing, spec) = with_start("case2");
    let start = Start::prepare(&packing, &spec, 1).unwrap();
    let mut other = spec.clone();
    other.contact.normal = sandquake::case::NormalLaw::Linear { stiffness: 1.4e5 };
    let err = Simulation::new(&start, other, 1).err().expect("refused");
    assert!(err.to_string().contains("hysteretic/coulomb/dashpot"), "{err}");
}

#[test]
fn a_packing_that_cannot_balance_in_time_is_refused_naming_the_key() {
    let (packing, mut spec) = with_start("case2");
    spec.start = Some(StartSection { unbalanced_force: 1e-9, max_time: 0.003 });
    let err = Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).err().expect("refused");
    let msg = err.to_string();
    assert!(msg.contains("start.max_time") && msg.contains("unbalanced force"), "{msg}");
}
