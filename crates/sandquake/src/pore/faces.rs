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

    /// Advances face `k` to the current positions and returns its contribution to the area of
    /// the pore on its left (the negative goes to the right), m^2, shoelace about `origin`.
    #[inline(always)]
    pub fn advance(&mut self, k: usize, p: &Particles, origin: Vec2) -> f64 {
        advance_face(self.ends[k], self.reach[k], self.half_r2_diff[k], &mut self.angle[k], &mut self.gap[k], &mut self.unit[k], p, origin)
    }

    /// [`Self::advance`] for every internal face, in parallel chunks, each contribution into
    /// `contribution` (one per internal face).
    pub fn advance_internal_in_parallel(&mut self, p: &Particles, origin: Vec2, contribution: &mut [f64]) {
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
            .for_each(|(angle, gap, unit, out, ends, reach, h)| {
                for k in 0..angle.len() {
                    out[k] = advance_face(ends[k], reach[k], h[k], &mut angle[k], &mut gap[k], &mut unit[k], p, origin);
                }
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

/// Face i -> j (`ends`) advanced to the current positions: its direction angle, gap and unit
/// vector; returns its area contribution (see [`Faces::advance`]).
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
