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
//! ([`crowded_grain_limit`]) bounds the assembly's stiffest mode, and
//! `dt = "auto"` (the safety factor, default 0.5, times the binding limit) stays below it too.

use crate::case::{FrameSection, IntegratorName, StepSize, WallModelName};
use crate::contact::LawSummary;
use crate::error::{Error, Result};
use crate::particles::Particles;
use crate::pore::{PoreSolver, PoreStage};

/// One stability limit: what it is, what sets it, and the largest stable step.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StabilityLimit {
    /// What spring or update this is.
    pub name: String,
    pub source: LimitSource,
    /// Largest stable step, s.
    pub dt_max: f64,
}

/// What sets a stability limit: a damped spring on a mass, or the relaxation rate of an
/// explicit first-order update.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum LimitSource {
    /// Stiffness, N/m; the mass it acts on, kg; its dashpot, N s/m.
    Spring { stiffness: f64, mass: f64, damping: f64 },
    /// A bound on half the largest relaxation rate, 1/s (dt_max = 1 / rate).
    Rate { rate: f64 },
}

impl std::fmt::Display for LimitSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            LimitSource::Spring { stiffness, mass, damping } => write!(f, "k = {stiffness:e} N/m, m = {mass:e} kg, c = {damping:e} N s/m"),
            LimitSource::Rate { rate } => write!(f, "rate = {rate:e} 1/s"),
        }
    }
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
    /// dt_max = 1 / rate).
    pub fn rate(name: impl Into<String>, rate: f64) -> Self {
        Self { name: name.into(), source: LimitSource::Rate { rate }, dt_max: if rate > 0.0 { 1.0 / rate } else { f64::INFINITY } }
    }

    /// The limit of a damped spring under velocity Verlet or symplectic Euler.
    pub fn new(name: impl Into<String>, stiffness: f64, mass: f64, damping: f64) -> Self {
        Self { name: name.into(), source: LimitSource::Spring { stiffness, mass, damping }, dt_max: damped_limit(stiffness, mass, damping) }
    }

    /// The limit of a damped spring under `integrator`.
    pub fn for_integrator(name: impl Into<String>, stiffness: f64, mass: f64, damping: f64, integrator: IntegratorName) -> Self {
        let dt_max = match integrator {
            IntegratorName::VelocityVerlet | IntegratorName::SymplecticEuler => damped_limit(stiffness, mass, damping),
            IntegratorName::VelocityVerletPredicted => predicted_limit(stiffness, mass, damping),
        };
        Self { name: name.into(), source: LimitSource::Spring { stiffness, mass, damping }, dt_max }
    }
}

/// The binding (smallest) limit.
pub fn binding(limits: &[StabilityLimit]) -> Option<&StabilityLimit> {
    limits.iter().min_by(|a, b| a.dt_max.total_cmp(&b.dt_max))
}

/// The pore water's stability limits: its stiffness on the grain it binds hardest, and the
/// explicit flow update's rate (none for the implicit solver).
pub fn pore_limits(pores: &PoreStage, p: &Particles) -> Vec<StabilityLimit> {
    let mut limits = Vec::new();
    let k_w = pores.particle_stiffness(p);
    let stiffest = p.free().filter(|&i| k_w[i] > 0.0).min_by(|&a, &b| (p.mass[a] / k_w[a]).total_cmp(&(p.mass[b] / k_w[b])));
    if let Some(i) = stiffest {
        limits.push(StabilityLimit::new(format!("pore water stiffness on grain {i} (E_w sum |S|^2/A over its pores)"), k_w[i], p.mass[i], 0.0));
    }
    // the flow advances flow_interval steps at once: its limit on dt is that much smaller
    let settings = pores.settings();
    if settings.solver == PoreSolver::Explicit {
        let interval = settings.flow_interval as f64;
        limits.push(StabilityLimit::rate(
            format!("explicit pore-pressure update (largest pore relaxation rate x flow_interval {})", settings.flow_interval),
            pores.flow_rate_bound() * interval,
        ));
    }
    limits
}

