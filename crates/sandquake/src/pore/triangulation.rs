//! Regular (radius-weighted) triangulation of disk centres, by incremental Bowyer-Watson
//! insertion with exact predicates.
//!
//! Each centre p with radius r is lifted to (x, y, |p|^2 - r^2); the regular triangulation is the
//! projection of the lower convex hull of the lifted points, so its triangles follow the power
//! (Laguerre) diagram of the disks: an edge joins two disks whose power cells touch. With
//! polydisperse disks this puts pore boundaries between the disks that really face each other,
//! where a plain Delaunay triangulation of the centres can cut across a large disk. The conflict
//! test is `orient3d` on the lifted points (the `robust` crate's adaptive exact predicate), so the
//! structure is consistent whatever the round-off. Coordinates are taken relative to the centre
//! of the point set before lifting. A point whose lifted image lies above the lower hull (a disk
//! inside the power cells of others: only possible with heavily overlapping disks) is redundant
//! and left out.

use crate::Vec2;
use robust::{orient2d, orient3d, Coord, Coord3D};

const NONE: u32 = u32::MAX;

/// A triangulation: triangles as counter-clockwise vertex triples (indices into the input).
#[derive(Debug, Clone, Default)]
pub struct Triangulation {
    pub triangles: Vec<[u32; 3]>,
    /// Neighbour across the edge opposite each vertex, or `u32::MAX` on the hull.
    pub neighbors: Vec<[u32; 3]>,
    /// Input points left out as redundant.
    pub redundant: Vec<u32>,
}

struct Builder {
    pts: Vec<[f64; 3]>,
    tri: Vec<[u32; 3]>,
    nbr: Vec<[u32; 3]>,
    alive: Vec<bool>,
    free: Vec<u32>,
    last: u32,
}

impl Builder {
    fn orient(&self, a: u32, b: u32, c: u32) -> f64 {
        let (pa, pb, pc) = (self.pts[a as usize], self.pts[b as usize], self.pts[c as usize]);
        orient2d(Coord { x: pa[0], y: pa[1] }, Coord { x: pb[0], y: pb[1] }, Coord { x: pc[0], y: pc[1] })
    }

    /// Whether point p conflicts with triangle t (its lifted image is below t's lifted plane).
    fn conflict(&self, t: u32, p: u32) -> bool {
        let [a, b, c] = self.tri[t as usize];
        let q = |i: u32| {
            let v = self.pts[i as usize];
            Coord3D { x: v[0], y: v[1], z: v[2] }
        };
        orient3d(q(a), q(b), q(c), q(p)) > 0.0
    }

    fn new_triangle(&mut self, v: [u32; 3], n: [u32; 3]) -> u32 {
        if let Some(t) = self.free.pop() {
            self.tri[t as usize] = v;
            self.nbr[t as usize] = n;
            self.alive[t as usize] = true;
            t
        } else {
            self.tri.push(v);
            self.nbr.push(n);
            self.alive.push(true);
            (self.tri.len() - 1) as u32
        }
    }

