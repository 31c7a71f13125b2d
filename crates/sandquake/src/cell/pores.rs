//! The pore network in the periodic cell: the grounds' pores, pressures and Darcy flow (the
//! paper's Eqs. 1-12, `crate::pore`) on the torus the cell is, sealed (no outside: the water
//! cannot leave the sample, only flow between its pores).
//!
//! **Triangulation.** At a rebuild the grains, wrapped into the cell, and their images within a
//! margin of the cell's faces are triangulated (the regular triangulation of the grounds); of the
//! triangles, each class of periodic translates is kept once, as the one whose centroid lies in
//! the cell. A corner of a kept triangle is a grain and an image (integers in the lattice basis
//! below), so every triangle, edge and pore is the same whichever face it crosses.
//!
//! **Positions that do not jump.** The broad phase wraps grains back into the cell and flips it;
//! the network follows each grain continuously instead: its network position is the grain's
//! centre plus the lattice vector nearest to the last step's network position mapped with the
//! cell, and its lattice basis is the cell's edges at the rebuild, mapped with the cell since
//! (never flipped: the same lattice as the cell's). A corner is at its grain's network position
//! plus the basis times its image.
//!
//! **A step.** Each edge of the triangulation is advanced (its vector, length, gap and direction
//! angle, tracked by the grounds' small-rotation series); each triangle's void is its area minus
//! its corners' disk sectors (the corner angles from the tracked edge angles); a pore's area A_K
//! is the sum of its triangles' voids and its excess pressure U_K = E_w (W_K - A_K) / W_K. Each
//! face (an edge between two different pores) pushes its grains by minus the gradient of the
//! water's energy (the grounds' `pore_force = "gradient"`: Eq. 3's arcs plus the gap
//! segments' share, so the water's energy changes only by the grains' work and the flow's
//! dissipation) and carries Darcy flow (Eqs. 8-11, k2 within epsilon_m of touching, k1 else),
//! advanced explicitly.
//!
//! **The water's stress** (what the cell's boundary holds besides the contacts) is minus the
//! derivative of the water's energy with respect to an affine strain of the whole cell, over
//! its area: sum over pores of U_K times dA_K / d eps, which is the pores' polygon areas times
//! U_K on the diagonal, less each face's pressure jump times its sectors' sensitivity
//! 1/2 (r_j^2 - r_i^2) u_perp (x) u. Under a uniform pressure it is exactly U on the diagonal.
//!
//! **Rebuilds** (every `rebuild_interval` steps, when a grain has moved more than
//! `rebuild_displacement` from the cell's affine motion since the last, or at once when a
//! triangle turns over) map the pressures onto the new pores: a new triangle that existed
//! before keeps its old pore's pressure, a new one takes the mean of the old pores across its
//! edges; a new pore takes the void-weighted mean over its triangles, its water follows, and the
//! difference in total water (the mapping's error) is spread over the pores by area, so the
//! total water is the same before and after. The energy the mapping adds is booked.
//!
//! Left out against the grounds' stage: Eq. 3's arc force alone (`pore_force = "arcs"`), the
//! implicit flow solver, flow updates every few steps, a parallel face loop. Every loop here is
//! serial, in a fixed order: the same on any thread count.

use crate::error::{Error, Result};
use crate::pore::faces::rotation_angle;
use crate::pore::triangulation::regular_triangulation;
use crate::pore::{coupling_area, darcy_transfer};
use crate::Vec2;
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The water of a sealed pore network in the cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NetworkSettings {
    /// E_w: the water's bulk modulus times the 2D cell's thickness, N/m.
    pub bulk_modulus: f64,
    /// k1, across a gap wider than `contact_gap`, 1/s.
    pub permeability_open: f64,
    /// k2, between grains within `contact_gap` of touching, 1/s.
    pub permeability_contact: f64,
    /// epsilon_m, m.
    pub contact_gap: f64,
    /// l_m: an edge across a wider gap is no pore boundary, m.
    pub pore_gap: f64,
    /// Rebuild at least every this many steps.
    pub rebuild_interval: u64,
    /// ... or once a grain has moved this far from the cell's affine motion since the last, m.
    pub rebuild_displacement: f64,
}

impl NetworkSettings {
    /// The grounds' settings (`cases/ground/*.toml`: Table 3's k1 and k2, epsilon_m 2e-5 m,
    /// l_m 5e-4 m, a rebuild every 1,000 steps or at 1e-4 m) with E_w `bulk_modulus`, N/m.
    pub fn grounds(bulk_modulus: f64) -> Self {
        Self {
            bulk_modulus,
            permeability_open: 1.0e3,
            permeability_contact: 1.0e2,
            contact_gap: 2.0e-5,
            pore_gap: 5.0e-4,
            rebuild_interval: 1000,
            rebuild_displacement: 1.0e-4,
        }
    }
}

