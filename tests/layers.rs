//! Effective stress by depth (`sandquake::layers`): at a balanced start the skeleton's vertical
//! stress in each layer is the weight of the grains above (buoyant when saturated), and the
//! layer series in the output file are what they say.

mod common;

use sandquake::case::StartSection;
use sandquake::layers::LayerGrid;
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::Simulation;
use std::f64::consts::PI;

/// Fraction of a disk of centre height `y` and radius `r` above the height `z`.
fn fraction_above(y: f64, r: f64, z: f64) -> f64 {
    let d = z - y;
    if d <= -r {
        1.0
    } else if d >= r {
        0.0
    } else {
        (r * r * (d / r).acos() - d * (r * r - d * d).sqrt()) / (PI * r * r)
    }
}

/// The mean over a layer's height of the (buoyant) weight of grain material above, per unit
/// width, N/m: in equilibrium without wall support, the layer's mean vertical stress.
fn weight_above(sim: &Simulation, z0: f64, z1: f64, specific_weight: f64) -> f64 {
    let p = &sim.world().particles;
    let g = &sim.info().geometry;
    let width = g.inner_right - g.inner_left;
    let samples = 200;
    let mut sum = 0.0;
    for s in 0..samples {
        let z = z0 + (s as f64 + 0.5) / samples as f64 * (z1 - z0);
        sum += p.free().map(|i| p.mass[i] * specific_weight * fraction_above(p.position[i].y, p.radius[i], z)).sum::<f64>();
    }
    sum / samples as f64 / width
}

/// Sum over the frame's contacts of (contact height - floor) times the vertical force on the grain,
/// N m/m, and the same for the grains' weights, sum of m g' (z_p - floor).
fn moments(sim: &Simulation, floor: f64, specific_weight: f64) -> (f64, f64) {
    let p = &sim.world().particles;
    let v = sim.contacts();
    let mut wall = 0.0;
    for (k, &[i, j]) in v.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        if i < p.free().end && j >= p.free().end {
            let (n, f_on_j) = v.pair_force(p, k);
            wall += (p.position[i].y + p.radius[i] * n.y - floor) * -f_on_j.y;
        }
    }
    let weight = p.free().map(|i| p.mass[i] * specific_weight * (p.position[i].y - floor)).sum();
    (wall, weight)
}

#[test]
fn the_love_weber_stress_of_the_whole_ground_balances_its_weight() {
    // In equilibrium, summing sigma' = -(1/A) sum (x_c - x_p) f_c over every grain leaves only
    // the frame's contacts and the weights (the grain-grain contacts cancel in pairs, and each
    // grain's contact forces sum to minus its weight): A sigma'_zz = sum m g' (z_p - z_f) - sum
    // over the frame's contacts (z_c - z_f) f_z, for any reference height z_f. One layer over
    // every grain; what the unbalanced force leaves (1e-3 of the mean contact force on each
    // grain) is well under the 0.5 % tolerance. (The walls' contacts are 3-4 % of it.)
    for (name, buoyancy) in [("case2", 0.0), ("case1", 1000.0 / 2700.0)] {
        let (sim, g) = balanced(name, buoyancy);
        let p = &sim.world().particles;
        let geometry = &sim.info().geometry;
        let top = p.free().map(|i| p.position[i].y + p.radius[i]).fold(0.0, f64::max);
        let grid = LayerGrid { bounds: vec![geometry.floor, top], surface: top, initial_sigma_v: vec![1.0] };
        let stress = grid.sample(&sim).sigma_v[0] * (geometry.inner_right - geometry.inner_left) * (top - geometry.floor);
        let (wall, weight) = moments(&sim, geometry.floor, g);
        eprintln!("{name}: A sigma'_v {stress:.5e}, weight moment {weight:.5e}, frame's {wall:.5e}, ratio {:.5}", stress / (weight - wall));
        assert!((stress / (weight - wall) - 1.0).abs() < 0.005, "{name}: {stress:.5e} against {:.5e}", weight - wall);
    }
}

