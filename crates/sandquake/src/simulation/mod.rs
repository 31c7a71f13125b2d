//! The simulation: a world and its step, stepped in a thread pool, and the preparation phase
//! a saturated scene starts from ([`start_state`]).

pub mod ledger;
pub mod prepare;
pub mod sample;
pub mod saved;
pub mod stiffness;

pub use crate::stage::Energy;

use crate::contact::ContactView;
use crate::diagnostics;
use crate::error::{Error, Result};
use crate::forces::{GroundWork, WaterAcceleration};
use crate::ground_motion::GroundMotion;
use crate::packing::PackingState;
use crate::scene::{Carried, Scene, SceneInfo, SceneSpec};
use crate::stage::{Direct, Timed};
use crate::step::{Shaking, Step};
use crate::world::World;
use std::borrow::Cow;
use std::time::Duration;

/// A running scene: its world and its step, stepped in a thread pool.
pub struct Simulation {
    world: World,
    step: Step,
    info: SceneInfo,
    /// The spec the scene was built from, without its ground motion (the step's shaking stage
    /// has the motion in force): what a checkpoint rebuilds the stages of.
    spec: SceneSpec,
    pool: Option<rayon::ThreadPool>,
    /// Wall time spent in each stage, when timing is on.
    timed: Option<Timed>,
    /// kinetic + potential + dissipated energy at the start of the ledger, J.
    initial_energy: f64,
    /// Initial kinetic + contact elastic energy, J: the smallest scale of the relative residual.
    energy_scale: f64,
    /// Displaced water mass over grain mass, when the scene's water accelerates with the box
    /// (`water.accelerates_with_ground`): for a still scene given a motion later.
    accelerating_water: Option<f64>,
}

/// The state a scene starts from, and how it got there ([`Start::prepare`]).
#[derive(Debug, Clone)]
pub struct Start<'a> {
    pub packing: Cow<'a, PackingState>,
    /// What the run goes on with from the relaxation under the case's law: the contact
    /// histories, the laminar walls' rest positions and velocities (none when the scene starts
    /// from the packing as given, or from a relaxation under buoyancy alone).
    pub carried: Option<Carried>,
    /// Simulated time spent relaxing before t = 0, s.
    pub relaxed_for: f64,
}

impl<'a> From<&'a PackingState> for Start<'a> {
    /// A packing as given: nothing carried, nothing relaxed.
    fn from(packing: &'a PackingState) -> Self {
        Start { packing: Cow::Borrowed(packing), carried: None, relaxed_for: 0.0 }
    }
}

impl<'a> From<&'a Start<'_>> for Start<'a> {
    fn from(start: &'a Start<'_>) -> Self {
        Start { packing: Cow::Borrowed(&*start.packing), carried: start.carried.clone(), relaxed_for: start.relaxed_for }
    }
}

impl Start<'_> {
    /// The same start, owning its packing.
    pub fn into_owned(self) -> Start<'static> {
        Start { packing: Cow::Owned(self.packing.into_owned()), carried: self.carried, relaxed_for: self.relaxed_for }
    }
}

/// A pool of `threads` threads; none (rayon's global pool) for 0.
pub(crate) fn thread_pool(threads: usize) -> Result<Option<rayon::ThreadPool>> {
    if threads == 0 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().map(Some).map_err(|e| Error::InvalidArgument(format!("cannot start {threads} threads: {e}")))
}

/// The threads `pool` has; rayon's global pool's without one.
pub(crate) fn pool_threads(pool: &Option<rayon::ThreadPool>) -> usize {
    pool.as_ref().map(|p| p.current_num_threads()).unwrap_or_else(rayon::current_num_threads)
}

