//! Element tests: grains in a periodic cell ([`crate::cell`]) under a loading program, the
//! laboratory's tests of a sand (isotropic compression, cyclic simple shear at constant
//! volume) without walls, gravity or a free surface.
//!
//! One step of [`ElementTest`]: the integrator's opening kick and drift (the grains' velocities
//! are fluctuations about the cell's homogeneous flow), the cell's affine deformation by the
//! velocity gradient its control chose from the last stress (positions and the cell's edges
//! mapped by I + L dt), the periodic broad phase, the contact stage (the production stage, with
//! each pair's image and the flow's relative velocity L d), the closing kick, then the cell's
//! stress.
//!
//! The energy ledger: the kinetic energy of the fluctuations, the contacts' stored energy and
//! what they dissipated add up to the energy at the start plus the work the cell's deformation
//! did on the contacts: minus the contacts' stress times the area, contracted with L dt, at the
//! mean of the step's two ends (exact in continuous time: the contacts' power on the flow's
//! relative velocity L d is what the fluctuations do not see). Left out of the dynamics: the
//! SLLOD term -m L v of a fluctuation in a deforming flow, of the order of the inertial number,
//! which the tests keep at or below 1e-3.

pub mod run;
pub mod sample;

use crate::case::checked::StepSize;
use crate::case::{ContactSection, FrameSection, IntegratorName};
use crate::cell::stress::{measure, CellStress};
use crate::cell::{control::velocity_gradient, CellControl, CellPores, NetworkSettings, PeriodicBroadPhase};
use crate::contact::{build_contact_stage, ContactForces, ContactView, LawSummary};
use crate::error::{Error, Result};
use crate::integrator::Integrator;
use crate::particles::Particles;
use crate::simulation::{pool_threads, thread_pool};
use crate::timestep::{ChosenStep, StabilityLimit, StepSettings};
use crate::world::{PeriodicCell, World};
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

/// Everything an element test is besides its grains and its loading.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CellSpec {
    pub contact: ContactSection,
    pub integrator: IntegratorName,
    pub step: StepSize,
    /// Verlet skin, m.
    pub skin: f64,
    /// Largest overlap over the smaller radius before the run stops.
    pub max_overlap: f64,
    /// Largest displacement in a step over the radius before the run stops.
    pub max_step_displacement: f64,
}

/// What a test's state is at a sample: the cell's stress, strain, size and contacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellSample {
    /// s.
    pub time: f64,
    /// (sxx, syy, tau), N/m (compression positive; see [`CellStress::components`]).
    pub stress: [f64; 3],
    /// (eps_xx, eps_yy, gamma): the time integrals of the strain rates (compression positive;
    /// natural strains for the normal components).
    pub strain: [f64; 3],
    /// m^2.
    pub area: f64,
    /// (cell area - grains' area) / grains' area.
    pub void_ratio: f64,
    /// Contact ends per grain.
    pub coordination: f64,
    /// Mean net force on a grain over the mean contact force.
    pub unbalanced_force: f64,
    /// The inertial number of the fastest strain rate at the mean stress (see
    /// [`ElementTest::inertial_number`]).
    pub inertial_number: f64,
    /// The sealed water's excess pressure, N/m (0 without water; see [`SealedWater`]); with a
    /// pore network, its pores' void-weighted mean.
    pub pore_pressure: f64,
    /// A pore network's water stress (sxx, syy, tau) as `stress`'s, N/m (zero without one): the
    /// total stress is `stress` plus this.
    #[serde(default)]
    pub water_stress: [f64; 3],
}

/// The grains, the cell and the contacts at one time (the radii do not change: the final
/// state has them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSnapshot {
    /// s.
    pub time: f64,
    /// Grain centres, m (in the cell at its last rebuild: a grain may be up to a skin outside).
    pub position: Vec<[f64; 2]>,
    /// Velocity fluctuations about the cell's flow, m/s.
    pub velocity: Vec<[f64; 2]>,
    /// rad/s.
    pub angular_velocity: Vec<f64>,
    /// The cell's edges as columns, row-major (h11, h12, h21, h22), m.
    pub cell: [f64; 4],
    /// The contact stage's pairs (j's image `contact_image`: j at x_j + h image), and their
    /// forces, N (zero for a listed pair not touching).
    pub contact_i: Vec<u32>,
    pub contact_j: Vec<u32>,
    pub contact_image: Vec<[i8; 2]>,
    pub normal_force: Vec<f64>,
    pub tangential_force: Vec<f64>,
}

