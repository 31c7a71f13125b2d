//! The preparation phase: the state a scene starts from at t = 0 ([`Start::prepare`]).

use super::{Simulation, Start};
use crate::error::{Error, Result};
use crate::packing::PackingState;
use crate::scene::{Carried, SceneSpec};
use std::borrow::Cow;

impl<'a> Start<'a> {
    /// The state a scene starts from:
    /// - with a `[start]` section: the packing relaxed under the scene's own contact law, frame and
    ///   gravity (buoyant weight with static water when saturated: no pore pressure, so the pores
    ///   close on W = A, U = 0 at t = 0), without shaking, until its unbalanced force
    ///   ([`Simulation::unbalanced_force`]) is below `start.unbalanced_force`, checked every
    ///   millisecond, and for at least `water.initial_relaxation`; its contact histories carry
    ///   into the run. Refused when not balanced within `start.max_time`;
    /// - without, for a saturated scene with pore pressure and `water.initial_relaxation` > 0: the
    ///   packing relaxed that long under buoyant weight (its contact histories are not carried);
    /// - otherwise the packing as given.
    ///
    /// The one preparation phase `run`, Python and `convergence` share; a study of several
    /// variants can start them all from one relaxed state.
    pub fn prepare(state: &'a PackingState, spec: &SceneSpec, threads: usize) -> Result<Start<'a>> {
        let min_time = spec.water.as_ref().filter(|w| w.network.is_some()).map_or(0.0, |w| w.initial_relaxation);
        match &spec.start {
            Some(start) => {
                let mut sim = Simulation::new(state, relaxation_spec(spec), threads)?;
                let chunk = ((1.0e-3 / sim.dt()).round() as u64).max(1);
                loop {
                    let unbalanced = sim.unbalanced_force();
                    if sim.time() >= min_time && unbalanced <= start.unbalanced_force {
                        break;
                    }
                    if sim.time() >= start.max_time {
                        return Err(Error::case(
                            if spec.source.is_empty() { "scene" } else { &spec.source },
                            "start.max_time",
                            format!(
                                "the packing is not in equilibrium after relaxing {} s under the case's law: unbalanced force {unbalanced:.3e} > start.unbalanced_force = {:.3e}; relax longer (start.max_time) or accept a looser bound",
                                start.max_time, start.unbalanced_force
                            ),
                        ));
                    }
                    sim.step(chunk)?;
                }
                let carried = Carried {
                    rest_position: sim.world.particles.rest_position.clone(),
                    wall_velocity: sim.world.particles.velocity.clone(),
                    contacts: sim.step.contacts.history(),
                };
                Ok(Start { packing: Cow::Owned(sim.packing_state()), carried: Some(carried), relaxed_for: sim.time() })
            }
            None if min_time > 0.0 => {
                let mut sim = Simulation::new(state, relaxation_spec(spec), threads)?;
                sim.step((min_time / sim.dt()).round() as u64)?;
                Ok(Start { packing: Cow::Owned(sim.packing_state()), carried: None, relaxed_for: sim.time() })
            }
            None => Ok(Start { packing: Cow::Borrowed(state), carried: None, relaxed_for: 0.0 }),
        }
    }
}

/// The scene a packing relaxes in before t = 0: the scene's own, still, with static water only.
fn relaxation_spec(spec: &SceneSpec) -> SceneSpec {
    let mut s = spec.clone();
    if let Some(w) = s.water.as_mut() {
        w.network = None;
    }
    s.motion = crate::ground_motion::GroundMotion::still();
    s.start = None;
    s
}
