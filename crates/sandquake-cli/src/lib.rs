//! The commands of the `sandquake` binary (`check`, `bench`; `run` and `convergence` are
//! [`sandquake_run`]'s), as a library so tests can call them directly.

use sandquake::case::Case;
use sandquake::{bench_scene, Error, Simulation};
use sandquake_io::load_or_settle;
pub use sandquake_run::{convergence, run, settle_progress, RunOptions, RunReport};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Exit code for an error.
pub fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Case { .. } | Error::Io { .. } | Error::InvalidArgument(_) => 2,
        Error::Unstable(_) => 3,
        Error::BlowUp { .. } => 4,
        Error::Interrupted { .. } => 130,
    }
}

/// Validates a case; returns the scene summary and its time-step limits.
pub fn check(path: &Path) -> sandquake::Result<String> {
    let mut o = String::new();
    let case = Case::from_path(path)?;
    let (packing, built) = load_or_settle(&case, 1, settle_progress(false))?;
    let sim = Simulation::from_case(&case, &packing, 1)?;
    let info = sim.info();
    let f = &case.file;
    let _ = writeln!(o, "case {}: ok", path.display());
    let _ = writeln!(o, "  packing      {} ({}{})", case.packing.packing.name, case.packing_path.display(), if built { ", settled now" } else { ", cached" });
    let _ = writeln!(o, "  particles    {} grains, {} laminar wall, {} moving with the ground", info.n_free, info.n_wall, info.n_ground);
    let _ = writeln!(o, 
        "  contact law  normal {} (k {:e} N/m, stiffest branch {:e}), tangential {}, damping {} (eta_n {}, eta_t {})",
        f.contact.normal.model(),
        f.contact.normal.stiffness(),
        info.law.normal_stiffness,
        f.contact.tangential.model(),
        f.contact.damping.model(),
        info.law.normal_damping,
        info.law.tangential_damping
    );
    let _ = writeln!(o, "  water        {}", match (&f.water, sim.pores()) {
        (Some(w), Some(p)) => format!(
            "saturated, pore pressure: rho_w {} kg/m^3, E_w {:e} N/m, k1 {:e} k2 {:e} k3 {:e} 1/s, eps_m {:e} m, l_m {:e} m; {} pores, {} links, rebuild every {} steps or {:e} m; pore force {}",
            w.density, p.settings().bulk_modulus, p.settings().permeability_open, p.settings().permeability_contact, p.settings().permeability_frame,
            p.settings().contact_gap, p.settings().pore_gap, p.area().len(), p.link_count(), p.settings().rebuild_interval, p.settings().rebuild_displacement,
            match (p.settings().gradient_force, p.settings().ledger_gap_work) {
                (true, _) => "minus the water energy's gradient (arcs and open gaps)",
                (false, true) => "Eq. 3 (arcs; the water's work on the open gaps booked in the energy balance)",
                (false, false) => "Eq. 3 (arcs; the open gaps' work not booked)",
            }
        ),
        (Some(w), None) => format!("saturated, static water only (buoyant weight, rho_w = {} kg/m^3)", w.density),
        (None, _) => "dry".into(),
    });
    let _ = writeln!(o, "  walls        {:?}", f.frame.walls);
    let _ = writeln!(o, "  motion       {}", info.motion);
    let _ = writeln!(o, "               peak ground displacement {:.3e} m, baseline correction peak {:.3e} m/s^2", info.motion_peak_displacement, info.motion_correction_peak);
    let _ = writeln!(o, "  stages       {}", info.stages.join(" -> "));
    let _ = writeln!(o, "  time-step limits ({:?} integrator, damped):", f.simulation.integrator);
    for l in &info.limits {
        let mark = if l == &info.binding { "  <- binding" } else { "" };
        if l.mass > 0.0 {
            let _ = writeln!(o, "    {:<78} k {:>9.3e} N/m  m {:>9.3e} kg  c {:>9.3e} N s/m  dt_max {:>9.3e} s{mark}", l.name, l.stiffness, l.mass, l.damping, l.dt_max);
        } else {
            let _ = writeln!(o, "    {:<78} rate {:>9.3e} 1/s {:>42} dt_max {:>9.3e} s{mark}", l.name, l.stiffness, "", l.dt_max);
        }
    }
    let _ = writeln!(o, 
        "  dt           {:e} s ({}; {:.2} of the binding limit)",
        info.dt,
        if case.dt_fixed().is_some() { "given" } else { "auto" },
        info.dt / info.binding.dt_max
    );
    let _ = writeln!(o, "  steps        {}", (f.simulation.duration / info.dt).round() as u64);
    for w in &info.warnings {
        let _ = writeln!(o, "  warning      {w}");
    }
    Ok(o)
}

/// Times the step on a generated shaking scene; returns the result line.
/// With `saturated`, the same settled packing is shaken with the paper's undrained pore water.
/// `flow_interval` sets the saturated scene's Darcy-flow interval (steps).
pub fn bench(particles: usize, steps: u64, threads: usize, settle_steps: u64, saturated: bool, flow_interval: u64) -> sandquake::Result<String> {
    let packing = bench_scene::deposit(particles, 12345);
    let mut settle = Simulation::new(&packing, bench_scene::spec(false), threads)?;
    settle.step(settle_steps)?;
    let roles = packing.role.clone();
    let settled = settle.packing_state(&roles);
    let mut spec = if saturated { bench_scene::saturated_spec(true) } else { bench_scene::spec(true) };
    if let Some(w) = spec.water.as_mut() {
        w.flow_interval = flow_interval.max(1);
    }
    let mut sim = Simulation::new(&settled, spec, threads)?;
    if std::env::var_os("SANDQUAKE_BENCH_TIMINGS").is_some() {
        sim.enable_timings();
    }
    let t0 = Instant::now();
    sim.step(steps)?;
    let wall = t0.elapsed().as_secs_f64();
    if let Some(t) = sim.timings() {
        for (name, d) in t {
            eprintln!("  {name:<16} {:>9.4} s", d.as_secs_f64());
        }
    }
    let (z, _) = sandquake::diagnostics::contact_statistics(&sim.contacts(), particles);
    let rate = particles as f64 * steps as f64 / wall;
    Ok(format!(
        "sandquake N={particles} {} threads={} steps={steps} wall_s={wall:.3} contacts_per_grain={z:.2} rebuilds={} particle_steps_per_s={rate:.4e}",
        if saturated { "saturated" } else { "dry" },
        sim.threads(),
        sim.world().monitor.rebuilds
    ))
}