/// Grains in a periodic cell under a loading program.
pub struct ElementTest {
    world: World,
    contacts: Box<dyn ContactForces>,
    integrator: Box<dyn Integrator>,
    /// The rest of what a checkpoint keeps.
    state: CellState,
    law: LawSummary,
    /// What the grains' sizes and masses make, for the void ratio and the inertial number.
    grains: Grains,
    pool: Option<rayon::ThreadPool>,
    /// Set from outside to stop the test at its next call to [`Self::step`].
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// What a checkpoint of an element test holds besides the world and the two stages behind
/// trait objects (the contacts', the integrator's).
#[derive(Serialize, Deserialize)]
struct CellState {
    spec: CellSpec,
    broad_phase: PeriodicBroadPhase,
    control: CellControl,
    /// The stress at the last force evaluation.
    stress: CellStress,
    /// The strain rates of the last step, 1/s (compression positive, gamma dot).
    rates: [f64; 3],
    /// The time integrals of the strain rates.
    strain: [f64; 3],
    /// Work the cell's deformation did on the contacts, J.
    work: f64,
    /// The ledger's total at the start, J.
    initial_energy: f64,
    /// The step and time the current dt began at: time = that time + steps since x dt.
    clock: (u64, f64),
    /// Sealed water filling the void, if any.
    water: Option<SealedWater>,
    /// A sealed pore network, if any.
    #[serde(default)]
    network: Option<CellPores>,
}

/// Water sealed in the cell's void at one pressure (a sample whose water cannot leave and
/// flows freely within it): its excess pressure u = modulus (void_area - void) / void_area, N/m,
/// from the void's area (the cell's minus the grains': grains incompressible). A uniform
/// pressure pushes no grain (its force on a whole disk is zero); it adds to the normal stresses
/// a boundary holds. Its energy, u^2 void_area / (2 modulus), is the work the cell did on it
/// and is not in the grains' ledger.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SealedWater {
    /// The water's bulk modulus times the thickness the 2D cell stands for, N/m (a 3D
    /// modulus in Pa times m).
    pub modulus: f64,
    /// The void's area at zero excess pressure, m^2.
    pub void_area: f64,
}

/// What the grains' sizes and masses make (they do not change during a test).
struct Grains {
    /// The grains' area, m^2.
    solid_area: f64,
    /// Mean diameter, m.
    mean_diameter: f64,
    /// Mass per area of grain, kg/m^2 (the 2D density).
    density: f64,
}

impl Grains {
    fn of(p: &Particles) -> Self {
        let solid_area = p.radius.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let mean_diameter = 2.0 * p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
        Self { solid_area, mean_diameter, density: p.mass.iter().sum::<f64>() / solid_area }
    }
}

impl ElementTest {
    /// Grains `particles` (all free) in the cell of edges `h` (m, upper triangular), driven by
    /// `control`, on `threads` threads (0: rayon's global pool; the results do not depend on it).
    pub fn new(particles: Particles, h: Matrix2<f64>, spec: CellSpec, control: CellControl, threads: usize) -> Result<Self> {
        if particles.n_free() != particles.len() {
            return Err(Error::InvalidArgument("an element test holds grains only: no walls or ground particles".into()));
        }
        if h[(1, 0)] != 0.0 || !(h.determinant() > 0.0) {
            return Err(Error::InvalidArgument(format!("the cell's edges {h:?} must be upper triangular with a positive area")));
        }
        let (contacts, law) = build_contact_stage(&spec.contact, spec.max_overlap);
        let chosen =
            ChosenStep::choose(&particles, &law, None, &StepSettings { step: &spec.step, integrator: spec.integrator, frame: &FrameSection::default() })?;
        let integrator = crate::integrator::build(spec.integrator, law.rotates, &particles, chosen.dt, spec.max_step_displacement);
        let grains = Grains::of(&particles);
        let mut world = World::new(particles, chosen.dt);
        world.cell = Some(PeriodicCell { h, velocity_gradient: Matrix2::zeros() });
        let pool = thread_pool(threads)?;
        world.threads = pool_threads(&pool);
        let state = CellState {
            broad_phase: PeriodicBroadPhase::new(spec.skin),
            control,
            spec,
            stress: CellStress::default(),
            rates: [0.0; 3],
            strain: [0.0; 3],
            work: 0.0,
            initial_energy: 0.0,
            clock: (0, 0.0),
            water: None,
            network: None,
        };
        let mut test = Self { world, contacts, integrator, state, law, grains, pool, stop: None };
        test.install(|t| t.forces(None))?;
        test.state.initial_energy = test.energy_total();
        Ok(test)
    }

