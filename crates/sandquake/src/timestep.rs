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
//! Symplectic Euler has the same condition. The predicted velocity-Verlet integrator (damping
//! at v_half + dt/2 a_n) has a smaller limit under damping, with no closed form here: it is the
//! largest step at which the scheme's 3 x 3 amplification matrix on (x, v, a) has spectral
//! radius at most 1, found by bisection ([`predicted_limit`]); without damping both are
//! 2 sqrt(m/k).
//!
//! These are single-contact estimates. A grain with several stiff contacts is stiffer: the
//! advisory limit of a lightest grain among six neighbours
//! ([`crate::scene::crowded_grain_limit`]) bounds the assembly's stiffest mode, and
//! `dt = "auto"` (the safety factor, default 0.5, times the binding limit) stays below it too.

use crate::case::IntegratorName;

/// One stability limit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// Largest stable step of the predicted velocity-Verlet scheme for mass `m`, stiffness `k`,
/// dashpot `c`: v_half = v + dt/2 a, x' = x + dt v_half, a' = -(k x' + c (v_half + dt/2 a)) / m,
/// v' = v_half + dt/2 a'. Bisection on dt between 0 and the undamped limit 2 sqrt(m/k), testing
/// whether the amplification matrix stays bounded under 2^48 applications (repeated squaring).
pub fn predicted_limit(k: f64, m: f64, c: f64) -> f64 {
    if !(k > 0.0) {
        // no spring to bisect against (a pure dashpot): the mid-step scheme's bound
        return damped_limit(k, m, c);
    }
    let (w2, g) = (k / m, c / m);
    let stable = |h: f64| {
        // rows: x', v', a' in terms of (x, v, a)
        let ax = [-w2, -(w2 * h + g), -(w2 * h * h / 2.0 + g * h)];
        let mut mat = [[1.0, h, h * h / 2.0], [h / 2.0 * ax[0], 1.0 + h / 2.0 * ax[1], h / 2.0 + h / 2.0 * ax[2]], ax];
        for _ in 0..48 {
            let mut sq = [[0.0; 3]; 3];
            for r in 0..3 {
                for col in 0..3 {
                    sq[r][col] = (0..3).map(|q| mat[r][q] * mat[q][col]).sum();
                }
            }
            mat = sq;
            let norm = mat.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            if !(norm < 1e100) {
                return false;
            }
        }
        // bounded powers grow at most polynomially (a Jordan block on the unit circle); scale by
        // the undamped problem's own size
        mat.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs())) < 1e12 * (1.0 + w2)
    };
    let (mut lo, mut hi) = (0.0, 2.0 / w2.sqrt());
    if stable(hi) {
        return hi;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

impl StabilityLimit {
    /// A limit from a relaxation rate of a first-order explicit update (forward Euler on
    /// dU/dt = -L U is stable for dt < 2 / lambda_max; `rate` bounds lambda_max / 2, so
    /// dt_max = 1 / rate). Stored with `stiffness` = rate (1/s) and `mass` = 0.
    pub fn rate(name: impl Into<String>, rate: f64) -> Self {
        Self { name: name.into(), stiffness: rate, mass: 0.0, damping: 0.0, dt_max: if rate > 0.0 { 1.0 / rate } else { f64::INFINITY } }
    }

    /// The limit of a damped spring under velocity Verlet or symplectic Euler.
    pub fn new(name: impl Into<String>, stiffness: f64, mass: f64, damping: f64) -> Self {
        Self { name: name.into(), stiffness, mass, damping, dt_max: damped_limit(stiffness, mass, damping) }
    }

    /// The limit of a damped spring under `integrator`.
    pub fn for_integrator(name: impl Into<String>, stiffness: f64, mass: f64, damping: f64, integrator: IntegratorName) -> Self {
        let dt_max = match integrator {
            IntegratorName::VelocityVerlet | IntegratorName::SymplecticEuler => damped_limit(stiffness, mass, damping),
            IntegratorName::VelocityVerletPredicted => predicted_limit(stiffness, mass, damping),
        };
        Self { name: name.into(), stiffness, mass, damping, dt_max }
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

    /// The predicted scheme, integrated as the simulation does it (half kick, drift, force at
    /// the predicted velocity, half kick from v_half).
    fn bounded_predicted(k: f64, m: f64, c: f64, dt: f64) -> bool {
        let (mut x, mut v, mut a) = (1.0f64, 0.0f64, -k / m);
        for _ in 0..20000 {
            let half = v + 0.5 * dt * a;
            x += dt * half;
            a = (-k * x - c * (half + 0.5 * dt * a)) / m;
            v = half + 0.5 * dt * a;
            if !(x.abs() < 1e6) {
                return false;
            }
        }
        true
    }

    #[test]
    fn predicted_limit_separates_stable_from_unstable_steps() {
        for &(k, m, c) in &[(1.4e5, 1.0e-5, 2.6), (5.6e5, 2.9e-6, 2.6), (5.6e9, 2.9e-6, 220.0), (1.0, 1.0, 0.3)] {
            let lim = predicted_limit(k, m, c);
            assert!(bounded_predicted(k, m, c, 0.98 * lim), "{k} {m} {c}: should be stable at 0.98 limit {lim:e}");
            assert!(!bounded_predicted(k, m, c, 1.02 * lim), "{k} {m} {c}: should blow up at 1.02 limit {lim:e}");
            // damping costs the predicted scheme more than the mid-step one
            assert!(lim < damped_limit(k, m, c), "{k} {m} {c}");
        }
        // undamped: the two schemes are the same, 2 sqrt(m/k)
        assert!((predicted_limit(4.0, 1.0, 0.0) - 1.0).abs() < 1e-12);
    }
}
