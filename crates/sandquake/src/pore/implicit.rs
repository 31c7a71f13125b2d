//! The implicit pore flow: backward Euler on the pressures, linearised, by preconditioned
//! conjugate gradients ([`super::pcg`]).

use super::network::OUTSIDE;
use super::pcg::{pcg, ImplicitScratch};
use super::PoreStage;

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
        let n = self.pores.water.len();
        let mut sc = std::mem::take(&mut self.implicit);
        sc.a.clear();
        sc.b.clear();
        sc.c.clear();
        self.for_each_link(true, |a, b, ka| {
            sc.a.push(a);
            sc.b.push(b);
            sc.c.push(self.conductance(ka));
        });
        // 1/s with s = dU/dW = E_w A / W^2
        sc.inv_s.clear();
        sc.inv_s.extend((0..n).map(|k| self.pores.water[k] * self.pores.water[k] / (ew * self.pores.area[k])));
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
                sc.r[a] -= c * self.pores.pressure[a];
            } else {
                let b = b as usize;
                let f = c * (self.pores.pressure[a] - self.pores.pressure[b]);
                sc.r[a] -= f;
                sc.r[b] += f;
            }
        }
        // PCG from x = 0 (r = b)
        let (mut x, mut r, mut z, mut p, mut q, diag) = (
            std::mem::take(&mut sc.x),
            std::mem::take(&mut sc.r),
            std::mem::take(&mut sc.z),
            std::mem::take(&mut sc.p),
            std::mem::take(&mut sc.q),
            std::mem::take(&mut sc.diag),
        );
        let solved = pcg(|v, y| Self::apply(&sc, dt, v, y), &diag, [&mut x, &mut r, &mut z, &mut p, &mut q], tolerance, max_iterations);
        (sc.x, sc.r, sc.z, sc.p, sc.q, sc.diag) = (x, r, z, p, q, diag);
        // (a solve that meets the tolerance on its last allowed iteration counts as capped)
        let iterations = solved.map_or(0, |(i, _)| i);
        if solved.is_some() && iterations >= max_iterations {
            sc.unconverged += 1;
        }
        sc.solves += 1;
        sc.iterations += iterations as u64;
        // fluxes of the new pressures U + dU
        self.scratch.dwater.clear();
        self.scratch.dwater.resize(n, 0.0);
        for l in 0..sc.c.len() {
            let (a, b, c) = (sc.a[l] as usize, sc.b[l], dt * sc.c[l]);
            if b == OUTSIDE {
                let q = c * (self.pores.pressure[a] + sc.x[a]);
                self.scratch.dwater[a] -= q;
                self.ledger.outflow += q;
            } else {
                let b = b as usize;
                let q = c * (self.pores.pressure[a] + sc.x[a] - self.pores.pressure[b] - sc.x[b]);
                self.scratch.dwater[a] -= q;
                self.scratch.dwater[b] += q;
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