    fn install<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.take() {
            Some(pool) => {
                let r = pool.install(|| f(self));
                self.pool = Some(pool);
                r
            }
            None => f(self),
        }
    }

    /// The forces at the current positions and the stress they make. `step_map` is the cell's
    /// map of the step that led here (a pore network follows the grains and moves its water);
    /// `None` evaluates the state as it is.
    fn forces(&mut self, step_map: Option<Matrix2<f64>>) -> Result<()> {
        self.state.broad_phase.update(&mut self.world)?;
        self.world.force.iter_mut().for_each(|f| *f = crate::Vec2::zeros());
        self.world.torque.iter_mut().for_each(|t| *t = 0.0);
        self.contacts.add_contact_forces(self.world.contact_world(), self.integrator.kept())?;
        self.state.stress = measure(&self.world, self.contacts.view(), self.law.normal_stiffness, self.law.tangential_stiffness);
        self.add_water();
        self.add_network(step_map)?;
        Ok(())
    }

    /// A sealed pore network's forces on the grains and its water's stress, with the water's
    /// affine stiffness (as sealed water's, [`Self::add_water`]) for the servo.
    fn add_network(&mut self, step_map: Option<Matrix2<f64>>) -> Result<()> {
        let Some(net) = self.state.network.as_mut() else { return Ok(()) };
        let h = self.world.cell.as_ref().expect("an element test has a cell").h;
        match step_map {
            Some(map) => net.step(&self.world.particles.position, h, map, self.world.dt, &mut self.world.force),
            None => net.evaluate(&mut self.world.force),
        }
        .map_err(|e| {
            // the step and time the network's own message cannot know, its kind kept
            let at = format!("at step {} (t = {:.6e} s)", self.world.step, self.world.time);
            match e {
                Error::Unstable(m) => Error::Unstable(format!("{at}: {m}")),
                e => Error::InvalidArgument(format!("{at}: {e}")),
            }
        })?;
        let s = &mut self.state.stress;
        s.water_moment = net.moment();
        let stiffness = net.settings().bulk_modulus * s.area / net.void_area();
        s.stiffness[0] += stiffness;
        s.stiffness[1] += stiffness;
        Ok(())
    }

    /// Seals the water of a pore network (`settings`) in the void as it is now, at zero excess
    /// pressure, and chooses the step again with the water's limits (its stiffness on the
    /// grains, the explicit flow's rate): a fixed step above them is refused.
    pub fn seal_network(&mut self, settings: NetworkSettings) -> Result<()> {
        let (h, p) = (self.cell().h, &self.world.particles);
        let net = CellPores::seal(settings, &p.position, &p.radius, &p.mass, h)?;
        let step = self.state.spec.step.clone();
        // refused before anything changes
        self.choose_step(step, net.limits())?;
        self.state.network = Some(net);
        // zero pressure: no force; the water's stress and stiffness join the stress
        self.add_network(None)
    }

    /// The sealed pore network, if any.
    pub fn network(&self) -> Option<&CellPores> {
        self.state.network.as_ref()
    }

    /// The sealed water's pressure on the current void, and its affine stiffness (a normal
    /// strain eps shrinks the void by area eps: du = modulus area / void_area eps), into the
    /// stress.
    fn add_water(&mut self) {
        if let Some(w) = self.state.water {
            let area = self.cell().area();
            let void = area - self.grains.solid_area;
            let s = &mut self.state.stress;
            s.pore_pressure = w.modulus * (w.void_area - void) / w.void_area;
            s.stiffness[0] += w.modulus * area / w.void_area;
            s.stiffness[1] += w.modulus * area / w.void_area;
        }
    }

    /// Seals water of `modulus` (N/m: a bulk modulus, Pa, times the 2D cell's thickness, m) in
    /// the void as it is now, at zero excess pressure; `None` takes it out.
    pub fn seal_water(&mut self, modulus: Option<f64>) {
        self.state.water = modulus.map(|modulus| SealedWater { modulus, void_area: self.cell().area() - self.grains.solid_area });
        self.state.stress.pore_pressure = 0.0;
        self.add_water();
    }

    /// The sealed water, if any.
    pub fn water(&self) -> Option<&SealedWater> {
        self.state.water.as_ref()
    }

    /// One step (see the module doc).
    fn advance(&mut self) -> Result<()> {
        let dt = self.world.dt;
        self.state.rates = self.state.control.rates(&self.state.stress, self.state.strain, self.world.time, dt);
        let gradient = velocity_gradient(self.state.rates);
        let before = self.state.stress.contact_moment + self.state.stress.water_moment;
        self.integrator.open(&mut self.world);
        let map = Matrix2::identity() + gradient * dt;
        let cell = self.world.cell.as_mut().expect("an element test has a cell");
        cell.velocity_gradient = gradient;
        cell.h = map * cell.h;
        for x in self.world.particles.position.iter_mut() {
            *x = map * *x;
        }
        self.forces(Some(map))?;
        self.integrator.close(&mut self.world)?;
        // the work on the contacts and the network's water: -(sum f (x) d + water's) : L dt, at
        // the mean of the step's two ends
        let moment = 0.5 * (before + self.state.stress.contact_moment + self.state.stress.water_moment);
        self.state.work -= moment.component_mul(&gradient).sum() * dt;
        for a in 0..3 {
            self.state.strain[a] += self.state.rates[a] * dt;
        }
        self.world.step += 1;
        self.world.time = self.state.clock.1 + (self.world.step - self.state.clock.0) as f64 * dt;
        Ok(())
    }

    /// Advances `n` steps. On an error the state is left at the failing step; refused with
    /// [`Error::Interrupted`] once the flag of [`Self::stop_on`] is set.
    pub fn step(&mut self, n: u64) -> Result<()> {
        self.refuse_if_stopped()?;
        self.install(|t| (0..n).try_for_each(|_| t.advance()))
    }

    /// [`Error::Interrupted`] once the flag of [`Self::stop_on`] is set.
    fn refuse_if_stopped(&self) -> Result<()> {
        if self.stop.as_ref().is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed)) {
            return Err(Error::Interrupted { step: self.world.step, time: self.world.time });
        }
        Ok(())
    }

    /// Stops the test (at its next call to [`Self::step`] or [`Self::step_until`]) once `flag`
    /// is set: how a run is interrupted.
    pub fn stop_on(&mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) {
        self.stop = Some(flag);
    }

    /// Advances until `done` says so after a step, or `max_steps` steps; returns the steps taken
    /// and whether `done` said so. Refused as [`Self::step`] is once stopped.
    pub fn step_until(&mut self, max_steps: u64, mut done: impl FnMut(&Self) -> bool + Send) -> Result<(u64, bool)> {
        self.refuse_if_stopped()?;
        self.install(|t| {
            for k in 0..max_steps {
                t.advance()?;
                if done(t) {
                    return Ok((k + 1, true));
                }
            }
            Ok((max_steps, false))
        })
    }

    pub fn world(&self) -> &World {
        &self.world
    }
    pub fn cell(&self) -> &PeriodicCell {
        self.world.cell.as_ref().expect("an element test has a cell")
    }
    pub fn stress(&self) -> &CellStress {
        &self.state.stress
    }
    pub fn strain(&self) -> [f64; 3] {
        self.state.strain
    }
    pub fn control(&self) -> &CellControl {
        &self.state.control
    }
    /// Changes the loading program (the strains and the ledger go on).
    pub fn set_control(&mut self, control: CellControl) {
        self.state.control = control;
    }
    pub fn spec(&self) -> &CellSpec {
        &self.state.spec
    }
    pub fn law(&self) -> &LawSummary {
        &self.law
    }
    pub fn contacts(&self) -> ContactView<'_> {
        self.contacts.view()
    }
    pub fn time(&self) -> f64 {
        self.world.time
    }
    pub fn dt(&self) -> f64 {
        self.world.dt
    }
    pub fn flips(&self) -> u64 {
        self.state.broad_phase.flips
    }

    /// Changes the time step to `step` (chosen against the stability limits again, so an
    /// unstable one is refused as at the start); the state goes on from this step.
    pub fn set_time_step(&mut self, step: StepSize) -> Result<()> {
        if self.state.network.is_some() {
            return Err(Error::InvalidArgument("the time step of a test with a pore network is chosen when it is sealed".into()));
        }
        self.choose_step(step, Vec::new())
    }

    /// [`Self::set_time_step`] with the water's limits `water`.
    fn choose_step(&mut self, step: StepSize, water: Vec<StabilityLimit>) -> Result<()> {
        let chosen = ChosenStep::choose_with(
            &self.world.particles,
            &self.law,
            water,
            &StepSettings { step: &step, integrator: self.state.spec.integrator, frame: &FrameSection::default() },
        )?;
        self.integrator =
            crate::integrator::build(self.state.spec.integrator, self.law.rotates, &self.world.particles, chosen.dt, self.state.spec.max_step_displacement);
        self.world.dt = chosen.dt;
        // the clock goes on from here, at the new step
        self.state.clock = (self.world.step, self.world.time);
        self.state.spec.step = step;
        Ok(())
    }

    /// Replaces the contact law by `contact` (a preparation's friction by the test's), carrying
    /// the contact histories: the same combination of sub-models is required.
    pub fn set_contact_law(&mut self, contact: &ContactSection) -> Result<()> {
        let (mut stage, law) = build_contact_stage(contact, self.state.spec.max_overlap);
        stage.set_history(&self.contacts.history())?;
        // the ledger goes on: what the old stage dissipated stays booked
        let dissipated = self.contacts.dissipated_energy();
        self.contacts = stage;
        self.law = law;
        self.state.spec.contact = contact.clone();
        self.install(|t| t.forces(None))?;
        self.state.initial_energy -= dissipated;
        Ok(())
    }

    /// (cell area - grains' area) / grains' area.
    pub fn void_ratio(&self) -> f64 {
        self.cell().area() / self.grains.solid_area - 1.0
    }

    /// Contact ends per grain (every grain counted; no rattler removed).
    pub fn coordination(&self) -> f64 {
        crate::diagnostics::contact_statistics(&self.contacts.view(), self.world.particles.len()).0
    }

    /// The unbalanced force: the mean net force on a grain over the mean force of the
    /// contacts carrying one (infinite without contacts).
    pub fn unbalanced_force(&self) -> f64 {
        crate::diagnostics::unbalanced_force(&self.world.force, &self.contacts.view())
    }

    /// The inertial number of the last step's fastest strain rate: I = rate d sqrt(rho / p),
    /// with d the mean grain diameter (m), rho the grains' mass per area of grain (kg/m^2: the
    /// 2D density, so no thickness enters) and p the mean stress (N/m). Infinite at p <= 0.
    pub fn inertial_number(&self) -> f64 {
        let rate = self.state.rates.iter().fold(0.0f64, |a, r| a.max(r.abs()));
        let mean = self.state.stress.mean();
        if mean > 0.0 {
            rate * self.grains.mean_diameter * (self.grains.density / mean).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// A sample of the test's state now.
    pub fn sample(&self) -> CellSample {
        CellSample {
            time: self.world.time,
            stress: self.state.stress.components(),
            strain: self.state.strain,
            area: self.cell().area(),
            void_ratio: self.void_ratio(),
            coordination: self.coordination(),
            unbalanced_force: self.unbalanced_force(),
            inertial_number: self.inertial_number(),
            pore_pressure: match self.state.network.as_ref() {
                Some(net) => net.mean_pressure(),
                None => self.state.stress.pore_pressure,
            },
            water_stress: self.state.stress.water_components(),
        }
    }

    /// A snapshot of the grains, the cell and the contacts now.
    pub fn snapshot(&self) -> CellSnapshot {
        let p = &self.world.particles;
        let v = self.contacts.view();
        let h = self.cell().h;
        CellSnapshot {
            time: self.world.time,
            position: p.position.iter().map(|x| [x.x, x.y]).collect(),
            velocity: p.velocity.iter().map(|x| [x.x, x.y]).collect(),
            angular_velocity: p.angular_velocity.clone(),
            cell: [h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]],
            contact_i: v.pairs.iter().map(|q| q[0]).collect(),
            contact_j: v.pairs.iter().map(|q| q[1]).collect(),
            contact_image: v.images.to_vec(),
            normal_force: v.normal_force.to_vec(),
            tangential_force: v.tangential_force.to_vec(),
        }
    }

    /// The grains' kinetic energy (fluctuations, with rotation), J.
    pub fn kinetic_energy(&self) -> f64 {
        crate::diagnostics::kinetic_energy(&self.world.particles)
    }

    /// The contacts' stored energy, J.
    pub fn stored_energy(&self) -> f64 {
        self.contacts.potential_energy(&self.world)
    }

    /// Energy the contacts dissipated, J.
    pub fn dissipated_energy(&self) -> f64 {
        self.contacts.dissipated_energy()
    }

    /// Work the cell's deformation did on the contacts, J.
    pub fn cell_work(&self) -> f64 {
        self.state.work
    }

    fn energy_total(&self) -> f64 {
        let water = self.state.network.as_ref().map_or(0.0, |n| n.energy() + n.darcy_dissipation() - n.rebuild_energy());
        self.kinetic_energy() + self.stored_energy() + self.dissipated_energy() + water
    }

    /// The ledger's error: kinetic + stored + dissipated (+ a pore network's water energy and
    /// Darcy dissipation, less what its rebuilds added) - work - the total at the start, J.
    pub fn energy_error(&self) -> f64 {
        self.energy_total() - self.state.work - self.state.initial_energy
    }

    /// The whole state, sealed: [`Self::restore`] makes from it a test that goes on bit for bit.
    pub fn checkpoint(&self) -> Result<Vec<u8>> {
        use crate::codec::{begin, finish, write_cbor, Head};
        let mut out = begin();
        write_cbor(&mut out, &Head::this_build())?;
        write_cbor(&mut out, &(&self.world, &self.state))?;
        self.contacts.save_state(&mut out)?;
        self.integrator.save_state(&mut out)?;
        Ok(finish(out))
    }

    /// The test a [`Self::checkpoint`] was taken of, on `threads` threads.
    pub fn restore(bytes: &[u8], threads: usize) -> Result<Self> {
        use crate::codec::{read_cbor, unseal, Head};
        let mut input = unseal(bytes)?;
        read_cbor::<Head>(&mut input, "the checkpoint's head")?.check()?;
        let (mut world, state): (World, CellState) = read_cbor(&mut input, "the element test's state")?;
        let spec = &state.spec;
        let (mut contacts, law) = build_contact_stage(&spec.contact, spec.max_overlap);
        contacts.restore_state(&mut input)?;
        let mut integrator = crate::integrator::build(spec.integrator, law.rotates, &world.particles, world.dt, spec.max_step_displacement);
        integrator.restore_state(&mut input)?;
        if !input.is_empty() {
            return Err(Error::Checkpoint(format!("{} bytes after the last item: the checkpoint is damaged", input.len())));
        }
        let pool = thread_pool(threads)?;
        world.threads = pool_threads(&pool);
        let grains = Grains::of(&world.particles);
        Ok(Self { world, contacts, integrator, state, law, grains, pool, stop: None })
    }
}

#[cfg(test)]
mod tests;
