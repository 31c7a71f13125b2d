//! The simulation's energy ledger: every stage's part summed in step order, and the balance's
//! residual ([`Simulation::energy_residual`]).

use super::Simulation;
use crate::diagnostics;
use crate::stage::{Energy, Ledger};

impl Simulation {
    /// The stages that keep a ledger, in step order.
    fn ledgers(&self) -> Vec<(&'static str, &dyn Ledger)> {
        self.step.ledgers(&self.info.stages)
    }

    /// The energy ledger now.
    pub fn energy(&self) -> Energy {
        let ledgers = self.ledgers();
        Energy {
            kinetic: diagnostics::kinetic_energy(&self.world.particles),
            potential: ledgers.iter().map(|(_, s)| s.potential_energy(&self.world)).sum(),
            dissipated: ledgers.iter().map(|(_, s)| s.dissipated_energy()).sum(),
            work_input: ledgers.iter().map(|(_, s)| s.work_input()).sum(),
        }
    }

    /// The ledger per stage of the step: (name, potential, dissipated, work input), J.
    pub fn energy_by_stage(&self) -> Vec<(&'static str, f64, f64, f64)> {
        let ledgers = self.ledgers();
        self.info
            .stages
            .iter()
            .map(|&name| match ledgers.iter().find(|(n, _)| *n == name) {
                Some((_, s)) => (name, s.potential_energy(&self.world), s.dissipated_energy(), s.work_input()),
                None => (name, 0.0, 0.0, 0.0),
            })
            .collect()
    }

    /// Energy-balance residual, J: kinetic + potential + dissipated - work input, less the same
    /// at the start. Zero for exact time integration; what is left is the integration error
    /// of the step (and of the ledger's own quadrature), and a blow-up shows as a jump.
    pub fn energy_residual(&self) -> f64 {
        self.residual_of(&self.energy())
    }

    fn residual_of(&self, e: &Energy) -> f64 {
        e.total() - e.work_input - self.initial_energy
    }

    /// [`Self::energy_residual`] relative to the energy turned over: the largest of the work
    /// the ground has moved in and out (the integral of |power|), the dissipated energy, and
    /// the initial kinetic + contact elastic energy (not the potential energy: gravity's zero
    /// is arbitrary).
    pub fn energy_residual_relative(&self) -> f64 {
        let e = self.energy();
        let turnover: f64 = self.ledgers().iter().map(|(_, s)| s.work_turnover()).sum();
        let scale = turnover.max(e.dissipated.abs()).max(self.energy_scale);
        self.residual_of(&e) / scale.max(f64::MIN_POSITIVE)
    }
}
