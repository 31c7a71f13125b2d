//! From a scene spec to a step: the particles, the stability limits and time step
//! ([`Scene::build`]), then the stages the scene needs, each with its sub-models
//! ([`Scene::into_step`]).

use crate::broad_phase::VerletBroadPhase;
use crate::case::*;
use crate::contact::{build_contact_stage, LawSummary};
use crate::error::{Error, Result};
use crate::forces::{Gravity, GroundWork, WaterAcceleration};
use crate::frame::{wall_chains, WallShear};
use crate::ground_motion::GroundMotion;
use crate::integrator;
use crate::packing::{PackingState, Role};
use crate::particles::{Kind, MassModel, Particles};
use crate::pore::{PoreSettings, PoreStage};
use crate::contact::ContactForces;
use crate::step::{Shaking, Step};
use crate::world::World;
use crate::frame::FrameGeometry;
use crate::timestep::{ChosenStep, StabilityLimit, StepSettings};

/// What a scene carries from the scene its packing relaxed in: the frame's rest positions (a
/// laminar wall's springs were loaded there), the wall particles' velocities and the contact
/// histories.
#[derive(Debug, Clone)]
pub struct Carried {
    /// Every particle's rest position, m (only the laminar walls' differ from the packing).
    pub rest_position: Vec<crate::Vec2>,
    /// Every particle's velocity, m/s (the wall particles' are taken).
    pub wall_velocity: Vec<crate::Vec2>,
    pub contacts: crate::contact::ContactHistory,
}

/// Everything that defines a scene besides its particles.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SceneSpec {
    pub material: MaterialSection,
    pub contact: ContactSection,
    pub frame: FrameSection,
    pub water: Option<WaterSection>,
    pub motion: GroundMotion,
    pub broad_phase: BroadPhaseSection,
    pub guard: GuardSection,
    /// Fixed time step, s; None for automatic.
    pub dt: Option<f64>,
    pub dt_safety: f64,
    pub allow_unstable: bool,
    /// Why a fixed dt above the advisory crowded-grain limit is kept (`simulation.dt_reason`).
    #[serde(default)]
    pub dt_reason: Option<String>,
    pub integrator: IntegratorName,
    /// Relax into equilibrium before t = 0 ([`crate::simulation::start_state`]).
    pub start: Option<StartSection>,
    /// The case file the spec was read from, for error messages ("" for a scene from arrays).
    pub source: String,
    /// The blocks the series' block porosity and pressure are taken over.
    pub blocks: crate::case::BlockGrid,
}

impl SceneSpec {
    /// Displaced water mass over grain mass when the scene's water accelerates with the box
    /// (`water.accelerates_with_ground`): what the shaken water's buoyancy stage is built with.
    pub fn accelerating_water_fraction(&self) -> Option<f64> {
        self.water.as_ref().filter(|w| w.accelerates_with_ground).map(|w| w.density / self.material.density)
    }

    pub fn from_case(case: &Case) -> Result<Self> {
        Self::from_case_file(&case.file, &case.base_dir, &case.path)
    }

    /// From a parsed case (see [`crate::case::parse_case_file`]); `base_dir` resolves the
    /// accelerogram path, `name` is used in error messages.
    pub fn from_case_file(f: &CaseFile, base_dir: &std::path::Path, name: &str) -> Result<Self> {
        Ok(Self {
            material: f.material.clone(),
            contact: f.contact.clone(),
            frame: f.frame.clone(),
            water: f.water.clone(),
            motion: GroundMotion::from_case(&f.motion, base_dir, name)?,
            broad_phase: f.broad_phase.clone(),
            guard: f.guard.clone(),
            dt: f.simulation.dt.fixed(),
            integrator: f.simulation.integrator,
            dt_safety: f.simulation.dt_safety,
            allow_unstable: f.simulation.allow_unstable,
            dt_reason: f.simulation.dt_reason.clone(),
            start: f.start.clone(),
            source: name.to_string(),
            blocks: f.output.blocks,
        })
    }