/// Integer image of a corner or an edge's far end, in the network's lattice basis.
type Image = [i32; 2];

/// The sealed pore network of a periodic cell (see the module doc).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CellPores {
    settings: NetworkSettings,
    /// Radii (m) and masses (kg) of the grains.
    radius: Vec<f64>,
    mass: Vec<f64>,
    /// Per grain: its network position, m.
    position: Vec<Vec2>,
    /// The lattice basis the images refer to (columns), m.
    basis: Matrix2<f64>,
    /// At the last rebuild: the network positions and the basis.
    reference: Vec<Vec2>,
    reference_basis: Matrix2<f64>,
    /// Edges: ends (i, j), j's image relative to i's, and their state on the current positions.
    edge_ends: Vec<[u32; 2]>,
    edge_image: Vec<Image>,
    /// i -> j, m.
    edge_vector: Vec<Vec2>,
    edge_unit: Vec<Vec2>,
    /// |i -> j| - r_i - r_j, m.
    edge_gap: Vec<f64>,
    /// Rotation of i -> j since the rebuild, rad.
    edge_turn: Vec<f64>,
    /// Triangles: corners (counter-clockwise), their images, their pore.
    triangle_corners: Vec<[u32; 3]>,
    triangle_images: Vec<[Image; 3]>,
    triangle_pore: Vec<u32>,
    /// Side s (corner s to s + 1): its edge, and whether it runs against it (j -> i).
    triangle_edge: Vec<[u32; 3]>,
    triangle_reversed: Vec<[bool; 3]>,
    /// Corner angles at the rebuild, rad.
    triangle_angle: Vec<[f64; 3]>,
    /// Faces: edges between two different pores, with the pore on the edge's left and right.
    face_edge: Vec<u32>,
    face_sides: Vec<[u32; 2]>,
    /// Per pore: its area A (m^2), polygon area (m^2), water W (m^2), excess pressure U (N/m).
    area: Vec<f64>,
    polygon: Vec<f64>,
    water: Vec<f64>,
    pressure: Vec<f64>,
    /// The water's stress times the cell's area (compression positive, as the contacts'
    /// moment), N m.
    moment: Matrix2<f64>,
    /// Whether a triangle has turned over.
    inverted: bool,
    steps_since_rebuild: u64,
    pub rebuilds: u64,
    /// Energy dissipated by Darcy flow, J; energy the rebuild mappings added, J.
    darcy_dissipation: f64,
    rebuild_energy: f64,
    /// The water when sealed, m^2.
    initial_water: f64,
    /// At the last rebuild: the new triangles found in the old network, and all of them.
    pub mapped_triangles: (u64, u64),
    /// Per pore: the water change of the current flow update, m^2 (written before it is read).
    #[serde(skip)]
    dwater: Vec<f64>,
}

/// Side s of a triangle (corner s to corner s + 1) and the corner before s.
const NEXT: [usize; 3] = [1, 2, 0];
const PREV: [usize; 3] = [2, 0, 1];

impl CellPores {
    /// Seals water at zero excess pressure in the pores of the grains at `position` (m, radii
    /// `radius`, m, masses `mass`, kg) in the cell of edges `h` (m).
    pub fn seal(settings: NetworkSettings, position: &[Vec2], radius: &[f64], mass: &[f64], h: Matrix2<f64>) -> Result<Self> {
        let mut s = Self {
            settings,
            radius: radius.to_vec(),
            mass: mass.to_vec(),
            position: Vec::new(),
            basis: h,
            reference: Vec::new(),
            reference_basis: h,
            edge_ends: Vec::new(),
            edge_image: Vec::new(),
            edge_vector: Vec::new(),
            edge_unit: Vec::new(),
            edge_gap: Vec::new(),
            edge_turn: Vec::new(),
            triangle_corners: Vec::new(),
            triangle_images: Vec::new(),
            triangle_pore: Vec::new(),
            triangle_edge: Vec::new(),
            triangle_reversed: Vec::new(),
            triangle_angle: Vec::new(),
            face_edge: Vec::new(),
            face_sides: Vec::new(),
            area: Vec::new(),
            polygon: Vec::new(),
            water: Vec::new(),
            pressure: Vec::new(),
            moment: Matrix2::zeros(),
            inverted: false,
            steps_since_rebuild: 0,
            rebuilds: 0,
            darcy_dissipation: 0.0,
            rebuild_energy: 0.0,
            initial_water: 0.0,
            mapped_triangles: (0, 0),
            dwater: Vec::new(),
        };
        s.build(position, h)?;
        s.measure();
        s.water = s.area.clone();
        s.pressure = vec![0.0; s.area.len()];
        s.initial_water = s.total_water();
        s.stress_moment();
        Ok(s)
    }

