use sandquake::case::Case;
use sandquake::Simulation;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let case = Case::from_path(std::path::Path::new(&path)).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 1, |_, _| {}).unwrap();
    let mut spec = sandquake::scene::SceneSpec::from_case(&case).unwrap();
    spec.motion = sandquake::ground_motion::GroundMotion::still();
    let mut sim = Simulation::new(&packing, spec, 1).unwrap();
    let n = sim.pores().unwrap().area().len();
    println!("pores {n} links {}", sim.pores().unwrap().topology().links.len());
    let outl = sim.pores().unwrap().topology().links.iter().filter(|l| l.b == u32::MAX).count();
    println!("outside links {outl}");
    let n0 = sim.pores().unwrap().area().len();
    let _ = n0;
    // uniform excess pressure of 1 N/m
    let ones = vec![1.0; n];
    // need mutable access: via a helper on Simulation
    sim.set_pore_pressure(&ones).unwrap();
    for k in 0..20 {
        let s = sim.sample();
        let p = sim.pores().unwrap();
        let u = p.pressure();
        let mx = u.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mn = u.iter().cloned().fold(f64::INFINITY, f64::min);
        println!("t={:.4} blocks {:?} min {mn:.3} max {mx:.3} W {:.6e} out {:.3e} rebuilds {}", sim.time(), s.pore.unwrap().block_excess_pore_pressure.map(|x| (x*100.0).round()/100.0), p.total_water(), p.outflow(), p.rebuilds);
        sim.step(if k < 10 { 100 } else { 2000 }).unwrap();
    }
}