/// The normal contacts of a lightest grain with six neighbours (the most a grain can touch among
/// grains no smaller), as a bound on the normal-contact modes of the whole assembly: each
/// contact's 2 x 2 blocks make K <= 2 diag(K), so the largest eigenvalue of M^-1 K is at most
/// 2 lambda_max(sum k n n^T) / m over the grains, and six contacts at least 60 degrees apart give
/// lambda_max = 3. The dashpots are the same multiple of K (one law), so the limit is the pair's
/// with k and c three times larger. (The tangential springs and rotation are left to their own
/// limit.)
/// Advisory: a given dt above it is not refused (the paper's Table 2 dt is above it for its
/// lightest grains, and the chatter it causes stays bounded), but warned of; `dt = "auto"` stays
/// below it.
pub fn crowded_grain_limit(p: &Particles, law: &LawSummary, integrator: IntegratorName) -> StabilityLimit {
    let m_min = p.free().map(|i| p.mass[i]).fold(f64::INFINITY, f64::min);
    StabilityLimit::for_integrator(
        format!("normal contacts ({}) of a lightest grain among six neighbours (advisory)", law.description),
        3.0 * law.normal_stiffness,
        0.5 * m_min,
        3.0 * law.normal_damping,
        integrator,
    )
}

/// The stability limits of the contacts and the laminar walls under `integrator` (see the
/// module doc).
pub fn stability_limits(p: &Particles, law: &LawSummary, frame: &FrameSection, integrator: IntegratorName) -> Vec<StabilityLimit> {
    let mut limits = Vec::new();
    let free = p.free();
    let m_min = free.clone().map(|i| p.mass[i]).fold(f64::INFINITY, f64::min);
    limits.push(StabilityLimit::for_integrator(
        format!("normal contact ({}) between the two lightest grains", law.description),
        law.normal_stiffness,
        0.5 * m_min,
        law.normal_damping,
        integrator,
    ));
    if law.rotates && law.tangential_stiffness > 0.0 {
        let m_t = free.clone().map(|i| 1.0 / (1.0 / p.mass[i] + p.radius[i] * p.radius[i] / p.inertia[i])).fold(f64::INFINITY, f64::min);
        limits.push(StabilityLimit::for_integrator(
            "tangential contact with rotation (contact-point mass of the lightest grains)",
            law.tangential_stiffness,
            0.5 * m_t,
            law.tangential_damping,
            integrator,
        ));
    }
    if law.rolling_friction > 0.0 && law.tangential_stiffness > 0.0 {
        // two lightest grains' relative rotation against the rolling spring k_t R_r^2 (R_r = r/2
        // for two equal grains): omega^2 = k_t r^2 / (2 I), a mass 2 I / r^2 on the spring k_t,
        // its dashpot of the same damping ratio
        let (i, _) = free.clone().map(|i| (i, p.inertia[i])).fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        let m_r = 2.0 * p.inertia[i] / (p.radius[i] * p.radius[i]);
        limits.push(StabilityLimit::for_integrator(
            "rolling spring (k_t R_r^2) of the two lightest grains",
            law.tangential_stiffness,
            m_r,
            law.rolling_damping_ratio * 2.0 * (law.tangential_stiffness * m_r).sqrt(),
            integrator,
        ));
    }
    if frame.walls == WallModelName::Laminar && !p.walls().is_empty() {
        let m_w = p.walls().map(|i| p.mass[i]).fold(f64::INFINITY, f64::min);
        limits.push(StabilityLimit::for_integrator(
            "laminar wall shear chain (highest mode, 4 k_w / m)",
            4.0 * frame.wall_shear_stiffness,
            m_w,
            4.0 * frame.wall_shear_damping,
            integrator,
        ));
    }
    limits
}