    /// The pore-water settings, when the scene has pore pressure (its keys are required then:
    /// [`crate::case::validate`]).
    pub fn pore_settings(&self) -> Option<PoreSettings> {
        let w = self.water.as_ref().filter(|w| w.pore_pressure)?;
        let (Some(bulk_modulus), Some(permeability_open), Some(permeability_contact), Some(permeability_frame)) =
            (w.bulk_modulus, w.permeability_open, w.permeability_contact, w.permeability_frame)
        else {
            unreachable!("a validated water section with pore_pressure = true has E_w and k1-k3");
        };
        Some(PoreSettings {
            bulk_modulus,
            permeability_open,
            permeability_contact,
            permeability_frame,
            contact_gap: w.contact_gap,
            pore_gap: w.pore_gap,
            rebuild_interval: w.rebuild_interval,
            rebuild_displacement: w.rebuild_displacement,
            flow_interval: w.flow_interval,
            ledger_gap_work: w.ledger_gap_work,
            gradient_force: w.pore_force == PoreForceName::Gradient,
            solver: match w.pore_solver {
                PoreSolverName::Explicit => crate::pore::PoreSolver::Explicit,
                PoreSolverName::Implicit => {
                    crate::pore::PoreSolver::Implicit { tolerance: w.solver_tolerance, max_iterations: w.solver_max_iterations }
                }
            },
        })
    }

    /// What the time step depends on besides the particles and stages.
    pub fn time_step(&self) -> StepSettings<'_> {
        StepSettings {
            dt: self.dt,
            dt_safety: self.dt_safety,
            allow_unstable: self.allow_unstable,
            dt_reason: self.dt_reason.as_deref(),
            integrator: self.integrator,
            frame: &self.frame,
        }
    }

    pub fn mass_model(&self) -> MassModel {
        match self.material.mass_model {
            MassModelName::Sphere => MassModel::Sphere,
            MassModelName::Disk => MassModel::Disk {
                thickness: self.material.disk_thickness.expect("a validated disk material has a thickness"),
            },
        }
    }
}

/// What `check` reports and the simulation keeps about its scene.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SceneInfo {
    /// Time step used, s.
    pub dt: f64,
    pub limits: Vec<StabilityLimit>,
    pub binding: StabilityLimit,
    /// From the contact stage's build (not kept in a checkpoint: the stage is built again).
    #[serde(skip)]
    pub law: LawSummary,
    pub geometry: FrameGeometry,
    /// Stage names in step order (from the step itself: not kept in a checkpoint).
    #[serde(skip)]
    pub stages: Vec<&'static str>,
    pub n_free: usize,
    pub n_wall: usize,
    pub n_ground: usize,
    pub motion: String,
    pub motion_peak_displacement: f64,
    pub motion_correction_peak: f64,
    pub warnings: Vec<String>,
    /// Simulated time the packing relaxed before t = 0, s ([`crate::simulation::start_state`]).
    pub relaxed_for: f64,
    /// The unbalanced force at t = 0 ([`crate::Simulation::unbalanced_force`]).
    pub start_unbalanced_force: f64,
    /// The blocks the series' block porosity and pressure are taken over.
    pub blocks: crate::case::BlockGrid,
    /// Each particle's role in the packing (grain, wall, bottom row), in particle order: the
    /// code table particles are given and reported in (a rigid wall particle moves with the
    /// ground, but is a wall).
    pub roles: Vec<Role>,
}

/// A scene ready to step: its particles, the stages whose build the time step depends on
/// (the contact law's, the pore network's), the time step and what `check` reports.
pub struct Scene {
    pub particles: Particles,
    pub spec: SceneSpec,
    pub info: SceneInfo,
    contacts: Box<dyn ContactForces>,
    pores: Option<PoreStage>,
}

