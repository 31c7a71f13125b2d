//! The cell's loading: each of its three components (the normal strains along x and y, the
//! shear) driven by a strain program or servo-controlled to a stress, the mask of an element
//! test.
//!
//! Signs follow soil mechanics: normal stresses and strains are compression positive; the shear
//! strain gamma is positive when the cell's top moves in +x (L_xy > 0), and the shear stress tau
//! is positive where a positive gamma built it ([`super::stress::CellStress::components`]).

use super::stress::CellStress;
use nalgebra::Matrix2;

/// How one component of the cell is driven.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Drive {
    /// No strain (the component held).
    Held,
    /// A constant strain rate, 1/s (compression positive for a normal component).
    Rate(f64),
    /// A sine of strain about the strain at t = 0: amplitude (dimensionless) and period, s.
    Sine { amplitude: f64, period: f64 },
    /// A normal component strained at the rate that servos the mean stress (sxx + syy) / 2 to
    /// `target` (N/m): the stress error over the cell's affine bulk stiffness and the servo's
    /// time constant `time` (s), capped at `max_rate` (1/s). The affine stiffness overestimates
    /// the assembly's (the grains relax non-affinely), so the error closes more slowly than
    /// `time`, never faster: the servo cannot overshoot by its own gain. Both normal components
    /// driven so strain equally: an isotropic compression.
    MeanStress { target: f64, time: f64, max_rate: f64 },
    /// A normal component strained at the rate that holds its own total stress (the grains'
    /// and any sealed water's) at `target` (N/m) while the others load: a
    /// proportional-integral servo. The proportional part is the
    /// stress error over the component's affine stiffness and the time constant `time` (s), as
    /// [`Drive::MeanStress`]; the integral part adds that rate's time integral over
    /// `integral_time` (s), so a steady loading of the other axes (which needs a steady strain
    /// rate of this one) leaves no steady error, where the proportional part alone lags by
    /// K_aff `time` (rate). The sum is capped at `max_rate` (1/s), and the integral is not
    /// accumulated while the cap binds (no wind-up).
    Stress { target: f64, time: f64, integral_time: f64, max_rate: f64 },
    /// Stress-amplitude cycles (a shear component): its direction reversed whenever the stress
    /// reaches +`amplitude` or -`amplitude` (N/m), each half cycle strained at the rate that
    /// spans the last half cycle's strain in `half_period` (s), capped at `rate` (1/s): a
    /// loading of constant frequency while the sample is stiff (so a half cycle of small strain
    /// is not over in a few steps, faster than the grains can relax), at the capped strain rate
    /// once it softens. The first quarter cycle's rate is from the affine shear stiffness; a
    /// half cycle that lasts longer than `half_period` has its rate doubled (up to the cap) each
    /// further `half_period`.
    Cycles { amplitude: f64, rate: f64, half_period: f64 },
}

/// The drives of the three components (sxx, syy, shear) and the cycles' state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellControl {
    pub drives: [Drive; 3],
    /// The direction of a cycled component's strain, +1 or -1 (starts +1).
    pub direction: [f64; 3],
    /// Times a cycled component's direction was reversed (two reversals per cycle; the first
    /// comes at a quarter cycle).
    pub reversals: [u64; 3],
    /// A cycled component's strain at its last reversal (at the start before the first).
    pub strain_at_reversal: [f64; 3],
    /// A cycled component's strain rate this half cycle, 1/s (0 before the first step).
    pub cycle_rate: [f64; 3],
    /// The fewest steps a half cycle took (u64::MAX before the first ends).
    pub fewest_steps: [u64; 3],
    /// Steps since the last reversal.
    pub steps_since: [u64; 3],
    /// Time of the last reversal or of the last doubling of a cycled component's rate, s.
    pub paced_at: [f64; 3],
    /// A stress servo's integral part, a strain rate (1/s).
    pub integral: [f64; 3],
}

impl CellControl {
    pub fn new(drives: [Drive; 3]) -> Self {
        Self {
            drives,
            direction: [1.0; 3],
            reversals: [0; 3],
            strain_at_reversal: [0.0; 3],
            cycle_rate: [0.0; 3],
            fewest_steps: [u64::MAX; 3],
            steps_since: [0; 3],
            paced_at: [0.0; 3],
            integral: [0.0; 3],
        }
    }

