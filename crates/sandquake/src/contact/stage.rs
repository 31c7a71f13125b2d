//! The contact stage: one monomorphised loop per combination of sub-models, owning the per-pair
//! history across neighbour-list rebuilds and its part of the energy ledger.

use super::damping::DampingModel;
use super::forces::{ContactForces, ContactView};
use super::history::{ContactHistory, HistoryValue};
use super::kernel::{pair_kernel, Inputs, LaneGeometry, PairForce, PairHistory, ScalarGeometry};
use super::law::ContactLaw;
use super::normal::NormalModel;
use super::rolling::{rolling_moment, NoRolling, RollingModel};
use super::tangential::TangentialModel;
use super::tiles::{TileSlices, Tiles};
use crate::codec::Checkpointed;
use crate::error::{Error, Result};
use crate::lanes::{simd, Lanes, NoLanes, Simd};
use crate::stage::{ForceStage, Ledger};
use crate::world::{ContactWorld, Kept, World};

/// The arrays of a previous neighbour list (histories, normal and tangential forces), kept for
/// their memory.
type Spare<NS, TS> = (Vec<PairHistory<NS, TS>>, Vec<f64>, Vec<f64>);

/// The contact stage: owns the per-pair history (tangential spring, plastic overlap), keeps it
/// across neighbour-list rebuilds, and adds the contact forces to the world.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct ContactStage<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel = NoRolling> {
    law: ContactLaw<N, T, D>,
    /// The rolling resistance ([`NoRolling`]: none, and its pass compiled out).
    rolling: R,
    /// Per pair: the rolling spring's moment, N m (empty without rolling resistance).
    rolling_spring: Vec<f64>,
    generation: u64,
    pairs: Vec<[u32; 2]>,
    /// In a periodic cell, per pair: the image of j it touches (the neighbour list's, taken with
    /// its pairs); empty without a cell.
    images: Vec<[i8; 2]>,
    /// Per pair: what its next evaluation needs of the last.
    history: Vec<PairHistory<N::State, T::State>>,
    /// Per pair: the normal and tangential force of the last evaluation (what outputs read).
    normal_force: Vec<f64>,
    tangential_force: Vec<f64>,
    /// Per cross pair (see [`Tiles`]), in pair order: its force this step.
    cross_force: Vec<PairForce>,
    /// The pairs by tile.
    tiles: Tiles,
    /// Per tile: the largest overlap ratio and the dissipated energy of its pairs, J.
    tile_sums: Vec<(f64, f64)>,
    /// The arrays of the previous neighbour list, kept to reuse their memory at the next remap
    /// (cleared before use: not part of a checkpoint).
    #[serde(skip)]
    spare: Spare<N::State, T::State>,
    /// Overlap guard: largest allowed overlap / smaller radius.
    max_overlap_ratio: f64,
    /// Energy dissipated by the contacts so far, J (summed per pair, per tile in pair order,
    /// then over the tiles in order, so it does not depend on the thread count).
    dissipated: f64,
    /// Whether the stage has evaluated once (the scene's forces at t = 0): from then on a pair
    /// that touches and did not at the last evaluation has just closed.
    started: bool,
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel> ContactStage<N, T, D, NoRolling> {
    pub fn new(law: ContactLaw<N, T, D>, max_overlap_ratio: f64) -> Self {
        ContactStage::with_rolling(law, NoRolling, max_overlap_ratio)
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel> ContactStage<N, T, D, R> {
    /// The law's name in a [`ContactHistory`].
    fn law_name() -> String {
        format!("{}/{}/{}{}", N::NAME, T::NAME, D::NAME, R::NAME)
    }

    /// The stage of `law` with the rolling resistance `rolling`.
    pub fn with_rolling(law: ContactLaw<N, T, D>, rolling: R, max_overlap_ratio: f64) -> Self {
        Self {
            law,
            rolling,
            rolling_spring: Vec::new(),
            generation: u64::MAX,
            pairs: Vec::new(),
            images: Vec::new(),
            history: Vec::new(),
            normal_force: Vec::new(),
            tangential_force: Vec::new(),
            cross_force: Vec::new(),
            tiles: Tiles::default(),
            tile_sums: Vec::new(),
            spare: (Vec::new(), Vec::new(), Vec::new()),
            max_overlap_ratio,
            dissipated: 0.0,
            started: false,
        }
    }

    /// Takes the new neighbour list (its pairs and, in a periodic cell, their images), carrying
    /// the history of pairs present in both (both lists are sorted, so this is one merge pass).
    fn remap(&mut self, new_pairs: &[[u32; 2]], new_images: &[[i8; 2]]) {
        let n = new_pairs.len();
        let (mut history, mut nf, mut tf) = std::mem::take(&mut self.spare);
        history.clear();
        history.resize(n, PairHistory::default());
        nf.clear();
        nf.resize(n, 0.0);
        tf.clear();
        tf.resize(n, 0.0);
        let mut rolling = if R::ACTIVE { vec![0.0; n] } else { Vec::new() };
        let (mut a, mut b) = (0, 0);
        while a < self.pairs.len() && b < n {
            match self.pairs[a].cmp(&new_pairs[b]) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    if R::ACTIVE {
                        rolling[b] = self.rolling_spring[a];
                    }
                    history[b] = self.history[a];
                    nf[b] = self.normal_force[a];
                    tf[b] = self.tangential_force[a];
                    a += 1;
                    b += 1;
                }
            }
        }
        self.rolling_spring = rolling;
        self.pairs.clear();
        self.pairs.extend_from_slice(new_pairs);
        self.images.clear();
        self.images.extend_from_slice(new_images);
        let old_history = std::mem::replace(&mut self.history, history);
        let old_nf = std::mem::replace(&mut self.normal_force, nf);
        let old_tf = std::mem::replace(&mut self.tangential_force, tf);
        self.spare = (old_history, old_nf, old_tf);
    }

    fn overlap_error(&self, world: &ContactWorld<'_>) -> Error {
        let p = &world.particles;
        let (mut worst, mut at) = (0.0, 0);
        let view = self.view();
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let d = view.branch(p, world.cell, k);
            let (i, j) = (i as usize, j as usize);
            let ov = p.radius[i] + p.radius[j] - d.norm();
            let ratio = ov / p.radius[i].min(p.radius[j]);
            if !(ratio <= worst) {
                worst = ratio;
                at = k;
            }
        }
        let [i, j] = self.pairs[at];
        Error::BlowUp {
            step: world.step,
            time: world.time,
            particle: i as usize,
            quantity: format!("overlap with particle {j} / smaller radius"),
            value: worst,
            limit: self.max_overlap_ratio,
            hint: "The contacts are too soft for the load, or the time step too large: lower dt, raise the stiffness, or raise guard.max_overlap.".into(),
        }
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel> ForceStage for ContactStage<N, T, D, R> {
    fn add_forces(&mut self, world: &mut World, kept: &Kept) -> Result<()> {
        self.add_contact_forces(world.contact_world(), kept)
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel> Ledger for ContactStage<N, T, D, R> {
    fn potential_energy(&self, world: &World) -> f64 {
        self.stored_energy(world)
    }

    fn dissipated_energy(&self) -> f64 {
        self.dissipated
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel> ContactForces for ContactStage<N, T, D, R> {
    fn view(&self) -> ContactView<'_> {
        ContactView { pairs: &self.pairs, images: &self.images, normal_force: &self.normal_force, tangential_force: &self.tangential_force }
    }

    fn history(&self) -> ContactHistory {
        ContactHistory {
            law: Self::law_name(),
            pairs: self.pairs.clone(),
            normal_state: self.history.iter().map(|h| h.normal.encode()).collect(),
            tangential_state: self.history.iter().map(|h| h.tangential.encode()).collect(),
            touching: self.history.iter().map(|h| h.touching).collect(),
            normal_force: self.normal_force.clone(),
            tangential_force: self.tangential_force.clone(),
            rolling_state: self.rolling_spring.clone(),
        }
    }

    fn set_history(&mut self, h: &ContactHistory) -> Result<()> {
        let n = h.pairs.len();
        let lengths = [h.normal_state.len(), h.tangential_state.len(), h.touching.len(), h.normal_force.len(), h.tangential_force.len()];
        let rolling = if R::ACTIVE { n } else { 0 };
        if h.law != Self::law_name() || lengths.iter().any(|&l| l != n) || h.rolling_state.len() != rolling || h.pairs.windows(2).any(|w| w[0] >= w[1]) {
            return Err(Error::InvalidArgument(format!(
                "contact histories of the law {} ({n} pairs) cannot go to a scene of the law {}: a history carries to the same law, one entry per sorted pair",
                h.law,
                Self::law_name()
            )));
        }
        self.pairs.clear();
        self.pairs.extend_from_slice(&h.pairs);
        self.history.clear();
        self.history.extend((0..n).map(|k| PairHistory {
            normal: N::State::decode(h.normal_state[k]),
            tangential: T::State::decode(h.tangential_state[k]),
            dissipative: Default::default(),
            touching: h.touching[k],
        }));
        self.normal_force.clear();
        self.normal_force.extend_from_slice(&h.normal_force);
        self.tangential_force.clear();
        self.tangential_force.extend_from_slice(&h.tangential_force);
        self.rolling_spring.clear();
        self.rolling_spring.extend_from_slice(&h.rolling_state);
        // the next evaluation takes the neighbour list afresh, carrying these by pair
        self.generation = u64::MAX;
        Ok(())
    }

    fn add_contact_forces(&mut self, world: ContactWorld<'_>, kept: &Kept) -> Result<()> {
        // which kernel: decided once per step, not per pair
        match (kept.is_kept(), world.cell.is_some()) {
            (true, false) => self.run_pairs::<true, false>(world, kept),
            (false, false) => self.run_pairs::<false, false>(world, kept),
            (true, true) => self.run_pairs::<true, true>(world, kept),
            (false, true) => self.run_pairs::<false, true>(world, kept),
        }
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel> Checkpointed for ContactStage<N, T, D, R> {
    fn tag(&self) -> String {
        Self::law_name()
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<()> {
        crate::codec::write_stage(out, &Self::law_name(), self)
    }

    fn restore_state(&mut self, input: &mut &[u8]) -> Result<()> {
        *self = crate::codec::read_stage(input, &Self::law_name(), "contact stage")?;
        Ok(())
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel, R: RollingModel> ContactStage<N, T, D, R> {
    /// One step of every candidate pair, with the kernel for `HALF` (see [`pair_kernel`]). Not
    /// inlined: each kernel is its own function, laid out on its own, so the predicted
    /// kernel's extra code does not slow the velocity-Verlet one.
    ///
    /// The pairs go tile by tile (see [`Tiles`]): each tile computes its pairs in order and
    /// adds each to its two particles, except a cross pair, whose force is added to its first
    /// particle and kept; then the kept forces are added to their second particles in one pass
    /// (each particle's in pair order, after the additions of its own tile). On several threads
    /// the tiles run in parallel; every particle gets the same additions in the same order on
    /// any thread count, and the dissipated energy is summed per tile in pair order, then over
    /// the tiles in order.
    #[inline(never)]
    fn run_pairs<const HALF: bool, const PERIODIC: bool>(&mut self, world: ContactWorld<'_>, kept: &Kept) -> Result<()> {
        let neighbors = world.neighbors;
        if self.generation != neighbors.generation {
            if PERIODIC && neighbors.images.len() != neighbors.pairs.len() {
                return Err(Error::InvalidArgument(format!(
                    "a periodic cell's neighbour list has {} pairs and {} images: its broad phase must give each pair its image",
                    neighbors.pairs.len(),
                    neighbors.images.len()
                )));
            }
            self.remap(&neighbors.pairs, &neighbors.images);
            self.tiles.rebuild(&neighbors.pairs, world.particles.len());
            self.cross_force.resize(self.tiles.cross_pair.len(), PairForce::default());
            self.generation = neighbors.generation;
        }
        let law = self.law;
        let input = Inputs { particles: world.particles, kept, dt: world.dt, started: self.started, cell: world.cell, images: &self.images };
        self.started = true;
        let tiles = &self.tiles;
        let n_tiles = tiles.len();
        self.tile_sums.resize(n_tiles, (0.0, 0.0));
        let pairs = &self.pairs;
        let state = TileSlices {
            history: &mut self.history[..],
            normal_force: &mut self.normal_force[..],
            tangential_force: &mut self.tangential_force[..],
            cross: &mut self.cross_force[..],
            force: &mut world.force[..],
            torque: &mut world.torque[..],
            sums: &mut self.tile_sums[..],
            first_tile: 0,
        };
        let kernel = simd();
        let tile_pass = |u: usize, mut s: TileSlices<'_, _>| {
            s.sums[0] = own_pairs::<N, T, D, HALF, PERIODIC>(&law, &input, pairs, tiles.pairs_of(u), &mut s, kernel);
        };
        if world.threads <= 1 || n_tiles < 2 {
            tiles.in_order(state, &tile_pass);
        } else {
            tiles.in_parallel(0..n_tiles, state, &tile_pass);
        }
        // the cross forces, each added to its second particle (a few per cent of the pairs,
        // in one pass: each particle's in pair order, after those of its own tile)
        for &c in &tiles.incoming {
            let pf = &self.cross_force[c as usize];
            if pf.touching {
                let j = pairs[tiles.cross_pair[c as usize] as usize][1] as usize;
                world.force[j] += pf.force;
                if T::ROTATES {
                    world.torque[j] += pf.torque_j;
                }
            }
        }
        if R::ACTIVE {
            let rate_of = if kept.is_kept() { &kept.angular[..] } else { &world.particles.angular_velocity[..] };
            self.dissipated += rolling_pass(
                &self.rolling,
                self.law.tangential.stiffness(),
                pairs,
                &self.normal_force,
                &mut self.rolling_spring,
                world.particles,
                rate_of,
                world.torque,
                world.dt,
            );
        }
        let (mut max_ratio, mut dissipated) = (0.0f64, 0.0);
        for &(m, d) in &self.tile_sums {
            max_ratio = max_ratio.max(m);
            dissipated += d;
        }
        self.dissipated += dissipated;
        world.monitor.max_overlap_ratio = max_ratio;
        if max_ratio > world.monitor.max_overlap_ratio_run {
            world.monitor.max_overlap_ratio_run = max_ratio;
        }
        if !(max_ratio <= self.max_overlap_ratio) {
            return Err(self.overlap_error(&world));
        }
        Ok(())
    }

    /// Energy in the contact springs, J.
    fn stored_energy(&self, world: &World) -> f64 {
        let p = &world.particles;
        let view = self.view();
        let mut e = 0.0;
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let d = view.branch(p, world.cell.as_ref(), k);
            let (i, j) = (i as usize, j as usize);
            let overlap = p.radius[i] + p.radius[j] - d.norm();
            let h = &self.history[k];
            if self.law.normal.engaged(overlap, &h.normal) {
                e += self.law.normal.elastic_energy(overlap, &h.normal);
                e += self.law.tangential.elastic_energy(&h.tangential);
            }
            if R::ACTIVE && self.rolling_spring[k] != 0.0 {
                let k_r = self.law.tangential.stiffness() * rolling_radius(p.radius[i], p.radius[j]).powi(2);
                e += self.rolling_spring[k] * self.rolling_spring[k] / (2.0 * k_r);
            }
        }
        e
    }
}

/// R_r = R_i R_j / (R_i + R_j), m.
#[inline(always)]
fn rolling_radius(ri: f64, rj: f64) -> f64 {
    ri * rj / (ri + rj)
}

/// The rolling moments of every pair, in pair order, after the contact forces (so each grain's
/// torque gets them in the same order on any thread count): each touching pair's spring and
/// dashpot ([`rolling_moment`]), -M on i and +M on j; a pair that does not touch has its spring
/// let go (its energy dissipated). `k_t` is the tangential stiffness (N/m), `rate_of` the
/// angular velocities the kicks move between (rad/s). Returns the energy dissipated, J.
#[inline(never)]
#[allow(clippy::too_many_arguments)] // the law, the pairs and their forces, the grains, the torques, dt
fn rolling_pass<R: RollingModel>(
    rolling: &R,
    k_t: f64,
    pairs: &[[u32; 2]],
    normal_force: &[f64],
    spring: &mut [f64],
    p: &crate::particles::Particles,
    rate_of: &[f64],
    torque: &mut [f64],
    dt: f64,
) -> f64 {
    let mut dissipated = 0.0;
    for (k, &[i, j]) in pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let r_r = rolling_radius(p.radius[i], p.radius[j]);
        let k_r = k_t * r_r * r_r;
        let fnorm = normal_force[k];
        if !(fnorm > 0.0) {
            if spring[k] != 0.0 {
                dissipated += spring[k] * spring[k] / (2.0 * k_r);
                spring[k] = 0.0;
            }
            continue;
        }
        let i_r = 1.0 / (1.0 / (p.inertia[i] + p.mass[i] * p.radius[i] * p.radius[i]) + 1.0 / (p.inertia[j] + p.mass[j] * p.radius[j] * p.radius[j]));
        let c_r = rolling.damping_ratio() * 2.0 * (i_r * k_r).sqrt();
        let (m, lost) = rolling_moment(&mut spring[k], rate_of[i] - rate_of[j], k_r, c_r, rolling.friction() * r_r * fnorm, dt);
        torque[i] -= m;
        torque[j] += m;
        dissipated += lost;
    }
    dissipated
}

/// One tile's pairs `range`, in order, each computed and added to its two particles; a cross
/// pair (second particle beyond the tile) only to its first, its force kept in `cross`.
/// Returns the largest overlap ratio and the energy dissipated, J, summed in pair order. With
/// `kernel` other than scalar the pairs' geometry is computed a few pairs at a time in SIMD
/// lanes ([`LaneGeometry`]) and each pair's law then runs on its lane: the same bits.
#[inline(never)]
fn own_pairs<N: NormalModel, T: TangentialModel, D: DampingModel, const HALF: bool, const PERIODIC: bool>(
    law: &ContactLaw<N, T, D>,
    input: &Inputs<'_>,
    pairs: &[[u32; 2]],
    range: std::ops::Range<usize>,
    s: &mut TileSlices<'_, PairHistory<N::State, T::State>>,
    kernel: Simd,
) -> (f64, f64) {
    match kernel {
        Simd::Scalar => own_pairs_in::<N, T, D, NoLanes, HALF, PERIODIC>(law, input, pairs, range, s),
        #[cfg(target_arch = "x86_64")]
        Simd::Sse2 => own_pairs_in::<N, T, D, crate::lanes::F64x2, HALF, PERIODIC>(law, input, pairs, range, s),
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => {
            #[target_feature(enable = "avx2")]
            unsafe fn avx2<N: NormalModel, T: TangentialModel, D: DampingModel, const HALF: bool, const PERIODIC: bool>(
                law: &ContactLaw<N, T, D>,
                input: &Inputs<'_>,
                pairs: &[[u32; 2]],
                range: std::ops::Range<usize>,
                s: &mut TileSlices<'_, PairHistory<N::State, T::State>>,
            ) -> (f64, f64) {
                own_pairs_in::<N, T, D, crate::lanes::F64x4, HALF, PERIODIC>(law, input, pairs, range, s)
            }
            // SAFETY: the stage runs the AVX2 kernel only where the processor has AVX2
            // (`Simd::available`, checked when it was chosen).
            debug_assert!(std::arch::is_x86_feature_detected!("avx2"));
            unsafe { avx2::<N, T, D, HALF, PERIODIC>(law, input, pairs, range, s) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        _ => own_pairs_in::<N, T, D, NoLanes, HALF, PERIODIC>(law, input, pairs, range, s),
    }
}

/// [`own_pairs`] with lanes `V` (`NoLanes`: one pair at a time, its geometry as the kernel
/// asks for it).
#[inline(always)]
fn own_pairs_in<N: NormalModel, T: TangentialModel, D: DampingModel, V: Lanes, const HALF: bool, const PERIODIC: bool>(
    law: &ContactLaw<N, T, D>,
    input: &Inputs<'_>,
    pairs: &[[u32; 2]],
    range: std::ops::Range<usize>,
    s: &mut TileSlices<'_, PairHistory<N::State, T::State>>,
) -> (f64, f64) {
    let (mut max_ratio, mut dissipated) = (0.0f64, 0.0);
    let first = s.first_particle();
    let TileSlices { history, normal_force, tangential_force, cross, force, torque, .. } = s;
    let (history, normal_force, tangential_force) = (&mut history[..], &mut normal_force[..], &mut tangential_force[..]);
    let (cross, force, torque) = (&mut cross[..], &mut force[..], &mut torque[..]);
    let end = first + force.len();
    let start = range.start;
    let mut c = 0;
    let mut k = start;
    if V::WIDTH > 1 {
        let mut lanes = LaneGeometry::default();
        while k + V::WIDTH <= range.end {
            lanes.compute::<V, HALF, PERIODIC>(input, pairs, k, T::ROTATES);
            for l in 0..V::WIDTH {
                let at = k + l - start;
                let pf = pair_kernel::<N, T, D, _, HALF>(
                    law,
                    input,
                    pairs[k + l],
                    &lanes.lane::<HALF>(l),
                    &mut history[at],
                    &mut normal_force[at],
                    &mut tangential_force[at],
                    &mut max_ratio,
                    &mut dissipated,
                );
                scatter::<T>(pairs[k + l], pf, first, end, force, torque, cross, &mut c);
            }
            k += V::WIDTH;
        }
    }
    #[allow(clippy::needless_range_loop)] // (k is the pair, l its place in the tile's slices)
    for k in k..range.end {
        let l = k - start;
        let geometry = ScalarGeometry::<HALF>::new::<PERIODIC>(input, k, pairs[k], T::ROTATES);
        let pf = pair_kernel::<N, T, D, _, HALF>(
            law,
            input,
            pairs[k],
            &geometry,
            &mut history[l],
            &mut normal_force[l],
            &mut tangential_force[l],
            &mut max_ratio,
            &mut dissipated,
        );
        scatter::<T>(pairs[k], pf, first, end, force, torque, cross, &mut c);
    }
    (max_ratio, dissipated)
}

/// Pair `pair`'s force `pf` added to its particles (the tile's from `first`, to `end`), or to
/// its first and kept in `cross[c]` for a cross pair, in pair order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn scatter<T: TangentialModel>(
    pair: [u32; 2],
    pf: PairForce,
    first: usize,
    end: usize,
    force: &mut [crate::Vec2],
    torque: &mut [f64],
    cross: &mut [PairForce],
    c: &mut usize,
) {
    let (i, j) = (pair[0] as usize - first, pair[1] as usize);
    if pf.touching {
        force[i] -= pf.force;
        if T::ROTATES {
            torque[i] += pf.torque_i;
        }
        if j < end {
            force[j - first] += pf.force;
            if T::ROTATES {
                torque[j - first] += pf.torque_j;
            }
        } else {
            cross[*c] = pf;
            *c += 1;
        }
    } else if j >= end {
        cross[*c].touching = false;
        *c += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::damping::*;
    use crate::contact::normal::*;
    use crate::contact::tangential::*;

    #[test]
    fn tangential_plastic_and_touching_history_follow_a_contact_across_rebuilds() {
        let law =
            ContactLaw { normal: WaltonBraun { loading: 1.0, unloading: 4.0 }, tangential: CoulombSpring { stiffness: 1.0, friction: 0.5 }, damping: Undamped };
        let mut stage = ContactStage::new(law, 0.1);
        stage.remap(&[[0, 1], [0, 2], [1, 3]], &[]);
        for (h, (n, (t, touching))) in stage.history.iter_mut().zip([1.0, 2.0, 3.0].into_iter().zip([10.0, 20.0, 30.0].into_iter().zip([true, true, false]))) {
            (h.normal, h.tangential, h.touching) = (n, t, touching);
        }
        // [0, 2] leaves, [0, 3] and [2, 3] arrive; [0, 1] and [1, 3] keep their history.
        stage.remap(&[[0, 1], [0, 3], [1, 3], [2, 3]], &[]);
        assert_eq!(stage.pairs, vec![[0, 1], [0, 3], [1, 3], [2, 3]]);
        assert_eq!(stage.history.iter().map(|h| h.normal).collect::<Vec<_>>(), vec![1.0, 0.0, 3.0, 0.0]);
        assert_eq!(stage.history.iter().map(|h| h.tangential).collect::<Vec<_>>(), vec![10.0, 0.0, 30.0, 0.0]);
        // a carried pair keeps whether it touched (else its next evaluation would take it for a
        // new contact and reset its spring); an arriving one has not touched
        assert_eq!(stage.history.iter().map(|h| h.touching).collect::<Vec<_>>(), vec![true, false, false, false]);
    }
}
