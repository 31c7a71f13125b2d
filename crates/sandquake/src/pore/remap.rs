//! The pressure field carried across a rebuild of the pore network.
//!
//! A rebuild maps the old pressure field onto the new pores: each new pore takes the
//! area-weighted mean of the old pressures sampled at the centroids of its triangles (located in
//! the old triangulation at the current positions; U = 0 where that was the outside), and its
//! water follows from that pressure, so the pressure field stays continuous. In a closed scene
//! (no outside at all) the difference between the water before and after, which is the sampling
//! error of that mean, is spread over the pores in proportion to their area: the total water is
//! exactly the same (round-off) and the pressures shift uniformly by about E_w times that
//! relative error. In an open scene the difference is exchanged with the outside reservoir and
//! booked (`rebuild_exchange`), so `total water + outflow` is conserved exactly either way;
//! spreading it instead would shift every pressure by E_w times a triangle's share of the total
//! area each time a surface triangle changes sides.

use super::network::{Topology, OUTSIDE};
use super::PoreStage;
use crate::particles::Particles;
use crate::Vec2;

impl PoreStage {
    /// Maps the old pressures onto the new pores (see the module doc).
    pub(super) fn map_water(&mut self, old: &Topology, p: &Particles) {
        let ew = self.settings.bulk_modulus;
        let old_pressure = std::mem::take(&mut self.pressure);
        let old_water = std::mem::take(&mut self.water);
        let locator = Locator::new(old, p);
        let n = self.topo.n_pores;
        // area-weighted old pressure over each new pore's triangles (outside counts as U = 0)
        let mut weighted = vec![0.0; n];
        for &t in &self.topo.pore_triangles {
            let (a, c) = Self::triangle_void_area(p, self.topo.triangles[t as usize]);
            let q = locator.pore_at(old, p, c);
            if q != OUTSIDE {
                weighted[self.topo.triangle_pore[t as usize] as usize] += a * old_pressure[q as usize];
            }
        }
        let mut water: Vec<f64> = (0..n).map(|k| self.area[k] / (1.0 - weighted[k] / self.area[k] / ew)).collect();
        let residual = old_water.iter().sum::<f64>() - water.iter().sum::<f64>();
        if old.is_closed() && self.topo.is_closed() {
            // Closed scene: the same water, spread in proportion to area (a uniform shift of
            // about E_w residual / total area, at the level of the sampling error).
            let total: f64 = self.area.iter().sum();
            for (w, a) in water.iter_mut().zip(&self.area) {
                *w += residual * a / total;
            }
        } else {
            // Open scene: the difference is exchanged with the outside reservoir, and booked.
            self.outflow += residual;
            self.rebuild_exchange += residual;
        }
        self.water = water;
    }
}


/// Point location in a (possibly slightly distorted) old triangulation, by a bucket grid.
struct Locator {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<u32>>,
}

impl Locator {
    fn new(old: &Topology, p: &Particles) -> Self {
        let (mut lo, mut hi) = (Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY));
        for x in &p.position {
            lo = lo.inf(x);
            hi = hi.sup(x);
        }
        let mean_r = p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
        let cell = (2.0 * mean_r).max(1e-12);
        let nx = (((hi.x - lo.x) / cell).ceil() as usize).max(1) + 1;
        let ny = (((hi.y - lo.y) / cell).ceil() as usize).max(1) + 1;
        let mut buckets = vec![Vec::new(); nx * ny];
        for (t, v) in old.triangles.iter().enumerate() {
            let pts = v.map(|i| p.position[i as usize]);
            let (mut a, mut b) = (pts[0], pts[0]);
            for q in &pts[1..] {
                a = a.inf(q);
                b = b.sup(q);
            }
            let (x0, x1) = (((a.x - lo.x) / cell) as usize, (((b.x - lo.x) / cell) as usize).min(nx - 1));
            let (y0, y1) = (((a.y - lo.y) / cell) as usize, (((b.y - lo.y) / cell) as usize).min(ny - 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    buckets[y * nx + x].push(t as u32);
                }
            }
        }
        Self { origin: lo, cell, nx, ny, buckets }
    }

    /// The old pore containing `c` ([`OUTSIDE`] if none, or if it is an outside triangle).
    fn pore_at(&self, old: &Topology, p: &Particles, c: Vec2) -> u32 {
        let x = ((c.x - self.origin.x) / self.cell).floor();
        let y = ((c.y - self.origin.y) / self.cell).floor();
        if x < 0.0 || y < 0.0 || x as usize >= self.nx || y as usize >= self.ny {
            return OUTSIDE;
        }
        let mut best = (f64::NEG_INFINITY, OUTSIDE);
        for &t in &self.buckets[y as usize * self.nx + x as usize] {
            let [a, b, d] = old.triangles[t as usize].map(|i| p.position[i as usize]);
            // smallest signed barycentric-like margin; > 0 inside
            let m = (b - a).perp(&(c - a)).min((d - b).perp(&(c - b))).min((a - d).perp(&(c - d)));
            if m > best.0 {
                best = (m, old.triangle_pore[t as usize]);
                if m >= 0.0 {
                    break;
                }
            }
        }
        best.1
    }
}
