//! The linear solver of the implicit pore flow and the steady seepage: Jacobi-preconditioned
//! conjugate gradients ([`pcg`]) and the scratch the implicit flow keeps for it.

/// All but the statistics is scratch, written afresh by every solve (CG starts from zero), so a
/// checkpoint keeps only the statistics.
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct ImplicitScratch {
    /// Per link (all kinds, in order): ends (b = OUTSIDE for the outside) and conductance
    /// C = K A_ab / E_w, m^2 s / (N/m) ... per unit pressure.
    #[serde(skip)]
    pub(super) a: Vec<u32>,
    #[serde(skip)]
    pub(super) b: Vec<u32>,
    #[serde(skip)]
    pub(super) c: Vec<f64>,
    /// CG vectors.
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
    pub(super) diag: Vec<f64>,
    #[serde(skip)]
    pub(super) inv_s: Vec<f64>,
    pub(super) solves: u64,
    pub(super) iterations: u64,
    pub(super) unconverged: u64,
}

/// Jacobi-preconditioned conjugate gradients for a symmetric positive-definite M (`apply`: y =
/// M v; `diag`: its diagonal, positive), from x = 0: `v` is [x, r, z, p, q], r holding the right
/// side on entry (x zero), x the solution and r its residual on exit. Stops when |r| <= `tolerance`
/// |b| or after `max_iterations`; returns the iterations and whether it met the tolerance, or
/// None when the right side is zero (x = 0 solves it; nothing was iterated).
pub fn pcg(apply: impl Fn(&[f64], &mut [f64]), diag: &[f64], v: [&mut Vec<f64>; 5], tolerance: f64, max_iterations: usize) -> Option<(usize, bool)> {
    let [x, r, z, p, q] = v;
    let n = diag.len();
    let norm_b = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut iterations = 0;
    if !(norm_b > 0.0) {
        return None;
    }
    for k in 0..n {
        z[k] = r[k] / diag[k];
    }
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
        if r.iter().map(|v| v * v).sum::<f64>().sqrt() <= tolerance * norm_b {
            return Some((iterations, true));
        }
        for k in 0..n {
            z[k] = r[k] / diag[k];
        }
        let rz_new: f64 = r.iter().zip(z.iter()).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for k in 0..n {
            p[k] = z[k] + beta * p[k];
        }
    }
    Some((iterations, false))
}
