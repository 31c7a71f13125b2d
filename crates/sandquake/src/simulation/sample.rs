//! What the simulation reports of its state: a time-series sample ([`Simulation::sample`]) and
//! the steady seepage through its pore network ([`Simulation::seepage`]).

use super::Simulation;
use crate::diagnostics::{self, SeriesSample};
use crate::error::Result;
use crate::packing::Role;

impl Simulation {
    /// Steady vertical seepage through the pore network as the grains stand
    /// ([`crate::pore::PoreStage::steady_seepage`]): the bottom row's pores held at `head` N/m,
    /// the surface open, over the ground (walls' inner faces, floor to free surface). Refused
    /// in a scene without pore pressure.
    pub fn seepage(&self, head: f64) -> Result<crate::pore::seepage::Seepage> {
        let pores = self
            .pores()
            .ok_or_else(|| crate::Error::InvalidArgument("seepage: the scene has no pore network (a dry scene, or water without pore pressure)".into()))?;
        let p = &self.world.particles;
        let region = diagnostics::region(p, &self.info.geometry, self.world.ground.displacement);
        let floor: Vec<bool> = self.info.roles.iter().map(|&r| r == Role::Bottom).collect();
        pores.steady_seepage(p, &floor, &region, head)
    }

    /// The ground's hydraulic conductivity K from a [`Self::seepage`], m/s: gamma_w t times its
    /// Darcy coefficient, gamma_w = rho_w g the water's unit weight and t the conductance law's
    /// thickness; none with the paper's law (which has no thickness) or without pore pressure.
    pub fn hydraulic_conductivity(&self, seepage: &crate::pore::seepage::Seepage) -> Option<f64> {
        self.pores()?.hydraulic_conductivity(seepage, self.spec.water_unit_weight()?)
    }

    /// One time-series sample of the current state.
    pub fn sample(&self) -> SeriesSample {
        let p = &self.world.particles;
        let region = diagnostics::region(p, &self.info.geometry, self.world.ground.displacement);
        let (porosity, block_porosity) = diagnostics::porosity(p, &region, self.info.blocks);
        let (coordination_number, mean_normal_force) = diagnostics::contact_statistics(&self.contacts(), p.free().len());
        SeriesSample {
            time: self.world.time,
            input_acceleration: self.world.ground.acceleration,
            porosity,
            block_porosity,
            kinetic_energy: diagnostics::kinetic_energy(p),
            coordination_number,
            mean_normal_force,
            surface_height: region.z1,
            pore: self.pores().map(|pores| diagnostics::PoreSample {
                block_excess_pore_pressure: pores.block_pressure(p, &region, self.info.blocks),
                total_water: pores.total_water(),
                outflow: pores.outflow(),
                max_excess_pore_pressure: pores.pressure().iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            }),
        }
    }
}
