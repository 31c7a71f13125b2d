//! Pore faces: the triangulation edges that separate two different pores, or a pore and the
//! outside. A step works on faces only, not on triangles: pore areas, pressure forces and Darcy
//! fluxes are all sums over faces.
//!
//! Why this is exact. Take a face i -> j (i < j) with direction w, the pore L on its left and R
//! on its right (either may be the outside).
//! - **Area.** The void of a triangle is its area minus the sectors 1/2 theta r^2 at its
//!   corners. Summed over a pore's triangles, the area is the shoelace sum
//!   1/2 (x_i - o) x (x_j - o) over its boundary sides (interior sides cancel), and each corner
//!   angle is a difference of side direction angles: with a_f the direction angle of face f, the
//!   sectors are sum_f (+-) h_f a_f + a constant, h_f = 1/2 (r_j^2 - r_i^2) (the angle enters
//!   corner i with - and corner j with +). So a pore's area is a constant fixed at the rebuild
//!   (from the exact triangle voids) plus sum over its faces of
//!   +- [1/2 (x_i - o) x (x_j - o) - h_f a_f], + on the face's left, - on its right. A face inside
//!   one pore (a merged wide gap) contributes nothing and is not tracked at all.
//! - **Force (Eq. 3).** The arc integral of r n at corner i between two sides is
//!   r_i J(u_out - u_in) with J(u) = (u_y, -u_x); summing the corners of all pores, each face
//!   pushes both its particles by r (U_L - U_R) J(w): toward the low-pressure side, and exactly
//!   zero under equal pressure.
//! - **Flow (Eqs. 8-11).** Each face with different pores on its sides is a Darcy link.
//!
//! Faces `0..internal` are grain faces between two pores (no outside, no frame edge): the hot
//! loops run over them without a branch. The rest (free surface, frame) are few.

use super::network::{Topology, OUTSIDE};
use crate::lanes::{Lanes, NoLanes, Simd, MAX_LANES};
use crate::particles::Particles;
use crate::Vec2;

/// The faces of a pore network, structure of arrays, in edge order.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Faces {
    /// The two particles, i < j.
    pub ends: Vec<[u32; 2]>,
    /// Pore on the left and on the right of i -> j ([`OUTSIDE`] only past `internal`).
    pub sides: Vec<[u32; 2]>,
    /// r_i, r_j, m.
    pub radius: Vec<[f64; 2]>,
    /// 1/2 (r_j^2 - r_i^2), m^2: the area's sensitivity to the face's direction angle.
    pub half_r2_diff: Vec<f64>,
    /// r_i + r_j, m.
    pub reach: Vec<f64>,
    /// Gap between the two disks, |x_j - x_i| - r_i - r_j, on the current positions, m.
    pub gap: Vec<f64>,
    /// Direction angle of i -> j (unwrapped, tracked), rad.
    pub angle: Vec<f64>,
    /// Unit vector i -> j on the current positions.
    pub unit: Vec<Vec2>,
    /// Whether both particles are frame particles (permeability k3).
    pub frame: Vec<bool>,
    /// Number of internal grain faces (the first ones).
    pub internal: usize,
}

