//! Neighbour search: a Verlet list built with parry's BVH, and the brute-force oracle.
//!
//! A pair (i, j) is listed when the gap between the two disks is below the skin. The list is
//! rebuilt only when some particle has moved more than half the skin since the last build,
//! measured relative to the ground (a common translation changes no distance), so every pair
//! that can touch before the next rebuild is in the list. Frame-frame pairs are never listed:
//! the frame carries no contacts within itself.

use crate::particles::Particles;
use crate::world::World;
use crate::Vec2;
use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::math::Vector as PVec;
use parry2d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};

/// The Verlet-list broad phase stage.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct VerletBroadPhase {
    /// Skin, m.
    skin: f64,
    /// Positions at the last build, in the ground frame.
    reference: Vec<Vec2>,
    built: bool,
    // scratch of a rebuild, cleared before use: not part of a checkpoint
    #[serde(skip)]
    workspace: BvhWorkspace,
    #[serde(skip)]
    aabbs: Vec<Aabb>,
    #[serde(skip)]
    keys: Vec<u64>,
}

impl VerletBroadPhase {
    pub fn new(skin: f64) -> Self {
        Self { skin, reference: Vec::new(), built: false, workspace: BvhWorkspace::default(), aabbs: Vec::new(), keys: Vec::new() }
    }

    /// Whether some particle moved more than half the skin since the last build.
    fn needs_rebuild(&self, world: &World) -> bool {
        if !self.built || self.reference.len() != world.particles.len() {
            return true;
        }
        world.moved_beyond(&self.reference, 0.5 * self.skin)
    }

    /// Rebuilds the list from the current positions.
    pub fn rebuild(&mut self, world: &mut World) {
        let p = &world.particles;
        let half = 0.5 * self.skin;
        self.aabbs.clear();
        self.aabbs.extend(p.position.iter().zip(&p.radius).map(|(x, r)| {
            let e = r + half;
            Aabb::new(PVec::new(x.x - e, x.y - e), PVec::new(x.x + e, x.y + e))
        }));
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &self.aabbs);
        let first_frame = p.first_frame() as u32;
        let keys = &mut self.keys;
        keys.clear();
        let skin = self.skin;
        bvh.traverse_bvtt_single_tree::<false>(&mut self.workspace, &mut |a, b| {
            let (i, j) = if a < b { (a, b) } else { (b, a) };
            if i >= first_frame {
                return;
            }
            let reach = p.radius[i as usize] + p.radius[j as usize] + skin;
            if (p.position[j as usize] - p.position[i as usize]).norm_squared() < reach * reach {
                keys.push(((i as u64) << 32) | j as u64);
            }
        });
        // The traversal yields pairs in no fixed order: sort for determinism.
        if world.threads > 1 && keys.len() >= 1 << 15 {
            use rayon::slice::ParallelSliceMut;
            keys.par_sort_unstable();
        } else {
            keys.sort_unstable();
        }
        keys.dedup();
        let pairs = &mut world.neighbors.pairs;
        pairs.clear();
        pairs.extend(keys.iter().map(|k| [(k >> 32) as u32, *k as u32]));
        world.neighbors.generation = world.neighbors.generation.wrapping_add(1);
        world.monitor.rebuilds += 1;
        crate::world::ground_frame_positions(&world.particles, world.ground.displacement, &mut self.reference);
        self.built = true;
    }
}

impl VerletBroadPhase {
    /// Rebuilds the list when some particle has moved more than half the skin.
    pub fn update(&mut self, world: &mut World) {
        if self.needs_rebuild(world) {
            self.rebuild(world);
        }
    }
}

/// O(N^2) oracle: every pair with a gap below `skin`, frame-frame pairs excluded, sorted.
pub fn brute_force_pairs(p: &Particles, skin: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..p.first_frame() {
        for j in i + 1..p.len() {
            let reach = p.radius[i] + p.radius[j] + skin;
            if (p.position[j] - p.position[i]).norm_squared() < reach * reach {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Kind, MassModel};
    use crate::rng::SplitMix64;

    fn random_set(seed: u64, n: usize, n_frame: usize) -> Particles {
        let mut rng = SplitMix64::new(seed);
        let side = (n as f64).sqrt() * 2.0e-3;
        let pos = (0..n).map(|_| Vec2::new(rng.uniform() * side, rng.uniform() * side)).collect();
        let rad = (0..n).map(|_| 1.0e-3 * (0.15 * rng.normal()).exp().clamp(0.6, 1.6)).collect();
        let kind = (0..n).map(|k| if k < n - n_frame { Kind::Free } else { Kind::Ground }).collect();
        Particles::new(pos, rad, kind, 2700.0, MassModel::Sphere).unwrap()
    }

    #[test]
    fn bvh_pairs_equal_brute_force_on_random_polydisperse_sets() {
        for seed in 0..6 {
            for &skin in &[0.0, 1.0e-4, 5.0e-4] {
                let p = random_set(seed, 700, 60);
                let mut world = World::new(p, 1e-6);
                let mut bp = VerletBroadPhase::new(skin);
                bp.rebuild(&mut world);
                let oracle = brute_force_pairs(&world.particles, skin);
                assert!(!oracle.is_empty());
                assert_eq!(world.neighbors.pairs, oracle, "seed {seed} skin {skin}");
            }
        }
    }

    #[test]
    fn verlet_list_covers_every_contact_until_rebuild() {
        // Move particles by random steps; whenever the stage does not rebuild, every touching
        // pair must already be in the list.
        let mut world = World::new(random_set(11, 400, 0), 1e-6);
        let mut bp = VerletBroadPhase::new(2.0e-4);
        let mut rng = SplitMix64::new(3);
        for _ in 0..200 {
            for x in world.particles.position.iter_mut() {
                *x += Vec2::new(rng.normal(), rng.normal()) * 1.0e-5;
            }
            bp.update(&mut world);
            let touching = brute_force_pairs(&world.particles, 0.0);
            for pair in touching {
                assert!(world.neighbors.pairs.binary_search(&pair).is_ok(), "missing {pair:?}");
            }
        }
        assert!(world.monitor.rebuilds > 1 && world.monitor.rebuilds < 200);
    }
}
