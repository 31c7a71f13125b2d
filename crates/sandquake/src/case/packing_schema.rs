//! The packing file's schema: how the settled packing a case starts from is made (shared by
//! cases; cached by its settings).

use serde::{Deserialize, Serialize};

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
    /// Grain density while settling, kg/m^3.
    pub density: f64,
    /// m/s^2.
    pub gravity: f64,
    /// N/m.
    pub normal_stiffness: f64,
    /// N/m.
    pub tangential_stiffness: f64,
    pub friction: f64,
    /// N s/m.
    pub normal_damping: f64,
    /// N s/m.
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
