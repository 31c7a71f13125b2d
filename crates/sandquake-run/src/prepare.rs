//! The one preparation path, case -> packing -> start -> simulation, that `sandquake run`,
//! Python's `Simulation.from_case` and the convergence study share: the case's packing loaded
//! from its cache (or settled and cached), its preparation phase
//! ([`sandquake::simulation::Start::prepare`]), then the simulation at t = 0.

use crate::observer::Observer;
use sandquake::case::Case;
use sandquake::packing::PackingState;
use sandquake::scene::SceneSpec;
use sandquake::simulation::Start;
use sandquake::{Result, Simulation};

/// A case prepared to run: its settled packing, the start its preparation phase made (the
/// packing relaxed and its contact histories, when the case relaxes before t = 0) and its
/// simulation at t = 0.
pub struct Prepared {
    pub case: Case,
    pub packing: PackingState,
    /// Whether the packing was settled now (not found in its cache).
    pub settled_now: bool,
    pub start: Start<'static>,
    pub simulation: Simulation,
}

/// A case's settled packing and the start its preparation phase made (the first half of
/// [`prepare`]: what a study of variants with time steps of their own starts from).
pub struct Started {
    pub packing: PackingState,
    /// Whether the packing was settled now (not found in its cache).
    pub settled_now: bool,
    pub start: Start<'static>,
    /// The case's scene spec, at the case's own settings.
    pub spec: SceneSpec,
}

/// Prepares `case` on `threads` threads, reporting its steps to `observer`. The scene's inputs
/// (a motion record) are read and checked before the packing is settled.
pub fn prepare(case: Case, threads: usize, observer: &mut dyn Observer) -> Result<Prepared> {
    let Started { packing, settled_now, start, spec } = start(&case, threads, observer)?;
    let simulation = Simulation::new(&start, spec, threads)?;
    let info = simulation.info();
    if info.relaxed_for > 0.0 {
        observer.note(&format!("  relaxed {:.4} s before t = 0 (no shaking)", info.relaxed_for));
    }
    observer.note(&format!("  unbalanced force at t = 0: {:.3e} (mean net force on a grain / mean contact force)", info.start_unbalanced_force));
    for w in &info.warnings {
        observer.warning(w);
    }
    Ok(Prepared { case, packing, settled_now, start, simulation })
}

/// The first half of [`prepare`]: the packing loaded (or settled and cached) and the start at
/// t = 0 (relaxed, when the case says so), without the simulation at the case's own dt.
pub fn start(case: &Case, threads: usize, observer: &mut dyn Observer) -> Result<Started> {
    observer.note(&format!("packing {} ({})", case.packing.packing.name, case.packing_path.display()));
    let spec = SceneSpec::from_case(case)?;
    let (packing, settled_now) = sandquake_io::load_or_settle(case, threads, |t, rms| observer.settling(t, rms))?;
    if settled_now {
        observer.note("  settled and cached");
    }
    let start = Start::prepare(&packing, &spec, threads)?.into_owned();
    Ok(Started { packing, settled_now, start, spec })
}

/// The start and the simulation of `case` from its settled `packing` (the second half of
/// [`prepare`], for a caller that has the packing).
pub fn simulation(case: &Case, packing: &PackingState, threads: usize) -> Result<Simulation> {
    Ok(started(packing, SceneSpec::from_case(case)?, threads)?.1)
}

/// The start of a scene of `spec` from its settled `packing`, and its simulation at t = 0.
pub fn started(packing: &PackingState, spec: SceneSpec, threads: usize) -> Result<(Start<'static>, Simulation)> {
    let start = Start::prepare(packing, &spec, threads)?.into_owned();
    let simulation = Simulation::new(&start, spec, threads)?;
    Ok((start, simulation))
}
