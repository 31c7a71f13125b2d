//! What validation makes of the sections whose keys depend on each other: types that hold only
//! what is allowed, so nothing later checks a key again. The file's schema ([`super::schema`])
//! keeps the keys as a user writes them (`mass_model = "disk"` beside `disk_thickness`,
//! `pore_pressure = true` beside the network's keys); [`super::validate::case`] turns them into
//! these:
//! - the mass model ([`crate::particles::MassModel`]): a disk always has its thickness;
//! - the water ([`Water`]): static, or with a pore network whose settings are all there
//!   ([`PoreSettings`]);
//! - the pore solver ([`PoreSolver`]): the implicit one with its tolerance and iteration cap,
//!   the explicit one with neither;
//! - the time step ([`StepSize`]): automatic with its safety fraction, or fixed with whether it
//!   may run above the binding limit and why it is kept above the advisory one.

use super::schema::CaseFile;
use crate::particles::MassModel;
use serde::{Deserialize, Serialize};

/// The grains' material.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Grain density, kg/m^3.
    pub density: f64,
    pub mass: MassModel,
    /// Gravitational acceleration, m/s^2 (acts in -z).
    pub gravity: f64,
}

/// Water in the pores: the grains get their buoyant weight; with a network, the pores carry
/// excess pressure and Darcy flow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Water {
    /// Water density, kg/m^3.
    pub density: f64,
    /// The static water accelerates with the shaken box (`water.accelerates_with_ground`).
    pub accelerates_with_ground: bool,
    /// Relaxation under buoyant weight before t = 0, s (`water.initial_relaxation`; a scene with
    /// a network only).
    pub initial_relaxation: f64,
    /// The pore network (`pore_pressure = true`); none: static water only.
    pub network: Option<PoreSettings>,
}

/// Settings of the pore-water network.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoreSettings {
    /// E_w, N/m.
    pub bulk_modulus: f64,
    /// k1 (gap wider than epsilon_m), 1/s.
    pub permeability_open: f64,
    /// k2 (disks within epsilon_m: touching), 1/s.
    pub permeability_contact: f64,
    /// k3 (through the frame), 1/s.
    pub permeability_frame: f64,
    /// epsilon_m, m.
    pub contact_gap: f64,
    /// l_m, m.
    pub pore_gap: f64,
    /// Rebuild at least every this many steps.
    pub rebuild_interval: u64,
    /// Rebuild when a particle has moved this far (relative to the ground) since the last, m.
    pub rebuild_displacement: f64,
    /// Update the water by Darcy flow every this many steps, with that many time steps at once
    /// (pressures and forces are updated every step). 1: every step.
    pub flow_interval: u64,
    /// How the flow is advanced.
    pub solver: PoreSolver,
    /// Book the work of the water on the faces' open-gap segments in the energy ledger (see
    /// `PoreStage::gap_work`): closes the saturated balance, at about a tenth of the stage's
    /// cost.
    pub ledger_gap_work: bool,
    /// Push the grains with minus the gradient of the water's energy (arcs and gap segments)
    /// instead of Eq. 3's arc force; the gap work is then zero by construction.
    pub gradient_force: bool,
}

impl PoreSettings {
    /// Whether the energy ledger books the water's work on the open-gap segments: asked for
    /// (`ledger_gap_work`) and not handed to the grains already by the gradient force.
    pub fn books_gap_work(&self) -> bool {
        self.ledger_gap_work && !self.gradient_force
    }
}

/// The time integration of the pore flow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum PoreSolver {
    /// Forward Euler on the fluxes: cheap, stable below the explicit flow limit.
    Explicit,
    /// Backward Euler, linearised about the current state (dU/dW = E_w A / W^2, link
    /// conductances frozen), solved by conjugate gradients with a Jacobi preconditioner on the
    /// symmetric positive-definite network matrix; stable at any permeability and E_w. The water
    /// is then moved by the resulting fluxes, so it is conserved whatever the solver residual.
    Implicit {
        /// Relative residual at which CG stops.
        tolerance: f64,
        /// Iteration cap (reaching it is counted, see `PoreStage::solver_stats`).
        max_iterations: usize,
    },
}

impl PoreSolver {
    /// The implicit solver with the case file's default tolerance and iteration cap.
    pub fn implicit() -> Self {
        PoreSolver::Implicit { tolerance: IMPLICIT_TOLERANCE, max_iterations: IMPLICIT_MAX_ITERATIONS }
    }
}

/// The implicit solver's default relative residual (`water.solver_tolerance`).
pub const IMPLICIT_TOLERANCE: f64 = 1.0e-10;
/// The implicit solver's default iteration cap (`water.solver_max_iterations`).
pub const IMPLICIT_MAX_ITERATIONS: usize = 500;

/// The time step of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StepSize {
    /// The binding stability limit times `safety` (and below the advisory limit).
    Auto { safety: f64 },
    /// A fixed step, s.
    Fixed {
        dt: f64,
        /// Run above the binding limit (warned of) instead of refusing it.
        allow_unstable: bool,
        /// Why it is kept above the advisory crowded-grain limit (`simulation.dt_reason`).
        reason: Option<String>,
    },
}

impl StepSize {
    /// The fixed step, s (none when automatic).
    pub fn fixed(&self) -> Option<f64> {
        match self {
            StepSize::Auto { .. } => None,
            StepSize::Fixed { dt, .. } => Some(*dt),
        }
    }
}

/// A case file's sections as validation made them (see the module doc); the rest of the file is
/// its [`CaseFile`], whose keys stand alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checked {
    pub material: Material,
    pub water: Option<Water>,
    pub step: StepSize,
}

/// A case file read: its keys as written, and its checked sections.
#[derive(Debug, Clone)]
pub struct Parsed {
    pub file: CaseFile,
    pub checked: Checked,
}
