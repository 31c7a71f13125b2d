//! # sandquake core
//!
//! A 2D distinct element model of sand grains (disks) shaken by an earthquake, following the
//! seed paper (see `shared/MODEL.md` for the equation-by-equation reading). This crate is pure
//! Rust: no Python, no HDF5. The CLI (`sandquake-cli`) and the I/O crate (`sandquake-io`) sit on
//! top of it.
//!
//! Layout, one module per piece of physics or machinery:
//! - [`particles`]: structure-of-arrays particle state (free grains and frame).
//! - [`case`]: the TOML case file, validated with errors that name file, key and allowed range.
//! - [`packing`]: deterministic packing by dropping.
//! - [`broad_phase`]: Verlet neighbour list from parry's BVH, plus the brute-force oracle.
//! - [`contact`]: the contact law composed of normal, tangential and damping sub-models.
//! - [`frame`]: the laminar shear walls.
//! - [`ground_motion`]: sine and accelerogram input, integrated without drift.
//! - [`step`], [`forces`], [`integrator`]: the step as a typed structure of named stages;
//!   [`scene`] builds it from a scene spec, [`simulation`] steps it.
//! - [`timestep`]: stable time step from every stiffness in the scene.
//! - [`diagnostics`]: porosity, blocks, energies, coordination.

pub mod bench_scene;
pub mod broad_phase;
pub mod case;
pub mod contact;
pub mod diagnostics;
pub mod error;
pub mod forces;
pub mod frame;
pub mod geometry;
pub mod ground_motion;
pub mod integrator;
pub mod packing;
pub mod particles;
pub mod pore;
pub mod rng;
pub mod scene;
pub mod simulation;
pub mod step;
pub mod timestep;

pub use error::{Error, Result};
pub use simulation::Simulation;

/// Version string written into every output file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// 2D vector type used for all particle state (x horizontal, z vertical, up positive).
pub type Vec2 = nalgebra::Vector2<f64>;
