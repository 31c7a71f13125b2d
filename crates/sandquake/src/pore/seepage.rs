//! Steady vertical seepage through the pore network, the grains where they are: what the
//! network's Darcy links add up to at the scale of the ground (a permeameter).
//!
//! The pores on the floor (those with a corner on a bottom frame particle) are held at an
//! excess pressure `head`, the outside above the free surface at zero; the frame's walls and
//! floor carry no flow (whatever k3 is), so the water rises straight through the ground. The
//! steady pressures solve sum over the links of C (U_a - U_b) = 0 in every free pore, with the
//! link conductances the flow uses, C = K A_ab / E_w (Eqs. 8-10, at the current W and A).
//!
//! Darcy's law at the ground's scale is then q = -k dU/dz: `darcy_coefficient` k is the flux
//! per unit width (m/s) over the mean pressure gradient (N/m per m), fitted over the middle
//! three fifths of the depth, away from the held floor pores and the surface (m^3/(N s)).
//! With the pores' storage S (the water a unit area of ground takes per unit of excess
//! pressure, sum of dW/dU = W^2 / (E_w A) over the ground's area, 1/(N/m)), a skeleton that
//! does not deform lets the excess pressure diffuse as dU/dt = (k / S) d^2U/dz^2: `diffusivity`
//! is Terzaghi's coefficient of consolidation for a rigid skeleton (m^2/s).

use super::network::OUTSIDE;
use super::pcg::pcg;
use super::PoreStage;
use crate::diagnostics::Region;
use crate::error::{Error, Result};
use crate::particles::Particles;

/// Steady vertical seepage through the network (see the module doc).
#[derive(Debug, Clone)]
pub struct Seepage {
    /// Flux per unit width over minus the mean excess-pressure gradient, m^3/(N s) (m/s per
    /// N/m^2).
    pub darcy_coefficient: f64,
    /// Water entering through the held floor pores and leaving through the surface, m^2/s.
    pub inflow: f64,
    pub outflow: f64,
    /// Mean excess-pressure gradient in the middle three fifths of the depth, N/m^2 (negative:
    /// falling upwards).
    pub gradient: f64,
    /// Coefficient of determination of the straight line fitted there (1: Darcy's linear
    /// profile exactly).
    pub linearity: f64,
    /// Water a unit area of ground takes per unit excess pressure, 1/(N/m).
    pub storage: f64,
    /// darcy_coefficient / storage: the coefficient of consolidation of a rigid skeleton, m^2/s.
    pub diffusivity: f64,
    /// Pores held at `head` (on the floor).
    pub held: usize,
    /// The steady excess pressure of every pore, N/m.
    pub pressure: Vec<f64>,
    /// CG iterations of the solve.
    pub iterations: usize,
}

