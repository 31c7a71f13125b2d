//! `sandquake convergence`: error against run time for each accuracy knob of a case.
//!
//! Variants: every integrator at every time step; every other pore solver, every rebuild
//! interval and every Darcy-flow interval at the case's own time step. The reference is the run at the finest time step with
//! the reference integrator (a setting; the CLI defaults to the predicted velocity Verlet). For each variant: wall time, steps, and the error against
//! the reference of (a) grain positions at a short horizon (before the assembly's chaos
//! separates trajectories), as RMS over grains in units of the mean radius; (b) the block
//! excess-pressure histories over the whole run, RMS over samples and blocks relative to the
//! reference's RMS; (c) the porosity history, RMS difference. The pore diagram's rebuild
//! interval (in steps) is rescaled with each variant's dt so that all rebuild at the same times,
//! and a saturated case's initial relaxation is run once, so that all start from one state.

use sandquake::case::{Case, IntegratorName, PoreSolverName};
use sandquake::packing::{PackingState, Role};
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::{Error, Result, Simulation, Vec2};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What to vary.
#[derive(Debug, Clone)]
pub struct Knobs {
    pub dts: Vec<f64>,
    pub integrators: Vec<IntegratorName>,
    pub pore_solvers: Vec<PoreSolverName>,
    pub rebuild_intervals: Vec<u64>,
    /// Darcy-flow update intervals (steps, saturated cases, explicit solver), at the case's dt.
    pub flow_intervals: Vec<u64>,
    /// Horizon of the position error, s.
    pub horizon: f64,
    /// Simulated time of each run, s (default: the case's duration).
    pub until: Option<f64>,
    /// Interval of the compared histories, s.
    pub sample_interval: f64,
    /// Integrator of the reference run (at the finest time step).
    pub reference_integrator: IntegratorName,
}

/// One variant's result.
#[derive(Debug, Clone)]
pub struct Row {
    pub knob: &'static str,
    pub label: String,
    pub dt: f64,
    pub steps: u64,
    pub wall_time_s: f64,
    pub position_error: f64,
    pub pressure_error: f64,
    pub porosity_error: f64,
    /// "ok", or why the variant has no errors (refused as unstable, blown up): a failed
    /// variant is a result of the study, not the end of it.
    pub status: String,
}

struct Trace {
    positions_at_horizon: Vec<Vec2>,
    pressure: Vec<Vec<f64>>,
    porosity: Vec<f64>,
    steps: u64,
    wall: f64,
}

#[derive(Debug, Clone)]
struct Variant {
    knob: &'static str,
    label: String,
    dt: f64,
    integrator: IntegratorName,
    solver: Option<PoreSolverName>,
    rebuild: Option<u64>,
    flow: Option<u64>,
}

impl Variant {
    /// A variant at `dt` with `integrator` and the case's own pore solver and intervals.
    fn new(knob: &'static str, label: String, dt: f64, integrator: IntegratorName) -> Self {
        Self { knob, label, dt, integrator, solver: None, rebuild: None, flow: None }
    }
}

/// Runs variant `v` from `packing` for `until` s: grain positions at `horizon` s, block
/// pressures and porosity every `sample_interval` s (which `v.dt` must divide).
fn run_variant(case: &Case, start: &Start<'_>, v: &Variant, horizon: f64, sample_interval: f64, until: f64, base_dt: f64) -> Result<Trace> {
    let mut spec = SceneSpec::from_case(case)?;
    spec.set_dt(v.dt);
    spec.integrator = v.integrator;
    if let Some(s) = v.solver {
        spec.set_pore_solver(s);
    }
    if let Some(w) = spec.pore_settings_mut() {
        // Rebuild intervals are counted in steps; keep them the same in time (the case's
        // interval at its own dt), so every variant rebuilds its pore diagram at the same
        // instants and the comparison measures the knob, not when the diagram was redrawn.
        let steps = v.rebuild.unwrap_or(w.rebuild_interval) as f64 * base_dt / v.dt;
        w.rebuild_interval = (steps.round() as u64).max(1);
        // the flow interval is a discretisation of the flow, refined with dt like the rest
        if let Some(f) = v.flow {
            w.flow_interval = f;
        }
    }
    let mut sim = Simulation::new(start, spec, 1)?;
    let per_sample = (sample_interval / v.dt).round() as u64;
    if per_sample == 0 || ((per_sample as f64) * v.dt - sample_interval).abs() > 1e-9 * sample_interval {
        return Err(Error::InvalidArgument(format!("dt {:e} s must divide the sample interval {:e} s", v.dt, sample_interval)));
    }
    let horizon_step = (horizon / v.dt).round() as u64;
    let total = (until / v.dt).round() as u64;
    let mut trace = Trace { positions_at_horizon: Vec::new(), pressure: Vec::new(), porosity: Vec::new(), steps: 0, wall: 0.0 };
    let t0 = Instant::now();
    while sim.steps() < total {
        let next = (sim.steps() + per_sample).min(total);
        let to_horizon = if sim.steps() < horizon_step && next > horizon_step { horizon_step } else { next };
        sim.step(to_horizon - sim.steps())?;
        if sim.steps() == horizon_step {
            trace.positions_at_horizon = sim.world().particles.position.clone();
        }
        if sim.steps() % per_sample == 0 {
            let s = sim.sample();
            trace.porosity.push(s.porosity);
            trace.pressure.push(s.pore.map_or_else(|| vec![0.0; s.block_porosity.len()], |p| p.block_excess_pore_pressure));
        }
    }
    trace.wall = t0.elapsed().as_secs_f64();
    trace.steps = sim.steps();
    Ok(trace)
}

