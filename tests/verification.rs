//! Verification of the pore water at the scale of a ground (cases/ground/ small grounds, as
//! they start): steady seepage obeys Darcy's law, the network's Darcy coefficient and storage
//! predict how a ground drains (Terzaghi's consolidation of a rigid skeleton), and a sealed
//! ground keeps its water through shaking and pore rebuilds.

mod common;

use sandquake::diagnostics::region;
use sandquake::pore::PoreStage;
use sandquake::simulation::Start;
use sandquake::stage::ForceStage;
use sandquake::world::{Kept, World};
use sandquake::{Simulation, Vec2};
use std::f64::consts::PI;
use std::path::Path;

/// A CSV the verification figures are drawn from (python/examples/verification_figures.py):
/// target/verification/<name>.csv, with `header` and one line per row.
fn write_csv(name: &str, header: &str, rows: &[String]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/verification");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{name}.csv")), format!("{header}\n{}\n", rows.join("\n"))).unwrap();
}

fn ground(name: &str) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../cases/{name}.toml"));
    let case = sandquake::case::Case::from_path(&path).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
    sandquake_run::prepare::simulation(&case, &packing, 2).unwrap()
}

/// The ground of `sim` (walls' inner faces, floor to free surface).
fn ground_region(sim: &Simulation) -> sandquake::diagnostics::Region {
    region(&sim.world().particles, &sim.info().geometry, sim.world().ground.displacement)
}

/// A copy of `sim`'s network (W = A) on its particles, held still, to step the flow alone with
/// the production stage, never rebuilt: the grains do not move.
fn still_network(sim: &Simulation, dt: f64) -> (World, PoreStage) {
    let particles = sim.world().particles.clone();
    let mut settings = *sim.pores().unwrap().settings();
    settings.rebuild_interval = u64::MAX;
    settings.rebuild_displacement = f64::INFINITY;
    let stage = PoreStage::new(settings, &particles);
    (World::new(particles, dt), stage)
}

/// Half the explicit flow's stable step on this network, s (`check`'s explicit pore-pressure
/// limit is the inverse of the largest pore relaxation rate).
fn explicit_step(stage: &PoreStage) -> f64 {
    0.5 / stage.flow_rate_bound()
}