impl Simulation {
    /// The scene of `start` (a packing as given, `&PackingState`, or the start its preparation
    /// phase made, [`Start::prepare`]), going on with what the start carries from a scene of
    /// the same law on the same particles. `threads` = 0 uses rayon's global pool, otherwise a
    /// pool of that many threads. Results do not depend on the thread count. (The other way to
    /// build one is from a checkpoint: [`Self::restore`].)
    pub fn new<'s>(start: impl Into<Start<'s>>, spec: SceneSpec, threads: usize) -> Result<Self> {
        let start = start.into();
        let carried = start.carried.as_ref();
        let accelerating_water = spec.accelerating_water_fraction();
        let kept_spec = SceneSpec { motion: GroundMotion::still(), ..spec.clone() };
        let (step, world, info) = Scene::build(&start.packing, carried, spec)?.into_step();
        let pool = thread_pool(threads)?;
        let mut sim = Self { world, step, info, spec: kept_spec, pool, timed: None, initial_energy: 0.0, energy_scale: 0.0, accelerating_water };
        sim.world.threads = pool_threads(&sim.pool);
        if let Some(c) = carried {
            sim.step.contacts.set_history(&c.contacts)?;
        }
        // Forces at t = 0, so the first kick has them.
        let (world, step) = (&mut sim.world, &mut sim.step);
        let mut run = || step.forces(world, &mut Direct);
        match &sim.pool {
            Some(p) => p.install(run)?,
            None => run()?,
        }
        sim.info.start_unbalanced_force = sim.unbalanced_force();
        sim.info.relaxed_for = start.relaxed_for;
        // the ledger starts here (what the first force evaluation booked is in it)
        sim.initial_energy = sim.energy().total();
        sim.energy_scale = diagnostics::kinetic_energy(&sim.world.particles) + sim.step.contacts.potential_energy(&sim.world);
        Ok(sim)
    }

    /// Advances `n` steps. On a blow-up the state is left at the failing step.
    pub fn step(&mut self, n: u64) -> Result<()> {
        let (world, step, timed) = (&mut self.world, &mut self.step, &mut self.timed);
        let mut run = || -> Result<()> {
            match timed {
                None => (0..n).try_for_each(|_| step.advance(world, &mut Direct)),
                Some(t) => (0..n).try_for_each(|_| step.advance(world, t)),
            }
        };
        match &self.pool {
            Some(p) => p.install(run),
            None => run(),
        }
    }

    /// Turns per-stage timing on (it costs two clock reads per stage and step).
    pub fn enable_timings(&mut self) {
        self.timed = Some(Timed::default());
    }

    /// Wall time per stage so far (stage name, time; the two halves of the integrator as one),
    /// in step order, when timing is on.
    pub fn timings(&self) -> Option<Vec<(&'static str, Duration)>> {
        self.timed.as_ref().map(|t| {
            let mut times = t.times.clone();
            // a stage added by set_ground_motion was timed first after the others
            times.sort_by_key(|(name, _)| self.info.stages.iter().position(|s| s == name).unwrap_or(usize::MAX));
            times
        })
    }

    pub fn time(&self) -> f64 {
        self.world.time
    }
    pub fn steps(&self) -> u64 {
        self.world.step
    }
    pub fn dt(&self) -> f64 {
        self.world.dt
    }
    pub fn info(&self) -> &SceneInfo {
        &self.info
    }
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The step's stages and the world they act on, to time or drive one stage alone (the
    /// per-stage benches). Stepping a stage out of its order leaves the ledger unclosed.
    pub fn parts_mut(&mut self) -> (&mut Step, &mut World) {
        (&mut self.step, &mut self.world)
    }
    pub fn threads(&self) -> usize {
        self.world.threads
    }

    /// The contact list of the last step.
    pub fn contacts(&self) -> ContactView<'_> {
        self.step.contacts.view()
    }

    /// The pore network, in saturated scenes with pore pressure.
    pub fn pores(&self) -> Option<&crate::pore::PoreStage> {
        self.step.pores.as_ref()
    }

    /// Sets the excess pressure of every pore, N/m (saturated scenes with pore pressure).
    pub fn set_pore_pressure(&mut self, pressure: &[f64]) -> Result<()> {
        self.pores_mut()?.set_pressure(pressure)
    }

    /// Sets the water of every pore, m^2 (saturated scenes with pore pressure).
    pub fn set_pore_water(&mut self, water: &[f64]) -> Result<()> {
        self.pores_mut()?.set_water(water)
    }

    fn pores_mut(&mut self) -> Result<&mut crate::pore::PoreStage> {
        self.step.pores.as_mut().ok_or_else(|| Error::InvalidArgument("the scene has no pore network".into()))
    }

    /// Sets the velocity of every particle (m/s). Frame particles moving with the ground are
    /// set again by the ground motion at the next step.
    pub fn set_velocities(&mut self, velocity: &[crate::Vec2]) -> Result<()> {
        let p = &mut self.world.particles;
        if velocity.len() != p.len() {
            return Err(Error::InvalidArgument(format!("{} particles, got {} velocities", p.len(), velocity.len())));
        }
        if velocity.iter().any(|v| !(v.x.is_finite() && v.y.is_finite())) {
            return Err(Error::InvalidArgument("velocities must be finite".into()));
        }
        p.velocity.copy_from_slice(velocity);
        Ok(())
    }

    /// Holds the given particles fixed (or releases them).
    pub fn set_fixed(&mut self, indices: &[usize], fixed: bool) -> Result<()> {
        let n = self.world.particles.len();
        if let Some(i) = indices.iter().find(|&&i| i >= n) {
            return Err(Error::InvalidArgument(format!("particle index {i} out of range (N = {n})")));
        }
        for &i in indices {
            self.world.particles.set_fixed(i, fixed);
        }
        Ok(())
    }

    /// Replaces the ground motion from now on (the motion's own times are absolute). The new
    /// motion goes on from where the ground stands ([`GroundMotion::continuing_from`]), so the
    /// frame does not jump (its velocity steps to the new motion's, if that differs). A scene
    /// built still gets the stages a shaking scene has: the ground
    /// motion at the head of its step, the ground's work at its end (the energy ledger's input),
    /// and, when its water accelerates with the box, that water's buoyancy among the forces.
    ///
    /// [`GroundMotion::continuing_from`]: crate::ground_motion::GroundMotion::continuing_from
    pub fn set_ground_motion(&mut self, motion: crate::ground_motion::GroundMotion) {
        let motion = motion.continuing_from(self.world.time, self.world.ground.displacement);
        self.info.motion = motion.description.clone();
        self.info.motion_peak_displacement = motion.peak_displacement();
        self.info.motion_correction_peak = motion.correction_peak;
        match &mut self.step.shaking {
            Some(s) => s.motion = motion,
            None => {
                self.step.shaking = Some(Shaking { motion, work: GroundWork::default() });
                if let Some(fraction) = self.accelerating_water {
                    self.step.shaken_water = Some(WaterAcceleration::joining(&self.world.particles, fraction));
                }
                self.info.stages = self.step.stage_names(&mut self.world);
            }
        }
    }

    /// The unbalanced force (YADE's `unbalancedForce`): the mean magnitude of the net force on
    /// a grain (contacts, weight, water) over the mean magnitude of the force-carrying contacts'
    /// forces (grain-grain and grain-frame), at the last force evaluation. Zero in equilibrium;
    /// about 1 for grains in free fall or a packing far from balance. Infinite without contacts.
    pub fn unbalanced_force(&self) -> f64 {
        diagnostics::unbalanced_force(&self.world.force[self.world.particles.free()], &self.contacts())
    }

    /// Root-mean-square speed of the grains, m/s.
    pub fn rms_free_speed(&self) -> f64 {
        let p = &self.world.particles;
        let n = p.free().len().max(1);
        (p.free().map(|i| p.velocity[i].norm_squared()).sum::<f64>() / n as f64).sqrt()
    }

    /// The current state as a packing (for saving a settled state), with the roles the scene
    /// was built with.
    pub fn packing_state(&self) -> PackingState {
        let p = &self.world.particles;
        PackingState {
            position: p.position.clone(),
            velocity: p.velocity.clone(),
            angular_velocity: p.angular_velocity.clone(),
            radius: p.radius.clone(),
            role: self.info.roles.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generated_scene;

    #[test]
    fn every_stage_that_keeps_a_ledger_is_summed_once_in_step_order() {
        // the ledgers are read off the step's own order: each energetic stage once, where the
        // step runs it (the pore water's end-of-step booking is part of its stage)
        let cases = [
            (generated_scene::spec(true), vec!["gravity", "contacts", "wall_shear", "ground_work"]),
            (generated_scene::saturated_spec(true), vec!["gravity", "contacts", "pore_water", "wall_shear", "ground_work"]),
            (generated_scene::spec(false), vec!["gravity", "contacts", "wall_shear"]),
        ];
        for (spec, expected) in cases {
            let sim = Simulation::new(&generated_scene::deposit(300, 3), spec, 1).unwrap();
            let ledger: Vec<&str> = sim.step.ledgers(&sim.info.stages).iter().map(|(n, _)| *n).collect();
            assert_eq!(ledger, expected, "stages {:?}", sim.info.stages);
        }
    }
}