    /// Walks from the last triangle to one containing p.
    fn locate(&self, p: u32) -> u32 {
        let mut t = self.last;
        if !self.alive[t as usize] {
            t = self.alive.iter().position(|a| *a).unwrap() as u32;
        }
        let mut guard = 0usize;
        'walk: loop {
            guard += 1;
            if guard > 4 * self.tri.len() + 16 {
                // Degenerate walk (should not happen with exact predicates): scan.
                for (k, tri) in self.tri.iter().enumerate() {
                    if self.alive[k] && (0..3).all(|e| self.orient(tri[(e + 1) % 3], tri[(e + 2) % 3], p) >= 0.0) {
                        return k as u32;
                    }
                }
                return t;
            }
            let tri = self.tri[t as usize];
            for e in 0..3 {
                let (a, b) = (tri[(e + 1) % 3], tri[(e + 2) % 3]);
                if self.orient(a, b, p) < 0.0 {
                    let n = self.nbr[t as usize][e];
                    if n != NONE {
                        t = n;
                        continue 'walk;
                    }
                }
            }
            return t;
        }
    }

    /// Inserts point p; returns false if it is redundant.
    fn insert(&mut self, p: u32) -> bool {
        let start = self.locate(p);
        if !self.conflict(start, p) {
            return false;
        }
        // Flood the conflict region.
        let mut cavity = vec![start];
        let mut stack = vec![start];
        self.alive[start as usize] = false;
        let mut boundary: Vec<(u32, u32, u32)> = Vec::new(); // (a, b, outside neighbour) with a->b CCW
        while let Some(t) = stack.pop() {
            let tri = self.tri[t as usize];
            for e in 0..3 {
                let n = self.nbr[t as usize][e];
                let (a, b) = (tri[(e + 1) % 3], tri[(e + 2) % 3]);
                if n != NONE && self.alive[n as usize] && self.conflict(n, p) {
                    self.alive[n as usize] = false;
                    cavity.push(n);
                    stack.push(n);
                } else if n == NONE || self.alive[n as usize] {
                    boundary.push((a, b, n));
                }
            }
        }
        for &t in &cavity {
            self.free.push(t);
        }
        // Fan of new triangles (a, b, p).
        let mut made: Vec<(u32, u32, u32)> = Vec::with_capacity(boundary.len()); // (a, b, triangle)
        for &(a, b, n) in &boundary {
            let t = self.new_triangle([a, b, p], [NONE, NONE, n]);
            if n != NONE {
                let nt = self.tri[n as usize];
                for e in 0..3 {
                    let (x, y) = (nt[(e + 1) % 3], nt[(e + 2) % 3]);
                    if x == b && y == a {
                        self.nbr[n as usize][e] = t;
                    }
                }
            }
            made.push((a, b, t));
        }
        // Link the fan: triangle (a, b, p) has edge (b, p) opposite a, shared with (b, c, p);
        // and edge (p, a) opposite b, shared with (z, a, p).
        for k in 0..made.len() {
            let (a, b, t) = made[k];
            for &(a2, b2, t2) in &made {
                if a2 == b {
                    self.nbr[t as usize][0] = t2;
                }
                if b2 == a {
                    self.nbr[t as usize][1] = t2;
                }
            }
        }
        self.last = made[0].2;
        true
    }
}

