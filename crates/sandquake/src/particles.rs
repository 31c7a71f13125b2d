//! Particle state as structure-of-arrays.
//!
//! Particles are stored sorted by kind: free grains first, then laminar wall particles, then the
//! particles that move rigidly with the ground (the bottom row, and rigid walls). Each stage loops
//! over the index range of the kind it acts on, so no per-particle loop tests a kind flag.

use crate::Vec2;
use std::ops::Range;

/// What moves a particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Kind {
    /// A grain: moves in x and z and rotates under contact forces and gravity.
    Free = 0,
    /// A laminar side-wall particle: keeps its height, moves horizontally, tied by shear springs.
    Wall = 1,
    /// Moves rigidly with the ground (bottom row; side walls of a rigid box).
    Ground = 2,
}

impl Kind {
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// How mass and moment of inertia follow from radius and density.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum MassModel {
    /// A sphere of the disk's radius: m = rho 4/3 pi r^3, I = 2/5 m r^2 (MODEL.md's default;
    /// it is what the paper's damping constants imply).
    Sphere,
    /// A disk (cylinder) of the given thickness in m: m = rho pi r^2 t, I = 1/2 m r^2.
    Disk { thickness: f64 },
}

impl MassModel {
    /// Mass (kg) and moment of inertia (kg m^2) of a particle of radius `r` (m).
    pub fn mass_inertia(self, density: f64, r: f64) -> (f64, f64) {
        use std::f64::consts::PI;
        match self {
            MassModel::Sphere => {
                let m = density * 4.0 / 3.0 * PI * r.powi(3);
                (m, 0.4 * m * r * r)
            }
            MassModel::Disk { thickness } => {
                let m = density * PI * r * r * thickness;
                (m, 0.5 * m * r * r)
            }
        }
    }
}

/// Structure-of-arrays particle state. All vectors have the same length.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    /// Centre position, m.
    pub position: Vec<Vec2>,
    /// Velocity, m/s.
    pub velocity: Vec<Vec2>,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec<f64>,
    /// Radius, m.
    pub radius: Vec<f64>,
    /// Mass, kg.
    pub mass: Vec<f64>,
    /// Moment of inertia, kg m^2.
    pub inertia: Vec<f64>,
    /// 1 / mass, 1/kg: zero for a particle held fixed.
    pub inv_mass: Vec<f64>,
    /// 1 / inertia, 1/(kg m^2): zero for a particle held fixed.
    pub inv_inertia: Vec<f64>,
    /// Kind of each particle (sorted: free, wall, ground).
    pub kind: Vec<Kind>,
    /// Position with the ground at rest (zero displacement); frame particles are driven
    /// relative to it.
    pub rest_position: Vec<Vec2>,
    n_free: usize,
    n_wall: usize,
}

impl Particles {
    /// Builds the arrays from per-particle data, which must already be sorted by kind.
    pub fn new(position: Vec<Vec2>, radius: Vec<f64>, kind: Vec<Kind>, density: f64, mass_model: MassModel) -> crate::Result<Self> {
        let n = position.len();
        if radius.len() != n || kind.len() != n {
            return Err(crate::Error::InvalidArgument(format!(
                "positions ({n}), radii ({}) and kinds ({}) must have the same length",
                radius.len(),
                kind.len()
            )));
        }
        if kind.windows(2).any(|w| w[0].code() > w[1].code()) {
            return Err(crate::Error::InvalidArgument("particles must be sorted by kind: free, then wall, then ground".into()));
        }
        if let Some(i) = radius.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(crate::Error::InvalidArgument(format!("radius of particle {i} is {}, must be a positive finite length in m", radius[i])));
        }
        let (mass, inertia): (Vec<f64>, Vec<f64>) = radius.iter().map(|&r| mass_model.mass_inertia(density, r)).unzip();
        let n_free = kind.iter().filter(|k| **k == Kind::Free).count();
        let n_wall = kind.iter().filter(|k| **k == Kind::Wall).count();
        Ok(Self {
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inertia.iter().map(|i| 1.0 / i).collect(),
            rest_position: position.clone(),
            position,
            velocity: vec![Vec2::zeros(); n],
            angular_velocity: vec![0.0; n],
            radius,
            mass,
            inertia,
            kind,
            n_free,
            n_wall,
        })
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
    /// Index range of the free grains.
    pub fn free(&self) -> Range<usize> {
        0..self.n_free
    }
    /// Number of free grains (they come first).
    pub fn n_free(&self) -> usize {
        self.n_free
    }
    /// Index range of the laminar wall particles.
    pub fn walls(&self) -> Range<usize> {
        self.n_free..self.n_free + self.n_wall
    }
    /// Index range of the particles moving rigidly with the ground.
    pub fn ground(&self) -> Range<usize> {
        self.n_free + self.n_wall..self.len()
    }
    /// Holds particle `i` fixed (it keeps its position and does not rotate) or releases it.
    pub fn set_fixed(&mut self, i: usize, fixed: bool) {
        if fixed {
            self.inv_mass[i] = 0.0;
            self.inv_inertia[i] = 0.0;
            self.velocity[i] = Vec2::zeros();
            self.angular_velocity[i] = 0.0;
        } else {
            self.inv_mass[i] = 1.0 / self.mass[i];
            self.inv_inertia[i] = 1.0 / self.inertia[i];
        }
    }

    /// Whether particle `i` is held fixed.
    pub fn is_fixed(&self, i: usize) -> bool {
        self.inv_mass[i] == 0.0
    }

    /// Index of the first frame (non-free) particle: pairs of two indices at or above it are
    /// frame-frame pairs, which carry no contact.
    pub fn first_frame(&self) -> usize {
        self.n_free
    }
}
