//! The periodic cell of the element tests: its neighbour search with images
//! ([`broad_phase`]), its stress ([`stress`]), its loading ([`control`]) and its sealed pore network
//! ([`pores`]). The cell itself
//! ([`crate::world::PeriodicCell`]) is part of the world, so the contact stage sees it.

pub mod broad_phase;
pub mod control;
pub mod pores;
pub mod stress;

pub use broad_phase::PeriodicBroadPhase;
pub use control::{CellControl, Drive};
pub use pores::{CellPores, NetworkSettings};
pub use stress::CellStress;