#[test]
fn steady_seepage_through_a_ground_obeys_darcys_law_and_the_time_stepped_flow_reaches_it() {
    for name in ["ground/small_loose_sine", "ground/small_dense_sine"] {
        let sim = ground(name);
        let r = ground_region(&sim);
        let pores = sim.pores().unwrap();
        let p = &sim.world().particles;
        let s1 = sim.seepage(1.0).unwrap();
        let s2 = sim.seepage(2.0).unwrap();
        eprintln!(
            "{name}: Darcy coefficient {:.4e} m^3/(N s), gradient {:.4e} N/m^2 (R^2 {:.5}), inflow {:.4e} outflow {:.4e} m^2/s, storage {:.4e} m/N, diffusivity {:.4e} m^2/s, {} held pores, {} CG iterations",
            s1.darcy_coefficient, s1.gradient, s1.linearity, s1.inflow, s1.outflow, s1.storage, s1.diffusivity, s1.held, s1.iterations
        );
        // steady: what enters through the floor leaves through the surface
        assert!((s1.inflow - s1.outflow).abs() < 1e-9 * s1.inflow, "{name}: in {:e} out {:e}", s1.inflow, s1.outflow);
        // Darcy: the flux is proportional to the head, the profile a straight line in the
        // middle of the ground (R^2 above 0.98: the pores are a random network, each layer of
        // pores about 1/30 of the depth)
        assert!((s2.inflow / s1.inflow - 2.0).abs() < 1e-9, "{name}: flux not linear in the head");
        assert!(s1.linearity > 0.98, "{name}: R^2 {}", s1.linearity);
        assert!(s1.gradient < 0.0 && s1.darcy_coefficient > 0.0);
        assert!(sim.seepage(0.0).is_err() && sim.seepage(f64::NAN).is_err(), "a head of zero has no gradient to divide by");
        let centroid = pores.centroids(p);
        let rows: Vec<String> = (0..centroid.len()).map(|k| format!("{:e},{:e},{:e}", centroid[k].y - r.z0, s1.pressure[k], pores.area()[k])).collect();
        write_csv(
            &format!("seepage_{}", name.trim_start_matches("ground/")),
            &format!("# height above the floor (m), steady excess pressure (N/m), pore area (m^2); depth {:e} m, Darcy coefficient {:e} m^3/(N s), gradient {:e} N/m^2, R^2 {:.5}\nheight,pressure,area", r.z1 - r.z0, s1.darcy_coefficient, s1.gradient, s1.linearity),
            &rows,
        );

        if name.contains("dense") {
            continue; // one time-stepped check is enough (the loose ground's, below)
        }
        // the production flow stepped in time (explicit, the case's solver, at half its stable
        // step: a held pore must not drain within a step), the floor pores held at 1 N/m,
        // reaches the same flux. It starts from a straight line, 1 N/m on the floor to 0 at the
        // surface, and runs two diffusion times H^2 / c: the slowest mode of the start's
        // difference from the steady profile decays to exp(-pi^2 / 2) = 7e-3 of it. The outflow
        // is taken over the last tenth.
        let h = r.z1 - r.z0;
        let (mut world, mut stage) = still_network(&sim, explicit_step(pores));
        let steps = (2.0 * h * h / s1.diffusivity / world.dt).ceil() as usize;
        let centroid = stage.centroids(&world.particles);
        let line: Vec<f64> = centroid.iter().map(|c| ((r.z1 - c.y) / h).clamp(0.0, 1.0)).collect();
        stage.set_pressure(&line).unwrap();
        let held: Vec<bool> = {
            let floor = world.particles.ground();
            let tri = stage.topology();
            let mut held = vec![false; stage.area().len()];
            for &t in &tri.pore_triangles {
                if tri.triangles[t as usize].iter().any(|&v| floor.contains(&(v as usize))) {
                    held[tri.triangle_pore[t as usize] as usize] = true;
                }
            }
            held
        };
        // the held pores' water set to what gives 1 N/m on their area (Eq. 1), the others' kept
        let ew = stage.settings().bulk_modulus;
        let hold = |stage: &mut PoreStage| {
            let w: Vec<f64> = stage.water().iter().zip(stage.area()).zip(&held).map(|((&w, &a), &h)| if h { a / (1.0 - 1.0 / ew) } else { w }).collect();
            stage.set_water(&w).unwrap();
        };
        hold(&mut stage);
        let mut out_at = 0.0;
        for k in 0..steps {
            if k == steps - steps / 10 {
                out_at = stage.outflow();
            }
            world.force.fill(Vec2::zeros());
            stage.add_forces(&mut world, &Kept::default()).unwrap();
            hold(&mut stage);
        }
        let marched = (stage.outflow() - out_at) / ((steps / 10) as f64 * world.dt);
        eprintln!("{name}: time-stepped outflow {marched:.5e} m^2/s against steady {:.5e} ({steps} steps of {:e} s)", s1.outflow, world.dt);
        assert!((marched / s1.outflow - 1.0).abs() < 0.01, "{name}: {marched:e} vs {:e}", s1.outflow);
    }
}

/// Terzaghi (1943): the mean excess pressure of a layer drained at one face, over its initial
/// uniform value, at time factor T = c t / H^2: sum over m of 2/M^2 exp(-M^2 T), M = pi (2m+1)/2;
/// and the pressure at depth fraction Z below the drained face, sum of 2/M sin(M Z) exp(-M^2 T).
fn terzaghi_mean(t: f64) -> f64 {
    (0..200).map(|m| PI * (2 * m + 1) as f64 / 2.0).map(|m| 2.0 / (m * m) * (-m * m * t).exp()).sum()
}
fn terzaghi_at(z: f64, t: f64) -> f64 {
    (0..2000).map(|m| PI * (2 * m + 1) as f64 / 2.0).map(|m| 2.0 / m * (m * z).sin() * (-m * m * t).exp()).sum()
}

