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
use crate::step::{ContactForces, Shaking, Step, World};
use crate::timestep::{binding, StabilityLimit};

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

    pub fn mass_model(&self) -> MassModel {
        match self.material.mass_model {
            MassModelName::Sphere => MassModel::Sphere,
            MassModelName::Disk => MassModel::Disk {
                thickness: self.material.disk_thickness.expect("a validated disk material has a thickness"),
            },
        }
    }
}

/// The internal region of the frame at rest (ground displacement zero), m.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameGeometry {
    /// Inner face of the left wall.
    pub inner_left: f64,
    /// Inner face of the right wall.
    pub inner_right: f64,
    /// Top of the bottom row.
    pub floor: f64,
}

impl FrameGeometry {
    /// From the frame particles of a packing (falls back to the grains' extent without a frame).
    pub fn of(p: &Particles) -> Self {
        let frame: Vec<usize> = (p.first_frame()..p.len()).collect();
        let pick = |idx: &[usize], f: &dyn Fn(usize) -> f64, max: bool| {
            idx.iter().map(|&i| f(i)).fold(if max { f64::NEG_INFINITY } else { f64::INFINITY }, |a, b| if max { a.max(b) } else { a.min(b) })
        };
        if frame.is_empty() {
            let all: Vec<usize> = p.free().collect();
            return Self {
                inner_left: pick(&all, &|i| p.rest_position[i].x - p.radius[i], false),
                inner_right: pick(&all, &|i| p.rest_position[i].x + p.radius[i], true),
                floor: pick(&all, &|i| p.rest_position[i].y - p.radius[i], false),
            };
        }
        Self {
            inner_left: pick(&frame, &|i| p.rest_position[i].x + p.radius[i], false),
            inner_right: pick(&frame, &|i| p.rest_position[i].x - p.radius[i], true),
            floor: pick(&frame, &|i| p.rest_position[i].y + p.radius[i], false),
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
        let mut limits = stability_limits(&particles, &law, &spec);
        // the limits that depend on the integrator (contacts, walls); the pore water's come after
        let integrator_limits = limits.len();
        // The pore network (saturated scenes with pore pressure) is built on the initial
        // positions; it adds the water's stiffness and the explicit flow update to the limits.
        let pores = spec.pore_settings().map(|settings| {
            let pores = PoreStage::new(settings, &particles);
            limits.extend(pore_limits(&pores, &particles));
            pores
        });
        let bind = binding(&limits).expect("at least the normal contact limit").clone();
        let crowd = crowded_grain_limit(&particles, &law, &spec);
        let mut warnings = Vec::new();
        let dt = match spec.dt {
            None => (spec.dt_safety * bind.dt_max).min(crowd.dt_max),
            Some(dt) => {
                if dt > bind.dt_max {
                    let what = if bind.mass > 0.0 {
                        format!("k = {:e} N/m, m = {:e} kg, c = {:e} N s/m", bind.stiffness, bind.mass, bind.damping)
                    } else {
                        format!("rate = {:e} 1/s", bind.stiffness)
                    };
                    let msg = format!(
                        "dt = {dt:e} s exceeds the stability limit {:e} s of the {} ({what}); use dt <= {:e} s or dt = \"auto\"",
                        bind.dt_max, bind.name, bind.dt_max
                    );
                    if !spec.allow_unstable {
                        return Err(Error::Unstable(format!("{msg} (or set simulation.allow_unstable = true)")));
                    }
                    warnings.push(format!("allow_unstable: {msg}"));
                }
                dt
            }
        };
        if dt > crowd.dt_max {
            warnings.push(format!(
                "dt = {dt:.3e} s exceeds {:.3e} s, the limit of the {}: a light grain with many contacts then chatters at the time step (a period-2 oscillation its no-tension clamp bounds), which keeps the assembly from coming to rest (measured in cases/ground: an unbalanced force of 2e-2 against 1e-4 at half the step); dt <= {:.3e} s or dt = \"auto\" is stable",
                crowd.dt_max, crowd.name, crowd.dt_max
            ));
        }
        limits.push(crowd);
        // Stable up to its limit, the predicted integrator is accurate only well below it (its
        // predicted velocity feeds the dashpots back; docs/accuracy.md).
        let own = binding(&limits[..integrator_limits]).unwrap_or(&bind);
        if spec.integrator == IntegratorName::VelocityVerletPredicted && dt > 0.6 * own.dt_max && dt <= own.dt_max {
            warnings.push(format!(
                "dt = {dt:.3e} s is {:.2} of the predicted integrator's limit {:.3e} s (the {}): stable, but its error rises steeply above about 0.6 of the limit (docs/accuracy.md); dt <= {:.3e} s keeps it accurate",
                dt / own.dt_max,
                own.dt_max,
                own.name,
                0.5 * own.dt_max
            ));
        }
        let info = SceneInfo {
            dt,
            limits,
            binding: bind,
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

/// The pore water's stability limits: its stiffness on the grain it binds hardest, and the
/// explicit flow update's rate (none for the implicit solver).
fn pore_limits(pores: &PoreStage, p: &Particles) -> Vec<StabilityLimit> {
    let mut limits = Vec::new();
    let k_w = pores.particle_stiffness(p);
    let stiffest = p.free().filter(|&i| k_w[i] > 0.0).min_by(|&a, &b| (p.mass[a] / k_w[a]).total_cmp(&(p.mass[b] / k_w[b])));
    if let Some(i) = stiffest {
        limits.push(StabilityLimit::new(format!("pore water stiffness on grain {i} (E_w sum |S|^2/A over its pores)"), k_w[i], p.mass[i], 0.0));
    }
    // the flow advances flow_interval steps at once: its limit on dt is that much smaller
    let settings = pores.settings();
    if settings.solver == crate::pore::PoreSolver::Explicit {
        let interval = settings.flow_interval as f64;
        limits.push(StabilityLimit::rate(
            format!("explicit pore-pressure update (largest pore relaxation rate x flow_interval {})", settings.flow_interval),
            pores.flow_rate_bound() * interval,
        ));
    }
    limits
}

/// The normal contacts of a lightest grain with six neighbours (the most a grain can touch among
/// grains no smaller), as a bound on the normal-contact modes of the whole assembly: each
/// contact's 2 x 2 blocks make K <= 2 diag(K), so the largest eigenvalue of M^-1 K is at most
/// 2 lambda_max(sum k n n^T) / m over the grains, and six contacts at least 60 degrees apart give
/// lambda_max = 3. The dashpots are the same multiple of K (one law), so the limit is the pair's
/// with k and c three times larger. (The tangential springs and rotation are left to their own
/// limit.)
/// Advisory: a given dt above it is not refused (the paper's Table 2 dt is above it for its
/// lightest grains, and the chatter it causes stays bounded), but warned of; `dt = "auto"` stays
/// below it.
pub fn crowded_grain_limit(p: &Particles, law: &LawSummary, spec: &SceneSpec) -> StabilityLimit {
    let m_min = p.free().map(|i| p.mass[i]).fold(f64::INFINITY, f64::min);
    StabilityLimit::for_integrator(
        format!("normal contacts ({}) of a lightest grain among six neighbours (advisory)", law.description),
        3.0 * law.normal_stiffness,
        0.5 * m_min,
        3.0 * law.normal_damping,
        spec.integrator,
    )
}

/// Every stability limit of the scene (see [`crate::timestep`]).
pub fn stability_limits(p: &Particles, law: &LawSummary, spec: &SceneSpec) -> Vec<StabilityLimit> {
    let mut limits = Vec::new();
    let free = p.free();
    let m_min = free.clone().map(|i| p.mass[i]).fold(f64::INFINITY, f64::min);
    limits.push(StabilityLimit::for_integrator(
        format!("normal contact ({}) between the two lightest grains", law.description),
        law.normal_stiffness,
        0.5 * m_min,
        law.normal_damping,
        spec.integrator,
    ));
    if law.rotates && law.tangential_stiffness > 0.0 {
        let m_t = free
            .clone()
            .map(|i| 1.0 / (1.0 / p.mass[i] + p.radius[i] * p.radius[i] / p.inertia[i]))
            .fold(f64::INFINITY, f64::min);
        limits.push(StabilityLimit::for_integrator(
            "tangential contact with rotation (contact-point mass of the lightest grains)",
            law.tangential_stiffness,
            0.5 * m_t,
            law.tangential_damping,
            spec.integrator,
        ));
    }
    if spec.frame.walls == WallModelName::Laminar && !p.walls().is_empty() {
        let m_w = p.walls().map(|i| p.mass[i]).fold(f64::INFINITY, f64::min);
        limits.push(StabilityLimit::for_integrator(
            "laminar wall shear chain (highest mode, 4 k_w / m)",
            4.0 * spec.frame.wall_shear_stiffness,
            m_w,
            4.0 * spec.frame.wall_shear_damping,
            spec.integrator,
        ));
    }
    limits
}
