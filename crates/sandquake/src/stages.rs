//! The step as a list of stages.
//!
//! [`World`] holds what every stage shares (particle state, accumulated forces, the neighbour
//! list, the ground state, the clock). Each stage is its own type implementing [`Stage`] and owns
//! only its private state (a contact stage owns its contact history, the broad phase its BVH).
//! The list is assembled once from the scene in [`crate::scene`]; a stage the scene does not need
//! is simply not in the list.

use crate::particles::Particles;
use crate::Vec2;

/// The ground (shaking table) state at the current time.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GroundState {
    /// Horizontal displacement, m.
    pub displacement: f64,
    /// Horizontal velocity, m/s.
    pub velocity: f64,
    /// Horizontal acceleration, m/s^2.
    pub acceleration: f64,
}

/// Candidate pairs from the broad phase, sorted by (i, j) with i < j.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    pub pairs: Vec<[u32; 2]>,
    /// Incremented at every rebuild, so stages holding per-pair state know to remap it.
    pub generation: u64,
}

/// Per-step quantities the guard and the diagnostics read.
#[derive(Debug, Clone, Copy, Default)]
pub struct Monitor {
    /// Largest overlap / smaller radius over all contacts in the last step.
    pub max_overlap_ratio: f64,
    /// Largest overlap / smaller radius over the whole run.
    pub max_overlap_ratio_run: f64,
    /// Number of neighbour-list rebuilds so far.
    pub rebuilds: u64,
}

/// Everything the stages share.
#[derive(Debug, Clone)]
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
    /// bit-identical either way).
    pub threads: usize,
    /// The half-step velocities the predicted velocity-Verlet integrator keeps between its two
    /// kicks (empty for the other integrators).
    pub half_step_velocity: HalfStepVelocity,
}

/// Velocities at the half step, kept by `integrator = "velocity_verlet_predicted"` while the
/// force stages see the predicted full-step velocity.
#[derive(Debug, Clone, Default)]
pub struct HalfStepVelocity {
    /// m/s, per particle.
    pub linear: Vec<Vec2>,
    /// rad/s, per particle.
    pub angular: Vec<f64>,
}

impl HalfStepVelocity {
    /// The linear velocities the kicks move between, m/s: the kept half-step ones under the
    /// predicted integrator (whose particle velocities `own` are then predicted), `own`
    /// otherwise. What an energy ledger books work at. (A method of this field, not of the
    /// world, so that a stage can hold it while it writes the forces.)
    pub fn kicked<'a>(&'a self, own: &'a [Vec2]) -> &'a [Vec2] {
        if self.linear.is_empty() {
            own
        } else {
            &self.linear
        }
    }
}

impl World {
    /// Positions in the frame moving with the ground (a common translation changes no
    /// distance), for the displacement checks of stages that cache geometry.
    pub fn ground_frame_positions(&self) -> Vec<Vec2> {
        let shift = Vec2::new(self.ground.displacement, 0.0);
        self.particles.position.iter().map(|x| x - shift).collect()
    }

    /// Whether the step keeps half-step velocities apart from the particles' (the predicted
    /// velocity-Verlet integrator), so the force stages see predicted velocities.
    pub fn predicts_velocities(&self) -> bool {
        !self.half_step_velocity.linear.is_empty()
    }

    /// Whether some particle has moved more than `distance` (m, ground frame) from `reference`
    /// (taken by [`Self::ground_frame_positions`]).
    pub fn moved_beyond(&self, reference: &[Vec2], distance: f64) -> bool {
        let shift = Vec2::new(self.ground.displacement, 0.0);
        let limit2 = distance * distance;
        let mut moved = false;
        for (x, r) in self.particles.position.iter().zip(reference) {
            moved |= (x - shift - r).norm_squared() > limit2;
        }
        moved
    }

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
            half_step_velocity: HalfStepVelocity::default(),
        }
    }
}

/// A read-only view of the contact list of a contact stage.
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

/// One stage of the step.
pub trait Stage: Send {
    /// Short name, for timings and reports.
    fn name(&self) -> &'static str;
    /// Advances this stage's part of the step.
    fn run(&mut self, world: &mut World) -> crate::Result<()>;
    /// Potential energy held by this stage's springs or fields, J (0 when none).
    fn potential_energy(&self, _world: &World) -> f64 {
        0.0
    }
    /// Energy this stage has dissipated since the start, J (dashpots, plastic flow, friction,
    /// Darcy flow; 0 when none): the `dissipated` term of the energy balance.
    fn dissipated_energy(&self) -> f64 {
        0.0
    }
    /// Work done on the scene from outside since the start, J: the `work input` of the energy
    /// balance (the ground motion's, and the shaken water's buoyancy).
    fn work_input(&self) -> f64 {
        0.0
    }
    /// The same with the power's magnitude, J: the energy the ground has moved in and out,
    /// the scale of the relative energy residual.
    fn work_turnover(&self) -> f64 {
        0.0
    }
    /// Called once per step after every stage has run (the closing kick included): for
    /// bookings that need the step's full-step velocities. Most stages have none.
    fn end_step(&mut self, _world: &World) {}
    /// The contact list, for stages that hold one.
    fn contacts(&self) -> Option<ContactView<'_>> {
        None
    }
    /// The pore network, for the pore-water stage.
    fn pores(&self) -> Option<&crate::pore::PoreStage> {
        None
    }
    fn pores_mut(&mut self) -> Option<&mut crate::pore::PoreStage> {
        None
    }
    /// The ground motion, for the ground-motion stage.
    fn ground_motion_mut(&mut self) -> Option<&mut crate::ground_motion::GroundMotion> {
        None
    }
}

