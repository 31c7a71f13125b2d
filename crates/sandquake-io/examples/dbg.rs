use sandquake::case::Case;
use sandquake::Simulation;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let u0: f64 = std::env::args().nth(2).unwrap().parse().unwrap();
    let case = Case::from_path(std::path::Path::new(&path)).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 1, |_, _| {}).unwrap();
    let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
    spec.motion = sandquake::ground_motion::GroundMotion::still();
    let mut sim = Simulation::new(&packing, spec, 1).unwrap();
    sim.step(5000).unwrap();
    let n = sim.pores().unwrap().area().len();
    sim.set_pore_pressure(&vec![u0; n]).unwrap();
    let mut line = String::new();
    for k in 0..40 {
        let s = sim.sample();
        let b = s.pore.unwrap().block_excess_pore_pressure;
        line += &format!("t={:.4}ms mean={:.4} | ", (sim.time() - 0.005) * 1e3, (b[0] + b[1] + b[2] + b[3]) / 4.0 / u0);
        if k % 4 == 3 { println!("{line}"); line.clear(); }
        sim.step(if k < 20 { 100 } else { 1000 }).unwrap();
    }
}
