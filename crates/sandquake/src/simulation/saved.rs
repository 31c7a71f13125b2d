//! What a simulation's checkpoint holds, in the codec's items ([`crate::codec`]): the scene
//! spec, what the simulation knows of its scene ([`SceneInfo`] but the stage names and the law
//! summary, which come from the rebuilt stages), the world (particles, forces of the last
//! evaluation, the neighbour list, the ground, the clock, the monitor), every stage of the step
//! with its own state (the broad phase's reference positions, the pore network with its faces'
//! tracked angles, water and ledgers, the ground motion and its work, the walls' dashpots) and
//! the start of the energy ledger; then the stages behind trait objects, each its own item
//! ([`crate::codec::Checkpointed`]): the contact stage's (its histories), the integrator's (its
//! kept velocities). Left out: scratch that every step writes afresh before reading it (the BVH
//! workspace, the parallel paths' per-face buffers, the implicit solver's vectors: its CG
//! starts from zero), and the thread count, which no result depends on.

use super::{pool_threads, thread_pool, Simulation};
use crate::broad_phase::VerletBroadPhase;
use crate::error::{Error, Result};
use crate::forces::{Gravity, WaterAcceleration};
use crate::frame::WallShear;
use crate::pore::PoreStage;
use crate::scene::{SceneInfo, SceneSpec};
use crate::step::{Shaking, Step};
use crate::world::World;
use serde::{Deserialize, Serialize};

/// What a checkpoint holds besides the stages behind trait objects (which follow it as items of
/// their own: the contact stage's, then the integrator's), borrowed from a running simulation
/// (written) ...
#[derive(Serialize)]
pub struct SavedRef<'a> {
    pub spec: &'a SceneSpec,
    pub info: &'a SceneInfo,
    pub world: &'a World,
    pub shaking: &'a Option<Shaking>,
    pub broad_phase: &'a VerletBroadPhase,
    pub gravity: &'a Option<Gravity>,
    pub shaken_water: &'a Option<WaterAcceleration>,
    pub pores: &'a Option<PoreStage>,
    pub walls: &'a Option<WallShear>,
    pub initial_energy: f64,
    pub energy_scale: f64,
    pub accelerating_water: Option<f64>,
}

/// ... and owned (read back): the same fields.
#[derive(Deserialize)]
pub struct Saved {
    pub spec: SceneSpec,
    pub info: SceneInfo,
    pub world: World,
    pub shaking: Option<Shaking>,
    pub broad_phase: VerletBroadPhase,
    pub gravity: Option<Gravity>,
    pub shaken_water: Option<WaterAcceleration>,
    pub pores: Option<PoreStage>,
    pub walls: Option<WallShear>,
    pub initial_energy: f64,
    pub energy_scale: f64,
    pub accelerating_water: Option<f64>,
}

impl Simulation {
    /// The whole state, sealed ([`crate::checkpoint`]): [`Self::restore`] makes from it a
    /// simulation that goes on bit for bit as this one does.
    pub fn checkpoint(&self) -> Result<Vec<u8>> {
        use crate::codec::{begin, finish, write_cbor, Head};
        let s = &self.step;
        let saved = SavedRef {
            spec: &self.spec,
            info: &self.info,
            world: &self.world,
            shaking: &s.shaking,
            broad_phase: &s.broad_phase,
            gravity: &s.gravity,
            shaken_water: &s.shaken_water,
            pores: &s.pores,
            walls: &s.walls,
            initial_energy: self.initial_energy,
            energy_scale: self.energy_scale,
            accelerating_water: self.accelerating_water,
        };
        let mut out = begin();
        write_cbor(&mut out, &Head::this_build())?;
        write_cbor(&mut out, &saved)?;
        s.contacts.save_state(&mut out)?;
        s.integrator.save_state(&mut out)?;
        Ok(finish(out))
    }

    /// The simulation a [`Self::checkpoint`] was taken of, on `threads` threads (0: rayon's
    /// global pool; the results do not depend on it). Refuses bytes that are not a whole
    /// checkpoint of this build. Timing is off.
    pub fn restore(bytes: &[u8], threads: usize) -> Result<Self> {
        use crate::codec::{read_cbor, unseal, Head};
        let mut input = unseal(bytes)?;
        read_cbor::<Head>(&mut input, "the checkpoint's head")?.check()?;
        let saved: Saved = read_cbor(&mut input, "the checkpoint's state")?;
        let Saved { spec, mut info, mut world, shaking, broad_phase, gravity, shaken_water, pores, walls, initial_energy, energy_scale, accelerating_water } =
            saved;
        // the stages behind trait objects: built for the spec's law and integrator, then given
        // their saved state
        let (mut contact_stage, law) = crate::contact::build_contact_stage(&spec.contact, spec.guard.max_overlap);
        contact_stage.restore_state(&mut input)?;
        let mut integrator_stage = crate::integrator::build(spec.integrator, law.rotates, &world.particles, world.dt, spec.guard.max_step_displacement);
        integrator_stage.restore_state(&mut input)?;
        if !input.is_empty() {
            return Err(Error::Checkpoint(format!("{} bytes after the last item: the checkpoint is damaged", input.len())));
        }
        let mut step = Step { shaking, integrator: integrator_stage, broad_phase, gravity, shaken_water, contacts: contact_stage, pores, walls };
        info.law = law;
        info.stages = step.stage_names(&mut world);
        let pool = thread_pool(threads)?;
        world.threads = pool_threads(&pool);
        Ok(Self { world, step, info, spec, pool, timed: None, initial_energy, energy_scale, accelerating_water })
    }
}
