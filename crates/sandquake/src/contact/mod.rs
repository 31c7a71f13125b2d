//! Disk-disk contact forces, composed from named sub-models.
//!
//! A contact law is a [`ContactLaw`] of a normal model ([`normal`]), a tangential model
//! ([`tangential`]) and a damping model ([`damping`]). [`ContactStage`] is generic over the
//! three, so each combination the case file chooses is compiled into its own loop, with no
//! per-pair test of what the scene fixed at build time. [`build_contact_stage`] picks the
//! combination from the case. The rest of the code sees the stage as [`ContactForces`].
//!
//! Inside, each file one job, importing only the ones above it in this list: the sub-models'
//! histories ([`history`]), the sub-models, the law ([`law`]), the per-pair kernel, the tiles
//! the pairs are grouped in, the trait ([`forces`]), the stage ([`stage`]), the factory
//! ([`build`]).

pub mod build;
pub mod damping;
pub mod forces;
pub mod history;
mod kernel;
pub mod law;
pub mod normal;
pub mod rolling;
pub mod stage;
pub mod tangential;
mod tiles;

pub use crate::lanes::{set_simd, simd, Simd};
pub use build::{build_contact_stage, LawSummary};
pub use forces::{ContactForces, ContactView};
pub use history::{ContactHistory, HistoryValue};
pub use law::ContactLaw;
pub use stage::ContactStage;
