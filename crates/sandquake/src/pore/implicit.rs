//! The implicit pore flow: backward Euler on the pressures, linearised, by preconditioned
//! conjugate gradients ([`super::pcg`]) from a warm start, with the diagonal or a lagged exact
//! factor as the preconditioner.
//!
//! The warm start: the guess that minimises the error's energy norm over two directions, the
//! last solve's pressure change (a steady process repeats it) and the way back to the last
//! solved pressures (what the grains' motion since has pushed the pressures away from). It
//! costs two products with the matrix and is never worse than starting from zero.
//!
//! The lagged Cholesky preconditioner: the matrix of some earlier step, factored exactly on its
//! envelope ([`super::direct::Envelope`]) in double precision and kept in single precision:
//! half the memory and half the bytes each solve streams, for a few more iterations (with real
//! water at N = 20,000: 2.5 against 2.2 per solve, and 20 % less time; 1.0-1.9 on the paper's
//! box with E_w from 4.4e6 to 4.4e12 N/m). A coarser copy only costs iterations: the refactoring
//! rule and the iteration cap still hold. While the grains barely move it is nearly the
//! current matrix and CG converges in a few iterations; as the gaps change it drifts, and the
//! solver refactors once the iterations it has needed beyond the first solve's count have cost
//! as many multiply-adds as a factorisation (so the run never pays more than twice the better
//! of the two). Every decision is made on operation counts, never on time, so a run is the
//! same on any machine and thread count.