impl Scene {
    /// The particles of a packing under a scene spec, their stability limits and time step
    /// (refusing a fixed one above the binding limit unless `allow_unstable`).
    /// `carried`: the frame's rest positions and velocities, and the contact histories, of the
    /// scene the packing relaxed in ([`crate::simulation::start_state`]); without, the frame
    /// rests where the packing has it.
    pub fn build(state: &PackingState, carried: Option<&Carried>, spec: SceneSpec) -> Result<Scene> {
        let rigid = spec.frame.walls == WallModelName::Rigid;
        let kind: Vec<Kind> = state
            .role
            .iter()
            .map(|r| match r {
                Role::Free => Kind::Free,
                Role::Wall if rigid => Kind::Ground,
                Role::Wall => Kind::Wall,
                Role::Bottom => Kind::Ground,
            })
            .collect();
        let mut particles = Particles::new(state.position.clone(), state.radius.clone(), kind, spec.material.density, spec.mass_model())?;
        // Frame particles are at rest in a packing; grains carry their settled velocities.
        for i in particles.free() {
            particles.velocity[i] = state.velocity[i];
            particles.angular_velocity[i] = state.angular_velocity[i];
        }
        if particles.free().is_empty() {
            return Err(Error::InvalidArgument("the scene has no free grains".into()));
        }
        if let Some(c) = carried {
            if c.rest_position.len() != particles.len() || c.wall_velocity.len() != particles.len() {
                return Err(Error::InvalidArgument(format!("a carried start has {} particles, the packing {}", c.rest_position.len(), particles.len())));
            }
            // laminar walls relaxed against their springs: they rest where the springs do
            for i in particles.walls() {
                particles.rest_position[i] = c.rest_position[i];
                particles.velocity[i] = c.wall_velocity[i];
            }
        }

        let (contacts, law) = build_contact_stage(&spec.contact, spec.guard.max_overlap);
        // The pore network (saturated scenes with pore pressure) is built on the initial
        // positions; it adds the water's stiffness and the explicit flow update to the limits.
        let pores = spec.pore_settings().map(|settings| PoreStage::new(settings, &particles));
        let ChosenStep { dt, limits, binding, warnings } = ChosenStep::choose(&particles, &law, pores.as_ref(), &spec.time_step())?;
        let info = SceneInfo {
            dt,
            limits,
            binding,
            law,
            geometry: FrameGeometry::of(&particles),
            stages: Vec::new(),
            n_free: particles.free().len(),
            n_wall: particles.walls().len(),
            n_ground: particles.ground().len(),
            motion: spec.motion.description.clone(),
            motion_peak_displacement: spec.motion.peak_displacement(),
            motion_correction_peak: spec.motion.correction_peak,
            warnings,
            relaxed_for: 0.0,
            start_unbalanced_force: f64::NAN,
            blocks: spec.blocks,
            roles: state.role.clone(),
        };
        Ok(Scene { particles, spec, info, contacts, pores })
    }

    /// The step the scene needs, each stage built for it, and the world it steps; the scene's
    /// info gets the stage names.
    pub fn into_step(self) -> (Step, World, SceneInfo) {
        let Scene { particles, spec, mut info, contacts, pores } = self;
        let dt = info.dt;
        let still = spec.motion.input_peak == 0.0;
        let buoyancy = spec.water.as_ref().map(|w| (spec.material.density - w.density) / spec.material.density).unwrap_or(1.0);
        let chains = wall_chains(&particles);
        let laminar = spec.frame.walls == WallModelName::Laminar && !chains.is_empty();
        let mut step = Step {
            shaking: (!still).then(|| Shaking { motion: spec.motion.clone(), work: GroundWork::default() }),
            integrator: integrator::build(spec.integrator, info.law.rotates, &particles, dt, spec.guard.max_step_displacement),
            broad_phase: VerletBroadPhase::new(spec.broad_phase.skin),
            gravity: (spec.material.gravity > 0.0).then(|| Gravity::new(&particles, spec.material.gravity, buoyancy)),
            shaken_water: spec.accelerating_water_fraction().filter(|_| !still).map(|f| WaterAcceleration::new(&particles, f)),
            contacts,
            pores,
            walls: laminar.then(|| WallShear::new(chains, spec.frame.wall_shear_stiffness, spec.frame.wall_shear_damping)),
        };
        let mut world = World::new(particles, dt);
        info.stages = step.stage_names(&mut world);
        (step, world, info)
    }
}