    pub fn settings(&self) -> &NetworkSettings {
        &self.settings
    }
    pub fn pores(&self) -> usize {
        self.area.len()
    }
    pub fn faces(&self) -> usize {
        self.face_edge.len()
    }
    pub fn triangles(&self) -> usize {
        self.triangle_corners.len()
    }
    /// Per pore: area, water (m^2), excess pressure (N/m).
    pub fn area(&self) -> &[f64] {
        &self.area
    }
    pub fn water(&self) -> &[f64] {
        &self.water
    }
    pub fn pressure(&self) -> &[f64] {
        &self.pressure
    }
    /// The water in the pores, m^2.
    pub fn total_water(&self) -> f64 {
        self.water.iter().sum()
    }
    /// The water now less the water sealed, m^2 (zero to round-off: the cell is sealed).
    pub fn water_change(&self) -> f64 {
        self.total_water() - self.initial_water
    }
    /// The pores' area: the void the network sees, m^2.
    pub fn void_area(&self) -> f64 {
        self.area.iter().sum()
    }
    /// The void-weighted mean excess pressure, N/m.
    pub fn mean_pressure(&self) -> f64 {
        let a = self.void_area();
        self.pressure.iter().zip(&self.area).map(|(u, a)| u * a).sum::<f64>() / a
    }
    /// The water's stress times the cell's area, N m (compression positive).
    pub fn moment(&self) -> Matrix2<f64> {
        self.moment
    }
    /// The water's energy, sum of 1/2 E_w (W - A)^2 / W, J (per the 2D cell: the thickness is
    /// in E_w).
    pub fn energy(&self) -> f64 {
        let ew = self.settings.bulk_modulus;
        self.water.iter().zip(&self.area).map(|(w, a)| 0.5 * ew * (w - a) * (w - a) / w).sum()
    }
    pub fn darcy_dissipation(&self) -> f64 {
        self.darcy_dissipation
    }
    pub fn rebuild_energy(&self) -> f64 {
        self.rebuild_energy
    }
    /// Network positions of the grains, m.
    pub fn positions(&self) -> &[Vec2] {
        &self.position
    }