#[test]
fn a_rigid_ground_drains_through_its_surface_as_terzaghis_consolidation() {
    let sim = ground("ground/small_loose_sine");
    let r = ground_region(&sim);
    let pores = sim.pores().unwrap();
    let seep = sim.seepage(1.0).unwrap();
    let h = r.z1 - r.z0;
    let c = seep.diffusivity;
    let (mut world, mut stage) = still_network(&sim, explicit_step(pores));
    let n = stage.area().len();
    stage.set_pressure(&vec![1.0; n]).unwrap();
    let centroid = stage.centroids(&world.particles);
    let rows = 6;
    let mut worst_mean: f64 = 0.0;
    let mut worst_row: f64 = 0.0;
    let mut t = 0.0;
    let mut csv = Vec::new();
    for tv in [0.02, 0.05, 0.1, 0.2, 0.4, 0.8] {
        while t < tv * h * h / c {
            world.force.fill(Vec2::zeros());
            stage.add_forces(&mut world, &Kept::default()).unwrap();
            t += world.dt;
        }
        let tv = c * t / (h * h);
        let (u, a) = (stage.pressure(), stage.area());
        let mean = u.iter().zip(a).map(|(u, a)| u * a).sum::<f64>() / a.iter().sum::<f64>();
        let mut num = vec![0.0; rows];
        let mut den = vec![0.0; rows];
        for k in 0..n {
            let z = ((r.z1 - centroid[k].y) / h).clamp(0.0, 0.999_999);
            let row = (z * rows as f64) as usize;
            num[row] += u[k] * a[k];
            den[row] += a[k];
        }
        let profile: Vec<f64> = num.iter().zip(&den).map(|(n, d)| n / d).collect();
        // the series averaged over each row's depth (Simpson over 20 points)
        let expected: Vec<f64> = (0..rows)
            .map(|row| {
                let m = 20;
                (0..=m)
                    .map(|j| {
                        let z = (row as f64 + j as f64 / m as f64) / rows as f64;
                        let w = if j == 0 || j == m {
                            1.0
                        } else if j % 2 == 1 {
                            4.0
                        } else {
                            2.0
                        };
                        w * terzaghi_at(z, tv)
                    })
                    .sum::<f64>()
                    / (3.0 * m as f64)
            })
            .collect();
        eprintln!(
            "T = {tv:.3}: mean {mean:.4} (Terzaghi {:.4}); rows {:?}; Terzaghi {:?}",
            terzaghi_mean(tv),
            profile.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>(),
            expected.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>()
        );
        for row in 0..rows {
            csv.push(format!("{tv:e},{:e},{:e},{:e}", (row as f64 + 0.5) / rows as f64, profile[row], expected[row]));
        }
        worst_mean = worst_mean.max((mean - terzaghi_mean(tv)).abs());
        worst_row = profile.iter().zip(&expected).fold(worst_row, |w, (a, b)| w.max((a - b).abs()));
    }
    eprintln!("worst difference: mean {worst_mean:.4}, rows {worst_row:.4}");
    write_csv(
        "consolidation_small_loose_sine",
        &format!("# Terzaghi's time factor T = c t / H^2, depth fraction below the surface (row middle), network's U / U0 (row mean), series (row mean); c {c:e} m^2/s, H {h:e} m\ntime_factor,depth_fraction,network,terzaghi"),
        &csv,
    );
    // measured 0.025 (mean) and 0.023 (rows): the network is a continuum only to within a few
    // pores (about 1/30 of the depth), and the drained depth H (floor to the median top of the
    // surface grains) is uncertain by a grain radius; the mean also counts the pores in the
    // walls' gaps, which drain slower
    assert!(worst_mean < 0.04, "{worst_mean}");
    assert!(worst_row < 0.04, "{worst_row}");
}

