//! The run driver: a case file to its HDF5 output. The case is validated and its packing loaded
//! (or settled and cached) and prepared before the output file is touched, so a bad case loses
//! nothing; then the scene is stepped between output intervals, sampled and written, and the
//! stop flag (Ctrl-C in the CLI, KeyboardInterrupt in Python) is checked between intervals. The
//! CLI (`sandquake run`) and the Python package (`sandquake.run_case`) both call [`run`].

pub mod convergence;

use indicatif::{ProgressBar, ProgressStyle};
use sandquake::case::Case;
use sandquake::layers::LayerGrid;
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::{Error, Simulation};
use sandquake_io::{load_or_settle, preflight, OutputWriter, RunStatus};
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
    /// No progress bar and no settling messages.
    pub quiet: bool,
    /// Print the end-of-run summary (status, speed, energy and water balance, timings) to
    /// stderr: the CLI does, the Python package does not.
    pub summary: bool,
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
    let (case, packing, _, sim) = prepare_start(Case::from_path(path)?, threads, quiet)?;
    Ok((case, packing, sim))
}

/// [`prepare`], with the start the simulation was built from (the packing relaxed and its
/// contact histories, when the case relaxes before t = 0).
fn prepare_start(case: Case, threads: usize, quiet: bool) -> sandquake::Result<(Case, sandquake::packing::PackingState, Start<'static>, Simulation)> {
    if !quiet {
        eprintln!("packing {} ({})", case.packing.packing.name, case.packing_path.display());
    }
    // the scene's inputs (a motion record) are read and checked before the packing is settled
    let spec = SceneSpec::from_case(&case)?;
    let (packing, built) = load_or_settle(&case, threads, settle_progress(quiet))?;
    if built && !quiet {
        eprintln!("  settled and cached");
    }
    let start = sandquake::simulation::start_state(&packing, &spec, threads)?.into_owned();
    let sim = Simulation::from_start(&start, spec, threads)?;
    if !quiet {
        report_start(&sim);
    }
    Ok((case, packing, start, sim))
}

/// Prints how the run starts: its relaxation and its unbalanced force at t = 0.
fn report_start(sim: &Simulation) {
    let info = sim.info();
    if info.relaxed_for > 0.0 {
        eprintln!("  relaxed {:.4} s before t = 0 (no shaking)", info.relaxed_for);
    }
    eprintln!("  unbalanced force at t = 0: {:.3e} (mean net force on a grain / mean contact force)", info.start_unbalanced_force);
}

/// Runs a case and writes its output; the interrupt flag is checked between output intervals.
pub fn run(path: &Path, opts: &RunOptions, stop: Arc<AtomicBool>) -> sandquake::Result<RunReport> {
    let RunOptions { output, until, threads, quiet, summary, timings, estimate_error } = opts.clone();
    // Everything is validated before the output file is touched, so a bad case loses nothing;
    // the output path and the disk's space before the packing is settled.
    let case = Case::from_path(path)?;
    let duration = until.unwrap_or(case.file.simulation.duration);
    if !(duration > 0.0) {
        return Err(Error::InvalidArgument(format!("--until must be a positive time in s, got {duration}")));
    }
    let out = output.unwrap_or_else(|| PathBuf::from(format!("{}.h5", path.file_stem().and_then(|s| s.to_str()).unwrap_or("out"))));
    preflight::check_output_path(&out)?;
    preflight::check_output_space(&out, preflight::estimated_output_bytes(&case, duration))?;
    let (case, _, start, mut sim) = prepare_start(case, threads, quiet)?;
    for w in &sim.info().warnings {
        eprintln!("warning: {w}");
    }
    if timings {
        sim.enable_timings();
    }
    // the error estimate starts from the run's own start (the saturated relaxation done once)
    let start = estimate_error.map(|_| start);
    let dt = sim.dt();
    let total = (duration / dt).round() as u64;
    let every = |interval: f64| ((interval / dt).round() as u64).max(1);
    let (series_every, snap_every) = (every(case.file.output.series_interval), every(case.file.output.snapshot_interval));

    let mut writer = OutputWriter::create(&out, &case.text, &sim)?;
    let layers = (case.file.output.layers > 0).then(|| LayerGrid::at_start(&sim, case.file.output.layers));
    if let Some(grid) = &layers {
        writer.add_layers(grid, sim.pores().is_some())?;
    }
    let push = |writer: &mut OutputWriter, sim: &Simulation| match &layers {
        Some(grid) => writer.push_sample_with_layers(sim.sample(), grid.sample(sim)),
        None => writer.push_sample(sim.sample()),
    };
    push(&mut writer, &sim)?;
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
            push(&mut writer, &sim)?;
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
    if summary {
        print_summary(&sim, &status, wall, &out, estimate.as_ref());
    }
    match (status, error) {
        (_, Some(e)) => Err(e),
        (RunStatus::Interrupted, _) => Err(Error::Interrupted { step: steps, time: sim.time() }),
        _ => Ok(RunReport { output: out, steps, wall_time_s: wall, particle_steps_per_s: n * steps as f64 / wall.max(1e-9) }),
    }
}

/// What a run prints when it ends: its status, speed, energy balance, water balance, error
/// estimate and stage timings.
fn print_summary(sim: &Simulation, status: &RunStatus, wall: f64, out: &Path, estimate: Option<&convergence::ErrorEstimate>) {
    let steps = sim.steps();
    let n = sim.world().particles.len() as f64;
    eprintln!(
        "{}: {steps} steps, t = {:.6} s, wall {wall:.2} s, {:.3e} particle-steps/s, largest overlap {:.3e} of a radius, {} neighbour rebuilds -> {}",
        status_word(status),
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
    if let Some(e) = estimate {
        eprintln!("{}", e.summary());
    }
    if let Some(t) = sim.timings() {
        let sum: f64 = t.iter().map(|(_, d)| d.as_secs_f64()).sum();
        eprintln!("stage timings (wall s, share of the step):");
        for (name, d) in t {
            eprintln!("  {name:<16} {:>9.4}  {:>5.1}%", d.as_secs_f64(), 100.0 * d.as_secs_f64() / sum.max(1e-12));
        }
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

