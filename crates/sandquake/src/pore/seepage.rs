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

/// Pores up to which the seepage is solved directly (envelope Cholesky), CG beyond: the
/// factor's envelope grows as n^(3/2) on a ground's network, 10^4-grain grounds take about a
/// second.
pub const DIRECT_SEEPAGE_PORES: usize = 60_000;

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
    /// CG iterations of the solve (0: solved directly, the network having at most
    /// [`DIRECT_SEEPAGE_PORES`] pores).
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
        let mut links: Vec<(u32, u32, f64)> = Vec::new();
        self.for_each_link(false, |a, b, ka| links.push((a, b, self.conductance(ka))));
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
        // the free pores that some path of links joins to a held pore or the outside; the
        // rest (none, when every link conducts) float: they keep zero and leave the system,
        // which would be singular with them
        let mut anchored = vec![false; n];
        let mut queue = Vec::new();
        for &(a, b, _) in &links {
            for (p, q) in [(a, b), (b, a)] {
                if p != OUTSIDE && !held[p as usize] && (q == OUTSIDE || held[q as usize]) && !anchored[p as usize] {
                    anchored[p as usize] = true;
                    queue.push(p);
                }
            }
        }
        let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &(a, b, _) in &links {
            if b != OUTSIDE && !held[a as usize] && !held[b as usize] {
                neighbours[a as usize].push(b);
                neighbours[b as usize].push(a);
            }
        }
        while let Some(p) = queue.pop() {
            for &q in &neighbours[p as usize] {
                if !anchored[q as usize] {
                    anchored[q as usize] = true;
                    queue.push(q);
                }
            }
        }
        let diag: Vec<f64> = (0..n).map(|k| if anchored[k] { diag[k] } else { 1.0 }).collect();
        let rhs: Vec<f64> = (0..n).map(|k| if anchored[k] { rhs[k] } else { 0.0 }).collect();
        let off: Vec<(u32, u32, f64)> =
            links.iter().filter(|&&(a, b, _)| b != OUTSIDE && anchored[a as usize] && anchored[b as usize]).map(|&(a, b, c)| (a, b, -c)).collect();
        // direct (envelope Cholesky) up to DIRECT_SEEPAGE_PORES, Jacobi-preconditioned CG above
        let (mut x, iterations) = if n <= DIRECT_SEEPAGE_PORES {
            let x = super::direct::solve(&super::direct::Sparse { diag: &diag, off: &off }, &rhs).ok_or_else(|| {
                Error::InvalidArgument("seepage: the network's matrix is not positive definite (a link of negative or non-finite conductance?)".into())
            })?;
            (x, 0)
        } else {
            let apply = |x: &[f64], y: &mut [f64]| {
                for k in 0..n {
                    y[k] = diag[k] * x[k];
                }
                for &(a, b, v) in &off {
                    let (a, b) = (a as usize, b as usize);
                    y[a] += v * x[b];
                    y[b] += v * x[a];
                }
            };
            let (mut x, mut r, mut z, mut d, mut q) = (vec![0.0; n], rhs, vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let cap = 20 * n + 100;
            let iterations = match pcg(apply, &diag, [&mut x, &mut r, &mut z, &mut d, &mut q], 1e-13, cap) {
                Some((_, false)) => return Err(Error::InvalidArgument(format!("seepage: the steady solve did not converge in {cap} iterations"))),
                Some((i, true)) => i,
                None => 0,
            };
            (x, iterations)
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
        let storage = self.storage(region);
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

impl PoreStage {
    /// The water a unit area of `region` takes per unit excess pressure, 1/(N/m): the sum of
    /// dW/dU = W^2 / (E_w A) over the pores, over the region's area.
    pub fn storage(&self, region: &Region) -> f64 {
        let ew = self.settings.bulk_modulus;
        (0..self.pores.water.len()).map(|k| self.pores.water[k] * self.pores.water[k] / (ew * self.pores.area[k])).sum::<f64>() / region.area()
    }

    /// The Darcy option ([`crate::case::Conductance::Darcy`]): multiplies the links by the one
    /// factor that gives the steady vertical seepage (as [`Self::steady_seepage`], on the
    /// current positions) the case's hydraulic conductivity K (m/s). The seepage's Darcy
    /// coefficient D (m^3/(N s)) is the flux per unit width over the gradient of U = p t, so
    /// K = gamma_w t D, with `unit_weight` gamma_w = rho_w g (N/m^3) and t the law's thickness.
    /// D is linear in the links, so one solve fixes the factor. Returns it.
    pub fn impose_hydraulic_conductivity(&mut self, p: &Particles, floor: &[bool], region: &Region, unit_weight: f64) -> Result<f64> {
        let crate::case::Conductance::Darcy { hydraulic_conductivity, .. } = self.settings.conductance else {
            return Err(Error::InvalidArgument("impose_hydraulic_conductivity: the network's conductance law is not the Darcy option".into()));
        };
        if !(unit_weight.is_finite() && unit_weight > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "impose_hydraulic_conductivity: the water's unit weight must be positive (got {unit_weight} N/m^3: no gravity?)"
            )));
        }
        self.conductance_scale = 1.0;
        let seepage = self.steady_seepage(p, floor, region, 1.0)?;
        let measured = self.hydraulic_conductivity(&seepage, unit_weight).unwrap_or(f64::NAN);
        if !(measured.is_finite() && measured > 0.0) {
            return Err(Error::InvalidArgument(format!("impose_hydraulic_conductivity: the unscaled network's conductivity is {measured} m/s")));
        }
        self.conductance_scale = hydraulic_conductivity / measured;
        Ok(self.conductance_scale)
    }

    /// The ground's hydraulic conductivity by steady vertical seepage, m/s: gamma_w t D (see
    /// [`Self::impose_hydraulic_conductivity`]), with `unit_weight` gamma_w (N/m^3) and the
    /// thickness t of a physical conductance law (none with the paper's law, which has none).
    pub fn hydraulic_conductivity(&self, seepage: &Seepage, unit_weight: f64) -> Option<f64> {
        match self.settings.conductance {
            crate::case::Conductance::Paper { .. } => None,
            crate::case::Conductance::Poiseuille(g) | crate::case::Conductance::Darcy { gap: g, .. } => {
                Some(seepage.darcy_coefficient * unit_weight * g.thickness)
            }
        }
    }
}