    /// Triangulates the grains at `x` (m) in the cell `h` and makes the pores (see the module
    /// doc); the positions become the wrapped ones and the basis `h`.
    fn build(&mut self, x: &[Vec2], h: Matrix2<f64>) -> Result<()> {
        let n = x.len();
        let inverse = h.try_inverse().ok_or_else(|| Error::InvalidArgument("the cell has collapsed".into()))?;
        self.position = x
            .iter()
            .map(|p| {
                let s = inverse * p;
                p - h * Vec2::new(s.x.floor(), s.y.floor())
            })
            .collect();
        self.basis = h;
        self.reference = self.position.clone();
        self.reference_basis = h;
        // the grains and their images within a margin of the faces
        let r_max = self.radius.iter().fold(0.0f64, |a, &r| a.max(r));
        let widths = [h.determinant() / h.column(1).norm(), h.determinant() / h.column(0).norm()];
        let margin = 6.0 * r_max + 2.0 * self.settings.pore_gap;
        let m = [margin / widths[0], margin / widths[1]];
        if m[0] > 1.0 || m[1] > 1.0 {
            return Err(Error::InvalidArgument(format!(
                "the cell ({:.3e} by {:.3e} m) is too small for its pore network (a margin of {margin:.3e} m: three largest diameters and two pore gaps each way): make the sample larger",
                widths[0], widths[1]
            )));
        }
        let mut points = Vec::new();
        let mut radii = Vec::new();
        let mut grain = Vec::new();
        let mut image = Vec::new();
        for (i, &p) in self.position.iter().enumerate() {
            let s = inverse * p;
            for b in -1..=1i32 {
                for a in -1..=1i32 {
                    let (sx, sy) = (s.x + a as f64, s.y + b as f64);
                    if sx >= -m[0] && sx < 1.0 + m[0] && sy >= -m[1] && sy < 1.0 + m[1] {
                        points.push(p + h * Vec2::new(a as f64, b as f64));
                        radii.push(self.radius[i]);
                        grain.push(i as u32);
                        image.push([a, b]);
                    }
                }
            }
        }
        let tri = regular_triangulation(&points, &radii);
        if !tri.redundant.is_empty() {
            return Err(Error::InvalidArgument(format!(
                "{} grains lie inside others' power cells (heavily overlapping): no pore network",
                tri.redundant.len()
            )));
        }
        // each triangle moved so that its centroid is in the cell: its corners and images
        let canonical = |t: usize| -> ([u32; 3], [Image; 3], bool) {
            let v = tri.triangles[t];
            let c = v.iter().map(|&k| points[k as usize]).sum::<Vec2>() / 3.0;
            let s = inverse * c;
            let shift = [s.x.floor() as i32, s.y.floor() as i32];
            let corners = v.map(|k| grain[k as usize]);
            let images = v.map(|k| [image[k as usize][0] - shift[0], image[k as usize][1] - shift[1]]);
            (corners, images, shift == [0, 0])
        };
        let key_of = |corners: [u32; 3], images: [Image; 3]| {
            // start at the least corner (grain, image): the same for every rotation of the triple
            let k = (0..3).min_by_key(|&k| (corners[k], images[k])).unwrap();
            [0, 1, 2].map(|o| (corners[(k + o) % 3], images[(k + o) % 3]))
        };
        let mut kept = Vec::new();
        let mut index: HashMap<[(u32, Image); 3], u32> = HashMap::new();
        for t in 0..tri.triangles.len() {
            let (corners, images, inside) = canonical(t);
            if inside {
                index.insert(key_of(corners, images), kept.len() as u32);
                kept.push(t);
            }
        }
        // neighbours across each side (side s is opposite corner s + 2)
        let side_neighbor = [2usize, 0, 1];
        let mut neighbor = Vec::with_capacity(kept.len());
        for &t in &kept {
            let mut nb = [0u32; 3];
            for (s, slot) in nb.iter_mut().enumerate() {
                let other = tri.neighbors[t][side_neighbor[s]];
                if other == u32::MAX {
                    return Err(Error::InvalidArgument("the pore network's margin did not cover a triangle's neighbour: make the sample larger".into()));
                }
                let (c, i, _) = canonical(other as usize);
                *slot = *index
                    .get(&key_of(c, i))
                    .ok_or_else(|| Error::InvalidArgument("a triangle's periodic neighbour is missing from the network: make the sample larger".into()))?;
            }
            neighbor.push(nb);
        }
        if kept.len() != 2 * n {
            return Err(Error::InvalidArgument(format!(
                "the periodic triangulation has {} triangles, not twice the {n} grains (a torus's): the margin is too thin",
                kept.len()
            )));
        }
        // edges, each once: (i, j, j's image relative to i's), the least grain first
        let mut edge_index: HashMap<(u32, u32, Image), u32> = HashMap::new();
        self.edge_ends.clear();
        self.edge_image.clear();
        self.triangle_corners.clear();
        self.triangle_images.clear();
        self.triangle_edge.clear();
        self.triangle_reversed.clear();
        for &t in &kept {
            let (corners, images, _) = canonical(t);
            let mut te = [0u32; 3];
            let mut tr = [false; 3];
            for s in 0..3 {
                let (a, b) = (s, NEXT[s]);
                let rel = [images[b][0] - images[a][0], images[b][1] - images[a][1]];
                let (key, reversed) = if (corners[a], [0, 0]) <= (corners[b], rel) {
                    ((corners[a], corners[b], rel), false)
                } else {
                    ((corners[b], corners[a], [-rel[0], -rel[1]]), true)
                };
                let e = *edge_index.entry(key).or_insert_with(|| {
                    self.edge_ends.push([key.0, key.1]);
                    self.edge_image.push(key.2);
                    (self.edge_ends.len() - 1) as u32
                });
                te[s] = e;
                tr[s] = reversed;
            }
            self.triangle_corners.push(corners);
            self.triangle_images.push(images);
            self.triangle_edge.push(te);
            self.triangle_reversed.push(tr);
        }
        let ne = self.edge_ends.len();
        self.edge_vector = vec![Vec2::zeros(); ne];
        self.edge_unit = vec![Vec2::zeros(); ne];
        self.edge_gap = vec![0.0; ne];
        self.edge_turn = vec![0.0; ne];
        for e in 0..ne {
            let d = self.edge_now(e);
            let len = d.norm();
            self.edge_vector[e] = d;
            self.edge_unit[e] = d / len;
            self.edge_gap[e] = len - self.radius[self.edge_ends[e][0] as usize] - self.radius[self.edge_ends[e][1] as usize];
        }
        // exact corner angles
        self.triangle_angle = (0..kept.len())
            .map(|t| {
                let sides = self.side_vectors(t);
                [0, 1, 2].map(|s| {
                    let (out, back) = (sides[s], -sides[PREV[s]]);
                    out.perp(&back).atan2(out.dot(&back))
                })
            })
            .collect();
        // pores: triangles joined across wide edges (union-find; the larger index the root)
        let nt = kept.len();
        let mut parent: Vec<u32> = (0..nt as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        for (t, nb) in neighbor.iter().enumerate() {
            for (&e, &other) in self.triangle_edge[t].iter().zip(nb) {
                if self.edge_gap[e as usize] > self.settings.pore_gap {
                    let (ra, rb) = (find(&mut parent, t as u32), find(&mut parent, other));
                    if ra != rb {
                        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                        parent[lo as usize] = hi;
                    }
                }
            }
        }
        let mut pore_of_root: HashMap<u32, u32> = HashMap::new();
        self.triangle_pore = (0..nt)
            .map(|t| {
                let root = find(&mut parent, t as u32);
                let next = pore_of_root.len() as u32;
                *pore_of_root.entry(root).or_insert(next)
            })
            .collect();
        let np = pore_of_root.len();
        if np < 2 {
            return Err(Error::InvalidArgument(format!(
                "the pore network of the cell is one pore (every gap wider than pore_gap = {:e} m): no network to compare",
                self.settings.pore_gap
            )));
        }
        // faces: the edges with different pores on their two sides
        let mut sides = vec![[u32::MAX; 2]; ne];
        for t in 0..nt {
            for s in 0..3 {
                sides[self.triangle_edge[t][s] as usize][self.triangle_reversed[t][s] as usize] = self.triangle_pore[t];
            }
        }
        self.face_edge.clear();
        self.face_sides.clear();
        for (e, sd) in sides.iter().enumerate() {
            if sd[0] != sd[1] {
                self.face_edge.push(e as u32);
                self.face_sides.push(*sd);
            }
        }
        self.area = vec![0.0; np];
        self.polygon = vec![0.0; np];
        self.steps_since_rebuild = 0;
        self.inverted = false;
        self.rebuilds += 1;
        Ok(())
    }

    /// Edge e's vector i -> j on the network positions, m.
    #[inline(always)]
    fn edge_now(&self, e: usize) -> Vec2 {
        let [i, j] = self.edge_ends[e];
        let im = self.edge_image[e];
        self.position[j as usize] - self.position[i as usize] + self.basis * Vec2::new(im[0] as f64, im[1] as f64)
    }

    /// The three sides of triangle t as vectors (corner s to s + 1), m.
    #[inline(always)]
    fn side_vectors(&self, t: usize) -> [Vec2; 3] {
        [0, 1, 2].map(|s| {
            let v = self.edge_vector[self.triangle_edge[t][s] as usize];
            if self.triangle_reversed[t][s] {
                -v
            } else {
                v
            }
        })
    }

    /// Per pore, its area and polygon area on the current edges; whether a triangle turned over.
    fn measure(&mut self) {
        self.area.iter_mut().for_each(|a| *a = 0.0);
        self.polygon.iter_mut().for_each(|a| *a = 0.0);
        let mut inverted = false;
        for t in 0..self.triangle_corners.len() {
            let (twice, void) = self.triangle_void(t);
            inverted |= twice <= 0.0;
            let k = self.triangle_pore[t] as usize;
            self.polygon[k] += 0.5 * twice;
            self.area[k] += void;
        }
        self.inverted = inverted;
    }

    /// Triangle t on the current edges: twice its area and its void (the area less its
    /// corners' disk sectors, the corner angles from the tracked edge angles), m^2.
    #[inline(always)]
    fn triangle_void(&self, t: usize) -> (f64, f64) {
        let sides = self.side_vectors(t);
        let twice = sides[0].perp(&(-sides[2]));
        let te = self.triangle_edge[t];
        let mut sectors = 0.0;
        for s in 0..3 {
            let r = self.radius[self.triangle_corners[t][s] as usize];
            let angle = self.triangle_angle[t][s] + self.edge_turn[te[PREV[s]] as usize] - self.edge_turn[te[s] as usize];
            sectors += 0.5 * r * r * angle;
        }
        (twice, 0.5 * twice - sectors)
    }

    /// The water's stress moment on the current pressures (see the module doc).
    fn stress_moment(&mut self) {
        let diagonal: f64 = self.pressure.iter().zip(&self.polygon).map(|(u, p)| u * p).sum();
        let mut m = Matrix2::identity() * diagonal;
        for (f, &e) in self.face_edge.iter().enumerate() {
            let [l, r] = self.face_sides[f];
            let jump = self.pressure[l as usize] - self.pressure[r as usize];
            let [i, j] = self.edge_ends[e as usize];
            let h = 0.5 * (self.radius[j as usize].powi(2) - self.radius[i as usize].powi(2));
            let u = self.edge_unit[e as usize];
            let perp = Vec2::new(-u.y, u.x);
            m -= (perp * u.transpose()) * (jump * h);
        }
        self.moment = m;
    }

    /// The network positions for the grains now at `x` in the cell `h`, after a step that
    /// mapped the cell by `map` (see the module doc).
    fn follow(&mut self, x: &[Vec2], h: Matrix2<f64>, map: Matrix2<f64>) {
        self.basis = map * self.basis;
        let inverse = h.try_inverse().unwrap_or_else(Matrix2::identity);
        for (y, &xi) in self.position.iter_mut().zip(x) {
            let s = inverse * (map * *y - xi);
            *y = xi + h * Vec2::new(s.x.round(), s.y.round());
        }
    }

    /// Whether the network must be rebuilt before this step's pressures (see the module doc).
    fn needs_rebuild(&self) -> bool {
        if self.inverted || self.steps_since_rebuild >= self.settings.rebuild_interval {
            return true;
        }
        let map = self.basis * self.reference_basis.try_inverse().unwrap_or_else(Matrix2::identity);
        let d2 = self.settings.rebuild_displacement * self.settings.rebuild_displacement;
        self.position.iter().zip(&self.reference).any(|(y, r)| (y - map * r).norm_squared() > d2)
    }

    /// One step: follows the grains at `x` (m; the cell `h`, mapped by `map` this step),
    /// rebuilds when due, updates the pores' areas and pressures, adds the water's forces to
    /// `force` (N) and its stress moment, and moves the water by Darcy flow over `dt` (s). An
    /// error names the pore whose pressure is not finite.
    pub fn step(&mut self, x: &[Vec2], h: Matrix2<f64>, map: Matrix2<f64>, dt: f64, force: &mut [Vec2]) -> Result<()> {
        self.follow(x, h, map);
        self.advance_edges();
        self.measure();
        if self.needs_rebuild() {
            self.rebuild(x, h)?;
            // new pores may be smaller, so stiffer on their grains: the step is checked again
            for limit in self.limits() {
                if dt > limit.dt_max {
                    return Err(Error::Unstable(format!(
                        "after rebuild {} of the pore network, {} allows dt <= {:.4e} s, and dt is {dt:.4e} s: run with a smaller step (simulation.dt, or dt = \"auto\" with a smaller dt_safety)",
                        self.rebuilds, limit.name, limit.dt_max
                    )));
                }
            }
        }
        self.update_pressure()?;
        self.push(force);
        self.stress_moment();
        self.flow(dt);
        self.steps_since_rebuild += 1;
        Ok(())
    }

    /// The forces (added to `force`, N) and the stress at the current state, without moving.
    pub fn evaluate(&mut self, force: &mut [Vec2]) -> Result<()> {
        self.update_pressure()?;
        self.push(force);
        self.stress_moment();
        Ok(())
    }

    fn advance_edges(&mut self) {
        for e in 0..self.edge_ends.len() {
            let d = self.edge_now(e);
            let len = d.norm();
            let inv = 1.0 / len;
            self.edge_turn[e] += rotation_angle(self.edge_unit[e], d, inv);
            self.edge_vector[e] = d;
            self.edge_unit[e] = d * inv;
            let [i, j] = self.edge_ends[e];
            self.edge_gap[e] = len - self.radius[i as usize] - self.radius[j as usize];
        }
    }

    fn update_pressure(&mut self) -> Result<()> {
        let ew = self.settings.bulk_modulus;
        for k in 0..self.area.len() {
            let u = ew * (self.water[k] - self.area[k]) / self.water[k];
            if !u.is_finite() || !(self.area[k] > 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "pore {k} of the cell's network has area {:e} m^2 and water {:e} m^2 (pressure {u:e} N/m): the water's stiffness or the step is too large for the grains",
                    self.area[k], self.water[k]
                )));
            }
            self.pressure[k] = u;
        }
        Ok(())
    }

    /// The water's forces on the grains: minus its energy's gradient, face by face.
    fn push(&self, force: &mut [Vec2]) {
        for (f, &e) in self.face_edge.iter().enumerate() {
            let e = e as usize;
            let [l, r] = self.face_sides[f];
            let jump = self.pressure[l as usize] - self.pressure[r as usize];
            let (push, on) = self.face_push(e, jump);
            let [i, j] = self.edge_ends[e];
            force[i as usize] += push * on[0];
            force[j as usize] += push * on[1];
        }
    }

    /// Face on edge e with pressure jump U_L - U_R: its push (U_L - U_R) J(w), N/m, and what
    /// multiplies it into the force on i and on j, m (`pore::faces::Faces::face_push` with the
    /// gradient force).
    #[inline(always)]
    fn face_push(&self, e: usize, jump: f64) -> (Vec2, [f64; 2]) {
        let n = self.edge_unit[e];
        let [i, j] = self.edge_ends[e];
        let (ri, rj) = (self.radius[i as usize], self.radius[j as usize]);
        let g = self.edge_gap[e];
        let scale = 0.5 * g / (g + ri + rj);
        (Vec2::new(n.y, -n.x) * jump, [ri + scale * (g + 2.0 * rj), rj + scale * (g + 2.0 * ri)])
    }

    /// Explicit Darcy flow across the faces over `dt`, with its dissipation.
    fn flow(&mut self, dt: f64) {
        let s = self.settings;
        let dt_ew = dt / s.bulk_modulus;
        let mut dwater = std::mem::take(&mut self.dwater);
        dwater.clear();
        dwater.resize(self.water.len(), 0.0);
        for (f, &e) in self.face_edge.iter().enumerate() {
            let [l, r] = self.face_sides[f];
            let k = if self.edge_gap[e as usize] <= s.contact_gap { s.permeability_contact } else { s.permeability_open };
            let q = darcy_transfer(dt_ew, k, coupling_area(&self.water, &self.area, l, r), self.pressure[l as usize] - self.pressure[r as usize]);
            dwater[l as usize] -= q;
            dwater[r as usize] += q;
        }
        let ew = s.bulk_modulus;
        for (k, dw) in dwater.iter().enumerate() {
            let u = self.pressure[k];
            self.darcy_dissipation -= u * (1.0 - u / (2.0 * ew)) * dw;
            self.water[k] += dw;
        }
        self.dwater = dwater;
    }

    /// The water's stability limits on the step: its stiffness on the grain it holds hardest
    /// (E_w sum over its pores of |dA/dx|^2 / W, against the grain's mass) and the explicit
    /// flow's largest pore relaxation rate.
    pub fn limits(&self) -> Vec<crate::timestep::StabilityLimit> {
        use crate::timestep::StabilityLimit;
        let k = self.grain_stiffness();
        let m = &self.mass;
        let mut limits = Vec::new();
        if let Some(i) = (0..k.len()).filter(|&i| k[i] > 0.0).min_by(|&a, &b| (m[a] / k[a]).total_cmp(&(m[b] / k[b]))) {
            limits.push(StabilityLimit::new(
                format!("the pore network's water stiffness on grain {i} (E_w sum |dA/dx|^2 / W over its pores)"),
                k[i],
                m[i],
                0.0,
            ));
        }
        limits.push(StabilityLimit::rate("the pore network's explicit flow (its largest pore relaxation rate)", self.flow_rate_bound()));
        limits
    }

    /// Rebuilds on the grains at `x` in the cell `h`, mapping the water (see the module doc).
    /// The old triangles and edges are found by their grains and images, the images carried
    /// into the new basis (the cell's edges now, which a flip may have changed: the old basis
    /// is the new one times an integer matrix) and to the grains' new positions (wrapped into
    /// the cell: each moved by a lattice vector).
    /// On an error (a network that cannot be built) the network is left unusable: the test
    /// ends there.
    fn rebuild(&mut self, x: &[Vec2], h: Matrix2<f64>) -> Result<()> {
        // the pressures of the water and areas now (the last step's are before its flow)
        self.update_pressure()?;
        let energy_before = self.energy();
        let water_before = self.total_water();
        let old_pressure = std::mem::take(&mut self.pressure);
        let old_basis = self.basis;
        let old_position = self.position.clone();
        let old_triangles: Vec<([u32; 3], [Image; 3], f64)> = (0..self.triangle_corners.len())
            .map(|t| (self.triangle_corners[t], self.triangle_images[t], old_pressure[self.triangle_pore[t] as usize]))
            .collect();
        let mut old_edges: Vec<([u32; 2], Image, f64)> = Vec::new();
        for t in 0..self.triangle_corners.len() {
            for &e in &self.triangle_edge[t] {
                let e = e as usize;
                old_edges.push((self.edge_ends[e], self.edge_image[e], old_pressure[self.triangle_pore[t] as usize]));
            }
        }
        self.build(x, h)?;
        let inverse = h.try_inverse().unwrap_or_else(Matrix2::identity);
        let change = (inverse * old_basis).map(f64::round);
        // each grain's old position is its new one plus h times this
        let moved: Vec<Image> = old_position
            .iter()
            .zip(&self.position)
            .map(|(old, new)| {
                let s = inverse * (old - new);
                [s.x.round() as i32, s.y.round() as i32]
            })
            .collect();
        let carry = |g: u32, im: Image| {
            let v = change * Vec2::new(im[0] as f64, im[1] as f64);
            let w = moved[g as usize];
            [v.x as i32 + w[0], v.y as i32 + w[1]]
        };
        let mut by_triangle: HashMap<[(u32, Image); 3], f64> = HashMap::new();
        for (corners, images, u) in old_triangles {
            let carried = [0, 1, 2].map(|c| carry(corners[c], images[c]));
            by_triangle.insert(relative_key(corners, carried), u);
        }
        let mut by_edge: HashMap<(u32, u32, Image), (f64, u32)> = HashMap::new();
        for ([i, j], image, u) in old_edges {
            // j at i's image plus `image`: carried, relative to i's carried position
            let (ci, cj) = (carry(i, [0, 0]), carry(j, image));
            let entry = by_edge.entry((i, j, [cj[0] - ci[0], cj[1] - ci[1]])).or_insert((0.0, 0));
            entry.0 += u;
            entry.1 += 1;
        }
        self.advance_edges();
        self.measure();
        let mut matched = 0u64;
        let ew = self.settings.bulk_modulus;
        let np = self.area.len();
        let mut weighted = vec![0.0; np];
        let mut weight = vec![0.0; np];
        for t in 0..self.triangle_corners.len() {
            let u = match by_triangle.get(&relative_key(self.triangle_corners[t], self.triangle_images[t])) {
                Some(&u) => {
                    matched += 1;
                    u
                }
                None => {
                    let (mut sum, mut count) = (0.0, 0u32);
                    for &edge in &self.triangle_edge[t] {
                        let ee = edge as usize;
                        if let Some(&(s, c)) = by_edge.get(&(self.edge_ends[ee][0], self.edge_ends[ee][1], self.edge_image[ee])) {
                            sum += s;
                            count += c;
                        }
                    }
                    if count > 0 {
                        sum / count as f64
                    } else {
                        old_pressure.iter().sum::<f64>() / old_pressure.len() as f64
                    }
                }
            };
            // the triangle's void on the current positions, for the weight
            let (_, void) = self.triangle_void(t);
            let k = self.triangle_pore[t] as usize;
            weighted[k] += void * u;
            weight[k] += void;
        }
        self.water = (0..np).map(|k| self.area[k] / (1.0 - weighted[k] / weight[k] / ew)).collect();
        let excess = self.total_water() - water_before;
        let area = self.void_area();
        for k in 0..np {
            self.water[k] -= excess * self.area[k] / area;
        }
        self.pressure = vec![0.0; np];
        self.update_pressure()?;
        self.rebuild_energy += self.energy() - energy_before;
        self.mapped_triangles = (matched, self.triangle_corners.len() as u64);
        Ok(())
    }

    /// Per grain, the water's stiffness on it, N/m: E_w sum over its pores of |dA_K/dx|^2 / W_K
    /// (what the stable step must resolve: a grain on the springs its pores are).
    pub fn grain_stiffness(&self) -> Vec<f64> {
        let mut s: std::collections::BTreeMap<(u32, u32), Vec2> = Default::default();
        for (f, &e) in self.face_edge.iter().enumerate() {
            let (push, on) = self.face_push(e as usize, 1.0);
            let [l, r] = self.face_sides[f];
            for (end, factor) in self.edge_ends[e as usize].iter().zip(on) {
                *s.entry((*end, l)).or_insert(Vec2::zeros()) += push * factor;
                *s.entry((*end, r)).or_insert(Vec2::zeros()) -= push * factor;
            }
        }
        let mut k = vec![0.0; self.radius.len()];
        for ((g, pore), v) in s {
            k[g as usize] += self.settings.bulk_modulus * v.norm_squared() / self.water[pore as usize];
        }
        k
    }

    /// The explicit flow's largest relaxation rate, 1/s: dt must stay below its inverse.
    pub fn flow_rate_bound(&self) -> f64 {
        let s = self.settings;
        let mut d = vec![0.0; self.area.len()];
        for (f, &e) in self.face_edge.iter().enumerate() {
            let [l, r] = self.face_sides[f];
            let k = if self.edge_gap[e as usize] <= s.contact_gap { s.permeability_contact } else { s.permeability_open };
            let a = coupling_area(&self.water, &self.area, l, r);
            d[l as usize] += k * a / self.area[l as usize];
            d[r as usize] += k * a / self.area[r as usize];
        }
        d.into_iter().fold(0.0, f64::max)
    }
}

/// A triangle's key independent of where it sits: its corners with the images relative to
/// the least one's, from the least one on.
fn relative_key(corners: [u32; 3], images: [Image; 3]) -> [(u32, Image); 3] {
    let k = (0..3).min_by_key(|&k| (corners[k], images[k])).unwrap();
    let base = images[k];
    [0, 1, 2].map(|o| {
        let m = (k + o) % 3;
        (corners[m], [images[m][0] - base[0], images[m][1] - base[1]])
    })
}

#[cfg(test)]
mod tests;