fn rms(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// Mean radius and number of the free grains.
fn grain_scale(p: &PackingState) -> (f64, usize) {
    let grains: Vec<f64> = (0..p.len()).filter(|&i| p.role[i] == Role::Free).map(|i| p.radius[i]).collect();
    (grains.iter().sum::<f64>() / grains.len().max(1) as f64, grains.len())
}

/// Errors of `t` against the reference `r`: (positions at the horizon, RMS over grains / mean
/// radius; block pressures, RMS over samples and blocks in N/m; porosity, RMS).
fn errors(t: &Trace, r: &Trace, n_grains: usize, mean_r: f64) -> (f64, f64, f64) {
    let pos = rms((0..n_grains).map(|i| (t.positions_at_horizon[i] - r.positions_at_horizon[i]).norm() / mean_r));
    let n = t.pressure.len().min(r.pressure.len());
    let pre = rms((0..n).flat_map(|k| t.pressure[k].iter().zip(&r.pressure[k]).map(|(a, b)| a - b)));
    let por = rms((0..n).map(|k| t.porosity[k] - r.porosity[k]));
    (pos, pre, por)
}

/// A run's own time-discretisation error estimate (`sandquake run --estimate-error`): the run's
/// first `window` s at its time step against a shadow run at half of it, from the same state.
#[derive(Debug, Clone)]
pub struct ErrorEstimate {
    /// Simulated time compared, s.
    pub window: f64,
    /// RMS difference of the grain positions at the window's end, in mean radii.
    pub position: f64,
    /// RMS difference of the block excess pressures over the window, N/m, and relative to
    /// the shadow's RMS (saturated scenes).
    pub pressure: Option<(f64, f64)>,
    /// RMS difference of the porosity history.
    pub porosity: f64,
    /// Wall time of both runs, s.
    pub wall_time_s: f64,
}

impl ErrorEstimate {
    /// One line for the run summary.
    pub fn summary(&self) -> String {
        let pressure = match self.pressure {
            Some((abs, rel)) => format!(", block pressures {rel:.2e} relative ({abs:.2e} N/m)"),
            None => String::new(),
        };
        format!(
            "error estimate (against a dt/2 shadow over the first {:.4} s, {:.2} s wall): positions {:.2e} of a mean radius{pressure}, porosity {:.2e}",
            self.window, self.wall_time_s, self.position, self.porosity
        )
    }
}

/// Runs `case` for `window` s at `dt` and at `dt / 2` from `start` (the run's own start: its
/// settled packing, relaxed when saturated; with the pore rebuilds at the same times) and
/// compares them: what halving the step would change, which for a scheme of order p is
/// (1 - 2^-p) of the run's own error (3/4 for second order, 1/2 for first).
pub fn estimate_error(case: &Case, start: &Start<'_>, dt: f64, window: f64) -> Result<ErrorEstimate> {
    if !(window > 0.0 && window.is_finite()) {
        return Err(Error::InvalidArgument(format!("--estimate-window must be a positive time in s, got {window}")));
    }
    // a whole number of steps, so that the run and its shadow (twice as many) end together
    let steps = (window / dt).round().max(1.0);
    let window = steps * dt;
    let sample_interval = ((steps / 20.0).floor()).max(1.0) * dt;
    let integrator = case.file.simulation.integrator;
    // (the pore rebuild interval stays the case's in time: base dt is the run's own)
    let run = |step: f64| run_variant(case, start, &Variant::new("dt", format!("dt={step:e}"), step, integrator), window, sample_interval, window, dt);
    let t0 = Instant::now();
    let (run, shadow) = (run(dt)?, run(0.5 * dt)?);
    let (mean_r, n_grains) = grain_scale(&start.packing);
    let (position, pressure, porosity) = errors(&run, &shadow, n_grains, mean_r);
    let saturated = case.file.water.as_ref().is_some_and(|w| w.pore_pressure);
    let scale = rms(shadow.pressure.iter().flat_map(|b| b.iter().copied()));
    Ok(ErrorEstimate {
        window,
        position,
        pressure: saturated.then(|| (pressure, if scale > 0.0 { pressure / scale } else { 0.0 })),
        porosity,
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
}

/// Runs every variant; returns the rows and a printable table.
pub fn convergence(path: &Path, knobs: &Knobs) -> Result<(Vec<Row>, String)> {
    // The state every variant starts from: the case's settled packing, relaxed once (under
    // buoyant weight when saturated, or into equilibrium under the case's law with a `[start]`
    // section) at the case's own dt, so that the errors measure the shaking run only, not the
    // divergence of the relaxation run at different steps.
    let case = Case::from_path(path)?;
    let packing = crate::prepare::start(&case, 1, &mut crate::Silent)?.start;
    let until = knobs.until.unwrap_or(case.file.simulation.duration);
    let base_dt = case.dt_fixed().ok_or_else(|| Error::InvalidArgument("convergence needs a case with a fixed dt".into()))?;
    let mut variants = Vec::new();
    for &integ in &knobs.integrators {
        for &dt in &knobs.dts {
            variants.push(Variant::new("dt", format!("{integ:?} dt={dt:e}"), dt, integ));
        }
    }
    let saturated = case.file.water.as_ref().is_some_and(|w| w.pore_pressure);
    let integrator = case.file.simulation.integrator;
    if saturated {
        for &s in &knobs.pore_solvers {
            variants.push(Variant { solver: Some(s), ..Variant::new("pore_solver", format!("{s:?}"), base_dt, integrator) });
        }
        for &f in &knobs.flow_intervals {
            variants.push(Variant { flow: Some(f), ..Variant::new("flow_interval", format!("flow every {f}"), base_dt, integrator) });
        }
        for &r in &knobs.rebuild_intervals {
            variants.push(Variant { rebuild: Some(r), ..Variant::new("rebuild_interval", format!("rebuild every {r}"), base_dt, integrator) });
        }
    }
    let finest = knobs.dts.iter().cloned().fold(f64::INFINITY, f64::min);
    let ref_integrator = knobs.reference_integrator;
    let reference = Variant::new("reference", format!("{ref_integrator:?} dt={finest:e}"), finest, ref_integrator);
    let run = |v: &Variant| run_variant(&case, &packing, v, knobs.horizon, knobs.sample_interval, until, base_dt);
    let r = run(&reference)?;
    let (mean_r, n_grains) = grain_scale(&packing.packing);
    let u_scale = rms(r.pressure.iter().flat_map(|b| b.iter().copied())).max(1e-300);
    let mut rows = vec![Row {
        knob: "reference",
        label: reference.label.clone(),
        dt: finest,
        steps: r.steps,
        wall_time_s: r.wall,
        position_error: 0.0,
        pressure_error: 0.0,
        porosity_error: 0.0,
        status: "ok".into(),
    }];
    for v in variants {
        if v.knob == "dt" && v.dt == finest && v.integrator == ref_integrator {
            continue; // that is the reference
        }
        match run(&v) {
            Ok(t) => {
                let (pos, pre, por) = errors(&t, &r, n_grains, mean_r);
                let pre = if saturated { pre / u_scale } else { 0.0 };
                rows.push(Row {
                    knob: v.knob,
                    label: v.label,
                    dt: v.dt,
                    steps: t.steps,
                    wall_time_s: t.wall,
                    position_error: pos,
                    pressure_error: pre,
                    porosity_error: por,
                    status: "ok".into(),
                });
            }
            Err(e @ (Error::Unstable(_) | Error::BlowUp { .. })) => {
                let status = match e {
                    Error::Unstable(_) => "refused: above the stability limit",
                    _ => "blown up",
                };
                rows.push(Row {
                    knob: v.knob,
                    label: v.label,
                    dt: v.dt,
                    steps: 0,
                    wall_time_s: 0.0,
                    position_error: f64::NAN,
                    pressure_error: f64::NAN,
                    porosity_error: f64::NAN,
                    status: status.into(),
                });
            }
            Err(e) => return Err(e),
        }
    }
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{:<17} {:<36} {:>10} {:>9} {:>9} {:>12} {:>12} {:>12}",
        "knob", "variant", "dt (s)", "steps", "wall (s)", "pos/r_mean", "pressure", "porosity"
    );
    for row in &rows {
        let _ = write!(
            table,
            "{:<17} {:<36} {:>10.3e} {:>9} {:>9.2} {:>12.3e} {:>12.3e} {:>12.3e}",
            row.knob, row.label, row.dt, row.steps, row.wall_time_s, row.position_error, row.pressure_error, row.porosity_error
        );
        let _ = writeln!(table, "{}", if row.status == "ok" { String::new() } else { format!("  ({})", row.status) });
    }
    Ok((rows, table))
}

/// The rows as CSV.
pub fn to_csv(rows: &[Row]) -> String {
    let mut s = String::from("knob,variant,dt_s,steps,wall_time_s,position_error_over_mean_radius,pressure_error_relative,porosity_error,status\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{:e},{},{},{:e},{:e},{:e},{}",
            r.knob, r.label, r.dt, r.steps, r.wall_time_s, r.position_error, r.pressure_error, r.porosity_error, r.status
        );
    }
    s
}
