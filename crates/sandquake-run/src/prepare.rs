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

/// Prepares `case` on `threads` threads, reporting its steps to `observer`. The scene's inputs
/// (a motion record) are read and checked before the packing is settled.
pub fn prepare(case: Case, threads: usize, observer: &mut dyn Observer) -> Result<Prepared> {
    observer.note(&format!("packing {} ({})", case.packing.packing.name, case.packing_path.display()));
    let spec = SceneSpec::from_case(&case)?;
    let (packing, built) = sandquake_io::load_or_settle(&case, threads, |t, rms| observer.settling(t, rms))?;
    if built {
        observer.note("  settled and cached");
    }
    let (start, simulation) = started(&packing, spec, threads)?;
    let info = simulation.info();
    if info.relaxed_for > 0.0 {
        observer.note(&format!("  relaxed {:.4} s before t = 0 (no shaking)", info.relaxed_for));
    }
    observer.note(&format!("  unbalanced force at t = 0: {:.3e} (mean net force on a grain / mean contact force)", info.start_unbalanced_force));
    for w in &info.warnings {
        observer.warning(w);
    }
    Ok(Prepared { case, packing, settled_now: built, start, simulation })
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