impl Faces {
    /// The faces of `topo` on the current positions, with exact direction angles.
    pub fn build(topo: &Topology, p: &Particles) -> Self {
        let mut sides = vec![[OUTSIDE, OUTSIDE]; topo.edges.len()];
        for (k, &t) in topo.pore_triangles.iter().enumerate() {
            let pore = topo.triangle_pore[t as usize];
            for s in 0..3 {
                // a side running along its edge (i -> j) has the triangle on the edge's left
                let e = topo.side_edge[k][s] as usize;
                sides[e][topo.side_reversed[k][s] as usize] = pore;
            }
        }
        let first_frame = p.first_frame() as u32;
        let is_face = |e: usize| sides[e][0] != sides[e][1];
        let is_internal = |e: usize| sides[e][0] != OUTSIDE && sides[e][1] != OUTSIDE && topo.edges[e][0] < first_frame;
        // internal faces first; each range in particle order (the particles are in space order,
        // so the gathers and scatters of neighbouring faces touch neighbouring memory)
        let mut order: Vec<usize> = (0..topo.edges.len()).filter(|&e| is_face(e)).collect();
        order.sort_unstable_by_key(|&e| (!is_internal(e), topo.edges[e]));
        let mut f = Faces::default();
        for e in order {
            let [i, j] = topo.edges[e];
            let (ri, rj) = (p.radius[i as usize], p.radius[j as usize]);
            let d = p.position[j as usize] - p.position[i as usize];
            let len = d.norm();
            f.ends.push([i, j]);
            f.sides.push(sides[e]);
            f.radius.push([ri, rj]);
            f.half_r2_diff.push(0.5 * (rj * rj - ri * ri));
            f.reach.push(ri + rj);
            f.angle.push(d.y.atan2(d.x));
            f.unit.push(d / len);
            f.gap.push(len - ri - rj);
            f.frame.push(i >= first_frame);
            if is_internal(e) {
                f.internal += 1;
            }
        }
        f
    }