#[test]
fn a_sealed_ground_keeps_its_water_and_changes_volume_only_as_the_water_compresses() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/verification/undrained_cyclic.toml");
    let case = sandquake::case::Case::from_path(&path).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
    let mut sealed = sandquake_run::prepare::simulation(&case, &packing, 2).unwrap();
    // the same ground dry: the same packing, law and shaking, no water
    let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
    spec.water = None;
    let mut dry = Simulation::new(Start::prepare(&packing, &spec, 2).unwrap(), spec, 2).unwrap();
    let (layers_sealed, layers_dry) = (sandquake::layers::LayerGrid::at_start(&sealed, 6), sandquake::layers::LayerGrid::at_start(&dry, 6));
    // the porosity of the middle four layers (fixed boxes cut at t = 0, inside the walls, away
    // from the floor's gaps and the surface), from the grain positions alone
    let interior = |g: &sandquake::layers::LayerGrid, sim: &Simulation| -> f64 { g.sample(sim).porosity[1..5].iter().sum::<f64>() / 4.0 };
    let (n0_sealed, n0_dry) = (interior(&layers_sealed, &sealed), interior(&layers_dry, &dry));
    let p0 = sealed.pores().unwrap();
    let (w0, a0) = (p0.total_water(), p0.area().iter().sum::<f64>());
    let ew = p0.settings().bulk_modulus;
    let steps = (0.1 / sealed.dt()).round() as u64; // one cycle of the sine
    let mut worst_water: f64 = 0.0;
    let mut worst_exchange: f64 = 0.0;
    let mut worst_volume: f64 = 0.0;
    let mut largest_strain: f64 = 0.0;
    let mut csv = vec![format!("0,{n0_sealed:e},{n0_dry:e},0")];
    for _ in 0..10 {
        sealed.step(steps / 10).unwrap();
        dry.step(steps / 10).unwrap();
        csv.push(format!(
            "{:e},{:e},{:e},{:e}",
            sealed.time(),
            interior(&layers_sealed, &sealed),
            interior(&layers_dry, &dry),
            (sealed.pores().unwrap().area().iter().sum::<f64>() - a0) / a0
        ));
        let p = sealed.pores().unwrap();
        // water: none flows, so all that ever leaves is what a rebuild hands to the outside
        // when a surface pore opens to it (or takes in when one closes); with that counted the
        // water is what it was, to round-off
        assert_eq!(p.outflow(), p.rebuild_exchange(), "water flowed out of a sealed ground");
        worst_water = worst_water.max(((p.total_water() + p.outflow() - w0) / w0).abs());
        worst_exchange = worst_exchange.max((p.rebuild_exchange() / w0).abs());
        // volume: the pores' area differs from their water only by the water's compression,
        // A = W (1 - U / E_w) (Eq. 1)
        let a: f64 = p.area().iter().sum();
        let compressed: f64 = p.water().iter().zip(p.pressure()).map(|(w, u)| w * (1.0 - u / ew)).sum();
        worst_volume = worst_volume.max(((a - compressed) / a0).abs());
        // so the pore space's strain is the water's: |dA| <= sum W |U| / E_w
        let bound: f64 = p.water().iter().zip(p.pressure()).map(|(w, u)| w * u.abs() / ew).sum();
        assert!((a - a0).abs() <= bound * (1.0 + 1e-9) + 1e-12 * a0, "{:e} against {bound:e}", a - a0);
        largest_strain = largest_strain.max(((a - a0) / a0).abs());
    }
    write_csv(
        "undrained_cyclic",
        "# time (s), interior porosity sealed, interior porosity dry, sealed pore-area strain\ntime,sealed,dry,pore_area_strain",
        &csv,
    );
    let (n_sealed, n_dry) = (interior(&layers_sealed, &sealed), interior(&layers_dry, &dry));
    let umax = sealed.pores().unwrap().pressure().iter().fold(0.0f64, |m, u| m.max(u.abs()));
    eprintln!(
        "sealed ground, {:.2} s: {} pore rebuilds, water drift {worst_water:e}, exchanged at the surface by rebuilds {worst_exchange:e}, pore area against compressed water {worst_volume:e}, largest pore-area strain {largest_strain:.3e} (largest |U| / E_w {:.3e}); interior porosity {n0_sealed:.7} -> {n_sealed:.7} sealed, {n0_dry:.7} -> {n_dry:.7} dry",
        sealed.time(),
        sealed.pores().unwrap().rebuilds,
        umax / ew
    );
    assert!(sealed.pores().unwrap().rebuilds >= 10, "the pores were rebuilt along the way");
    assert!(worst_water < 1e-12, "total water drifted by {worst_water:e} (relative)");
    assert!(worst_exchange < 1e-6, "the surface's rebuilds exchanged {worst_exchange:e} of the water");
    assert!(worst_volume < 1e-12, "{worst_volume:e}");
    // and the grains, measured alone: the sealed ground's interior keeps its porosity to within
    // the water's strain times the porosity (n |dA / A| < 1e-5 here; 2e-5 allowed for the
    // boxes' edges, whose grains come and go), while the dry ground compacts (the shaking's
    // work goes into it) at least ten times as much
    let (d_sealed, d_dry) = (n_sealed - n0_sealed, n_dry - n0_dry);
    assert!(d_sealed.abs() < 2e-5, "sealed porosity changed by {d_sealed:e}");
    assert!(d_dry < -10.0 * d_sealed.abs().max(2e-5), "dry porosity changed by {d_dry:e}, sealed by {d_sealed:e}");
}
