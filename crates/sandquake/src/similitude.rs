//! The dimensionless groups that say how a model ground compares with the field ground it
//! stands for (docs/real-sand.md, "The model's groups"): one set of formulas for the model
//! (in its 2D units: stress N/m, density kg/m^2) and for a prototype (3D: Pa, kg/m^3), each in
//! its own consistent units.

use crate::case::PrototypeSection;

/// What the groups of a layer are made from, in one consistent set of units.
#[derive(Debug, Clone, Copy)]
pub struct Layer {
    /// Depth H, m.
    pub depth: f64,
    /// Fundamental shear frequency f0, Hz (the model's measured, a prototype's V_s / 4H).
    pub fundamental_frequency: f64,
    /// Shear modulus G and the skeleton's drained constrained modulus M (stress units).
    pub shear_modulus: f64,
    pub constrained_modulus: f64,
    /// Density of the layer as it moves (mass per volume, or per area in 2D).
    pub density: f64,
    /// Its buoyant density (what gravity loads the skeleton with).
    pub buoyant_density: f64,
    /// The grains' own density (same units).
    pub grain_density: f64,
    /// Mean grain diameter, m.
    pub grain_diameter: f64,
    /// The pore fluid's storage per unit volume per unit pressure (1 / stress units): n / K_f;
    /// none without pore pressure.
    pub storage: Option<f64>,
    /// Flux per unit area over the pressure gradient (K / gamma_w; the seepage's D in 2D),
    /// none when it cannot drain.
    pub darcy_coefficient: Option<f64>,
    /// The motion's frequency (Hz) and peak acceleration (m/s^2); no frequency: no shaking.
    pub frequency: Option<f64>,
    pub peak_acceleration: f64,
    /// Gravity, m/s^2.
    pub gravity: f64,
    /// The contacts' stiffness over the real grains' (1 for a prototype).
    pub softening: f64,
}

/// The groups (see docs/real-sand.md for each one's meaning).
#[derive(Debug, Clone, Copy)]
pub struct Groups {
    /// f0 / f.
    pub frequency_ratio: Option<f64>,
    /// a_max / g.
    pub acceleration_ratio: f64,
    /// Skempton's one-dimensional B = 1 / (1 + S M).
    pub skempton_b: Option<f64>,
    /// c_v = D / (S + 1/M), m^2/s, and the drainage time H^2 / c_v, s.
    pub consolidation_coefficient: Option<f64>,
    pub drainage_time: Option<f64>,
    /// The drainage time over the shaking period, t_drain f.
    pub drainage_ratio: Option<f64>,
    /// The quasi-static inertial number gamma_dot d sqrt(rho_s / sigma'): the base's shear
    /// strain a_max rho H / G at 2 pi f, sigma'_v at mid-depth.
    pub inertial_number: Option<f64>,
    /// k_n / k_real.
    pub softening: f64,
}

impl Layer {
    /// The groups of this layer.
    pub fn groups(&self) -> Groups {
        let b = self.storage.map(|s| 1.0 / (1.0 + s * self.constrained_modulus));
        let cv = self.darcy_coefficient.map(|d| d / (self.storage.unwrap_or(0.0) + 1.0 / self.constrained_modulus));
        let drainage = cv.map(|c| self.depth * self.depth / c);
        let inertial = self.frequency.map(|f| {
            let strain = self.peak_acceleration * self.density * self.depth / self.shear_modulus;
            let stress = 0.5 * self.buoyant_density * self.gravity * self.depth;
            2.0 * std::f64::consts::PI * f * strain * self.grain_diameter * (self.grain_density / stress).sqrt()
        });
        Groups {
            frequency_ratio: self.frequency.map(|f| self.fundamental_frequency / f),
            acceleration_ratio: self.peak_acceleration / self.gravity,
            skempton_b: b,
            consolidation_coefficient: cv,
            drainage_time: drainage,
            drainage_ratio: drainage.zip(self.frequency).map(|(t, f)| t * f),
            inertial_number: inertial,
            softening: self.softening,
        }
    }

    /// A prototype's layer, in 3D units: rho_sat = (1 - n) rho_s + n rho_f, G = rho_sat V_s^2,
    /// f0 = V_s / 4H (a uniform layer), S = n / K_f, D = K / (rho_f g).
    pub fn of_prototype(p: &PrototypeSection) -> Layer {
        let n = p.porosity;
        let density = (1.0 - n) * p.grain_density + n * p.fluid_density;
        Layer {
            depth: p.depth,
            fundamental_frequency: p.shear_wave_velocity / (4.0 * p.depth),
            shear_modulus: density * p.shear_wave_velocity * p.shear_wave_velocity,
            constrained_modulus: p.constrained_modulus,
            density,
            buoyant_density: (1.0 - n) * (p.grain_density - p.fluid_density),
            grain_density: p.grain_density,
            grain_diameter: p.grain_diameter,
            storage: Some(n / p.fluid_bulk_modulus),
            darcy_coefficient: Some(p.hydraulic_conductivity / (p.fluid_density * p.gravity)),
            frequency: Some(p.frequency),
            peak_acceleration: p.peak_acceleration,
            gravity: p.gravity,
            softening: 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A prototype of round numbers, by hand: 4 m of sand, V_s 150 m/s, M 1e8 Pa, n 0.4,
    /// K 1e-4 m/s, a 1 Hz motion of 0.15 g.
    #[test]
    fn a_prototypes_groups_are_their_formulas_by_hand() {
        let p = PrototypeSection {
            name: None,
            depth: 4.0,
            shear_wave_velocity: 150.0,
            constrained_modulus: 1.0e8,
            porosity: 0.4,
            grain_diameter: 2.0e-4,
            grain_density: 2650.0,
            hydraulic_conductivity: 1.0e-4,
            fluid_bulk_modulus: 2.2e9,
            fluid_density: 1000.0,
            frequency: 1.0,
            peak_acceleration: 0.15 * 9.81,
            gravity: 9.81,
        };
        let g = Layer::of_prototype(&p).groups();
        // f0 = 150 / 16 = 9.375 Hz
        assert!((g.frequency_ratio.unwrap() - 9.375).abs() < 1e-12);
        assert!((g.acceleration_ratio - 0.15).abs() < 1e-12);
        // B = 1 / (1 + 0.4 x 1e8 / 2.2e9) = 1 / 1.0181818...
        assert!((g.skempton_b.unwrap() - 1.0 / (1.0 + 0.4e8 / 2.2e9)).abs() < 1e-14);
        // c_v = (1e-4 / 9810) / (1e-8 + 0.4 / 2.2e9) = 1.019368e-8 / 1.0181818e-8 = 1.001165 m^2/s
        let cv = 1.0e-4 / 9810.0 / (1.0e-8 + 0.4 / 2.2e9);
        assert!((g.consolidation_coefficient.unwrap() / cv - 1.0).abs() < 1e-14);
        assert!((g.drainage_ratio.unwrap() - 16.0 / cv).abs() < 1e-9);
        // rho_sat = 0.6 x 2650 + 400 = 1990, G = 1990 x 22500, rho' = 0.6 x 1650 = 990
        let strain = 0.15 * 9.81 * 1990.0 * 4.0 / (1990.0 * 22500.0);
        let inertial = 2.0 * std::f64::consts::PI * strain * 2.0e-4 * (2650.0f64 / (0.5 * 990.0 * 9.81 * 4.0)).sqrt();
        assert!((g.inertial_number.unwrap() / inertial - 1.0).abs() < 1e-12);
        assert_eq!(g.softening, 1.0);
    }
}
