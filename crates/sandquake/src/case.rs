//! The TOML case file: schema, loading and validation.
//!
//! Every key is documented with its unit in the case files under `cases/`. Unknown keys, wrong
//! types and out-of-range values are errors that name the file, the key and what is allowed.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A whole case file, as written by the user.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    pub simulation: SimulationSection,
    /// Required for a case run from a file; a scene built from arrays has none.
    #[serde(default)]
    pub packing: Option<PackingRef>,
    #[serde(default)]
    pub material: MaterialSection,
    pub contact: ContactSection,
    #[serde(default)]
    pub frame: FrameSection,
    #[serde(default)]
    pub water: Option<WaterSection>,
    #[serde(default)]
    pub motion: MotionSection,
    #[serde(default)]
    pub broad_phase: BroadPhaseSection,
    #[serde(default)]
    pub guard: GuardSection,
    #[serde(default)]
    pub output: OutputSection,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Simulated time, s.
    pub duration: f64,
    /// Time step, s, or the string "auto".
    pub dt: toml::Value,
    /// Fraction of the critical time step used when `dt = "auto"`.
    #[serde(default = "default_dt_safety")]
    pub dt_safety: f64,
    /// Run even when `dt` exceeds a stability limit (a warning instead of a refusal).
    #[serde(default)]
    pub allow_unstable: bool,
    /// Time integrator.
    #[serde(default)]
    pub integrator: IntegratorName,
}
fn default_dt_safety() -> f64 {
    0.5
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorName {
    /// Velocity Verlet (kick-drift-kick leapfrog), second order.
    #[default]
    VelocityVerlet,
    /// Symplectic (semi-implicit) Euler, first order: the classic DEM update.
    SymplecticEuler,
    /// Velocity Verlet whose damping forces see a predicted full-step velocity
    /// (v_half + dt/2 a_n): second order with dashpots too, at a lower stability limit.
    VelocityVerletPredicted,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackingRef {
    /// Packing file (TOML), relative to the case file.
    pub file: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// Grain density, kg/m^3.
    #[serde(default = "default_density")]
    pub density: f64,
    /// "sphere" (default) or "disk".
    #[serde(default)]
    pub mass_model: MassModelName,
    /// Disk thickness, m (only with mass_model = "disk").
    #[serde(default)]
    pub disk_thickness: Option<f64>,
    /// Gravitational acceleration, m/s^2 (acts in -z).
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}
fn default_density() -> f64 {
    2700.0
}
fn default_gravity() -> f64 {
    9.81
}
impl Default for MaterialSection {
    fn default() -> Self {
        Self { density: default_density(), mass_model: MassModelName::Sphere, disk_thickness: None, gravity: default_gravity() }
    }
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum MassModelName {
    #[default]
    Sphere,
    Disk,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    pub normal: NormalSection,
    pub tangential: TangentialSection,
    #[serde(default)]
    pub damping: DampingSection,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum NormalModelName {
    /// F = k delta.
    Linear,
    /// Walton-Braun: loading k, unloading/reloading k * unloading_ratio, plastic overlap.
    Hysteretic,
    /// Linear, and once touching also in tension: the contact never opens.
    LinearBonded,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalSection {
    pub model: NormalModelName,
    /// Loading stiffness k_n, N/m.
    pub stiffness: f64,
    /// k_2 / k_1 (> 1), hysteretic only.
    #[serde(default)]
    pub unloading_ratio: Option<f64>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TangentialModelName {
    /// No tangential force; rotation is not integrated.
    None,
    /// Incremental spring with history, capped by Coulomb friction (slip).
    Coulomb,
    /// Incremental spring with history that never slips ("complete elasticity").
    Stick,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TangentialSection {
    pub model: TangentialModelName,
    /// Tangential stiffness k_t, N/m.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Coulomb friction coefficient mu (coulomb only).
    #[serde(default)]
    pub friction: Option<f64>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum DampingModelName {
    None,
    #[default]
    Dashpot,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingSection {
    #[serde(default)]
    pub model: DampingModelName,
    /// Normal dashpot eta_n, N s/m.
    #[serde(default)]
    pub normal: f64,
    /// Tangential dashpot eta_t, N s/m.
    #[serde(default)]
    pub tangential: f64,
}
impl Default for DampingSection {
    fn default() -> Self {
        Self { model: DampingModelName::None, normal: 0.0, tangential: 0.0 }
    }
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallModelName {
    /// Each wall particle moves horizontally, tied to the one below by a shear spring.
    #[default]
    Laminar,
    /// The walls move rigidly with the ground.
    Rigid,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSection {
    #[serde(default)]
    pub walls: WallModelName,
    /// Shear spring between neighbouring wall particles, N/m.
    #[serde(default = "default_kw")]
    pub wall_shear_stiffness: f64,
    /// Shear dashpot between neighbouring wall particles, N s/m.
    #[serde(default = "default_etaw")]
    pub wall_shear_damping: f64,
}
fn default_kw() -> f64 {
    1.5e5
}
fn default_etaw() -> f64 {
    0.6
}
impl Default for FrameSection {
    fn default() -> Self {
        Self { walls: WallModelName::Laminar, wall_shear_stiffness: default_kw(), wall_shear_damping: default_etaw() }
    }
}

/// Water in the pores: the scene is saturated. Grains get their buoyant weight (static water);
/// with `pore_pressure = true` (default) the pore network carries excess pressure and Darcy flow.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterSection {
    /// Water density, kg/m^3.
    #[serde(default = "default_rho_w")]
    pub density: f64,
    /// Model the excess pore pressure (the pore network); false: static water only.
    #[serde(default = "yes")]
    pub pore_pressure: bool,
    /// E_w, N/m (the paper's water modulus over a unit-depth slab).
    #[serde(default)]
    pub bulk_modulus: Option<f64>,
    /// k1: permeability across a gap wider than contact_gap, 1/s.
    #[serde(default)]
    pub permeability_open: Option<f64>,
    /// k2: permeability between touching disks (within contact_gap), 1/s.
    #[serde(default)]
    pub permeability_contact: Option<f64>,
    /// k3: permeability through the frame (walls and bottom) to the outside, 1/s.
    #[serde(default)]
    pub permeability_frame: Option<f64>,
    /// epsilon_m of Eq. 4, m: disks closer than this count as touching.
    #[serde(default = "default_contact_gap")]
    pub contact_gap: f64,
    /// l_m of Eq. 5, m: a wider gap is not a pore boundary (the triangles on both sides merge).
    #[serde(default = "default_pore_gap")]
    pub pore_gap: f64,
    /// Rebuild the pore diagram at least every this many steps.
    #[serde(default = "default_rebuild_interval")]
    pub rebuild_interval: u64,
    /// ... and when a particle has moved this far since the last rebuild (relative to the ground), m.
    #[serde(default = "default_rebuild_displacement")]
    pub rebuild_displacement: f64,
    /// Update the water by Darcy flow every this many steps (with that many time steps at once);
    /// pressures and forces follow the grains every step. Must keep flow_interval x dt below the
    /// explicit flow limit that `check` prints.
    #[serde(default = "default_flow_interval")]
    pub flow_interval: u64,
    /// "explicit" (forward Euler, limited by the flow limit `check` prints) or "implicit"
    /// (linearised backward Euler with a CG solve: stable at any permeability and E_w).
    #[serde(default)]
    pub pore_solver: PoreSolverName,
    /// Implicit: relative residual at which the CG solve stops.
    #[serde(default = "default_solver_tolerance")]
    pub solver_tolerance: f64,
    /// Implicit: CG iteration cap per solve.
    #[serde(default = "default_solver_max_iterations")]
    pub solver_max_iterations: usize,
    /// Before the run, the packing (settled dry) relaxes this long under its buoyant weight with
    /// static water only, so the pores close (W = A, U = 0) on a state in equilibrium, s.
    #[serde(default = "default_initial_relaxation")]
    pub initial_relaxation: f64,
    /// The static water accelerates with the shaken box: its pressure then carries, besides the
    /// hydrostatic gradient rho_w g, a horizontal gradient rho_w a_ground, whose buoyancy pushes
    /// each grain with its displaced water mass times the ground acceleration (the Froude-Krylov
    /// force). The consistent extension of the buoyant weight to a shaken box; false: buoyancy
    /// acts on gravity only (the paper's literal treatment, which loads the skeleton with the
    /// grains' full mass against their buoyant weight).
    #[serde(default = "yes")]
    pub accelerates_with_ground: bool,
    /// Book, in the energy ledger, the work the water's pressure does on the open-gap segments of
    /// the pore boundaries (the straight part between two grains not touching): Eq. 3 pushes the
    /// grains only through their arcs, so that part of the water's energy change reaches no
    /// grain and, unbooked, is the saturated balance's residual (about 2e-2 of the energy turned
    /// over in case 1; booked, 5e-6). Costs about a tenth of the pore stage; on by default, so
    /// that the residual a run reports is its integration error.
    #[serde(default = "yes")]
    pub ledger_gap_work: bool,
    /// The force of the pore water on the grains: "arcs" (Eq. 3: the pressure on each grain's
    /// arcs, the paper's) or "gradient" (minus the gradient of the water's energy: the arcs plus,
    /// where two grains do not touch, the pressure difference across the gap segment between
    /// them shared by its two ends; conserves energy, so the ledger has no gap work to book).
    #[serde(default)]
    pub pore_force: PoreForceName,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PoreForceName {
    /// Eq. 3: the pressure on the grains' arcs.
    #[default]
    Arcs,
    /// Minus the gradient of the water's energy (arcs and open-gap segments).
    Gradient,
}
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PoreSolverName {
    #[default]
    Explicit,
    Implicit,
}
fn default_solver_tolerance() -> f64 {
    1.0e-10
}
fn default_solver_max_iterations() -> usize {
    500
}
fn default_flow_interval() -> u64 {
    1
}
fn default_initial_relaxation() -> f64 {
    0.02
}
fn yes() -> bool {
    true
}
fn default_contact_gap() -> f64 {
    2.0e-5
}
fn default_pore_gap() -> f64 {
    5.0e-4
}
fn default_rebuild_interval() -> u64 {
    1000
}
fn default_rebuild_displacement() -> f64 {
    1.0e-4
}
fn default_rho_w() -> f64 {
    1000.0
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum MotionKind {
    /// No shaking.
    #[default]
    None,
    /// a(t) = amplitude sin(2 pi f t), tapered.
    Sine,
    /// An accelerogram from a CSV file.
    Record,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
pub enum AccelUnit {
    #[serde(rename = "g")]
    G,
    #[serde(rename = "m/s2")]
    MetrePerSecond2,
    #[serde(rename = "gal")]
    Gal,
}
impl AccelUnit {
    /// Factor to m/s^2.
    pub fn to_si(self) -> f64 {
        match self {
            AccelUnit::G => 9.80665,
            AccelUnit::MetrePerSecond2 => 1.0,
            AccelUnit::Gal => 0.01,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSection {
    #[serde(default, rename = "type")]
    pub kind: MotionKind,
    /// Sine: acceleration amplitude, m/s^2.
    #[serde(default)]
    pub amplitude: Option<f64>,
    /// Sine: frequency, Hz.
    #[serde(default)]
    pub frequency: Option<f64>,
    /// Shaking duration in simulated time, s (sine: required; record: default from the window).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Start time of the shaking, s.
    #[serde(default)]
    pub start: f64,
    /// Length of the cosine ramp at the start and the end of the shaking, s.
    #[serde(default)]
    pub taper: f64,
    /// Record: CSV file, relative to the case file. Lines starting with '#' are comments; the
    /// first other line is the header.
    #[serde(default)]
    pub file: Option<String>,
    #[serde(default)]
    pub time_column: Option<String>,
    #[serde(default)]
    pub acceleration_column: Option<String>,
    /// Record: unit of the acceleration column: "g", "m/s2" or "gal".
    #[serde(default)]
    pub acceleration_unit: Option<AccelUnit>,
    /// Record: window of the record used, in record time, s.
    #[serde(default)]
    pub record_start: f64,
    #[serde(default)]
    pub record_duration: Option<f64>,
    /// Record: time compression: record seconds played per simulated second (25 plays 5 s of
    /// record in 0.2 s).
    #[serde(default = "one")]
    pub time_compression: f64,
    /// Record: scale so that the peak |a| of the window is this, m/s^2 (omit: unscaled).
    #[serde(default)]
    pub peak: Option<f64>,
}
fn one() -> f64 {
    1.0
}
impl Default for MotionSection {
    fn default() -> Self {
        toml::from_str("").expect("empty motion section")
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BroadPhaseSection {
    /// Verlet skin, m: pairs closer than this gap are listed; the list is rebuilt when some
    /// particle has moved more than half of it (relative to the ground).
    #[serde(default = "default_skin")]
    pub skin: f64,
}
fn default_skin() -> f64 {
    1.0e-4
}
impl Default for BroadPhaseSection {
    fn default() -> Self {
        Self { skin: default_skin() }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardSection {
    /// Largest allowed overlap, as a fraction of the smaller radius of the pair.
    #[serde(default = "default_max_overlap")]
    pub max_overlap: f64,
    /// Largest allowed displacement in one step, as a fraction of the particle's radius.
    #[serde(default = "default_max_step")]
    pub max_step_displacement: f64,
}
fn default_max_overlap() -> f64 {
    0.1
}
fn default_max_step() -> f64 {
    0.1
}
impl Default for GuardSection {
    fn default() -> Self {
        Self { max_overlap: default_max_overlap(), max_step_displacement: default_max_step() }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Interval between time-series samples, s.
    #[serde(default = "default_series_interval")]
    pub series_interval: f64,
    /// Interval between snapshots, s (a snapshot is also written at the start and the end).
    #[serde(default = "default_snapshot_interval")]
    pub snapshot_interval: f64,
}
fn default_series_interval() -> f64 {
    1.0e-4
}
fn default_snapshot_interval() -> f64 {
    0.01
}
impl Default for OutputSection {
    fn default() -> Self {
        Self { series_interval: default_series_interval(), snapshot_interval: default_snapshot_interval() }
    }
}

/// The packing file: how the shared initial state is made.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingFile {
    pub packing: PackingSection,
    pub frame: FrameLayoutSection,
    pub settle: SettleSection,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingSection {
    /// Name, used for the cache file.
    pub name: String,
    /// Random seed of the loose initial arrangement.
    pub seed: u64,
    /// Number of free grains.
    pub particles: usize,
    /// Median radius, m.
    pub radius_median: f64,
    /// Standard deviation of ln(radius).
    pub radius_log_sd: f64,
    /// Clip range of the radius, m.
    pub radius_min: f64,
    pub radius_max: f64,
    /// Horizontal gap between grains in the loose initial rows, as a fraction of the largest
    /// diameter.
    #[serde(default = "default_gap")]
    pub initial_gap: f64,
}
fn default_gap() -> f64 {
    0.2
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrameLayoutSection {
    /// Number of particles in the bottom row (touching, centre spacing 2 r).
    pub bottom_particles: usize,
    /// Number of particles in each side wall, above the bottom row's end particles.
    pub wall_particles: usize,
    /// Radius of the frame particles, m.
    pub radius: f64,
    /// Vertical centre spacing of the wall particles, m (> 2 radius: walls have gaps).
    pub wall_spacing: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SettleSection {
    pub density: f64,
    pub gravity: f64,
    pub normal_stiffness: f64,
    pub tangential_stiffness: f64,
    pub friction: f64,
    pub normal_damping: f64,
    pub tangential_damping: f64,
    /// Time step of the settling run, s.
    pub dt: f64,
    /// Settling stops once the rms speed of the grains is below this, m/s ...
    pub rms_speed_threshold: f64,
    /// ... but not before this simulated time, s ...
    pub min_time: f64,
    /// ... and fails if not reached by this time, s.
    pub max_time: f64,
}

/// A case file read, validated and with its packing file loaded.
#[derive(Debug, Clone)]
pub struct Case {
    /// Path of the case file (or a name for text given directly).
    pub path: String,
    /// Directory that relative paths in the case are taken from.
    pub base_dir: PathBuf,
    /// The case text as given.
    pub text: String,
    pub file: CaseFile,
    /// Resolved path and content of the packing file.
    pub packing_path: PathBuf,
    pub packing: PackingFile,
    /// `dt` as given: None for "auto".
    pub dt_fixed: Option<f64>,
}

impl Case {
    /// Reads and validates a case file from disk.
    pub fn from_path(path: &Path) -> Result<Case> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Io { path: path.display().to_string(), message: format!("cannot read case file: {e}") })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Case::from_toml(&text, &path.display().to_string(), &base)
    }

    /// Parses and validates case text; `name` is used in error messages, `base_dir` resolves
    /// relative paths.
    pub fn from_toml(text: &str, name: &str, base_dir: &Path) -> Result<Case> {
        let (file, dt_fixed) = parse_case_file(text, name)?;
        let packing_ref = file
            .packing
            .as_ref()
            .ok_or_else(|| Error::case(name, "packing.file", "is required: the packing file (TOML) the case starts from"))?;
        let packing_path = base_dir.join(&packing_ref.file);
        let packing_text = std::fs::read_to_string(&packing_path).map_err(|e| {
            Error::case(name, "packing.file", format!("cannot read packing file {}: {e}", packing_path.display()))
        })?;
        let packing: PackingFile = parse_toml(&packing_text, &packing_path.display().to_string())?;
        validate_packing(&packing, &packing_path.display().to_string())?;
        Ok(Case { path: name.to_string(), base_dir: base_dir.to_path_buf(), text: text.to_string(), file, packing_path, packing, dt_fixed })
    }

    /// Resolves a path named in the case relative to the case file.
    pub fn resolve(&self, relative: &str) -> PathBuf {
        self.base_dir.join(relative)
    }
}

/// Parses and validates case text (without loading its packing); returns the case and its fixed
/// time step (None for "auto").
pub fn parse_case_file(text: &str, name: &str) -> Result<(CaseFile, Option<f64>)> {
    let file: CaseFile = parse_toml(text, name)?;
    let dt = validate_case(&file, name)?;
    Ok((file, dt))
}

/// Parses TOML into `T`, turning serde's message into an error naming the dotted key.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, name: &str) -> Result<T> {
    toml::from_str::<T>(text).map_err(|e| {
        let key = e.span().map(|s| key_at(text, s.start)).unwrap_or_else(|| "(document)".into());
        Error::case(name, key, e.message().trim().to_string())
    })
}

/// The dotted key (table.key) of the TOML line holding byte `offset`.
fn key_at(text: &str, offset: usize) -> String {
    let mut table = String::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let end = start + line.len();
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            table = trimmed.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
        if offset < end || end == text.len() {
            if trimmed.starts_with('[') {
                return table;
            }
            let key = trimmed.split('=').next().unwrap_or("").trim();
            return if table.is_empty() { key.to_string() } else { format!("{table}.{key}") };
        }
        start = end;
    }
    table
}

struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn err(&self, key: &str, message: String) -> Error {
        Error::case(self.file, key, message)
    }
    fn positive(&self, key: &str, v: f64, unit: &str) -> Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be a positive number in {unit}, got {v}")))
        }
    }
    fn non_negative(&self, key: &str, v: f64, unit: &str) -> Result<f64> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be >= 0 (in {unit}), got {v}")))
        }
    }
    fn range(&self, key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<f64> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be {what} in [{lo}, {hi}], got {v}")))
        }
    }
    fn required<T: Copy>(&self, key: &str, v: Option<T>, why: &str) -> Result<T> {
        v.ok_or_else(|| self.err(key, format!("is required {why}")))
    }
    fn forbidden<T>(&self, key: &str, v: &Option<T>, why: &str) -> Result<()> {
        match v {
            Some(_) => Err(self.err(key, format!("is not allowed {why}"))),
            None => Ok(()),
        }
    }
}

fn validate_case(f: &CaseFile, file: &str) -> Result<Option<f64>> {
    let c = Check { file };
    c.positive("simulation.duration", f.simulation.duration, "s")?;
    let dt = match &f.simulation.dt {
        toml::Value::String(s) if s == "auto" => None,
        toml::Value::Float(v) => Some(c.positive("simulation.dt", *v, "s")?),
        toml::Value::Integer(v) => Some(c.positive("simulation.dt", *v as f64, "s")?),
        other => return Err(c.err("simulation.dt", format!("must be a time step in s or \"auto\", got {other}"))),
    };
    if let Some(dt) = dt {
        if dt > f.simulation.duration {
            return Err(c.err("simulation.dt", format!("{dt} s is longer than simulation.duration")));
        }
    }
    c.range("simulation.dt_safety", f.simulation.dt_safety, 1e-3, 1.0, "a fraction of the critical step")?;

    let m = &f.material;
    c.positive("material.density", m.density, "kg/m^3")?;
    c.non_negative("material.gravity", m.gravity, "m/s^2")?;
    match m.mass_model {
        MassModelName::Sphere => c.forbidden("material.disk_thickness", &m.disk_thickness, "with mass_model = \"sphere\"")?,
        MassModelName::Disk => {
            let t = c.required("material.disk_thickness", m.disk_thickness, "with mass_model = \"disk\" (m)")?;
            c.positive("material.disk_thickness", t, "m")?;
        }
    }

    let n = &f.contact.normal;
    c.positive("contact.normal.stiffness", n.stiffness, "N/m")?;
    match n.model {
        NormalModelName::Linear | NormalModelName::LinearBonded => {
            c.forbidden("contact.normal.unloading_ratio", &n.unloading_ratio, "with a linear model")?
        }
        NormalModelName::Hysteretic => {
            let r = c.required("contact.normal.unloading_ratio", n.unloading_ratio, "with model = \"hysteretic\" (k2/k1 > 1)")?;
            c.range("contact.normal.unloading_ratio", r, 1.0, 1e6, "k2/k1")?;
        }
    }
    let t = &f.contact.tangential;
    match t.model {
        TangentialModelName::None => {
            c.forbidden("contact.tangential.stiffness", &t.stiffness, "with model = \"none\"")?;
            c.forbidden("contact.tangential.friction", &t.friction, "with model = \"none\"")?;
        }
        TangentialModelName::Coulomb => {
            let k = c.required("contact.tangential.stiffness", t.stiffness, "with model = \"coulomb\" (N/m)")?;
            c.positive("contact.tangential.stiffness", k, "N/m")?;
            let mu = c.required("contact.tangential.friction", t.friction, "with model = \"coulomb\"")?;
            c.range("contact.tangential.friction", mu, 0.0, 10.0, "a friction coefficient")?;
        }
        TangentialModelName::Stick => {
            let k = c.required("contact.tangential.stiffness", t.stiffness, "with model = \"stick\" (N/m)")?;
            c.positive("contact.tangential.stiffness", k, "N/m")?;
            c.forbidden("contact.tangential.friction", &t.friction, "with model = \"stick\" (it never slips)")?;
        }
    }
    let d = &f.contact.damping;
    c.non_negative("contact.damping.normal", d.normal, "N s/m")?;
    c.non_negative("contact.damping.tangential", d.tangential, "N s/m")?;
    if d.model == DampingModelName::None && (d.normal != 0.0 || d.tangential != 0.0) {
        return Err(c.err("contact.damping.model", "is \"none\" but dashpot constants are given; use model = \"dashpot\"".into()));
    }

    c.non_negative("frame.wall_shear_stiffness", f.frame.wall_shear_stiffness, "N/m")?;
    c.non_negative("frame.wall_shear_damping", f.frame.wall_shear_damping, "N s/m")?;
    if f.frame.walls == WallModelName::Laminar {
        c.positive("frame.wall_shear_stiffness", f.frame.wall_shear_stiffness, "N/m")?;
    }
    if let Some(w) = &f.water {
        c.positive("water.density", w.density, "kg/m^3")?;
        if w.density >= m.density {
            return Err(c.err("water.density", format!("must be below material.density ({}) so grains sink", m.density)));
        }
        if w.pore_pressure {
            let ew = c.required("water.bulk_modulus", w.bulk_modulus, "with pore_pressure = true (E_w, N/m)")?;
            c.positive("water.bulk_modulus", ew, "N/m")?;
            for (key, v) in [
                ("water.permeability_open", w.permeability_open),
                ("water.permeability_contact", w.permeability_contact),
                ("water.permeability_frame", w.permeability_frame),
            ] {
                let k = c.required(key, v, "with pore_pressure = true (1/s)")?;
                c.non_negative(key, k, "1/s")?;
            }
            c.non_negative("water.contact_gap", w.contact_gap, "m")?;
            c.positive("water.pore_gap", w.pore_gap, "m")?;
            if w.pore_gap <= w.contact_gap {
                return Err(c.err("water.pore_gap", format!("must be larger than water.contact_gap ({} m)", w.contact_gap)));
            }
            if w.rebuild_interval == 0 {
                return Err(c.err("water.rebuild_interval", "must be at least 1 step".into()));
            }
            c.positive("water.rebuild_displacement", w.rebuild_displacement, "m")?;
            c.non_negative("water.initial_relaxation", w.initial_relaxation, "s")?;
            c.range("water.solver_tolerance", w.solver_tolerance, 1e-16, 1e-2, "a relative residual")?;
            if w.solver_max_iterations == 0 {
                return Err(c.err("water.solver_max_iterations", "must be at least 1".into()));
            }
            if w.flow_interval == 0 {
                return Err(c.err("water.flow_interval", "must be at least 1 step".into()));
            }
        } else {
            for (key, v) in [
                ("water.bulk_modulus", w.bulk_modulus),
                ("water.permeability_open", w.permeability_open),
                ("water.permeability_contact", w.permeability_contact),
                ("water.permeability_frame", w.permeability_frame),
            ] {
                c.forbidden(key, &v, "with pore_pressure = false (static water only)")?;
            }
        }
    }

    let mo = &f.motion;
    c.non_negative("motion.start", mo.start, "s")?;
    c.non_negative("motion.taper", mo.taper, "s")?;
    match mo.kind {
        MotionKind::None => {}
        MotionKind::Sine => {
            let a = c.required("motion.amplitude", mo.amplitude, "with type = \"sine\" (m/s^2)")?;
            c.non_negative("motion.amplitude", a, "m/s^2")?;
            let fr = c.required("motion.frequency", mo.frequency, "with type = \"sine\" (Hz)")?;
            c.positive("motion.frequency", fr, "Hz")?;
            let du = c.required("motion.duration", mo.duration, "with type = \"sine\" (s)")?;
            c.positive("motion.duration", du, "s")?;
            if 2.0 * mo.taper > du {
                return Err(c.err("motion.taper", format!("must be at most half of motion.duration ({du} s)")));
            }
            for (key, v) in [("motion.file", mo.file.is_some()), ("motion.peak", mo.peak.is_some())] {
                if v {
                    return Err(c.err(key, "is only allowed with type = \"record\"".into()));
                }
            }
        }
        MotionKind::Record => {
            c.required("motion.file", mo.file.as_ref().map(|_| ()), "with type = \"record\" (CSV path)")?;
            c.required("motion.time_column", mo.time_column.as_ref().map(|_| ()), "with type = \"record\"")?;
            c.required("motion.acceleration_column", mo.acceleration_column.as_ref().map(|_| ()), "with type = \"record\"")?;
            c.required("motion.acceleration_unit", mo.acceleration_unit, "with type = \"record\" (\"g\", \"m/s2\" or \"gal\")")?;
            c.positive("motion.time_compression", mo.time_compression, "record s per simulated s")?;
            c.non_negative("motion.record_start", mo.record_start, "s")?;
            if let Some(d) = mo.record_duration {
                c.positive("motion.record_duration", d, "s")?;
            }
            if let Some(p) = mo.peak {
                c.positive("motion.peak", p, "m/s^2")?;
            }
            if let Some(d) = mo.duration {
                c.positive("motion.duration", d, "s")?;
            }
            for (key, v) in [("motion.amplitude", mo.amplitude.is_some()), ("motion.frequency", mo.frequency.is_some())] {
                if v {
                    return Err(c.err(key, "is only allowed with type = \"sine\"".into()));
                }
            }
        }
    }

    c.positive("broad_phase.skin", f.broad_phase.skin, "m")?;
    c.range("guard.max_overlap", f.guard.max_overlap, 1e-6, 1.0, "a fraction of the smaller radius")?;
    c.range("guard.max_step_displacement", f.guard.max_step_displacement, 1e-6, 1.0, "a fraction of the radius")?;
    c.positive("output.series_interval", f.output.series_interval, "s")?;
    c.positive("output.snapshot_interval", f.output.snapshot_interval, "s")?;
    Ok(dt)
}

/// Validates a packing file's values.
pub fn validate_packing(p: &PackingFile, file: &str) -> Result<()> {
    let c = Check { file };
    let s = &p.packing;
    if s.particles == 0 {
        return Err(c.err("packing.particles", "must be at least 1".into()));
    }
    c.positive("packing.radius_median", s.radius_median, "m")?;
    c.non_negative("packing.radius_log_sd", s.radius_log_sd, "(dimensionless)")?;
    c.positive("packing.radius_min", s.radius_min, "m")?;
    c.positive("packing.radius_max", s.radius_max, "m")?;
    if s.radius_min > s.radius_median || s.radius_max < s.radius_median {
        return Err(c.err("packing.radius_min", "radius_min <= radius_median <= radius_max is required".into()));
    }
    c.range("packing.initial_gap", s.initial_gap, 0.0, 5.0, "a fraction of the largest diameter")?;
    let f = &p.frame;
    if f.bottom_particles < 3 {
        return Err(c.err("frame.bottom_particles", "must be at least 3".into()));
    }
    c.positive("frame.radius", f.radius, "m")?;
    if !(f.wall_spacing >= 2.0 * f.radius) {
        return Err(c.err("frame.wall_spacing", format!("must be at least 2 * frame.radius = {} m", 2.0 * f.radius)));
    }
    let inner = (f.bottom_particles - 1) as f64 * 2.0 * f.radius - 2.0 * f.radius;
    if inner < 2.0 * s.radius_max * 2.0 {
        return Err(c.err("frame.bottom_particles", format!("inner width {inner} m is too narrow for grains of radius {}", s.radius_max)));
    }
    let st = &p.settle;
    c.positive("settle.density", st.density, "kg/m^3")?;
    c.non_negative("settle.gravity", st.gravity, "m/s^2")?;
    c.positive("settle.normal_stiffness", st.normal_stiffness, "N/m")?;
    c.positive("settle.tangential_stiffness", st.tangential_stiffness, "N/m")?;
    c.range("settle.friction", st.friction, 0.0, 10.0, "a friction coefficient")?;
    c.non_negative("settle.normal_damping", st.normal_damping, "N s/m")?;
    c.non_negative("settle.tangential_damping", st.tangential_damping, "N s/m")?;
    c.positive("settle.dt", st.dt, "s")?;
    c.positive("settle.rms_speed_threshold", st.rms_speed_threshold, "m/s")?;
    c.non_negative("settle.min_time", st.min_time, "s")?;
    c.positive("settle.max_time", st.max_time, "s")?;
    if st.max_time < st.min_time {
        return Err(c.err("settle.max_time", "must be at least settle.min_time".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_at_names_table_and_key() {
        let text = "[a]\nx = 1\n[b.c]\ny = \"z\"\n";
        assert_eq!(key_at(text, text.find("y").unwrap()), "b.c.y");
        assert_eq!(key_at(text, text.find("1").unwrap()), "a.x");
    }

    #[test]
    fn unknown_key_is_named_with_its_table() {
        #[derive(Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct T {
            a: A,
        }
        #[derive(Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct A {
            x: f64,
        }
        let err = parse_toml::<T>("[a]\nx = 1.0\nstiffnes = 2.0\n", "f.toml").unwrap_err();
        match err {
            Error::Case { file, key, message } => {
                assert_eq!(file, "f.toml");
                assert_eq!(key, "a.stiffnes");
                assert!(message.contains("unknown field"), "{message}");
            }
            e => panic!("{e:?}"),
        }
    }
}
