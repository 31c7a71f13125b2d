//! The step: a typed structure of named stages, each owning its state.
//!
//! [`World`] holds what every stage shares (particle state, accumulated forces, the neighbour
//! list, the ground state, the clock). [`Step`] holds the stages, one field each, present only
//! when the scene needs them (a dry scene has no pore stage, a still one no ground motion); it
//! is assembled once from the scene ([`crate::scene::Scene::step`]). The order of a step is
//! written once, in [`Step::advance`] and [`Step::forces`]; the stage names, the timings and
//! the energy ledger follow from it.
//!
//! Velocities the force stages see: the integrator opens the step with a kick and a drift
//! ([`Integrator::open`]) and leaves in `particles.velocity` the velocities the forces are
//! evaluated at: the drift velocities (velocity Verlet, symplectic Euler) or predicted full-step
//! ones (the predicted integrator, which keeps the drift velocities apart: [`Kept`]). Ground
//! particles carry the rate the drift moved them at while the forces run; the closing kick
//! ([`Integrator::close`]) gives them the ground's own velocity back, which is what outputs
//! and samples read between steps. A new force stage that books work uses [`Kept::kicked`].

use crate::error::Result;
use crate::forces::{Gravity, GroundWork, WaterAcceleration};
use crate::frame::WallShear;
use crate::ground_motion::GroundMotion;
use crate::integrator::Integrator;
use crate::particles::Particles;
use crate::pore::PoreStage;
use crate::Vec2;
use crate::broad_phase::VerletBroadPhase;
use std::time::{Duration, Instant};

/// The ground (shaking table) state at the current time.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroundState {
    /// Horizontal displacement, m.
    pub displacement: f64,
    /// Horizontal velocity, m/s.
    pub velocity: f64,
    /// Horizontal acceleration, m/s^2.
    pub acceleration: f64,
}

/// Candidate pairs from the broad phase, sorted by (i, j) with i < j.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighborList {
    pub pairs: Vec<[u32; 2]>,
    /// Incremented at every rebuild, so stages holding per-pair state know to remap it.
    pub generation: u64,
}

/// Per-step quantities the guard and the diagnostics read.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Monitor {
    /// Largest overlap / smaller radius over all contacts in the last step.
    pub max_overlap_ratio: f64,
    /// Largest overlap / smaller radius over the whole run.
    pub max_overlap_ratio_run: f64,
    /// Number of neighbour-list rebuilds so far.
    pub rebuilds: u64,
}

/// Everything the stages share.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct World {
    pub particles: Particles,
    /// Force on each particle, N (accumulated by the force stages each step).
    pub force: Vec<Vec2>,
    /// Torque on each particle, N m.
    pub torque: Vec<f64>,
    pub neighbors: NeighborList,
    pub ground: GroundState,
    /// Simulated time, s.
    pub time: f64,
    /// Time step, s.
    pub dt: f64,
    /// Steps taken.
    pub step: u64,
    pub monitor: Monitor,
    /// Worker threads available to the stages (1 selects the sequential paths; the result is
    /// bit-identical either way). Not part of the state a checkpoint keeps.
    #[serde(skip)]
    pub threads: usize,
}

impl World {
    pub fn new(particles: Particles, dt: f64) -> Self {
        let n = particles.len();
        Self {
            particles,
            force: vec![Vec2::zeros(); n],
            torque: vec![0.0; n],
            neighbors: NeighborList::default(),
            ground: GroundState::default(),
            time: 0.0,
            dt,
            step: 0,
            monitor: Monitor::default(),
            threads: 1,
        }
    }

    /// Whether some particle has moved more than `distance` (m, ground frame) from `reference`
    /// (taken by [`ground_frame_positions`]).
    pub fn moved_beyond(&self, reference: &[Vec2], distance: f64) -> bool {
        moved_beyond(&self.particles, self.ground.displacement, reference, distance, self.threads)
    }

    /// The world as the contact stage reads and writes it, borrowed field by field, so that a
    /// stage reading only the particles can run beside it.
    pub fn contact_world(&mut self) -> ContactWorld<'_> {
        ContactWorld {
            particles: &self.particles,
            neighbors: &self.neighbors,
            force: &mut self.force,
            torque: &mut self.torque,
            monitor: &mut self.monitor,
            dt: self.dt,
            step: self.step,
            time: self.time,
            threads: self.threads,
        }
    }
}

/// Whether some particle of `p` has moved more than `distance` (m) from `reference` (positions
/// in the frame of the ground, now displaced by `ground_displacement`, m); on `threads` threads.
pub fn moved_beyond(p: &Particles, ground_displacement: f64, reference: &[Vec2], distance: f64, threads: usize) -> bool {
    let shift = Vec2::new(ground_displacement, 0.0);
    let limit2 = distance * distance;
    let n = p.position.len().min(reference.len());
    crate::par::for_each(
        (&p.position[..n], &reference[..n]),
        n,
        crate::par::pieces(n, threads),
        &|(position, reference), _| {
            let mut moved = false;
            for (x, r) in position.iter().zip(reference) {
                moved |= (x - shift - r).norm_squared() > limit2;
            }
            moved
        },
        &|a, b| a | b,
    )
}

