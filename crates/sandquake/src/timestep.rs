//! Stable time step from every stiffness in the scene.
//!
//! For a mass m on a spring k with a dashpot c, integrated by velocity Verlet with the damping
//! force taken at the mid-step velocity, the step is stable when
//! (k/m) dt^2 + 2 (c/m) dt < 4, i.e. dt < 2 / (sqrt(k/m + gamma^2) + gamma) with
//! gamma = c / (2 m). Without damping this is Cundall's 2 sqrt(m/k); heavy damping lowers it
//! towards 2 m / c. Each spring of the scene gives one such limit, with the smallest mass that
//! spring can act on:
//! - normal contact: the stiffest normal branch between the two smallest grains (reduced mass
//!   m_min / 2);
//! - tangential contact with rotation: the tangential spring acts on the contact point, whose
//!   effective mass is 1 / (1/m + r^2/I) per grain (m/3.5 for a sphere), halved for a pair;
//! - laminar wall: a wall particle between two shear springs, highest chain mode 4 k_w / m.
//!
//! These are single-contact estimates; a grain with several stiff contacts is stiffer, which is
//! what the safety factor of `dt = "auto"` (default 0.5) covers.

/// One stability limit.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityLimit {
    /// What spring this is.
    pub name: String,
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Mass it acts on, kg.
    pub mass: f64,
    /// Dashpot, N s/m.
    pub damping: f64,
    /// Largest stable step, s.
    pub dt_max: f64,
}

/// Largest stable velocity-Verlet step for mass `m`, stiffness `k`, dashpot `c`.
pub fn damped_limit(k: f64, m: f64, c: f64) -> f64 {
    let gamma = c / (2.0 * m);
    2.0 / ((k / m + gamma * gamma).sqrt() + gamma)
}

impl StabilityLimit {
    /// A limit from a relaxation rate of a first-order explicit update (forward Euler on
    /// dU/dt = -L U is stable for dt < 2 / lambda_max; `rate` bounds lambda_max / 2, so
    /// dt_max = 1 / rate). Stored with `stiffness` = rate (1/s) and `mass` = 0.
    pub fn rate(name: impl Into<String>, rate: f64) -> Self {
        Self { name: name.into(), stiffness: rate, mass: 0.0, damping: 0.0, dt_max: if rate > 0.0 { 1.0 / rate } else { f64::INFINITY } }
    }

    pub fn new(name: impl Into<String>, stiffness: f64, mass: f64, damping: f64) -> Self {
        Self { name: name.into(), stiffness, mass, damping, dt_max: damped_limit(stiffness, mass, damping) }
    }
}

/// The binding (smallest) limit.
pub fn binding(limits: &[StabilityLimit]) -> Option<&StabilityLimit> {
    limits.iter().min_by(|a, b| a.dt_max.total_cmp(&b.dt_max))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates m x'' = -k x - c v with the same kick-drift-kick scheme as the simulation
    /// and reports whether it stays bounded.
    fn bounded(k: f64, m: f64, c: f64, dt: f64) -> bool {
        let (mut x, mut v, mut f) = (1.0f64, 0.0f64, -k);
        for _ in 0..20000 {
            v += 0.5 * dt * f / m;
            x += dt * v;
            f = -k * x - c * v;
            v += 0.5 * dt * f / m;
            if !(x.abs() < 1e6) {
                return false;
            }
        }
        true
    }

    #[test]
    fn damped_limit_separates_stable_from_unstable_steps() {
        for &(k, m, c) in &[(1.4e5, 1.0e-5, 0.0), (1.4e5, 1.0e-5, 2.6), (5.6e5, 2.9e-6, 2.6), (1.0, 1.0, 100.0)] {
            let lim = damped_limit(k, m, c);
            assert!(bounded(k, m, c, 0.98 * lim), "{k} {m} {c}: should be stable at 0.98 limit");
            assert!(!bounded(k, m, c, 1.02 * lim), "{k} {m} {c}: should blow up at 1.02 limit");
        }
        assert!((damped_limit(4.0, 1.0, 0.0) - 1.0).abs() < 1e-15);
    }
}