    pub fn len(&self) -> usize {
        self.ends.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// Advances faces `range` to the current positions, in order, and gives each one's pores
    /// (left, right) and contribution to the area of the pore on its left (the negative goes to
    /// the right), m^2, shoelace about `origin`, to `out` in face order. With `lanes` other
    /// than scalar, a few faces at a time in SIMD lanes, to the same bits ([`advance_lanes`]).
    #[inline(always)]
    pub fn advance_range(&mut self, range: std::ops::Range<usize>, p: &Particles, origin: Vec2, lanes: Simd, mut out: impl FnMut([u32; 2], f64)) {
        let r = range.clone();
        let sides = &self.sides[r.clone()];
        let slices = FaceSlices {
            ends: &self.ends[r.clone()],
            reach: &self.reach[r.clone()],
            half_r2_diff: &self.half_r2_diff[r.clone()],
            angle: &mut self.angle[r.clone()],
            gap: &mut self.gap[r.clone()],
            unit: &mut self.unit[r],
        };
        advance_slices(slices, p, origin, lanes, |k, c| out(sides[k], c));
    }

    /// [`Self::advance_range`] for every internal face, in parallel chunks, each contribution
    /// into `contribution` (one per internal face).
    pub fn advance_internal_in_parallel(&mut self, p: &Particles, origin: Vec2, contribution: &mut [f64], lanes: Simd) {
        use rayon::prelude::*;
        const CHUNK: usize = 4096;
        let n = self.internal;
        let (ends, reach, half_r2_diff) = (&self.ends[..n], &self.reach[..n], &self.half_r2_diff[..n]);
        (
            self.angle[..n].par_chunks_mut(CHUNK),
            self.gap[..n].par_chunks_mut(CHUNK),
            self.unit[..n].par_chunks_mut(CHUNK),
            contribution.par_chunks_mut(CHUNK),
            ends.par_chunks(CHUNK),
            reach.par_chunks(CHUNK),
            half_r2_diff.par_chunks(CHUNK),
        )
            .into_par_iter()
            .for_each(|(angle, gap, unit, out, ends, reach, half_r2_diff)| {
                advance_slices(FaceSlices { ends, reach, half_r2_diff, angle, gap, unit }, p, origin, lanes, |k, c| out[k] = c);
            });
    }

    /// The same contribution without advancing (the exact state after a rebuild).
    pub fn contribution(&self, k: usize, p: &Particles, origin: Vec2) -> f64 {
        let [i, j] = self.ends[k];
        let xi = p.position[i as usize];
        0.5 * (xi - origin).perp(&(p.position[j as usize] - xi)) - self.half_r2_diff[k] * self.angle[k]
    }

    /// Adds `value` to the pore on face `k`'s left and subtracts it from the one on its
    /// right, skipping the outside.
    #[inline(always)]
    pub fn add_across(&self, k: usize, value: f64, per_pore: &mut [f64]) {
        let [l, r] = self.sides[k];
        if l != OUTSIDE {
            per_pore[l as usize] += value;
        }
        if r != OUTSIDE {
            per_pore[r as usize] -= value;
        }
    }

    /// How much of face `k`'s gap segment each of its grains carries: g / 2L and the lengths
    /// (g + 2 r_j, g + 2 r_i) it multiplies (m) for i and j. The motion of the gap segment (the
    /// straight part of i -> j outside both disks) adds to the area of the pore on its left at
    /// the sweep rate -(g / 2L) ((g + 2 r_j) v_i.n + (g + 2 r_i) v_j.n), n the left normal (a
    /// pore's area changes by its arcs' sweep, what Eq. 3's force works through, plus these):
    /// these are the weights of the two normal velocities in it, and of the pressure jump in the
    /// gap's share of the energy-gradient force ([`Self::face_push`]). (The common factor
    /// stays apart: multiplied into both lengths, the pore stage is slower.)
    #[inline(always)]
    fn gap_shares(&self, k: usize) -> (f64, [f64; 2]) {
        let [ri, rj] = self.radius[k];
        let g = self.gap[k];
        (0.5 * g / (g + ri + rj), [g + 2.0 * rj, g + 2.0 * ri])
    }

    /// Face `k`'s pressure force on its grains, added to `force` (and with `GAP` its gap
    /// share to `gap_force`): see [`Self::face_push`].
    #[inline(always)]
    pub fn push_face<const GAP: bool, const GRADIENT: bool>(&self, k: usize, pressure_jump: f64, force: &mut [Vec2], gap_force: &mut [Vec2]) {
        self.face_push::<GAP, GRADIENT>(k, pressure_jump).add::<GAP>(self.ends[k], force, gap_force);
    }

    /// Face `k`'s pressure force on its grains, as numbers (the push (U_L - U_R) J(w), N/m, with
    /// `pressure_jump` = U_L - U_R, and what multiplies it into the force on i and on j, m):
    /// - **Eq. 3**, summed over the face's corners: r_i and r_j.
    /// - With `GAP`, also what the gap segment would add to it for the energy gradient, into
    ///   `gap_force`: the face's power on its gap segment at any velocities v is then
    ///   gap_force_i . v_i + gap_force_j . v_j, = (U_L - U_R) times the sweep rate
    ///   ([`Self::gap_shares`]).
    /// - With `GRADIENT`, minus the gradient of the water's energy: Eq. 3's arc force plus the
    ///   gap segment's share, (r_i + (g/2L)(g + 2 r_j)) and (r_j + (g/2L)(g + 2 r_i)). Its power
    ///   on the grains is then exactly the rate at which the pressure difference changes the two
    ///   pores' areas.
    #[inline(always)]
    pub fn face_push<const GAP: bool, const GRADIENT: bool>(&self, k: usize, pressure_jump: f64) -> FacePush {
        let n = self.unit[k];
        let push = Vec2::new(n.y, -n.x) * pressure_jump;
        let [ri, rj] = self.radius[k];
        if GRADIENT {
            let (scale, [si, sj]) = self.gap_shares(k);
            FacePush { push, on: [ri + scale * si, rj + scale * sj], gap: [0.0; 2] }
        } else if GAP {
            let (scale, [si, sj]) = self.gap_shares(k);
            FacePush { push, on: [ri, rj], gap: [scale * si, scale * sj] }
        } else {
            FacePush { push, on: [ri, rj], gap: [0.0; 2] }
        }
    }

    /// Permeability of grain face `k` by its current gap: k2 within `contact_gap`, else k1.
    /// Without a branch: which of the two it is changes from face to face unpredictably.
    #[inline(always)]
    pub fn grain_permeability(&self, k: usize, contact_gap: f64, open: f64, contact: f64) -> f64 {
        let touching = (self.gap[k] <= contact_gap) as u8 as f64;
        open + (contact - open) * touching
    }
}

/// A face's pressure force, to be added later (see [`Faces::face_push`]).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct FacePush {
    /// (U_L - U_R) J(w), N/m.
    pub push: Vec2,
    /// Its multipliers into the force on i and on j, m.
    pub on: [f64; 2],
    /// Its multipliers into the gap forces of i and j, m (`GAP` only).
    pub gap: [f64; 2],
}