impl PoreStage {
    /// Steady seepage with the floor pores (those with a corner on a particle `floor` marks:
    /// the bottom row) at excess pressure `head` (N/m, not zero) and the outside at zero, on
    /// the current positions; `region` is the ground (walls' inner faces, floor to free
    /// surface). Refused when no pore touches the floor, no water reaches the surface, no pore
    /// lies in the middle of the depth, or the solve does not converge.
    pub fn steady_seepage(&self, p: &Particles, floor: &[bool], region: &Region, head: f64) -> Result<Seepage> {
        let n = self.topo.n_pores;
        let s = &self.settings;
        if !(head.is_finite() && head != 0.0) || floor.len() != p.len() {
            return Err(Error::InvalidArgument(format!(
                "seepage: need a finite, non-zero head (got {head} N/m) and a floor mark per particle ({} for {})",
                floor.len(),
                p.len()
            )));
        }
        let mut held = vec![false; n];
        for t in &self.triangles {
            if t.v.iter().any(|&v| floor[v as usize]) {
                held[t.pore as usize] = true;
            }
        }
        let n_held = held.iter().filter(|&&h| h).count();
        if n_held == 0 {
            return Err(Error::InvalidArgument("seepage: no pore touches the floor (a scene without bottom frame particles has none to hold)".into()));
        }
        // grain links only: the frame's walls and floor carry no flow in a permeameter
        let links: Vec<(u32, u32, f64)> = self.links_of(false).map(|(a, b, k)| (a, b, self.conductance(a, b, k))).collect();
        if !links.iter().any(|l| l.1 == OUTSIDE) {
            return Err(Error::InvalidArgument("seepage: no permeable link reaches the outside (no free surface, or k1 = k2 = 0: sealed)".into()));
        }
        // L_ff U_f = rhs, the held pores' and the outside's pressures moved to the right
        let mut diag = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        for &(a, b, c) in &links {
            let (ha, hb) = (held[a as usize], b != OUTSIDE && held[b as usize]);
            if !ha {
                diag[a as usize] += c;
                if hb {
                    rhs[a as usize] += c * head;
                }
            }
            if b != OUTSIDE && !hb {
                diag[b as usize] += c;
                if ha {
                    rhs[b as usize] += c * head;
                }
            }
        }
        // a pore without a link gets diagonal 1 (its right side is 0: it keeps zero)
        let diag: Vec<f64> = diag.iter().map(|&d| if d > 0.0 { d } else { 1.0 }).collect();
        let apply = |x: &[f64], y: &mut [f64]| {
            for k in 0..n {
                y[k] = diag[k] * x[k];
            }
            for &(a, b, c) in &links {
                if b == OUTSIDE || held[a as usize] || held[b as usize] {
                    continue;
                }
                let (a, b) = (a as usize, b as usize);
                y[a] -= c * x[b];
                y[b] -= c * x[a];
            }
        };
        // Jacobi-preconditioned CG from zero
        let (mut x, mut r, mut z, mut d, mut q) = (vec![0.0; n], rhs, vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let cap = 20 * n + 100;
        let iterations = match pcg(apply, &diag, [&mut x, &mut r, &mut z, &mut d, &mut q], 1e-13, cap) {
            Some((_, false)) => return Err(Error::InvalidArgument(format!("seepage: the steady solve did not converge in {cap} iterations"))),
            Some((i, true)) => i,
            None => 0,
        };
        for k in 0..n {
            if held[k] {
                x[k] = head;
            }
        }
        let u = |b: u32| if b == OUTSIDE { 0.0 } else { x[b as usize] };
        let (mut inflow, mut outflow) = (0.0, 0.0);
        for &(a, b, c) in &links {
            let (ha, hb) = (held[a as usize], b != OUTSIDE && held[b as usize]);
            if ha != hb {
                inflow += c * if ha { u(a) - u(b) } else { u(b) - u(a) };
            }
            if b == OUTSIDE {
                outflow += c * u(a);
            }
        }
        // the mean gradient in the middle three fifths of the depth: an area-weighted straight
        // line through the pores whose centroid lies there
        let centroid = self.centroids(p);
        let (z0, z1) = (region.z0 + 0.2 * (region.z1 - region.z0), region.z0 + 0.8 * (region.z1 - region.z0));
        let (mut sw, mut sz, mut su, mut szz, mut szu, mut suu) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..n {
            let c = centroid[k];
            if c.y < z0 || c.y >= z1 || c.x < region.x0 || c.x >= region.x1 {
                continue;
            }
            let w = self.pores.area[k];
            sw += w;
            sz += w * c.y;
            su += w * x[k];
            szz += w * c.y * c.y;
            szu += w * c.y * x[k];
            suu += w * x[k] * x[k];
        }
        if !(sw > 0.0) {
            return Err(Error::InvalidArgument("seepage: no pore in the middle three fifths of the depth to measure the gradient on".into()));
        }
        let (mz, mu) = (sz / sw, su / sw);
        let (vz, vu, czu) = (szz / sw - mz * mz, suu / sw - mu * mu, szu / sw - mz * mu);
        if !(vz > 0.0 && vu > 0.0) {
            return Err(Error::InvalidArgument("seepage: the middle of the depth has no spread of heights or pressures to fit a gradient to".into()));
        }
        let gradient = czu / vz;
        let linearity = czu * czu / (vz * vu);
        let width = region.x1 - region.x0;
        let darcy_coefficient = 0.5 * (inflow + outflow) / width / -gradient;
        let ew = s.bulk_modulus;
        let storage = (0..n).map(|k| self.pores.water[k] * self.pores.water[k] / (ew * self.pores.area[k])).sum::<f64>() / region.area();
        Ok(Seepage {
            darcy_coefficient,
            inflow,
            outflow,
            gradient,
            linearity,
            storage,
            diffusivity: darcy_coefficient / storage,
            held: n_held,
            pressure: x,
            iterations,
        })
    }
}