/// What the time step of a scene depends on besides its particles and stages.
#[derive(Debug, Clone, Copy)]
pub struct StepSettings<'a> {
    /// Automatic, or fixed (with whether it may run above the binding limit, and why it is
    /// kept above the advisory one: then that is no warning).
    pub step: &'a StepSize,
    pub integrator: IntegratorName,
    pub frame: &'a FrameSection,
}

/// The time step a scene runs at, every limit it was chosen against, and what is warned of.
#[derive(Debug, Clone)]
pub struct ChosenStep {
    /// s.
    pub dt: f64,
    /// Every limit: the contacts', the walls', the pore water's, then the advisory one.
    pub limits: Vec<StabilityLimit>,
    /// The smallest of the limits that are not advisory.
    pub binding: StabilityLimit,
    /// One line each, saying what to do.
    pub warnings: Vec<String>,
}

impl ChosenStep {
    /// The time step of particles `p` under contact law `law` and pore stage `pores`: automatic
    /// (the safety fraction of the binding limit, and below the advisory one), or the fixed one,
    /// refused above the binding limit unless `allow_unstable`.
    pub fn choose(p: &Particles, law: &LawSummary, pores: Option<&PoreStage>, s: &StepSettings<'_>) -> Result<Self> {
        Self::choose_with(p, law, pores.map(|pores| pore_limits(pores, p)).unwrap_or_default(), s)
    }

    /// [`Self::choose`] with the pore water's limits `water` (none without water).
    pub fn choose_with(p: &Particles, law: &LawSummary, water: Vec<StabilityLimit>, s: &StepSettings<'_>) -> Result<Self> {
        let mut limits = stability_limits(p, law, s.frame, s.integrator);
        // the limits that depend on the integrator (contacts, walls); the pore water's come after
        let integrator_limits = limits.len();
        limits.extend(water);
        let Some(bind) = binding(&limits).cloned() else {
            return Err(Error::InvalidArgument("the scene has no stability limit (no free grain)".into()));
        };
        let crowd = crowded_grain_limit(p, law, s.integrator);
        let mut warnings = Vec::new();
        let (dt, reason) = match *s.step {
            StepSize::Auto { safety } => ((safety * bind.dt_max).min(crowd.dt_max), None),
            StepSize::Fixed { dt, allow_unstable, ref reason } => {
                if dt > bind.dt_max {
                    let msg = format!(
                        "dt = {dt:e} s exceeds the stability limit {:e} s of the {} ({}); use dt <= {:e} s or dt = \"auto\"",
                        bind.dt_max, bind.name, bind.source, bind.dt_max
                    );
                    if !allow_unstable {
                        return Err(Error::Unstable(format!("{msg} (or set simulation.allow_unstable = true)")));
                    }
                    warnings.push(format!("allow_unstable: {msg}"));
                }
                (dt, reason.as_deref())
            }
        };
        if dt > crowd.dt_max && reason.is_none() {
            warnings.push(format!(
                "dt = {dt:.3e} s is above the advisory limit {:.3e} s of a crowded light grain, which may chatter and not come to rest (docs/cases.md): use dt <= {:.3e} s, dt = \"auto\", or say why in simulation.dt_reason",
                crowd.dt_max, crowd.dt_max
            ));
        }
        limits.push(crowd);
        // Stable up to its limit, the predicted integrator is accurate only well below it (its
        // predicted velocity feeds the dashpots back; docs/accuracy.md).
        let own = binding(&limits[..integrator_limits]).unwrap_or(&bind);
        if s.integrator == IntegratorName::VelocityVerletPredicted && dt > 0.6 * own.dt_max && dt <= own.dt_max {
            warnings.push(format!(
                "dt = {dt:.3e} s is {:.2} of the predicted integrator's limit {:.3e} s, where its error rises steeply (docs/accuracy.md): use dt <= {:.3e} s",
                dt / own.dt_max,
                own.dt_max,
                0.5 * own.dt_max
            ));
        }
        Ok(Self { dt, limits, binding: bind, warnings })
    }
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