impl FacePush {
    /// Adds it to the face's grains `ends` (i, j), and with `GAP` its gap share to `gap_force`.
    #[inline(always)]
    pub fn add<const GAP: bool>(&self, ends: [u32; 2], force: &mut [Vec2], gap_force: &mut [Vec2]) {
        let [i, j] = ends.map(|x| x as usize);
        force[i] += self.push * self.on[0];
        force[j] += self.push * self.on[1];
        if GAP {
            gap_force[i] += self.push * self.gap[0];
            gap_force[j] += self.push * self.gap[1];
        }
    }
}

/// A run of faces' constant and advanced arrays.
struct FaceSlices<'a> {
    ends: &'a [[u32; 2]],
    reach: &'a [f64],
    half_r2_diff: &'a [f64],
    angle: &'a mut [f64],
    gap: &'a mut [f64],
    unit: &'a mut [Vec2],
}

/// Advances every face of `f` in order, giving `out(k, contribution)` in order: `lanes` wide
/// where the processor runs it (the AVX2 loop compiled for AVX2), one at a time otherwise.
#[inline(always)]
fn advance_slices(f: FaceSlices<'_>, p: &Particles, origin: Vec2, lanes: Simd, out: impl FnMut(usize, f64)) {
    match lanes {
        #[cfg(target_arch = "x86_64")]
        Simd::Sse2 => advance_slices_in::<crate::lanes::F64x2>(f, p, origin, out),
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(f: FaceSlices<'_>, p: &Particles, origin: Vec2, out: impl FnMut(usize, f64)) {
                advance_slices_in::<crate::lanes::F64x4>(f, p, origin, out)
            }
            // SAFETY: the AVX2 loops run only where the processor has AVX2 (`Simd::available`,
            // checked when they were chosen).
            unsafe { avx2(f, p, origin, out) }
        }
        _ => advance_slices_in::<NoLanes>(f, p, origin, out),
    }
}

#[inline(always)]
fn advance_slices_in<V: Lanes>(mut f: FaceSlices<'_>, p: &Particles, origin: Vec2, mut out: impl FnMut(usize, f64)) {
    let n = f.ends.len();
    let mut k = 0;
    if V::WIDTH > 1 {
        while k + V::WIDTH <= n {
            let c = advance_lanes::<V>(&mut f, k, p, origin);
            for (l, &c) in c.iter().enumerate().take(V::WIDTH) {
                out(k + l, c);
            }
            k += V::WIDTH;
        }
    }
    for k in k..n {
        out(k, advance_face(f.ends[k], f.reach[k], f.half_r2_diff[k], &mut f.angle[k], &mut f.gap[k], &mut f.unit[k], p, origin));
    }
}

