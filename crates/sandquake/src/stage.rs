//! What a stage is: a part of the energy ledger ([`Ledger`]; the scene's sums: [`Energy`]), a force stage ([`ForceStage`]),
//! and how a step runs its stages ([`Runner`]: [`Direct`], [`Timed`], or only listed).

use crate::error::Result;
use crate::world::{Kept, World};
use std::time::{Duration, Instant};

/// A stage's part of the energy ledger, J (per metre of depth). Zero for what it has none of.
pub trait Ledger {
    /// Energy held by its springs or fields.
    fn potential_energy(&self, _world: &World) -> f64 {
        0.0
    }
    /// Energy it has dissipated since the start (dashpots, plastic flow, friction, Darcy flow).
    fn dissipated_energy(&self) -> f64 {
        0.0
    }
    /// Work done on the scene from outside since the start (the ground motion's, the shaken
    /// water's buoyancy).
    fn work_input(&self) -> f64 {
        0.0
    }
    /// The same with the power's magnitude: the energy moved in and out, the scale of the
    /// relative residual.
    fn work_turnover(&self) -> f64 {
        0.0
    }
}

/// Energies of the scene, J (per metre of depth: the scene is 2D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Grains and wall particles, translation and rotation.
    pub kinetic: f64,
    /// Stored: contact springs, wall springs, gravity (buoyant weight), pore water.
    pub potential: f64,
    /// Dissipated since the start: contact dashpots, plastic flow and slip, wall dashpots,
    /// Darcy flow (less what pore rebuilds added).
    pub dissipated: f64,
    /// Work done by the prescribed ground motion since the start.
    pub work_input: f64,
}

impl Energy {
    /// kinetic + potential + dissipated: what the work input must account for.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.dissipated
    }
}

/// A stage that adds forces to the world: its part of the step, given the integrator's kept
/// velocities (see the module doc).
pub trait ForceStage: Ledger + Send + Sync {
    fn add_forces(&mut self, world: &mut World, kept: &Kept) -> Result<()>;
}

/// How a step's stages are run: directly, timed, or only listed.
pub trait Runner {
    fn run(&mut self, name: &'static str, stage: impl FnOnce() -> Result<()>) -> Result<()>;
    /// Whether independent stages may run at the same time (not when each is timed or listed).
    fn concurrent(&self) -> bool {
        false
    }
}

/// Runs each stage.
pub struct Direct;
impl Runner for Direct {
    #[inline(always)]
    fn run(&mut self, _name: &'static str, stage: impl FnOnce() -> Result<()>) -> Result<()> {
        stage()
    }

    fn concurrent(&self) -> bool {
        true
    }
}

/// Runs each stage and adds its wall time to its name's total.
#[derive(Debug, Default, Clone)]
pub struct Timed {
    pub times: Vec<(&'static str, Duration)>,
}
impl Runner for Timed {
    fn run(&mut self, name: &'static str, stage: impl FnOnce() -> Result<()>) -> Result<()> {
        let t0 = Instant::now();
        let r = stage();
        let dt = t0.elapsed();
        match self.times.iter_mut().find(|(n, _)| *n == name) {
            Some((_, t)) => *t += dt,
            None => self.times.push((name, dt)),
        }
        r
    }
}

/// Runs nothing: lists the stage names in step order.
pub struct Listing(pub Vec<&'static str>);
impl Runner for Listing {
    fn run(&mut self, name: &'static str, _stage: impl FnOnce() -> Result<()>) -> Result<()> {
        self.0.push(name);
        Ok(())
    }
}