/// Sets forces and torques to zero at the start of the force stages.
pub struct ResetForces;

impl Stage for ResetForces {
    fn name(&self) -> &'static str {
        "reset_forces"
    }
    fn run(&mut self, world: &mut World) -> crate::Result<()> {
        world.force.fill(Vec2::zeros());
        world.torque.fill(0.0);
        Ok(())
    }
}

/// Weight of the free grains: m g, or the buoyant weight (rho - rho_w)/rho m g in a saturated
/// scene (the paper's treatment of static water pressure).
pub struct Gravity {
    /// Downward force on each free grain, N.
    weight: Vec<f64>,
    /// Effective gravity (buoyancy included), m/s^2, for the potential energy.
    g_effective: f64,
}

impl Gravity {
    pub fn new(particles: &Particles, gravity: f64, buoyancy_factor: f64) -> Self {
        let weight = particles.free().map(|i| particles.mass[i] * gravity * buoyancy_factor).collect();
        Self { weight, g_effective: gravity * buoyancy_factor }
    }
}

impl Stage for Gravity {
    fn name(&self) -> &'static str {
        "gravity"
    }
    fn run(&mut self, world: &mut World) -> crate::Result<()> {
        for (f, w) in world.force.iter_mut().zip(&self.weight) {
            f.y -= w;
        }
        Ok(())
    }
    fn potential_energy(&self, world: &World) -> f64 {
        let p = &world.particles;
        p.free().map(|i| p.mass[i] * self.g_effective * p.position[i].y).sum()
    }
}

/// Buoyancy of the shaken static water (Froude-Krylov force): water at rest relative to the box
/// accelerates with the ground, so its pressure has a horizontal gradient -rho_w a_ground, which
/// pushes each free grain with (rho_w/rho) m a_ground. Only in saturated scenes that shake and ask
/// for it (`water.accelerates_with_ground`).
///
/// Its work is booked as input, W = sum over steps of 1/2 (a_n + a_{n+1}) (X_{n+1} - X_n) with
/// X = sum (rho_w/rho) m_i x_i (the trapezoidal rule on the path; the force is uniform in space,
/// so one scalar moment carries it).
pub struct WaterAcceleration {
    /// Displaced water mass of each free grain, kg.
    water_mass: Vec<f64>,
    /// Ground acceleration and water-mass moment sum m_w x at the last evaluation.
    last: Option<(f64, f64)>,
    work: f64,
    turnover: f64,
}

impl WaterAcceleration {
    pub fn new(particles: &Particles, water_fraction: f64) -> Self {
        let water_mass = particles.free().map(|i| particles.mass[i] * water_fraction).collect();
        Self { water_mass, last: None, work: 0.0, turnover: 0.0 }
    }

    /// The same, added to a running scene whose ground was still until now: the trapezoid's
    /// first interval starts from zero acceleration at the grains' current positions.
    pub fn joining(particles: &Particles, water_fraction: f64) -> Self {
        let mut s = Self::new(particles, water_fraction);
        let moment = s.water_mass.iter().zip(particles.free()).map(|(m, i)| m * particles.position[i].x).sum();
        s.last = Some((0.0, moment));
        s
    }
}

impl Stage for WaterAcceleration {
    fn name(&self) -> &'static str {
        "water_acceleration"
    }
    fn run(&mut self, world: &mut World) -> crate::Result<()> {
        let a = world.ground.acceleration;
        let mut moment = 0.0;
        for ((f, m), x) in world.force.iter_mut().zip(&self.water_mass).zip(&world.particles.position) {
            f.x += m * a;
            moment += m * x.x;
        }
        if let Some((a0, moment0)) = self.last {
            let dw = 0.5 * (a0 + a) * (moment - moment0);
            self.work += dw;
            self.turnover += dw.abs();
        }
        self.last = Some((a, moment));
        Ok(())
    }
    fn work_input(&self) -> f64 {
        self.work
    }
    fn work_turnover(&self) -> f64 {
        self.turnover
    }
}

/// The work the prescribed ground motion does on the scene, J: at the end of each step, the
/// power -v_ground sum F_x over the ground particles (the forces of this step on them, from
/// contacts, wall anchors and pore water), integrated by the trapezoidal rule. The last stage of
/// the step; it adds no force. It starts at zero power: the ground starts at rest.
#[derive(Debug, Default)]
pub struct GroundWork {
    power: f64,
    work: f64,
    turnover: f64,
}

impl Stage for GroundWork {
    fn name(&self) -> &'static str {
        "ground_work"
    }
    fn run(&mut self, world: &mut World) -> crate::Result<()> {
        let pushed: f64 = world.force[world.particles.ground()].iter().map(|f| f.x).sum();
        let power = -world.ground.velocity * pushed;
        self.work += 0.5 * world.dt * (self.power + power);
        self.turnover += 0.5 * world.dt * (self.power.abs() + power.abs());
        self.power = power;
        Ok(())
    }
    fn work_input(&self) -> f64 {
        self.work
    }
    fn work_turnover(&self) -> f64 {
        self.turnover
    }
}
