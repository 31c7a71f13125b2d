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
    let n = m.diag.len();
    // adjacency
    let mut degree = vec![0usize; n];
    for &(i, j, _) in m.off {
        degree[i as usize] += 1;
        degree[j as usize] += 1;
    }
    let mut start = vec![0usize; n + 1];
    for i in 0..n {
        start[i + 1] = start[i] + degree[i];
    }
    let mut fill = start.clone();
    let mut adj = vec![0u32; start[n]];
    for &(i, j, _) in m.off {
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
    // envelope: row i (new numbering) holds columns first[i]..=i
    let mut first: Vec<usize> = (0..n).collect();
    for &(i, j, _) in m.off {
        let (a, b) = (position[i as usize], position[j as usize]);
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        first[hi] = first[hi].min(lo);
    }
    let mut row_start = vec![0usize; n + 1];
    for i in 0..n {
        row_start[i + 1] = row_start[i] + (i - first[i] + 1);
    }
    let mut l = vec![0.0; row_start[n]];
    let at = |i: usize, j: usize| row_start[i] + (j - first[i]);
    for (old, &d) in m.diag.iter().enumerate() {
        let i = position[old];
        l[at(i, i)] = d;
    }
    for &(i, j, v) in m.off {
        let (a, b) = (position[i as usize], position[j as usize]);
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        l[at(hi, lo)] += v;
    }
    // L L^T, row by row
    for i in 0..n {
        for j in first[i]..=i {
            let k0 = first[i].max(first[j]);
            let mut s = l[at(i, j)];
            for k in k0..j {
                s -= l[at(i, k)] * l[at(j, k)];
            }
            if j == i {
                if !(s > 0.0) {
                    return None;
                }
                l[at(i, i)] = s.sqrt();
            } else {
                l[at(i, j)] = s / l[at(j, j)];
            }
        }
    }
    // L y = b, L^T x = y
    let mut y: Vec<f64> = order.iter().map(|&old| b[old]).collect();
    for i in 0..n {
        let mut s = y[i];
        for k in first[i]..i {
            s -= l[at(i, k)] * y[k];
        }
        y[i] = s / l[at(i, i)];
    }
    for i in (0..n).rev() {
        y[i] /= l[at(i, i)];
        let yi = y[i];
        for k in first[i]..i {
            y[k] -= l[at(i, k)] * yi;
        }
    }
    let mut x = vec![0.0; n];
    for (new, &old) in order.iter().enumerate() {
        x[old] = y[new];
    }
    Some(x)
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
