//! A direct solver for the steady network problems (the seepage solve): Cholesky on the
//! matrix's envelope, the pores numbered by reverse Cuthill-McKee so the envelope is narrow.
//!
//! Why not CG alone: with a physical conductance law the links' conductances span five decades
//! and more (an open gap against a touching pair's residual aperture), and Jacobi-preconditioned
//! CG then stalls before the seepage's tolerance. The envelope of a ground's network numbered
//! this way is a few rows of pores wide, so the factorisation costs about n b^2 / 2 operations
//! (b the envelope's mean width): a fraction of a second for a 2,000-grain ground.

/// A symmetric positive-definite matrix given by its diagonal and its off-diagonal entries
/// (i, j, value) with i != j, each pair once: the graph Laplacian of the free pores' links plus
/// what couples them to the held ones.
pub(super) struct Sparse<'a> {
    pub diag: &'a [f64],
    pub off: &'a [(u32, u32, f64)],
}

/// Solves M x = b by envelope Cholesky; none when a pivot is not positive (M not positive
/// definite). The caller leaves out the blocks with no link to a held pressure, which make M
/// singular.
pub(super) fn solve(m: &Sparse<'_>, b: &[f64]) -> Option<Vec<f64>> {
    let mut e = Envelope::new(m.diag.len(), m.off);
    if !e.factor::<false>(m) {
        return None;
    }
    let mut x = vec![0.0; b.len()];
    e.solve::<false>(b, &mut x);
    Some(x)
}

/// An envelope Cholesky factor L L^T of a symmetric positive-definite matrix, its rows in
/// reverse Cuthill-McKee order: the structure ([`Envelope::new`]) from the links, the numbers
/// ([`Envelope::factor`]) from any matrix on the same links (a lagged preconditioner refactors
/// on its structure), and solves ([`Envelope::solve`]).
#[derive(Debug, Default, Clone)]
pub(super) struct Envelope {
    /// Old index of each new row, and new row of each old index.
    order: Vec<usize>,
    position: Vec<usize>,
    /// Row i (new numbering) holds columns first[i]..=i, from l[row_start[i]].
    first: Vec<usize>,
    row_start: Vec<usize>,
    l: Vec<f64>,
    /// The factor in single precision, for a preconditioner ([`Self::narrow`]).
    l32: Vec<f32>,
    /// The solve's work vector (new numbering).
    y: Vec<f64>,
}