/// What the contact stage reads (particles, neighbour list, step) and writes (forces, torques,
/// the overlap monitor) of the [`World`].
pub struct ContactWorld<'a> {
    pub particles: &'a Particles,
    pub neighbors: &'a NeighborList,
    pub force: &'a mut [Vec2],
    pub torque: &'a mut [f64],
    pub monitor: &'a mut Monitor,
    /// Time step, s.
    pub dt: f64,
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    pub threads: usize,
}

/// Positions of `p` in the frame of a ground displaced by `displacement` (m), into `out` (its
/// memory reused): a common translation changes no distance, so the stages that cache geometry
/// check displacements against these.
pub fn ground_frame_positions(p: &Particles, displacement: f64, out: &mut Vec<Vec2>) {
    let shift = Vec2::new(displacement, 0.0);
    out.clear();
    out.extend(p.position.iter().map(|x| x - shift));
}

/// The half-step velocities the predicted velocity-Verlet integrator keeps between its two
/// kicks while the force stages see predicted full-step velocities; empty for the other
/// integrators, whose force stages see the velocities the kicks move between.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Kept {
    /// m/s, per particle.
    pub linear: Vec<Vec2>,
    /// rad/s, per particle.
    pub angular: Vec<f64>,
}

impl Kept {
    /// Whether velocities are kept apart (the predicted integrator).
    pub fn is_kept(&self) -> bool {
        !self.linear.is_empty()
    }

    /// The linear velocities the kicks move between, m/s: the kept ones when there are, `own`
    /// (the particles') otherwise. What an energy ledger books work at.
    pub fn kicked<'a>(&'a self, own: &'a [Vec2]) -> &'a [Vec2] {
        if self.is_kept() {
            &self.linear
        } else {
            own
        }
    }
}

/// A read-only view of the contact list of the contact stage.
#[derive(Debug, Clone, Copy)]
pub struct ContactView<'a> {
    /// Candidate pairs (i, j); a pair is in contact when its normal force is not zero.
    pub pairs: &'a [[u32; 2]],
    /// Normal force of each pair in the last step, N (positive in compression; negative only
    /// for a bonded model in tension).
    pub normal_force: &'a [f64],
    /// Tangential force on j along the tangent (-n_z, n_x), N.
    pub tangential_force: &'a [f64],
}

impl ContactView<'_> {
    /// Pair `k`'s unit normal n, from i towards j, and the force on j, n f_n + t f_t with t =
    /// (-n_z, n_x), N (i gets its opposite), at the positions of `p`.
    pub fn pair_force(&self, p: &crate::particles::Particles, k: usize) -> (Vec2, Vec2) {
        let [i, j] = self.pairs[k];
        let d = p.position[j as usize] - p.position[i as usize];
        let n = d / d.norm();
        (n, n * self.normal_force[k] + Vec2::new(-n.y, n.x) * self.tangential_force[k])
    }
}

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

/// A stage that adds forces to the world: its part of the step, given the integrator's kept
/// velocities (see the module doc).
pub trait ForceStage: Ledger + Send + Sync {
    fn add_forces(&mut self, world: &mut World, kept: &Kept) -> Result<()>;
}

/// The contact stage, whichever combination of sub-models it is compiled for.
pub trait ContactForces: ForceStage {
    /// The contact list of the last evaluation.
    fn view(&self) -> ContactView<'_>;
    /// The contact histories by pair, to carry to another scene of the same law.
    fn history(&self) -> crate::contact::ContactHistory;
    /// Takes the histories of `history` for the pairs it shares with the next neighbour list
    /// (before the first evaluation: the scene goes on from the state they came from). Refuses
    /// the histories of another law.
    fn set_history(&mut self, history: &crate::contact::ContactHistory) -> Result<()>;
    /// [`ForceStage::add_forces`] on the parts of the world the contacts use.
    fn add_contact_forces(&mut self, world: ContactWorld<'_>, kept: &Kept) -> Result<()>;
    /// Appends the stage's whole state to a checkpoint ([`crate::checkpoint`]).
    fn save_state(&self, out: &mut Vec<u8>) -> Result<()>;
    /// Takes the state [`Self::save_state`] wrote from the front of `input`; refuses another
    /// law's.
    fn restore_state(&mut self, input: &mut &[u8]) -> Result<()>;
}

/// The ground motion of a shaking scene: it sets the ground state at the head of the step, and
/// its work on the scene is booked at the step's end.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Shaking {
    pub motion: GroundMotion,
    pub work: GroundWork,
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
struct Listing(Vec<&'static str>);
impl Runner for Listing {
    fn run(&mut self, name: &'static str, _stage: impl FnOnce() -> Result<()>) -> Result<()> {
        self.0.push(name);
        Ok(())
    }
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

    /// The stages that keep a ledger, in step order (what [`Step::forces`] and
    /// [`Step::advance`] run them in: the energy sums follow it).
    pub fn ledgers(&self) -> Vec<(&'static str, &dyn Ledger)> {
        let mut v: Vec<(&'static str, &dyn Ledger)> = Vec::new();
        if let Some(g) = &self.gravity {
            v.push(("gravity", g));
        }
        if let Some(w) = &self.shaken_water {
            v.push(("water_acceleration", w));
        }
        v.push(("contacts", &*self.contacts));
        if let Some(p) = &self.pores {
            v.push(("pore_water", p));
        }
        if let Some(w) = &self.walls {
            v.push(("wall_shear", w));
        }
        if let Some(s) = &self.shaking {
            v.push(("ground_work", &s.work));
        }
        v
    }
}