/// Hilbert-curve index of (x, y) in [0, 1)^2 at 16-bit resolution (insertion order).
pub(crate) fn hilbert(x: f64, y: f64) -> u64 {
    let n: u32 = 1 << 16;
    let (mut x, mut y) = ((x * n as f64) as u32 % n, (y * n as f64) as u32 % n);
    let mut d: u64 = 0;
    let mut s = n / 2;
    while s > 0 {
        let rx = ((x & s) > 0) as u32;
        let ry = ((y & s) > 0) as u32;
        d += s as u64 * s as u64 * ((3 * rx) ^ ry) as u64;
        if ry == 0 {
            if rx == 1 {
                x = s.wrapping_mul(2).wrapping_sub(1).wrapping_sub(x) & (n - 1);
                y = s.wrapping_mul(2).wrapping_sub(1).wrapping_sub(y) & (n - 1);
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// Regular triangulation of disks (centres, radii). Triangles touching the enclosing super
/// triangle are dropped, so the result covers the hull of the centres up to the thin slivers a
/// finite super triangle cannot reach.
pub fn regular_triangulation(centres: &[Vec2], radii: &[f64]) -> Triangulation {
    let n = centres.len();
    if n < 3 {
        return Triangulation::default();
    }
    let (mut lo, mut hi) = (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
    for c in centres {
        lo = lo.inf(c);
        hi = hi.sup(c);
    }
    let mid = (lo + hi) * 0.5;
    let span = (hi - lo).max().max(1e-12);
    let mut pts: Vec<[f64; 3]> = centres
        .iter()
        .zip(radii)
        .map(|(c, r)| {
            let (x, y) = (c.x - mid.x, c.y - mid.y);
            [x, y, x * x + y * y - r * r]
        })
        .collect();
    // Super triangle, far away, with lifted height far above every real point.
    let big = 1.0e3 * span;
    for (x, y) in [(-big, -big), (big, -big), (0.0, big)] {
        pts.push([x, y, x * x + y * y]);
    }
    let s = n as u32;
    let mut b = Builder { pts, tri: vec![[s, s + 1, s + 2]], nbr: vec![[NONE; 3]], alive: vec![true], free: Vec::new(), last: 0 };
    let mut order: Vec<u32> = (0..n as u32).collect();
    let keys: Vec<u64> = centres.iter().map(|c| hilbert((c.x - lo.x) / (span * 1.000001), (c.y - lo.y) / (span * 1.000001))).collect();
    order.sort_by_key(|&i| (keys[i as usize], i));
    let mut redundant = Vec::new();
    for &p in &order {
        if !b.insert(p) {
            redundant.push(p);
        }
    }
    // Keep the triangles of real points, renumbering the neighbours.
    let mut new_index = vec![NONE; b.tri.len()];
    let mut triangles = Vec::new();
    for (t, tri) in b.tri.iter().enumerate() {
        if b.alive[t] && tri.iter().all(|&v| v < s) {
            new_index[t] = triangles.len() as u32;
            triangles.push(*tri);
        }
    }
    let mut neighbors = Vec::with_capacity(triangles.len());
    for (t, _) in b.tri.iter().enumerate() {
        if new_index[t] != NONE {
            neighbors.push(b.nbr[t].map(|m| if m == NONE { NONE } else { new_index[m as usize] }));
        }
    }
    redundant.sort_unstable();
    Triangulation { triangles, neighbors, redundant }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn power(c: Vec2, r: f64, p: Vec2) -> f64 {
        (p - c).norm_squared() - r * r
    }

    /// Brute-force regular property: for each triangle, no other disk is closer in power
    /// distance to the triangle's orthocentre (the point of equal power to its three disks)
    /// than the three are.
    #[test]
    fn triangles_are_regular_and_tile_the_hull() {
        for seed in 0..4 {
            let mut rng = SplitMix64::new(seed);
            let n = 300;
            let c: Vec<Vec2> = (0..n).map(|_| Vec2::new(rng.uniform() * 0.03, rng.uniform() * 0.03)).collect();
            let r: Vec<f64> = (0..n).map(|_| 1e-3 * (0.3 * rng.normal()).exp().clamp(0.5, 2.0) * 0.3).collect();
            let t = regular_triangulation(&c, &r);
            assert!(t.redundant.is_empty());
            let mut area = 0.0;
            for tri in &t.triangles {
                let [a, b, d] = tri.map(|v| v as usize);
                let cross = (c[b] - c[a]).perp(&(c[d] - c[a]));
                assert!(cross > 0.0, "counter-clockwise");
                area += 0.5 * cross;
                // orthocentre: solve power(a) = power(b) = power(d)
                let m = nalgebra::Matrix2::new(2.0 * (c[b].x - c[a].x), 2.0 * (c[b].y - c[a].y), 2.0 * (c[d].x - c[a].x), 2.0 * (c[d].y - c[a].y));
                let rhs = nalgebra::Vector2::new(
                    c[b].norm_squared() - r[b] * r[b] - c[a].norm_squared() + r[a] * r[a],
                    c[d].norm_squared() - r[d] * r[d] - c[a].norm_squared() + r[a] * r[a],
                );
                let o = m.lu().solve(&rhs).unwrap();
                let pw = power(c[a], r[a], o);
                for k in 0..n {
                    if k != a && k != b && k != d {
                        assert!(power(c[k], r[k], o) >= pw - 1e-12 * (1.0 + pw.abs()), "seed {seed}: disk {k} violates triangle {tri:?}");
                    }
                }
            }
            // Every triangle has 3 neighbours or a hull edge; neighbours are mutual.
            for (k, nb) in t.neighbors.iter().enumerate() {
                for &m in nb {
                    if m != NONE {
                        assert!(t.neighbors[m as usize].contains(&(k as u32)));
                    }
                }
            }
            // Tiles the convex hull (Euler: triangles = 2n - 2 - hull vertices) up to slivers.
            assert!(area > 0.9 * 0.03 * 0.03, "area {area}");
        }
    }
}