impl Envelope {
    /// The envelope of an n x n matrix with off-diagonal entries at `off`'s (i, j) (each
    /// pair any number of times; the values are not read).
    pub(super) fn new(n: usize, off: &[(u32, u32, f64)]) -> Self {
        let mut degree = vec![0usize; n];
        for &(i, j, _) in off {
            degree[i as usize] += 1;
            degree[j as usize] += 1;
        }
        let mut start = vec![0usize; n + 1];
        for i in 0..n {
            start[i + 1] = start[i] + degree[i];
        }
        let mut fill = start.clone();
        let mut adj = vec![0u32; start[n]];
        for &(i, j, _) in off {
            adj[fill[i as usize]] = j;
            fill[i as usize] += 1;
            adj[fill[j as usize]] = i;
            fill[j as usize] += 1;
        }
        let order = reverse_cuthill_mckee(n, &start, &adj, &degree);
        let mut position = vec![0usize; n];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new;
        }
        let mut first: Vec<usize> = (0..n).collect();
        for &(i, j, _) in off {
            let (a, b) = (position[i as usize], position[j as usize]);
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            first[hi] = first[hi].min(lo);
        }
        let mut row_start = vec![0usize; n + 1];
        for i in 0..n {
            row_start[i + 1] = row_start[i] + (i - first[i] + 1);
        }
        Self { order, position, first, row_start, l: Vec::new(), l32: Vec::new(), y: Vec::with_capacity(n) }
    }

    /// Entries the envelope holds (its memory is 8 bytes each).
    pub(super) fn entries(&self) -> usize {
        self.row_start.last().copied().unwrap_or(0)
    }

    /// Multiply-adds of a factorisation: sum over rows of the row's length squared over two.
    pub(super) fn factor_cost(&self) -> f64 {
        (0..self.first.len()).map(|i| ((i - self.first[i] + 1) as f64).powi(2) * 0.5).sum()
    }

    /// L L^T = m (m's links within the envelope's); false when a pivot is not positive. With
    /// `LANES` the inner products are summed in four interleaved partial sums (vectorised; the
    /// same numbers on every machine, but not the one-by-one sums' bits).
    pub(super) fn factor<const LANES: bool>(&mut self, m: &Sparse<'_>) -> bool {
        let (first, row_start) = (&self.first, &self.row_start);
        let n = first.len();
        let at = |i: usize, j: usize| row_start[i] + (j - first[i]);
        let l = &mut self.l;
        l.clear();
        l.resize(row_start[n], 0.0);
        for (old, &d) in m.diag.iter().enumerate() {
            let i = self.position[old];
            l[at(i, i)] = d;
        }
        for &(i, j, v) in m.off {
            let (a, b) = (self.position[i as usize], self.position[j as usize]);
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            l[at(hi, lo)] += v;
        }
        // L L^T, row by row
        for i in 0..n {
            for j in first[i]..=i {
                let k0 = first[i].max(first[j]);
                let mut s = l[at(i, j)];
                if LANES {
                    s -= dot(&l[at(i, k0)..at(i, j)], &l[at(j, k0)..at(j, j)]);
                } else {
                    for k in k0..j {
                        s -= l[at(i, k)] * l[at(j, k)];
                    }
                }
                if j == i {
                    if !(s > 0.0) {
                        return false;
                    }
                    l[at(i, i)] = s.sqrt();
                } else {
                    l[at(i, j)] = s / l[at(j, j)];
                }
            }
        }
        true
    }

    /// Keeps the factor in single precision only, for [`Self::solve_narrow`]: half the memory
    /// and half the bytes a solve streams. L rounded to f32 is still a triangular factor with a
    /// positive diagonal, so L L^T stays a symmetric positive-definite preconditioner; it is
    /// only a less exact one.
    /// (Kept in double precision when a diagonal entry would not survive the rounding: below
    /// f32's range or above it.)
    pub(super) fn narrow(&mut self) {
        let l32: Vec<f32> = self.l.iter().map(|&v| v as f32).collect();
        let n = self.first.len();
        if (0..n).all(|i| {
            let d = l32[self.row_start[i + 1] - 1];
            d.is_finite() && d > 0.0
        }) {
            self.l32 = l32;
            self.l = Vec::new();
        }
    }

    /// x = (L L^T)^-1 b, in the original numbering (`LANES` as in [`Self::factor`]).
    pub(super) fn solve<const LANES: bool>(&mut self, b: &[f64], x: &mut [f64]) {
        let l = std::mem::take(&mut self.l);
        self.solve_with::<f64, LANES>(&l, b, x);
        self.l = l;
    }

    /// [`Self::solve`] with the single-precision factor [`Self::narrow`] kept (in double
    /// precision arithmetic, with lanes).
    pub(super) fn solve_narrow(&mut self, b: &[f64], x: &mut [f64]) {
        if self.l32.is_empty() {
            return self.solve::<true>(b, x);
        }
        let l = std::mem::take(&mut self.l32);
        self.solve_with::<f32, true>(&l, b, x);
        self.l32 = l;
    }

    fn solve_with<T: Copy + Into<f64>, const LANES: bool>(&mut self, l: &[T], b: &[f64], x: &mut [f64]) {
        let (first, row_start) = (&self.first, &self.row_start);
        let n = first.len();
        let at = |i: usize, j: usize| row_start[i] + (j - first[i]);
        let y = &mut self.y;
        y.clear();
        y.extend(self.order.iter().map(|&old| b[old]));
        // L y = b, L^T x = y
        for i in 0..n {
            let mut s = y[i];
            if LANES {
                s -= dot(&l[row_start[i]..at(i, i)], &y[first[i]..i]);
            } else {
                for k in first[i]..i {
                    s -= l[at(i, k)].into() * y[k];
                }
            }
            y[i] = s / l[at(i, i)].into();
        }
        for i in (0..n).rev() {
            y[i] /= l[at(i, i)].into();
            let yi = y[i];
            let (row, ys) = (&l[row_start[i]..at(i, i)], &mut y[first[i]..i]);
            for (yk, &lk) in ys.iter_mut().zip(row) {
                *yk -= lk.into() * yi;
            }
        }
        for (new, &old) in self.order.iter().enumerate() {
            x[old] = y[new];
        }
    }
}

