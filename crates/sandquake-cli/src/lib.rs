//! The commands of the `sandquake` binary, as a library so tests can call them directly.

pub mod convergence;

use indicatif::{ProgressBar, ProgressStyle};
use sandquake::case::Case;
use sandquake::{bench_scene, Error, Simulation};
use sandquake_io::{load_or_settle, OutputWriter, RunStatus};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Options of `sandquake run`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output file (default: the case name with .h5, in the current directory).
    pub output: Option<PathBuf>,
    /// Stop at this simulated time, s.
    pub until: Option<f64>,
    /// Worker threads (0: all cores).
    pub threads: usize,
    pub quiet: bool,
    pub timings: bool,
    /// After the run, estimate its time-discretisation error by a shadow run at dt/2 over
    /// this early window, s (clipped to the run's length).
    pub estimate_error: Option<f64>,
}

/// What a finished `run` reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub output: PathBuf,
    pub steps: u64,
    pub wall_time_s: f64,
    pub particle_steps_per_s: f64,
}

/// Exit code for an error.
pub fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Case { .. } | Error::Io { .. } | Error::InvalidArgument(_) => 2,
        Error::Unstable(_) => 3,
        Error::BlowUp { .. } => 4,
        Error::Interrupted { .. } => 130,
    }
}

pub fn settle_progress(quiet: bool) -> impl FnMut(f64, f64) {
    let mut last = Instant::now();
    move |t, rms| {
        if !quiet && last.elapsed().as_secs_f64() > 1.0 {
            eprintln!("  settling packing: t = {t:.3} s, rms speed {rms:.2e} m/s");
            last = Instant::now();
        }
    }
}

/// The case, its settled packing (loaded or settled and cached) and its simulation at t = 0.
pub fn prepare(path: &Path, threads: usize, quiet: bool) -> sandquake::Result<(Case, sandquake::packing::PackingState, Simulation)> {
    let case = Case::from_path(path)?;
    if !quiet {
        eprintln!("packing {} ({})", case.packing.packing.name, case.packing_path.display());
    }
    let (packing, built) = load_or_settle(&case, threads, settle_progress(quiet))?;
    if built && !quiet {
        eprintln!("  settled and cached");
    }
    let sim = Simulation::from_case(&case, &packing, threads)?;
    Ok((case, packing, sim))
}