/// [`advance_face`] of faces `k0 .. k0 + V::WIDTH` of `f` together, with its operations in
/// its order lane by lane (so the same bits); the rotation angle of a lane that turned by
/// 1e-3 rad or more in the step is its atan2, one lane at a time.
#[inline(always)]
fn advance_lanes<V: Lanes>(f: &mut FaceSlices<'_>, k0: usize, p: &Particles, origin: Vec2) -> [f64; MAX_LANES] {
    let (mut a, mut b) = ([[0.0; MAX_LANES]; 4], [[0.0; MAX_LANES]; 4]);
    let (mut reach, mut half, mut ux, mut uy) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES]);
    for l in 0..V::WIDTH {
        let [i, j] = f.ends[k0 + l];
        let (xi, xj) = (p.position[i as usize], p.position[j as usize]);
        (a[0][l], a[1][l], b[0][l], b[1][l]) = (xi.x, xi.y, xj.x, xj.y);
        (reach[l], half[l]) = (f.reach[k0 + l], f.half_r2_diff[k0 + l]);
        (ux[l], uy[l]) = (f.unit[k0 + l].x, f.unit[k0 + l].y);
    }
    let (xix, xiy) = (V::load(&a[0]), V::load(&a[1]));
    let dx = V::load(&b[0]).sub(xix);
    let dy = V::load(&b[1]).sub(xiy);
    // (nalgebra's norm: sqrt(0 + (x x + y y)), the same bits as sqrt(x x + y y))
    let len = dx.mul(dx).add(dy.mul(dy)).sqrt();
    let inv = V::splat(1.0).div(len);
    let (ux, uy) = (V::load(&ux), V::load(&uy));
    // rotation_angle: the cross and dot products of the old unit vector and the new branch
    let cross = ux.mul(dy).sub(uy.mul(dx));
    let sine = cross.mul(inv);
    let s2 = sine.mul(sine);
    let series = sine.mul(V::splat(1.0).add(s2.mul(V::splat(1.0 / 6.0).add(s2.mul(V::splat(3.0 / 40.0))))));
    let dot = ux.mul(dx).add(uy.mul(dy));
    let (mut sine_l, mut series_l, mut cross_l, mut dot_l) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES]);
    sine.store(&mut sine_l);
    series.store(&mut series_l);
    cross.store(&mut cross_l);
    dot.store(&mut dot_l);
    let mut angle = [0.0; MAX_LANES];
    for l in 0..V::WIDTH {
        let turn = if sine_l[l].abs() < 1e-3 { series_l[l] } else { cross_l[l].atan2(dot_l[l]) };
        angle[l] = f.angle[k0 + l] + turn;
    }
    let gap = len.sub(V::load(&reach));
    let (nx, ny) = (dx.mul(inv), dy.mul(inv));
    // 0.5 (x_i - o) x d - 1/2 (r_j^2 - r_i^2) angle
    let shoelace = V::splat(0.5).mul(xix.sub(V::splat(origin.x)).mul(dy).sub(xiy.sub(V::splat(origin.y)).mul(dx)));
    let contribution = shoelace.sub(V::load(&half).mul(V::load(&angle)));
    let (mut gap_l, mut nx_l, mut ny_l, mut c) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES]);
    gap.store(&mut gap_l);
    nx.store(&mut nx_l);
    ny.store(&mut ny_l);
    contribution.store(&mut c);
    for l in 0..V::WIDTH {
        f.angle[k0 + l] = angle[l];
        f.gap[k0 + l] = gap_l[l];
        f.unit[k0 + l] = Vec2::new(nx_l[l], ny_l[l]);
    }
    c
}

/// Face i -> j (`ends`) advanced to the current positions: its direction angle, gap and unit
/// vector; returns its area contribution (see [`Faces::advance_range`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn advance_face(ends: [u32; 2], reach: f64, half_r2_diff: f64, angle: &mut f64, gap: &mut f64, unit: &mut Vec2, p: &Particles, origin: Vec2) -> f64 {
    let [i, j] = ends;
    let xi = p.position[i as usize];
    let d = p.position[j as usize] - xi;
    let len = d.norm();
    let inv = 1.0 / len;
    *angle += rotation_angle(*unit, d, inv);
    *gap = len - reach;
    *unit = d * inv;
    0.5 * (xi - origin).perp(&d) - half_r2_diff * *angle
}

/// Rotation angle from the unit vector `prev` to `now` (of inverse length `inv_now`): asin of
/// the normalised cross product by its series (exact to round-off below 1e-3 rad), atan2
/// beyond. No division.
#[inline(always)]
pub(crate) fn rotation_angle(prev: Vec2, now: Vec2, inv_now: f64) -> f64 {
    let sine = prev.perp(&now) * inv_now;
    // (a rotation near pi in one step is impossible: the guard stops any particle crossing a
    // tenth of its radius per step)
    if sine.abs() < 1e-3 {
        let s2 = sine * sine;
        sine * (1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0)))
    } else {
        prev.perp(&now).atan2(prev.dot(&now))
    }
}