    /// The strain rates (compression positive, shear gamma dot), 1/s, for the next step from
    /// the last stress `stress` and the strains so far `strain` at time `time` (s), for a step
    /// of `dt` (s).
    pub fn rates(&mut self, stress: &CellStress, strain: [f64; 3], time: f64, dt: f64) -> [f64; 3] {
        // a boundary holds the total stress: the grains' and the water's
        let measured = stress.total_components();
        let mut rates = [0.0; 3];
        for a in 0..3 {
            rates[a] = match self.drives[a] {
                Drive::Held => 0.0,
                Drive::Rate(r) => r,
                Drive::Sine { amplitude, period } => {
                    let w = 2.0 * std::f64::consts::PI / period;
                    amplitude * w * (w * time).cos()
                }
                // a compression too low compresses (rate > 0); a shear stress too low shears on
                Drive::MeanStress { target, time, max_rate } => servo(target - stress.mean(), stress.bulk_stiffness, time, max_rate),
                Drive::Stress { target, time, integral_time, max_rate } => {
                    let proportional = servo(target - measured[a], stress.stiffness[a], time, max_rate);
                    let rate = proportional + self.integral[a];
                    if rate.abs() < max_rate {
                        // the integral of the proportional rate over integral_time
                        self.integral[a] += proportional * dt / integral_time;
                    }
                    rate.clamp(-max_rate, max_rate)
                }
                Drive::Cycles { amplitude, rate, half_period } => {
                    let s = measured[a];
                    if self.cycle_rate[a] == 0.0 {
                        // the first quarter: the affine stiffness's strain to the amplitude
                        self.strain_at_reversal[a] = strain[a];
                        let estimate = if stress.stiffness[a] > 0.0 { 2.0 * (amplitude / stress.stiffness[a]) / half_period } else { rate };
                        self.cycle_rate[a] = estimate.min(rate);
                        self.paced_at[a] = time;
                    }
                    if time - self.paced_at[a] > half_period {
                        // a half cycle longer than its period (a sample softer than the last
                        // half cycle, or than the affine estimate): twice the rate, up to the cap
                        self.cycle_rate[a] = (2.0 * self.cycle_rate[a]).min(rate);
                        self.paced_at[a] = time;
                    }
                    if (self.direction[a] > 0.0 && s >= amplitude) || (self.direction[a] < 0.0 && s <= -amplitude) {
                        // the half cycle to come spans about what the last did (twice the first quarter)
                        let done = (strain[a] - self.strain_at_reversal[a]).abs();
                        let span = if self.reversals[a] == 0 { 2.0 * done } else { done };
                        if span > 0.0 {
                            self.cycle_rate[a] = (span / half_period).min(rate);
                        }
                        if self.reversals[a] > 0 {
                            self.fewest_steps[a] = self.fewest_steps[a].min(self.steps_since[a]);
                        }
                        self.strain_at_reversal[a] = strain[a];
                        self.steps_since[a] = 0;
                        self.paced_at[a] = time;
                        self.direction[a] = -self.direction[a];
                        self.reversals[a] += 1;
                    }
                    self.steps_since[a] += 1;
                    self.direction[a] * self.cycle_rate[a]
                }
            };
        }
        rates
    }
}

/// The strain rate that closes the stress `error` (N/m) at the affine `stiffness` (N/m) in the
/// time `time` (s), capped at `max_rate` (1/s; the cap without contacts).
fn servo(error: f64, stiffness: f64, time: f64, max_rate: f64) -> f64 {
    let rate = if stiffness > 0.0 { error / (stiffness * time) } else { error.signum() * max_rate };
    rate.clamp(-max_rate, max_rate)
}

/// The velocity gradient L (1/s) of strain rates `rates` (compression positive, shear gamma
/// dot): L = [[-r_xx, r_xy], [0, -r_yy]], which keeps an upper-triangular cell upper
/// triangular.
pub fn velocity_gradient(rates: [f64; 3]) -> Matrix2<f64> {
    Matrix2::new(-rates[0], rates[2], 0.0, -rates[1])
}
