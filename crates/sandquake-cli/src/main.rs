//! `sandquake`: run TOML case files and write HDF5, check cases, benchmark the step.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use sandquake::case::Case;
use sandquake::{bench_scene, Error, Simulation};
use sandquake_io::{load_or_settle, OutputWriter, RunStatus};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "sandquake", version, about = "2D DEM of saturated sand under seismic shaking")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case file and write its HDF5 output.
    Run {
        case: PathBuf,
        /// Output file (default: the case name with .h5, in the current directory).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Stop at this simulated time, s (default: the case's duration).
        #[arg(long)]
        until: Option<f64>,
        /// Worker threads (0: all cores). Results do not depend on it.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
        /// Print the wall time of each stage of the step at the end.
        #[arg(long)]
        timings: bool,
    },
    /// Validate a case and print its scene summary and time-step limits.
    Check { case: PathBuf },
    /// Time the step on a generated dry shaking scene of N grains.
    Bench {
        #[arg(long, default_value_t = 20000)]
        particles: usize,
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Untimed settling steps before the timed ones.
        #[arg(long, default_value_t = 3000)]
        settle_steps: u64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run { case, output, until, threads, quiet, timings } => run(&case, output, until, threads, quiet, timings),
        Command::Check { case } => check(&case),
        Command::Bench { particles, steps, threads, settle_steps } => bench(particles, steps, threads, settle_steps),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                Error::Case { .. } | Error::Io { .. } | Error::InvalidArgument(_) => 2,
                Error::Unstable(_) => 3,
                Error::BlowUp { .. } => 4,
                Error::Interrupted { .. } => 130,
            })
        }
    }
}

fn settle_progress(quiet: bool) -> impl FnMut(f64, f64) {
    let mut last = Instant::now();
    move |t, rms| {
        if !quiet && last.elapsed().as_secs_f64() > 1.0 {
            eprintln!("  settling packing: t = {t:.3} s, rms speed {rms:.2e} m/s");
            last = Instant::now();
        }
    }
}

fn prepare(path: &Path, threads: usize, quiet: bool) -> sandquake::Result<(Case, Simulation)> {
    let case = Case::from_path(path)?;
    if !quiet {
        eprintln!("packing {} ({})", case.packing.packing.name, case.packing_path.display());
    }
    let (packing, built) = load_or_settle(&case, threads, settle_progress(quiet))?;
    if built && !quiet {
        eprintln!("  settled and cached");
    }
    let sim = Simulation::from_case(&case, &packing, threads)?;
    Ok((case, sim))
}

fn run(path: &Path, output: Option<PathBuf>, until: Option<f64>, threads: usize, quiet: bool, timings: bool) -> sandquake::Result<()> {
    // Everything is validated before the output file is touched, so a bad case loses nothing.
    let (case, mut sim) = prepare(path, threads, quiet)?;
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
    let out = output.unwrap_or_else(|| PathBuf::from(format!("{}.h5", path.file_stem().and_then(|s| s.to_str()).unwrap_or("out"))));
    let dt = sim.dt();
    let total = (duration / dt).round() as u64;
    let every = |interval: f64| ((interval / dt).round() as u64).max(1);
    let (series_every, snap_every) = (every(case.file.output.series_interval), every(case.file.output.snapshot_interval));

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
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
        _ => Ok(()),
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

fn check(path: &Path) -> sandquake::Result<()> {
    let case = Case::from_path(path)?;
    let (packing, built) = load_or_settle(&case, 1, settle_progress(false))?;
    let sim = Simulation::from_case(&case, &packing, 1)?;
    let info = sim.info();
    let f = &case.file;
    println!("case {}: ok", path.display());
    println!("  packing      {} ({}{})", case.packing.packing.name, case.packing_path.display(), if built { ", settled now" } else { ", cached" });
    println!("  particles    {} grains, {} laminar wall, {} moving with the ground", info.n_free, info.n_wall, info.n_ground);
    println!(
        "  contact law  normal {:?} (k {:e} N/m, stiffest branch {:e}), tangential {:?}, damping {:?} (eta_n {}, eta_t {})",
        f.contact.normal.model,
        f.contact.normal.stiffness,
        info.law.normal_stiffness,
        f.contact.tangential.model,
        f.contact.damping.model,
        info.law.normal_damping,
        info.law.tangential_damping
    );
    println!("  water        {}", match &f.water { Some(w) => format!("saturated (buoyant weight, rho_w = {} kg/m^3; no pore-pressure network in this version)", w.density), None => "dry".into() });
    println!("  walls        {:?}", f.frame.walls);
    println!("  motion       {}", info.motion);
    println!("               peak ground displacement {:.3e} m, baseline correction peak {:.3e} m/s^2", info.motion_peak_displacement, info.motion_correction_peak);
    println!("  stages       {}", info.stages.join(" -> "));
    println!("  time-step limits (velocity Verlet, damped):");
    for l in &info.limits {
        let mark = if l == &info.binding { "  <- binding" } else { "" };
        println!("    {:<78} k {:>9.3e} N/m  m {:>9.3e} kg  c {:>9.3e} N s/m  dt_max {:>9.3e} s{mark}", l.name, l.stiffness, l.mass, l.damping, l.dt_max);
    }
    println!(
        "  dt           {:e} s ({}; {:.2} of the binding limit)",
        info.dt,
        if case.dt_fixed.is_some() { "given" } else { "auto" },
        info.dt / info.binding.dt_max
    );
    println!("  steps        {}", (f.simulation.duration / info.dt).round() as u64);
    for w in &info.warnings {
        println!("  warning      {w}");
    }
    Ok(())
}

fn bench(particles: usize, steps: u64, threads: usize, settle_steps: u64) -> sandquake::Result<()> {
    let packing = bench_scene::deposit(particles, 12345);
    let mut settle = Simulation::new(&packing, bench_scene::spec(false), threads)?;
    settle.step(settle_steps)?;
    let roles = packing.role.clone();
    let settled = settle.packing_state(&roles);
    let mut sim = Simulation::new(&settled, bench_scene::spec(true), threads)?;
    let t0 = Instant::now();
    sim.step(steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let (z, _) = sandquake::diagnostics::contact_statistics(&sim.contacts(), particles);
    let rate = particles as f64 * steps as f64 / wall;
    println!(
        "sandquake N={particles} threads={} steps={steps} wall_s={wall:.3} contacts_per_grain={z:.2} rebuilds={} particle_steps_per_s={rate:.4e}",
        sim.threads(),
        sim.world().monitor.rebuilds
    );
    Ok(())
}
