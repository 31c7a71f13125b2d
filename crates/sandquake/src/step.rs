//! The step: a typed structure of named stages, each owning its state.
//!
//! [`Step`] holds the stages, one field each, present only when the scene needs them (a dry
//! scene has no pore stage, a still one no ground motion); it is assembled once from the scene
//! ([`crate::scene::Scene::into_step`]). The order of a step is written once, in
//! [`Step::advance`] and [`Step::forces`]; the stage names ([`Step::stage_names`]) are listed by
//! running that order with a [`Listing`] runner, and the ledgers ([`Step::ledgers`]) follow it.
//! What the force stages see of the velocities: [`crate::world`].

use crate::broad_phase::VerletBroadPhase;
use crate::contact::ContactForces;
use crate::error::Result;
use crate::forces::{Gravity, GroundWork, WaterAcceleration};
use crate::frame::WallShear;
use crate::ground_motion::GroundMotion;
use crate::integrator::Integrator;
use crate::pore::PoreStage;
use crate::stage::{ForceStage, Ledger, Listing, Runner};
use crate::world::World;
use crate::Vec2;

/// The ground motion of a shaking scene: it sets the ground state at the head of the step, and
/// its work on the scene is booked at the step's end.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Shaking {
    pub motion: GroundMotion,
    pub work: GroundWork,
}

/// The stages of a step, one field each; `None` where the scene does not need one.
pub struct Step {
    /// Sets the ground state for the step's end time and books the ground's work (shaking
    /// scenes only).
    pub shaking: Option<Shaking>,
    /// Velocity Verlet (plain or predicted) or symplectic Euler, compiled for the scene's
    /// rotation and prediction.
    pub integrator: Box<dyn Integrator>,
    pub broad_phase: VerletBroadPhase,
    /// Weight (buoyant in saturated scenes), when gravity is on.
    pub gravity: Option<Gravity>,
    /// Buoyancy of the static water accelerating with a shaken box (`water.accelerates_with_ground`).
    pub shaken_water: Option<WaterAcceleration>,
    pub contacts: Box<dyn ContactForces>,
    /// Pore pressures and Darcy flow (saturated scenes with pore pressure).
    pub pores: Option<PoreStage>,
    /// The laminar walls' shear springs.
    pub walls: Option<WallShear>,
}

impl Step {
    /// The force stages, in order: what the forces of a state are (run alone once at the
    /// start, so that the first kick has them).
    pub fn forces(&mut self, world: &mut World, r: &mut impl Runner) -> Result<()> {
        let kept = self.integrator.kept();
        r.run("broad_phase", || {
            self.broad_phase.update(world);
            Ok(())
        })?;
        r.run("reset_forces", || {
            let n = world.force.len();
            crate::par::for_each(
                (&mut world.force[..], &mut world.torque[..]),
                n,
                crate::par::pieces(n, world.threads),
                &|(force, torque), _| {
                    force.fill(Vec2::zeros());
                    torque.fill(0.0);
                },
                &|(), ()| (),
            );
            Ok(())
        })?;
        if let Some(g) = &mut self.gravity {
            r.run("gravity", || g.add_forces(world, kept))?;
        }
        if let Some(w) = &mut self.shaken_water {
            r.run("water_acceleration", || w.add_forces(world, kept))?;
        }
        match &mut self.pores {
            Some(pores) if r.concurrent() && world.threads > 1 && pores.is_large() => {
                // the pore network's geometry reads only the particles: it runs beside the
                // contacts, and its forces are added after theirs, as in step order
                let (g, step, time, threads) = (world.ground.displacement, world.step, world.time + world.dt, world.threads);
                let contacts = &mut self.contacts;
                let cw = world.contact_world();
                let particles = cw.particles;
                let (c, p) = rayon::join(|| contacts.add_contact_forces(cw, kept), || pores.prepare(particles, g, step, time, threads));
                c?;
                p?;
                pores.push_and_move_water(world)?;
            }
            pores => {
                let contacts = r.run("contacts", || self.contacts.add_forces(world, kept));
                if let Err(e) = contacts {
                    // as the concurrent path leaves it: a large network's geometry has been
                    // brought to the positions the contacts failed on (so the state after an
                    // error is the same on any thread count)
                    if let Some(p) = pores.as_mut().filter(|p| p.is_large()) {
                        let _ = p.prepare_in(world);
                    }
                    return Err(e);
                }
                if let Some(p) = pores {
                    r.run("pore_water", || p.add_forces(world, kept))?;
                }
            }
        }
        if let Some(w) = &mut self.walls {
            r.run("wall_shear", || w.add_forces(world, kept))?;
        }
        Ok(())
    }

    /// One time step. On an error the state is left at the failing stage (a contact error with a
    /// large pore network: with that network's geometry brought to the current positions too).
    pub fn advance(&mut self, world: &mut World, r: &mut impl Runner) -> Result<()> {
        if let Some(s) = &self.shaking {
            r.run("ground_motion", || {
                world.ground = s.motion.state(world.time + world.dt);
                Ok(())
            })?;
        }
        r.run("integrate", || {
            self.integrator.open(world);
            Ok(())
        })?;
        self.forces(world, r)?;
        r.run("integrate", || self.integrator.close(world))?;
        if let Some(s) = &mut self.shaking {
            r.run("ground_work", || {
                s.work.book(world);
                Ok(())
            })?;
        }
        // bookings at the full-step velocities the closing kick left
        if let Some(p) = &mut self.pores {
            r.run("pore_water", || {
                p.end_step(world);
                Ok(())
            })?;
        }
        world.step += 1;
        world.time = world.step as f64 * world.dt;
        Ok(())
    }

    /// The stage names of a step, in order.
    pub fn stage_names(&mut self, world: &mut World) -> Vec<&'static str> {
        let mut names = Listing(Vec::new());
        let (step, time) = (world.step, world.time);
        let _ = self.advance(world, &mut names);
        (world.step, world.time) = (step, time);
        // the end-of-step booking is part of the pore stage
        let end = names.0.iter().rposition(|n| *n == "pore_water").filter(|&k| names.0[..k].contains(&"pore_water"));
        if let Some(k) = end {
            names.0.remove(k);
        }
        names.0
    }

    /// The ledger of the stage named `stage` (a name of [`Self::stage_names`]), if it keeps
    /// one.
    pub fn ledger(&self, stage: &str) -> Option<&dyn Ledger> {
        match stage {
            "gravity" => self.gravity.as_ref().map(|g| g as &dyn Ledger),
            "water_acceleration" => self.shaken_water.as_ref().map(|w| w as &dyn Ledger),
            "contacts" => Some(self.contacts.as_ref() as &dyn Ledger),
            "pore_water" => self.pores.as_ref().map(|p| p as &dyn Ledger),
            "wall_shear" => self.walls.as_ref().map(|w| w as &dyn Ledger),
            "ground_work" => self.shaking.as_ref().map(|s| &s.work as &dyn Ledger),
            _ => None,
        }
    }

    /// The stages that keep a ledger, in the step's order `stages` (its
    /// [`Self::stage_names`]), each once: the energy sums follow it, so the order is the one
    /// the step is written in, not a second list.
    pub fn ledgers<'a>(&'a self, stages: &[&'static str]) -> Vec<(&'static str, &'a dyn Ledger)> {
        let mut v: Vec<(&'static str, &'a dyn Ledger)> = Vec::new();
        for &name in stages {
            if let Some(l) = self.ledger(name).filter(|_| !v.iter().any(|(n, _)| *n == name)) {
                v.push((name, l));
            }
        }
        v
    }
}
