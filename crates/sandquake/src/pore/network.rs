//! The pore network ("constitution diagram"): pores as unions of triangles of the regular
//! triangulation, and the links between them.
//!
//! An edge i-j of the triangulation is a pore boundary when the gap between the two disks is at
//! most l_m (Eq. 5); across a wider gap the two triangles belong to the same pore. A hull edge
//! with a wide gap opens the triangle to the outside: triangles joined to the outside that way
//! (the wide dips of the free surface, the space above it inside the walls) are the outside, a
//! reservoir at zero excess pressure. Every boundary edge between two different pores, or
//! between a pore and the outside, is a link that carries Darcy flow.

use super::triangulation::Triangulation;
use crate::particles::Particles;
use std::collections::HashMap;

/// Marker of the outside reservoir in pore indices.
pub const OUTSIDE: u32 = u32::MAX;
const NONE: u32 = u32::MAX;

/// The pore network for a fixed triangulation.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Topology {
    /// All triangles (counter-clockwise) and their pore (or [`OUTSIDE`]).
    pub triangles: Vec<[u32; 3]>,
    pub triangle_pore: Vec<u32>,
    pub n_pores: usize,
    /// Triangles that belong to a pore (indices into `triangles`).
    pub pore_triangles: Vec<u32>,
    /// For each pore triangle, the edge of each side (v0-v1, v1-v2, v2-v0) ...
    pub side_edge: Vec<[u32; 3]>,
    /// ... and whether the side runs from the edge's second particle to its first.
    pub side_reversed: Vec<[bool; 3]>,
    /// Edges of the pore triangles, (i, j) with i < j.
    pub edges: Vec<[u32; 2]>,
    /// Whether no water can reach the outside: no outside triangles, no free surface, and no
    /// permeable frame edge to the outside.
    pub closed: bool,
}

impl Topology {
    /// Whether no water can reach the outside (see [`Topology::closed`]).
    pub fn is_closed(&self) -> bool {
        self.closed
    }
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // the larger index becomes the root, so the outside node (the largest) stays a root
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[lo as usize] = hi;
    }
}

/// Side s of a triangle (v_s -> v_{s+1}) is opposite vertex s+2: its neighbour slot.
const SIDE_NEIGHBOR: [usize; 3] = [2, 0, 1];

/// Builds the pores from a triangulation of the particles' current positions. `frame_permeable`
/// is whether k3 > 0 (whether a frame edge to the outside opens the scene).
pub fn build(tri: &Triangulation, p: &Particles, pore_gap: f64, frame_permeable: bool) -> Topology {
    let nt = tri.triangles.len();
    let out_node = nt as u32;
    let mut parent: Vec<u32> = (0..=nt as u32).collect();
    let wide = |i: u32, j: u32| {
        let (i, j) = (i as usize, j as usize);
        (p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j] > pore_gap
    };
    for (t, v) in tri.triangles.iter().enumerate() {
        for s in 0..3 {
            let (a, b) = (v[s], v[(s + 1) % 3]);
            if !wide(a, b) {
                continue;
            }
            let n = tri.neighbors[t][SIDE_NEIGHBOR[s]];
            union(&mut parent, t as u32, if n == NONE { out_node } else { n });
        }
    }
    let out_root = find(&mut parent, out_node);
    let mut pore_of_root: HashMap<u32, u32> = HashMap::new();
    let mut triangle_pore = vec![OUTSIDE; nt];
    let mut pore_triangles = Vec::new();
    #[allow(clippy::needless_range_loop)] // t is a triangle's id, written into the union-find too
    for t in 0..nt {
        let root = find(&mut parent, t as u32);
        if root == out_root {
            continue;
        }
        let next = pore_of_root.len() as u32;
        triangle_pore[t] = *pore_of_root.entry(root).or_insert(next);
        pore_triangles.push(t as u32);
    }
    let first_frame = p.first_frame() as u32;
    let mut edge_index: HashMap<(u32, u32), u32> = HashMap::new();
    let mut edges = Vec::new();
    let mut side_edge = Vec::with_capacity(pore_triangles.len());
    let mut side_reversed = Vec::with_capacity(pore_triangles.len());
    let mut open = triangle_pore.contains(&OUTSIDE);
    for &t in &pore_triangles {
        let v = tri.triangles[t as usize];
        let mut se = [0u32; 3];
        let mut sr = [false; 3];
        for s in 0..3 {
            let (a, b) = (v[s], v[(s + 1) % 3]);
            let key = (a.min(b), a.max(b));
            let e = *edge_index.entry(key).or_insert_with(|| {
                edges.push([key.0, key.1]);
                (edges.len() - 1) as u32
            });
            se[s] = e;
            sr[s] = a > b;
            if wide(a, b) {
                continue; // inside one pore (or opening to the outside)
            }
            let n = tri.neighbors[t as usize][SIDE_NEIGHBOR[s]];
            let other = if n == NONE { OUTSIDE } else { triangle_pore[n as usize] };
            // a free-surface edge, or a permeable frame edge, to the outside
            open |= other == OUTSIDE && (key.0 < first_frame || frame_permeable);
        }
        side_edge.push(se);
        side_reversed.push(sr);
    }
    Topology { triangles: tri.triangles.clone(), triangle_pore, n_pores: pore_of_root.len(), pore_triangles, side_edge, side_reversed, edges, closed: !open }
}