/// Paper case `name` relaxed into equilibrium ([start]), and its grains' specific weight,
/// m/s^2 (buoyant when saturated).
fn balanced(name: &str, buoyancy: f64) -> (Simulation, f64) {
    let (case, packing) = common::paper_case(name);
    let mut spec = SceneSpec::from_case(&case).unwrap();
    spec.start = Some(StartSection::default());
    let g = spec.material.gravity * (1.0 - buoyancy);
    (Start::prepare(&packing, &spec, 1).and_then(|s| Simulation::new(s, spec, 1)).unwrap(), g)
}

#[test]
fn at_a_balanced_start_each_layers_vertical_effective_stress_is_the_weight_of_the_grains_above() {
    // dry case 2: the grains' weight; saturated case 1: their buoyant weight (the pores close
    // at U = 0 on the balanced state; hydrostatic water carries the rest). This box is 15 grains
    // wide and its walls have gaps that grains rest in: at some heights the wall contacts take
    // up to a tenth of the weight above, and a layer 2.6 grains thick averages few force
    // chains (what the layers reached is in docs/notes/measurement-log.md, "Layer stresses at
    // a balanced start"). Tolerance: 15 % for every layer, 3 % for the middle two.
    for (name, buoyancy) in [("case2", 0.0), ("case1", 1000.0 / 2700.0)] {
        let (sim, g) = balanced(name, buoyancy);
        let grid = LayerGrid::at_start(&sim, 5);
        for l in 0..grid.len() {
            let w = weight_above(&sim, grid.bounds[l], grid.bounds[l + 1], g);
            let ratio = grid.initial_sigma_v[l] / w;
            eprintln!("{name} layer {l}: sigma'_v {:.4e} N/m, weight above {w:.4e} N/m, ratio {ratio:.4}", grid.initial_sigma_v[l]);
            let tol = if l == 1 || l == 2 { 0.03 } else { 0.15 };
            assert!((ratio - 1.0).abs() < tol, "{name} layer {l}: sigma'_v / weight above = {ratio:.4}");
        }
    }
}

#[test]
fn the_output_file_has_the_layers_and_their_series_with_r_u_the_excess_pressure_over_the_initial_stress() {
    let case = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/paper/case1.toml");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("case1.h5");
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), until: Some(0.005), threads: 1, ..Default::default() };
    sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let read = |name: &str| -> Vec<f64> { f.dataset(name).unwrap().read_raw().unwrap() };
    let time = read("series/time");
    let sigma0 = read("layers/initial_sigma_v");
    let (depth, bottom, top) = (read("layers/depth"), read("layers/z_bottom"), read("layers/z_top"));
    // the case file's default: five layers, bottom up, touching, depths decreasing upwards
    assert_eq!(sigma0.len(), 5);
    for l in 0..5 {
        assert!(bottom[l] < top[l] && (l == 0 || bottom[l] == top[l - 1]));
        assert!(l == 0 || depth[l] < depth[l - 1]);
        assert!(sigma0[l] > 0.0, "layer {l}: {}", sigma0[l]);
    }
    for name in ["sigma_v", "sigma_h", "shear", "porosity", "coordination", "excess_pore_pressure", "r_u"] {
        let ds = f.dataset(&format!("series/layer_{name}")).unwrap();
        assert_eq!(ds.shape(), vec![time.len(), 5], "layer_{name}");
    }
    let (u, r_u, sigma_v) = (read("series/layer_excess_pore_pressure"), read("series/layer_r_u"), read("series/layer_sigma_v"));
    assert_eq!(&sigma_v[..5], &sigma0[..], "the first sample is the start");
    for (k, (u, r)) in u.iter().zip(&r_u).enumerate() {
        assert_eq!(*r, u / sigma0[k % 5]);
    }
    // the pressures move during the run (the case is shaken)
    assert!(u.iter().any(|u| *u != 0.0));
}
