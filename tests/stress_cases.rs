//! The stiff and extreme cases of cases/stress/: each runs stably (CI-sized: 20,000 steps, one
//! input period at the paper's dt) or is refused before the first step with a message naming
//! the limit, as its first line declares. One test per case file (libtest-mimic), so that one
//! failing case does not hide the others.

mod common;

use libtest_mimic::{Arguments, Failed, Trial};
use sandquake::case::Case;
use std::path::Path;

fn stable_or_refused_as_declared(f: &Path) -> Result<(), Failed> {
    let text = std::fs::read_to_string(f).unwrap();
    let expect = text.lines().next().unwrap().trim_start_matches("# expect:").trim().to_string();
    let case = Case::from_path(f)?;
    let (packing, _) = sandquake_io::load_or_settle(&case, 1, |_, _| {})?;
    let name = f.file_name().unwrap().to_string_lossy().to_string();
    match (expect.as_str(), sandquake_run::prepare::simulation(&case, &packing, 1)) {
        ("refused", Err(sandquake::Error::Unstable(msg))) => {
            eprintln!("{name}: refused: {msg}");
            assert!(msg.contains("exceeds the stability limit"), "{name}: {msg}");
        }
        ("stable", Ok(mut sim)) => {
            sim.step(20_000).unwrap_or_else(|e| panic!("{name}: {e}"));
            let p = &sim.world().particles;
            assert!(p.position.iter().chain(&p.velocity).all(|v| v.x.is_finite() && v.y.is_finite()), "{name}");
            let overlap = sim.world().monitor.max_overlap_ratio_run;
            let residual = sim.energy_residual_relative();
            eprintln!(
                "{name}: stable, dt {:e} s, largest overlap {overlap:.2e} of the smaller radius, energy residual {residual:.2e} of the energy turned over",
                sim.dt()
            );
            assert!(overlap < 0.05, "{name}: overlap {overlap}");
            // The energy balance closes: kinetic + stored + dissipated against the work put
            // in, relative to the energy turned over (docs/accuracy.md, "Energy balance"):
            // every case, dry or saturated (with the water's work on the pores' open-gap
            // segments booked), within 2.5e-3 over this window.
            let tolerance = 2.5e-3;
            assert!(residual.abs() < tolerance, "{name}: energy residual {residual:e} of the energy turned over (tolerance {tolerance})");
            if let Some(pores) = sim.pores() {
                assert!(pores.water_balance_residual().abs() < 1e-12, "{name}: water balance");
                // an implicit solve that stops at its cap moves water by an unconverged
                // pressure: conservative, but not backward Euler
                let (solves, iterations, capped) = pores.solver_stats();
                if solves > 0 {
                    eprintln!(
                        "{name}: implicit pore solver {:.1} CG iterations per solve, {capped} of {solves} solves at the cap",
                        iterations as f64 / solves as f64
                    );
                    assert_eq!(capped, 0, "{name}: {capped} implicit solves stopped at the iteration cap");
                }
            }
        }
        (e, r) => panic!("{name}: expected {e}, got {:?}", r.err()),
    }
    Ok(())
}

fn main() {
    let args = Arguments::from_args();
    let files = common::stress_files();
    common::settle_shared_packings(&files);
    let count = files.len();
    let mut trials = vec![Trial::test("the_suite_has_its_eighteen_stress_cases", move || {
        if count >= 18 {
            Ok(())
        } else {
            Err(format!("{count} stress cases found, expected at least 18").into())
        }
    })];
    trials.extend(files.into_iter().map(|f| {
        let name = f.file_stem().unwrap().to_string_lossy().to_string();
        Trial::test(name, move || stable_or_refused_as_declared(&f))
    }));
    libtest_mimic::run(&args, trials).exit();
}
