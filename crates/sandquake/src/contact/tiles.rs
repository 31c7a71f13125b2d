//! The pairs grouped by tiles of particles, so that pairs are computed in parallel tile by
//! tile with each particle's force summed in pair order on any thread count.

use super::kernel::PairForce;

/// Particles per tile of the contact pass: a constant, so that the tiles, and with them every
/// sum, do not depend on the thread count. 1,024 gives about 20 tiles at N = 20,000 (grains and
/// frame; enough for two or three threads to share evenly) and one at the paper's N = 239.
pub(super) const TILE: usize = 1024;

/// The pairs grouped by fixed tiles of [`TILE`] particles: a tile owns the pairs whose first
/// particle it holds (a contiguous range, as pairs are sorted). A pair whose second particle
/// lies in a later tile is a cross pair: its force reaches two tiles.
#[derive(Default, serde::Serialize, serde::Deserialize)]
pub(super) struct Tiles {
    /// Tile u's pairs are `pair_start[u]..pair_start[u + 1]`.
    pub(super) pair_start: Vec<usize>,
    /// Per cross pair, in pair order: its pair index.
    pub(super) cross_pair: Vec<u32>,
    /// Tile u's cross pairs are `cross_start[u]..cross_start[u + 1]` of `cross_pair`.
    pub(super) cross_start: Vec<usize>,
    /// The cross pairs (indices into `cross_pair`) by the tile of their second particle, then
    /// in pair order.
    pub(super) incoming: Vec<u32>,
}

impl Tiles {
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.pair_start.len().saturating_sub(1)
    }

    #[inline]
    pub(super) fn pairs_of(&self, u: usize) -> std::ops::Range<usize> {
        self.pair_start[u]..self.pair_start[u + 1]
    }

    /// Groups the sorted `pairs` of `n_particles` particles (at a neighbour-list rebuild; the
    /// buffers are reused).
    pub(super) fn rebuild(&mut self, pairs: &[[u32; 2]], n_particles: usize) {
        let n_tiles = n_particles.div_ceil(TILE).max(1);
        let tile = |k: u32| k as usize / TILE;
        self.pair_start.clear();
        self.pair_start.push(0);
        self.cross_start.clear();
        self.cross_start.push(0);
        self.cross_pair.clear();
        let mut k = 0;
        for u in 0..n_tiles {
            while k < pairs.len() && tile(pairs[k][0]) == u {
                if tile(pairs[k][1]) != u {
                    self.cross_pair.push(k as u32);
                }
                k += 1;
            }
            self.pair_start.push(k);
            self.cross_start.push(self.cross_pair.len());
        }
        // by receiving tile, stably: each particle's cross forces stay in pair order
        self.incoming.clear();
        self.incoming.extend(0..self.cross_pair.len() as u32);
        let cross_pair = &self.cross_pair;
        self.incoming.sort_by_key(|&c| tile(pairs[cross_pair[c as usize] as usize][1]));
    }

    /// Runs `work(u, state of tile u)` for every tile in order, on this thread.
    pub(super) fn in_order<H>(&self, mut state: TileSlices<'_, H>, work: &impl Fn(usize, TileSlices<'_, H>)) {
        if self.len() == 0 {
            return;
        }
        for u in 0..self.len() - 1 {
            let (a, b) = state.split(self, u + 1);
            work(u, a);
            state = b;
        }
        work(self.len() - 1, state);
    }

    /// Runs `work(u, state of tile u)` for every tile of `tiles`, in parallel.
    pub(super) fn in_parallel<H: Send>(&self, tiles: std::ops::Range<usize>, state: TileSlices<'_, H>, work: &(impl Fn(usize, TileSlices<'_, H>) + Sync)) {
        if tiles.len() == 1 {
            work(tiles.start, state);
            return;
        }
        let mid = tiles.start + tiles.len() / 2;
        let (a, b) = state.split(self, mid);
        rayon::join(|| self.in_parallel(tiles.start..mid, a, work), || self.in_parallel(mid..tiles.end, b, work));
    }
}

/// The part of the stage's arrays a run of tiles from `first_tile` on works on: its pairs',
/// its cross pairs', its particles' and its tiles' entries.
pub(super) struct TileSlices<'a, H> {
    pub(super) history: &'a mut [H],
    pub(super) normal_force: &'a mut [f64],
    pub(super) tangential_force: &'a mut [f64],
    /// The forces of its cross pairs.
    pub(super) cross: &'a mut [PairForce],
    pub(super) force: &'a mut [crate::Vec2],
    pub(super) torque: &'a mut [f64],
    pub(super) sums: &'a mut [(f64, f64)],
    pub(super) first_tile: usize,
}

impl<H> TileSlices<'_, H> {
    /// The first particle of these slices.
    #[inline]
    pub(super) fn first_particle(&self) -> usize {
        self.first_tile * TILE
    }

    /// Splits before tile `tile` of `tiles`.
    pub(super) fn split(self, tiles: &Tiles, tile: usize) -> (Self, Self) {
        fn cut<T>(s: &mut [T], at: usize) -> (&mut [T], &mut [T]) {
            s.split_at_mut(at.min(s.len()))
        }
        let u = self.first_tile;
        let p = tiles.pair_start[tile] - tiles.pair_start[u];
        let c = tiles.cross_start[tile] - tiles.cross_start[u];
        let (q, t) = ((tile - u) * TILE, tile - u);
        let (h0, h1) = cut(self.history, p);
        let (n0, n1) = cut(self.normal_force, p);
        let (t0, t1) = cut(self.tangential_force, p);
        let (c0, c1) = cut(self.cross, c);
        let (x0, x1) = cut(self.force, q);
        let (w0, w1) = cut(self.torque, q);
        let (s0, s1) = cut(self.sums, t);
        (
            Self { history: h0, normal_force: n0, tangential_force: t0, cross: c0, force: x0, torque: w0, sums: s0, first_tile: u },
            Self { history: h1, normal_force: n1, tangential_force: t1, cross: c1, force: x1, torque: w1, sums: s1, first_tile: tile },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_own_the_pairs_of_their_first_particle_and_list_cross_pairs_by_receiving_tile() {
        let t = TILE as u32;
        // tile 0: (0,1) own, (1, t) cross to 1, (2, 2t) cross to 2; tile 1: (t, t+1) own,
        // (t+1, 2t+1) cross to 2; tile 2: none
        let pairs = [[0, 1], [1, t], [2, 2 * t], [t, t + 1], [t + 1, 2 * t + 1]];
        let mut tiles = Tiles::default();
        tiles.rebuild(&pairs, 2 * TILE + 5);
        assert_eq!(tiles.len(), 3);
        assert_eq!((tiles.pairs_of(0), tiles.pairs_of(1), tiles.pairs_of(2)), (0..3, 3..5, 5..5));
        assert_eq!(tiles.cross_pair, vec![1, 2, 4]);
        assert_eq!(tiles.cross_start, vec![0, 2, 3, 3]);
        // tile 1 receives pair 1; tile 2 pairs 2 then 4 (pair order within a receiving tile)
        assert_eq!(tiles.incoming.iter().map(|&c| tiles.cross_pair[c as usize]).collect::<Vec<_>>(), vec![1, 2, 4]);
    }
}
