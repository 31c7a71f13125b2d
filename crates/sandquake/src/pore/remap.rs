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

use super::faces::Faces;
use super::network::{self, Topology, OUTSIDE};
use super::triangulation::{regular_triangulation, Triangulation};
use super::{PoreStage, PoreTriangle};
use crate::particles::Particles;
use crate::Vec2;

impl PoreStage {
    /// Rebuilds the triangulation and pores on the current positions, mapping the water.
    /// `ground_displacement` (m) is the ground's, for the displacement check against the next
    /// rebuild.
    pub fn rebuild(&mut self, p: &Particles, ground_displacement: f64) {
        // the water's energy on the old network at the current positions (the pressures the
        // mapping samples stay those of the last step)
        let energy_before = if self.rebuilds > 0 {
            self.update_areas(p, 1);
            self.water_energy()
        } else {
            0.0
        };
        let tri: Triangulation = regular_triangulation(&p.position, &p.radius);
        let topo = network::build(&tri, p, self.settings.pore_gap, self.settings.frame_permeable());
        let old_topo = std::mem::replace(&mut self.topo, topo);
        self.triangles.clear();
        self.watch.clear();
        let d = self.settings.rebuild_displacement * (1.0 + 1e-9);
        for &t in &self.topo.pore_triangles {
            let v = self.topo.triangles[t as usize];
            let [x0, x1, x2] = v.map(|i| p.position[i as usize]);
            let twice_area = (x1 - x0).perp(&(x2 - x0));
            let perimeter = (x1 - x0).norm() + (x2 - x1).norm() + (x0 - x2).norm();
            if twice_area <= d * perimeter + 4.0 * d * d {
                self.watch.push(self.triangles.len() as u32);
            }
            self.triangles.push(PoreTriangle { v, pore: self.topo.triangle_pore[t as usize] });
        }
        // exact areas, and the constants that make the face sums equal them
        let n = self.topo.n_pores;
        self.pores.area = vec![0.0; n];
        for t in &self.triangles {
            self.pores.area[t.pore as usize] += Self::triangle_void_area(p, t.v).0;
        }
        self.faces = Faces::build(&self.topo, p);
        self.origin = p.position.iter().sum::<Vec2>() / p.len().max(1) as f64;
        self.area_constant = self.pores.area.clone();
        for k in 0..self.faces.len() {
            self.faces.add_across(k, -self.faces.contribution(k, p, self.origin), &mut self.area_constant);
        }
        if self.rebuilds == 0 {
            self.pores.water = self.pores.area.clone();
            self.ledger.initial_water = self.pores.water.iter().sum();
        } else {
            self.map_water(&old_topo, p);
        }
        self.pores.pressure = vec![0.0; n];
        let _ = self.update_pressure();
        if self.rebuilds > 0 {
            self.ledger.rebuild_energy += self.water_energy() - energy_before;
        }
        crate::world::ground_frame_positions(p, ground_displacement, &mut self.reference);
        self.steps_since_rebuild = 0;
        self.inverted = false;
        self.implicit.forget();
        self.rebuilds += 1;
    }

    /// Void area (triangle minus corner sectors) and centroid of any triangle, from exact angles.
    pub(super) fn triangle_void_area(p: &Particles, v: [u32; 3]) -> (f64, Vec2) {
        let [v0, v1, v2] = v.map(|x| x as usize);
        let (a, b, c) = (p.position[v0], p.position[v1], p.position[v2]);
        let area = 0.5 * (b - a).perp(&(c - a));
        let sectors =
            0.5 * (exact_corner(a, b, c) * p.radius[v0].powi(2) + exact_corner(b, c, a) * p.radius[v1].powi(2) + exact_corner(c, a, b) * p.radius[v2].powi(2));
        (area - sectors, (a + b + c) / 3.0)
    }

    /// Maps the old pressures onto the new pores (see the module doc).
    pub(super) fn map_water(&mut self, old: &Topology, p: &Particles) {
        let ew = self.settings.bulk_modulus;
        let old_pressure = std::mem::take(&mut self.pores.pressure);
        let old_water = std::mem::take(&mut self.pores.water);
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
        let mut water: Vec<f64> = (0..n).map(|k| self.pores.area[k] / (1.0 - weighted[k] / self.pores.area[k] / ew)).collect();
        let residual = old_water.iter().sum::<f64>() - water.iter().sum::<f64>();
        if old.is_closed() && self.topo.is_closed() {
            // Closed scene: the same water, spread in proportion to area (a uniform shift of
            // about E_w residual / total area, at the level of the sampling error).
            let total: f64 = self.pores.area.iter().sum();
            for (w, a) in water.iter_mut().zip(&self.pores.area) {
                *w += residual * a / total;
            }
        } else {
            // Open scene: the difference is exchanged with the outside reservoir, and booked.
            self.ledger.outflow += residual;
            self.ledger.rebuild_exchange += residual;
        }
        self.pores.water = water;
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

/// Angle at corner `o` of the triangle (o, x, y), from exact atan2.
fn exact_corner(o: Vec2, x: Vec2, y: Vec2) -> f64 {
    let (u, w) = (x - o, y - o);
    u.perp(&w).atan2(u.dot(&w))
}
