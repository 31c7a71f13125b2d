//! A packing as data: each particle's position, velocity, radius and role ([`PackingState`],
//! [`Role`]), and the arrangement a packing file starts from before it settles (a loose random
//! arrangement of grains above the floor of the frame, deterministic from the seed:
//! [`initial_arrangement`]). Settling it by the DEM is [`crate::settle`], above the
//! simulation; the settled state is what every case sharing the packing file starts from (the
//! I/O crate caches it, keyed by [`cache_key`]).

use crate::case::*;
use crate::rng::SplitMix64;
use crate::Vec2;

/// Bump when the algorithm changes, so cached packings are rebuilt.
pub const PACKING_ALGORITHM_VERSION: u32 = 1;

/// What a particle is in the packing; the case decides how it moves (a wall particle is
/// laminar or rigid).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Role {
    Free = 0,
    Wall = 1,
    Bottom = 2,
}

impl Role {
    pub fn from_code(c: u8) -> Option<Role> {
        match c {
            0 => Some(Role::Free),
            1 => Some(Role::Wall),
            2 => Some(Role::Bottom),
            _ => None,
        }
    }
}

/// A packing: particles sorted free, wall, bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct PackingState {
    /// m.
    pub position: Vec<Vec2>,
    /// m/s.
    pub velocity: Vec<Vec2>,
    /// rad/s.
    pub angular_velocity: Vec<f64>,
    /// m.
    pub radius: Vec<f64>,
    pub role: Vec<Role>,
}

impl PackingState {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Cache key of a packing file: a hash of its canonical form and the algorithm version.
pub fn cache_key(spec: &PackingFile) -> String {
    let mut canonical = toml::to_string(spec).unwrap_or_default().into_bytes();
    canonical.extend(PACKING_ALGORITHM_VERSION.to_le_bytes());
    format!("{:016x}", xxhash_rust::xxh3::xxh3_64(&canonical))
}

/// Centres of the bottom row: touching, at z = 0, from x = 0.
pub(crate) fn bottom_row(f: &FrameLayoutSection) -> Vec<Vec2> {
    (0..f.bottom_particles).map(|k| Vec2::new(k as f64 * 2.0 * f.radius, 0.0)).collect()
}

/// A packing of the given grains (at rest) in the frame `f`: the grains, the two walls above
/// the bottom row's end particles (left wall bottom to top, then right), the bottom row.
pub(crate) fn in_frame(grains: Vec<Vec2>, grain_radii: Vec<f64>, f: &FrameLayoutSection) -> PackingState {
    let x_right = (f.bottom_particles - 1) as f64 * 2.0 * f.radius;
    let mut position = grains;
    let mut radius = grain_radii;
    let mut role = vec![Role::Free; position.len()];
    for x in [0.0, x_right] {
        for k in 1..=f.wall_particles {
            position.push(Vec2::new(x, k as f64 * f.wall_spacing));
            radius.push(f.radius);
            role.push(Role::Wall);
        }
    }
    for b in bottom_row(f) {
        position.push(b);
        radius.push(f.radius);
        role.push(Role::Bottom);
    }
    let n = position.len();
    PackingState { position, velocity: vec![Vec2::zeros(); n], angular_velocity: vec![0.0; n], radius, role }
}

/// Draws the grain radii: log-normal around the median, clipped.
pub fn grain_radii(s: &PackingSection, rng: &mut SplitMix64) -> Vec<f64> {
    (0..s.particles).map(|_| (s.radius_median * (s.radius_log_sd * rng.normal()).exp()).clamp(s.radius_min, s.radius_max)).collect()
}

/// The loose initial arrangement: rows of grains with gaps and random horizontal offsets, from
/// just above the floor upwards, inside the walls.
pub fn initial_arrangement(spec: &PackingFile) -> PackingState {
    let s = &spec.packing;
    let f = &spec.frame;
    let mut rng = SplitMix64::new(s.seed);
    let radii = grain_radii(s, &mut rng);
    let inner_left = f.radius;
    let inner_right = (f.bottom_particles - 1) as f64 * 2.0 * f.radius - f.radius;
    let cell = 2.0 * s.radius_max * (1.0 + s.initial_gap);
    let columns = (((inner_right - inner_left) / cell).floor() as usize).max(1);
    let pitch = (inner_right - inner_left) / columns as f64;
    let mut position = Vec::with_capacity(s.particles);
    for (k, r) in radii.iter().enumerate() {
        let (col, row) = (k % columns, k / columns);
        let room = 0.5 * (pitch - 2.0 * r).max(0.0);
        let x = inner_left + (col as f64 + 0.5) * pitch + room * (2.0 * rng.uniform() - 1.0);
        let z = f.radius + (row as f64 + 0.5) * cell;
        position.push(Vec2::new(x, z));
    }
    in_frame(position, radii, f)
}