/// sum a_k b_k in four interleaved partial sums, added (s0 + s1) + (s2 + s3), then the rest.
#[inline(always)]
fn dot<T: Copy + Into<f64>>(a: &[T], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut s = [0.0f64; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            s[k] += x[k].into() * y[k];
        }
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for (x, y) in ra.iter().zip(rb) {
        t += (*x).into() * y;
    }
    t
}

/// The reverse Cuthill-McKee numbering of the graph (`start`, `adj`: its adjacency lists):
/// each component from a pseudo-peripheral node (the far end of a breadth-first search from its
/// lowest-degree node), neighbours taken by increasing degree, then reversed. Deterministic.
fn reverse_cuthill_mckee(n: usize, start: &[usize], adj: &[u32], degree: &[usize]) -> Vec<usize> {
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&i| (degree[i], i));
    let mut seen = vec![false; n];
    let bfs = |root: usize, seen: &mut Vec<bool>, out: &mut Vec<usize>| {
        let begin = out.len();
        seen[root] = true;
        out.push(root);
        let mut head = begin;
        let mut next = Vec::new();
        while head < out.len() {
            let v = out[head];
            head += 1;
            next.clear();
            next.extend(adj[start[v]..start[v + 1]].iter().map(|&u| u as usize).filter(|&u| !seen[u]));
            next.sort_by_key(|&u| (degree[u], u));
            next.dedup();
            for &u in &next {
                seen[u] = true;
                out.push(u);
            }
        }
    };
    for &root in &by_degree {
        if placed[root] {
            continue;
        }
        // the far end of a search from the root: a pseudo-peripheral start
        let mut probe = Vec::new();
        bfs(root, &mut seen, &mut probe);
        for &v in &probe {
            seen[v] = false;
        }
        let far = *probe.last().unwrap();
        let begin = order.len();
        bfs(far, &mut seen, &mut order);
        for &v in &order[begin..] {
            placed[v] = true;
        }
    }
    order.reverse();
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_cholesky_solves_a_random_network_laplacian_to_round_off() {
        // a ring of 60 nodes with chords, conductances over six decades, grounded at two nodes
        let n = 60;
        let mut rng = crate::rng::SplitMix64::new(7);
        let mut off = Vec::new();
        for i in 0..n {
            off.push((i as u32, ((i + 1) % n) as u32, 10f64.powf(-6.0 * rng.uniform())));
            if i % 7 == 0 {
                off.push((i as u32, ((i + 23) % n) as u32, 10f64.powf(-6.0 * rng.uniform())));
            }
        }
        let mut diag = vec![0.0; n];
        for &(i, j, c) in &off {
            diag[i as usize] += c;
            diag[j as usize] += c;
        }
        diag[0] += 1.0;
        diag[31] += 1e-3;
        let lap: Vec<(u32, u32, f64)> = off.iter().map(|&(i, j, c)| (i, j, -c)).collect();
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b: Vec<f64> = (0..n).map(|i| diag[i] * x_true[i]).collect();
        for &(i, j, v) in &lap {
            b[i as usize] += v * x_true[j as usize];
            b[j as usize] += v * x_true[i as usize];
        }
        let x = solve(&Sparse { diag: &diag, off: &lap }, &b).unwrap();
        let err = x.iter().zip(&x_true).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-8, "{err}");
    }
}
