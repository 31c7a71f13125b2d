use sandquake::case::Case;
use sandquake::Simulation;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let case = Case::from_path(std::path::Path::new(&path)).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 1, |_, _| {}).unwrap();
    let mut sim = Simulation::from_case(&case, &packing, 1).unwrap();
    {
        let p = sim.pores().unwrap();
        let t = p.topology();
        let w = &sim.world().particles;
        let eps = p.settings().contact_gap;
        let touching = t.links.iter().filter(|l| { let [i, j] = t.edges[l.edge as usize]; (w.position[j as usize] - w.position[i as usize]).norm() - w.radius[i as usize] - w.radius[j as usize] <= eps }).count();
        println!("links {} (touching {}), surface {}, frame {}", t.links.len(), touching, t.surface_links.len(), t.frame_links.len());
    }
    for _ in 0..30 {
        sim.step(1000).unwrap();
        let s = sim.sample();
        let p = &sim.world().particles;
        let vz: f64 = p.free().map(|i| p.velocity[i].y).sum::<f64>() / p.free().len() as f64;
        println!("t={:.3} vz_mean={:+.2e} por={:.4} U={:?} z={:.2}", sim.time(), vz, s.porosity, s.pore.unwrap().block_excess_pore_pressure.map(|x| (x * 100.0).round() / 100.0), s.coordination_number);
    }
}