/// Runs a case and writes its output; the interrupt flag is checked between output intervals.
pub fn run(path: &Path, opts: &RunOptions, stop: Arc<AtomicBool>) -> sandquake::Result<RunReport> {
    let RunOptions { output, until, threads, quiet, timings, estimate_error } = opts.clone();
    // Everything is validated before the output file is touched, so a bad case loses nothing.
    let (case, packing, mut sim) = prepare(path, threads, quiet)?;
    let duration = until.unwrap_or(case.file.simulation.duration);
    if !(duration > 0.0) {
        return Err(Error::InvalidArgument(format!("--until must be a positive time in s, got {duration}")));
    }
    for w in &sim.info().warnings {
        eprintln!("warning: {w}");
    }
    if timings {
        sim.enable_timings();
    }
    // the error estimate starts from the run's own start (the saturated relaxation done once)
    let start = estimate_error.map(|_| sim.packing_state(&packing.role));
    let out = output.unwrap_or_else(|| PathBuf::from(format!("{}.h5", path.file_stem().and_then(|s| s.to_str()).unwrap_or("out"))));
    let dt = sim.dt();
    let total = (duration / dt).round() as u64;
    let every = |interval: f64| ((interval / dt).round() as u64).max(1);
    let (series_every, snap_every) = (every(case.file.output.series_interval), every(case.file.output.snapshot_interval));

    let mut writer = OutputWriter::create(&out, &case.text, &sim)?;
    writer.push_sample(sim.sample())?;
    writer.write_snapshot(&sim)?;
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} steps  t = {msg}  {per_sec}  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let n = sim.world().particles.len() as f64;
    let started = Instant::now();
    let mut status = RunStatus::Complete;
    let mut error = None;
    while sim.steps() < total {
        if stop.load(Ordering::SeqCst) {
            status = RunStatus::Interrupted;
            break;
        }
        let s = sim.steps();
        let next = ((s / series_every + 1) * series_every).min((s / snap_every + 1) * snap_every).min(total);
        if let Err(e) = sim.step(next - s) {
            status = RunStatus::BlownUp(e.to_string());
            error = Some(e);
            break;
        }
        let s = sim.steps();
        if s % series_every == 0 || s == total {
            writer.push_sample(sim.sample())?;
        }
        if s % snap_every == 0 && s != total {
            writer.write_snapshot(&sim)?;
        }
        bar.set_position(s);
        bar.set_message(format!("{:.4} s", sim.time()));
    }
    writer.write_snapshot(&sim)?;
    let wall = started.elapsed().as_secs_f64();
    writer.finish(&sim, &status, wall)?;
    bar.finish_and_clear();
    // The error estimate runs after the output is complete, so an interrupt or a failure in it
    // loses nothing of the run; a blown-up run gets none.
    let estimate = match (estimate_error, &status, &start) {
        (Some(window), RunStatus::Complete, Some(start)) => match convergence::estimate_error(&case, start, sim.dt(), window.min(duration)) {
            Ok(e) => {
                writer.write_error_estimate(e.window, e.position, e.pressure, e.porosity, e.wall_time_s)?;
                Some(e)
            }
            Err(e) => {
                // the run itself is complete and written: a failed estimate is reported, not fatal
                eprintln!("warning: no error estimate: {e}");
                None
            }
        },
        _ => None,
    };
    let steps = sim.steps();
    eprintln!(
        "{}: {steps} steps, t = {:.6} s, wall {wall:.2} s, {:.3e} particle-steps/s, largest overlap {:.3e} of a radius, {} neighbour rebuilds -> {}",
        status_word(&status),
        sim.time(),
        n * steps as f64 / wall.max(1e-9),
        sim.world().monitor.max_overlap_ratio_run,
        sim.world().monitor.rebuilds,
        out.display()
    );
    let e = sim.energy();
    eprintln!(
        "energy (J/m): work input {:.4e}, dissipated {:.4e}, kinetic {:.3e}; balance residual {:.3e} ({:.2e} of the energy turned over)",
        e.work_input,
        e.dissipated,
        e.kinetic,
        sim.energy_residual(),
        sim.energy_residual_relative()
    );
    if let Some(p) = sim.pores() {
        let (solves, iterations, unconverged) = p.solver_stats();
        eprintln!(
            "pore water: {} rebuilds, water balance residual {:.2e} (relative), exchanged at rebuilds {:.3e} m^2{}",
            p.rebuilds,
            p.water_balance_residual(),
            p.rebuild_exchange(),
            if solves > 0 { format!(", implicit solver {:.1} CG iterations per solve, {unconverged} unconverged", iterations as f64 / solves as f64) } else { String::new() }
        );
    }
    if let Some(e) = &estimate {
        eprintln!("{}", e.summary());
    }
    if let Some(t) = sim.timings() {
        let sum: f64 = t.iter().map(|(_, d)| d.as_secs_f64()).sum();
        eprintln!("stage timings (wall s, share of the step):");
        for (name, d) in t {
            eprintln!("  {name:<16} {:>9.4}  {:>5.1}%", d.as_secs_f64(), 100.0 * d.as_secs_f64() / sum.max(1e-12));
        }
    }
    match (status, error) {
        (_, Some(e)) => Err(e),
        (RunStatus::Interrupted, _) => Err(Error::Interrupted { step: steps, time: sim.time() }),
        _ => Ok(RunReport { output: out, steps, wall_time_s: wall, particle_steps_per_s: n * steps as f64 / wall.max(1e-9) }),
    }
}

fn status_word(s: &RunStatus) -> &'static str {
    match s {
        RunStatus::Complete => "done",
        RunStatus::Interrupted => "interrupted",
        RunStatus::BlownUp(_) => "BLOWN UP",
        RunStatus::Running => "running",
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
