//! The linear solvers of the implicit pore flow and the steady seepage: preconditioned
//! conjugate gradients ([`pcg_from`], and [`pcg`] with Jacobi from zero) and what the implicit
//! flow keeps between its solves: the warm start and the lagged Cholesky preconditioner.

use super::direct::Envelope;

/// The implicit flow's state between solves. The links, CG vectors and diagonals are scratch,
/// written afresh by every solve. Kept, and checkpointed, so a resumed run repeats the same
/// iterates: the last solve's pressure change and solved pressures (the warm start), the
/// matrix the preconditioner was factored from (the factor itself is rebuilt from it after a
/// load, deterministically) and the counters that decide when to refactor.
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct ImplicitScratch {
    /// Per link (all kinds, in order): ends (b = OUTSIDE for the outside) and conductance
    /// C = K A_ab / E_w, m^3/(N s) (water per second per unit pressure difference).
    #[serde(skip)]
    pub(super) a: Vec<u32>,
    #[serde(skip)]
    pub(super) b: Vec<u32>,
    #[serde(skip)]
    pub(super) c: Vec<f64>,
    /// CG vectors, and the right side.
    #[serde(skip)]
    pub(super) x: Vec<f64>,
    #[serde(skip)]
    pub(super) r: Vec<f64>,
    #[serde(skip)]
    pub(super) z: Vec<f64>,
    #[serde(skip)]
    pub(super) p: Vec<f64>,
    #[serde(skip)]
    pub(super) q: Vec<f64>,
    #[serde(skip)]
    pub(super) rhs: Vec<f64>,
    #[serde(skip)]
    pub(super) diag: Vec<f64>,
    #[serde(skip)]
    pub(super) inv_s: Vec<f64>,
    /// The last solve's pressure change dU and solved pressure U + dU, N/m (empty when there is
    /// none on this network: at the start, after a rebuild or a set pressure).
    #[serde(default)]
    pub(super) last_change: Vec<f64>,
    #[serde(default)]
    pub(super) last_solved: Vec<f64>,
    /// The lagged preconditioner: the matrix it factors (diagonal, and the off-diagonal links
    /// as (pore, pore, value)), and its factor (rebuilt from the matrix when absent).
    #[serde(default)]
    pub(super) factored_diag: Vec<f64>,
    #[serde(default)]
    pub(super) factored_off: Vec<(u32, u32, f64)>,
    #[serde(skip)]
    pub(super) factor: Option<Envelope>,
    /// Iterations of the first solve after the last factorisation, and the iterations beyond
    /// that count summed over the solves since: the solver refactors when their cost reaches a
    /// factorisation's (each extra iteration's multiply-adds against the factor's).
    #[serde(default)]
    pub(super) baseline_iterations: Option<usize>,
    #[serde(default)]
    pub(super) excess_iterations: u64,
    /// The factor's costs in multiply-adds, fixed when it was made: a factorisation, and one
    /// more CG iteration with it (kept, so a resumed run, whose factor is rebuilt only when
    /// used, decides to refactor at the same solve as the run made at once).
    #[serde(default)]
    pub(super) factorisation_cost: f64,
    #[serde(default)]
    pub(super) iteration_cost: f64,
    /// The factor was refused on this network, its envelope too large or its matrix not
    /// positive definite (Jacobi until the next rebuild).
    #[serde(default)]
    pub(super) factor_refused: bool,
    pub(super) solves: u64,
    pub(super) iterations: u64,
    pub(super) unconverged: u64,
    #[serde(default)]
    pub(super) factorizations: u64,
}

impl ImplicitScratch {
    /// Forgets the warm start (the pressures were set from outside).
    pub(super) fn forget_guess(&mut self) {
        self.last_change.clear();
        self.last_solved.clear();
    }

    /// Forgets the warm start and the factor (the pores were renumbered or reset).
    pub(super) fn forget(&mut self) {
        self.forget_guess();
        self.factored_diag.clear();
        self.factored_off.clear();
        self.factor = None;
        self.baseline_iterations = None;
        self.excess_iterations = 0;
        self.factor_refused = false;
    }
}

/// Jacobi-preconditioned conjugate gradients for a symmetric positive-definite M (`apply`: y =
/// M v; `diag`: its diagonal, positive), from x = 0: `v` is [x, r, z, p, q], r holding the right
/// side on entry (x zero), x the solution and r its residual on exit. Stops when |r| <= `tolerance`
/// |b| or after `max_iterations`; returns the iterations and whether it met the tolerance, or
/// None when the right side is zero (x = 0 solves it; nothing was iterated).
pub fn pcg(apply: impl Fn(&[f64], &mut [f64]), diag: &[f64], v: [&mut Vec<f64>; 5], tolerance: f64, max_iterations: usize) -> Option<(usize, bool)> {
    let norm_b = norm(v[1]);
    pcg_from(apply, jacobi(diag), v, norm_b, tolerance, max_iterations)
}

/// The Jacobi preconditioner of a matrix of diagonal `diag`: z = r / diag.
pub(super) fn jacobi(diag: &[f64]) -> impl Fn(&[f64], &mut [f64]) + '_ {
    move |r, z| {
        for k in 0..r.len() {
            z[k] = r[k] / diag[k];
        }
    }
}

/// The Euclidean norm, summed in order.
pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Preconditioned conjugate gradients for a symmetric positive-definite M (`apply`: y = M v;
/// `precondition`: z = P^-1 r for a symmetric positive-definite P) from the x given: `v` is [x,
/// r, z, p, q], r holding the residual b - M x on entry, x the solution and r its residual on
/// exit. Stops when |r| <= `tolerance` `norm_b` (|b|, the right side's norm) or after
/// `max_iterations`; returns the iterations and whether it met the tolerance (zero iterations
/// when the x given does), or None when the right side is zero.
pub fn pcg_from(
    apply: impl Fn(&[f64], &mut [f64]),
    mut precondition: impl FnMut(&[f64], &mut [f64]),
    v: [&mut Vec<f64>; 5],
    norm_b: f64,
    tolerance: f64,
    max_iterations: usize,
) -> Option<(usize, bool)> {
    let [x, r, z, p, q] = v;
    let n = r.len();
    let mut iterations = 0;
    if !(norm_b > 0.0) {
        return None;
    }
    if norm(r) <= tolerance * norm_b {
        return Some((0, true));
    }
    precondition(r, z);
    p.copy_from_slice(z);
    let mut rz: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
    while iterations < max_iterations {
        iterations += 1;
        apply(p, q);
        let alpha = rz / p.iter().zip(q.iter()).map(|(a, b)| a * b).sum::<f64>();
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * q[k];
        }
        if norm(r) <= tolerance * norm_b {
            return Some((iterations, true));
        }
        precondition(r, z);
        let rz_new: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for k in 0..n {
            p[k] = z[k] + beta * p[k];
        }
    }
    Some((iterations, false))
}