use super::direct::{Envelope, Sparse};
use super::network::OUTSIDE;
use super::pcg::{jacobi, norm, pcg_from, ImplicitScratch};
use super::{PoreStage, Preconditioner};
use crate::case::FACTOR_MAX_ENTRIES;
use crate::error::Result;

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
    /// solved pressures (conservative whatever the residual). A solve that does not reach its
    /// tolerance within `max_iterations` stops the run before any water moves, with a
    /// diagnosis (in step `step`, ending at `time`, s): water moved by an unconverged pressure
    /// empties pores or throws grains within a few steps, far from the cause.
    pub(super) fn implicit_flow(&mut self, dt: f64, solver: (f64, usize, Preconditioner), step: u64, time: f64) -> Result<()> {
        let (tolerance, max_iterations, preconditioner) = solver;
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
        for v in [&mut sc.x, &mut sc.r, &mut sc.z, &mut sc.p, &mut sc.q, &mut sc.rhs] {
            v.clear();
            v.resize(n, 0.0);
        }
        for l in 0..sc.c.len() {
            let (a, b, c) = (sc.a[l] as usize, sc.b[l], dt * sc.c[l]);
            if b == OUTSIDE {
                sc.rhs[a] -= c * self.pores.pressure[a];
            } else {
                let b = b as usize;
                let f = c * (self.pores.pressure[a] - self.pores.pressure[b]);
                sc.rhs[a] -= f;
                sc.rhs[b] += f;
            }
        }
        let norm_b = norm(&sc.rhs);
        Self::warm_start(&mut sc, dt, &self.pores.pressure);
        let factored = preconditioner == Preconditioner::LaggedCholesky && Self::ensure_factor(&mut sc, dt);
        let (mut x, mut r, mut z, mut p, mut q, diag, mut factor) = (
            std::mem::take(&mut sc.x),
            std::mem::take(&mut sc.r),
            std::mem::take(&mut sc.z),
            std::mem::take(&mut sc.p),
            std::mem::take(&mut sc.q),
            std::mem::take(&mut sc.diag),
            sc.factor.take(),
        );
        let solved = {
            let apply = |v: &[f64], y: &mut [f64]| Self::apply(&sc, dt, v, y);
            let vectors = [&mut x, &mut r, &mut z, &mut p, &mut q];
            match factor.as_mut() {
                Some(f) if factored => pcg_from(apply, |r: &[f64], z: &mut [f64]| f.solve_narrow(r, z), vectors, norm_b, tolerance, max_iterations),
                _ => pcg_from(apply, jacobi(&diag), vectors, norm_b, tolerance, max_iterations),
            }
        };
        (sc.x, sc.r, sc.z, sc.p, sc.q, sc.diag, sc.factor) = (x, r, z, p, q, diag, factor);
        let iterations = solved.map_or(0, |(i, _)| i);
        sc.solves += 1;
        sc.iterations += iterations as u64;
        if let Some((_, false)) = solved {
            sc.unconverged += 1;
            let worst = (0..n).max_by(|&i, &j| sc.r[i].abs().total_cmp(&sc.r[j].abs())).unwrap_or(0);
            let residual = norm(&sc.r) / norm_b;
            let with = match (preconditioner, factored) {
                (Preconditioner::Jacobi, _) => "the Jacobi preconditioner (water.solver_preconditioner = \"lagged_cholesky\", the default, needs a few iterations where Jacobi needs thousands)".to_string(),
                (_, false) => format!(
                    "the Jacobi preconditioner: the lagged Cholesky factor was refused on this network (its envelope above {FACTOR_MAX_ENTRIES} entries, or its matrix not positive definite)"
                ),
                (_, true) => "the lagged Cholesky preconditioner".to_string(),
            };
            self.implicit = sc;
            return Err(crate::Error::BlowUp {
                step: step + 1,
                time,
                particle: self.triangles.iter().find(|t| t.pore as usize == worst).map(|t| t.v[0] as usize).unwrap_or(0),
                quantity: format!("relative residual of the implicit pore solve (largest in pore {worst})"),
                value: residual,
                limit: tolerance,
                hint: format!(
                    "The implicit pore solve stopped at its cap of {max_iterations} CG iterations with {with}, before moving any water: raise water.solver_max_iterations or loosen water.solver_tolerance."
                ),
            });
        }
        if factored {
            match sc.baseline_iterations {
                // (at least one: a first solve that the warm start met alone would count every
                // later iteration as drift)
                None => sc.baseline_iterations = Some(iterations.max(1)),
                Some(base) => sc.excess_iterations += iterations.saturating_sub(base) as u64,
            }
        }
        // the warm start of the next solve
        sc.last_change.clone_from(&sc.x);
        sc.last_solved.clear();
        sc.last_solved.extend(self.pores.pressure.iter().zip(&sc.x).map(|(u, du)| u + du));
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
        Ok(())
    }

    /// Sets x to the warm start and r to b - M x (x = 0 and r = b without a last solve on this
    /// network): x = a1 v1 + a2 v2 with v1 the last change and v2 the last solved pressures less
    /// the current ones, (a1, a2) solving the 2 x 2 Galerkin system [v_i . M v_j] a = [v_i . b]
    /// (one direction when the two are nearly parallel or one is zero).
    fn warm_start(sc: &mut ImplicitScratch, dt: f64, pressure: &[f64]) {
        let n = pressure.len();
        sc.r.copy_from_slice(&sc.rhs);
        if sc.last_change.len() != n || sc.last_solved.len() != n {
            return;
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        // v2 in p, M v1 in z, M v2 in q
        for ((v2, solved), u) in sc.p.iter_mut().zip(&sc.last_solved).zip(pressure) {
            *v2 = solved - u;
        }
        let (mut z, mut q) = (std::mem::take(&mut sc.z), std::mem::take(&mut sc.q));
        Self::apply(sc, dt, &sc.last_change, &mut z);
        Self::apply(sc, dt, &sc.p, &mut q);
        let (g11, g12, g22) = (dot(&sc.last_change, &z), dot(&sc.last_change, &q), dot(&sc.p, &q));
        let (b1, b2) = (dot(&sc.last_change, &sc.rhs), dot(&sc.p, &sc.rhs));
        let det = g11 * g22 - g12 * g12;
        let (a1, a2) = if det > 1e-10 * g11 * g22 {
            ((b1 * g22 - b2 * g12) / det, (g11 * b2 - g12 * b1) / det)
        } else if g11 >= g22 && g11 > 0.0 {
            (b1 / g11, 0.0)
        } else if g22 > 0.0 {
            (0.0, b2 / g22)
        } else {
            (0.0, 0.0)
        };
        if a1.is_finite() && a2.is_finite() {
            for k in 0..n {
                sc.x[k] = a1 * sc.last_change[k] + a2 * sc.p[k];
                sc.r[k] = sc.rhs[k] - a1 * z[k] - a2 * q[k];
            }
        }
        (sc.z, sc.q) = (z, q);
    }

    /// Makes the lagged factor ready: refactored from this step's matrix when there is none on
    /// this network, or when the extra iterations since the last factorisation have cost its
    /// multiply-adds; rebuilt from the matrix it was made of after a load. False when the
    /// network's envelope is above [`FACTOR_MAX_ENTRIES`] or its matrix is not positive
    /// definite (Jacobi then).
    fn ensure_factor(sc: &mut ImplicitScratch, dt: f64) -> bool {
        if sc.factor_refused {
            return false;
        }
        let n = sc.diag.len();
        let drifted = !sc.factored_diag.is_empty() && sc.excess_iterations as f64 * sc.iteration_cost >= sc.factorisation_cost;
        let new = sc.factored_diag.len() != n || drifted;
        if new {
            sc.factored_diag.clone_from(&sc.diag);
            sc.factored_off.clear();
            for l in 0..sc.c.len() {
                if sc.b[l] != OUTSIDE {
                    sc.factored_off.push((sc.a[l], sc.b[l], -dt * sc.c[l]));
                }
            }
            sc.factor = None;
            sc.baseline_iterations = None;
            sc.excess_iterations = 0;
        }
        if sc.factor.is_none() {
            let mut e = Envelope::new(n, &sc.factored_off);
            if e.entries() > FACTOR_MAX_ENTRIES || !e.factor::<true>(&Sparse { diag: &sc.factored_diag, off: &sc.factored_off }) {
                // too large, or not positive definite (a link of negative or non-finite
                // conductance): Jacobi until the next rebuild
                sc.factor_refused = true;
                sc.factored_diag.clear();
                sc.factored_off.clear();
                return false;
            }
            e.narrow();
            if new {
                sc.factorizations += 1;
                sc.factorisation_cost = e.factor_cost();
                sc.iteration_cost = 2.0 * e.entries() as f64 + 3.0 * sc.c.len() as f64 + 6.0 * n as f64;
            }
            sc.factor = Some(e);
        }
        true
    }

    /// Implicit solver statistics: (solves, total CG iterations, solves that hit the cap).
    pub fn solver_stats(&self) -> (u64, u64, u64) {
        (self.implicit.solves, self.implicit.iterations, self.implicit.unconverged)
    }

    /// Factorisations of the lagged Cholesky preconditioner so far, and whether it was refused on
    /// this network (its envelope too large, or its matrix not positive definite: Jacobi until
    /// the next rebuild).
    pub fn factor_stats(&self) -> (u64, bool) {
        (self.implicit.factorizations, self.implicit.factor_refused)
    }
}
