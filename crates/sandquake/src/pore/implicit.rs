//! The implicit pore flow: backward Euler on the pressures, linearised, by preconditioned
//! conjugate gradients.

use super::network::OUTSIDE;
use super::{coupling_area, darcy_transfer, PoreStage};

#[derive(Debug, Default, Clone)]
pub(super) struct ImplicitScratch {
    /// Per link (all kinds, in order): ends (b = OUTSIDE for the outside) and conductance
    /// C = K A_ab / E_w, m^2 s / (N/m) ... per unit pressure.
    a: Vec<u32>,
    b: Vec<u32>,
    c: Vec<f64>,
    /// CG vectors.
    x: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    diag: Vec<f64>,
    inv_s: Vec<f64>,
    solves: u64,
    iterations: u64,
    unconverged: u64,
}

impl PoreStage {
    /// y = M x for the implicit network matrix M = diag(1/s) + dt (conductance Laplacian).
    fn apply(sc: &ImplicitScratch, dt: f64, x: &[f64], y: &mut [f64]) {
        for k in 0..x.len() {
            y[k] = sc.inv_s[k] * x[k];
        }
        for l in 0..sc.c.len() {
            let (a, b, c) = (sc.a[l] as usize, sc.b[l], dt * sc.c[l]);
            if b == OUTSIDE {
                y[a] += c * x[a];
            } else {
                let b = b as usize;
                let f = c * (x[a] - x[b]);
                y[a] += f;
                y[b] -= f;
            }
        }
    }

    /// Backward Euler on the pressures, linearised; the water then moves by the fluxes of the
    /// solved pressures (conservative whatever the residual).
    pub(super) fn implicit_flow(&mut self, dt: f64, tolerance: f64, max_iterations: usize) {
        let ew = self.settings.bulk_modulus;
        let n = self.water.len();
        let mut sc = std::mem::take(&mut self.implicit);
        sc.a.clear();
        sc.b.clear();
        sc.c.clear();
        for (a, b, k) in self.links() {
            let akl = coupling_area(&self.water, &self.area, a, b);
            sc.a.push(a);
            sc.b.push(b);
            // the link's conductance, K A_ab / E_w
            sc.c.push(darcy_transfer(1.0, k, akl, 1.0) / ew);
        }
        // 1/s with s = dU/dW = E_w A / W^2
        sc.inv_s.clear();
        sc.inv_s.extend((0..n).map(|k| self.water[k] * self.water[k] / (ew * self.area[k])));
        sc.diag.clear();
        sc.diag.extend_from_slice(&sc.inv_s);
        for l in 0..sc.c.len() {
            let c = dt * sc.c[l];
            sc.diag[sc.a[l] as usize] += c;
            if sc.b[l] != OUTSIDE {
                sc.diag[sc.b[l] as usize] += c;
            }
        }
        // b = -dt L U (the explicit fluxes)
        for v in [&mut sc.x, &mut sc.r, &mut sc.z, &mut sc.p, &mut sc.q] {
            v.clear();
            v.resize(n, 0.0);
        }
        for l in 0..sc.c.len() {
            let (a, b, c) = (sc.a[l] as usize, sc.b[l], dt * sc.c[l]);
            if b == OUTSIDE {
                sc.r[a] -= c * self.pressure[a];
            } else {
                let b = b as usize;
                let f = c * (self.pressure[a] - self.pressure[b]);
                sc.r[a] -= f;
                sc.r[b] += f;
            }
        }
        // PCG from x = 0 (r = b)
        let norm_b = sc.r.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut iterations = 0;
        if norm_b > 0.0 {
            for k in 0..n {
                sc.z[k] = sc.r[k] / sc.diag[k];
            }
            sc.p.copy_from_slice(&sc.z);
            let mut rz: f64 = sc.r.iter().zip(&sc.z).map(|(a, b)| a * b).sum();
            while iterations < max_iterations {
                iterations += 1;
                let mut q = std::mem::take(&mut sc.q);
                Self::apply(&sc, dt, &sc.p, &mut q);
                sc.q = q;
                let alpha = rz / sc.p.iter().zip(&sc.q).map(|(a, b)| a * b).sum::<f64>();
                for k in 0..n {
                    sc.x[k] += alpha * sc.p[k];
                    sc.r[k] -= alpha * sc.q[k];
                }
                if sc.r.iter().map(|v| v * v).sum::<f64>().sqrt() <= tolerance * norm_b {
                    break;
                }
                for k in 0..n {
                    sc.z[k] = sc.r[k] / sc.diag[k];
                }
                let rz_new: f64 = sc.r.iter().zip(&sc.z).map(|(a, b)| a * b).sum();
                let beta = rz_new / rz;
                rz = rz_new;
                for k in 0..n {
                    sc.p[k] = sc.z[k] + beta * sc.p[k];
                }
            }
            if iterations >= max_iterations {
                sc.unconverged += 1;
            }
        }
        sc.solves += 1;
        sc.iterations += iterations as u64;
        // fluxes of the new pressures U + dU
        self.dwater.clear();
        self.dwater.resize(n, 0.0);
        for l in 0..sc.c.len() {
            let (a, b, c) = (sc.a[l] as usize, sc.b[l], dt * sc.c[l]);
            if b == OUTSIDE {
                let q = c * (self.pressure[a] + sc.x[a]);
                self.dwater[a] -= q;
                self.outflow += q;
            } else {
                let b = b as usize;
                let q = c * (self.pressure[a] + sc.x[a] - self.pressure[b] - sc.x[b]);
                self.dwater[a] -= q;
                self.dwater[b] += q;
            }
        }
        self.implicit = sc;
        self.move_water();
    }

    /// Implicit solver statistics: (solves, total CG iterations, solves that hit the cap).
    pub fn solver_stats(&self) -> (u64, u64, u64) {
        (self.implicit.solves, self.implicit.iterations, self.implicit.unconverged)
    }
}
