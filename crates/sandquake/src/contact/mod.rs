//! Disk-disk contact forces, composed from named sub-models.
//!
//! A contact law is a [`ContactLaw`] of a normal model ([`normal`]), a tangential model
//! ([`tangential`]) and a damping model ([`damping`]). [`ContactStage`] is generic over the
//! three, so each combination the case file chooses is compiled into its own loop, with no
//! per-pair test of what the scene fixed at build time. [`build_contact_stage`] picks the
//! combination from the case.

pub mod damping;
mod kernel;
pub mod normal;
pub mod tangential;

use crate::case::{ContactSection, DampingLaw, NormalLaw, TangentialLaw};
use crate::error::{Error, Result};
use crate::step::{ContactForces, ContactView, ForceStage, Kept, Ledger, World};
use damping::{Dashpot, DampingModel, Undamped};
use kernel::{pair_kernel, Inputs, PairForce, PairHistory};
use normal::{BondedLinear, LinearSpring, NormalModel, WaltonBraun};
use rayon::prelude::*;
use tangential::{CoulombSpring, Frictionless, StickSpring, TangentialModel};

/// A contact law: normal, tangential and damping sub-models.
#[derive(Debug, Clone, Copy)]
pub struct ContactLaw<N, T, D> {
    pub normal: N,
    pub tangential: T,
    pub damping: D,
}

/// Pairs per parallel work item.
const CHUNK: usize = 2048;
/// The contact stage: owns the per-pair history (tangential spring, plastic overlap), keeps it
/// across neighbour-list rebuilds, and adds the contact forces to the world.
pub struct ContactStage<N: NormalModel, T: TangentialModel, D: DampingModel> {
    law: ContactLaw<N, T, D>,
    generation: u64,
    pairs: Vec<[u32; 2]>,
    /// Per pair: what its next evaluation needs of the last.
    history: Vec<PairHistory<N::State, T::State>>,
    /// Per pair: the normal and tangential force of the last evaluation (what outputs read).
    normal_force: Vec<f64>,
    tangential_force: Vec<f64>,
    pair_force: Vec<PairForce>,
    /// Per chunk of pairs: the largest overlap ratio and the dissipated energy (the parallel
    /// path's partial sums, added in chunk order).
    chunk_sums: Vec<(f64, f64)>,
    /// The arrays of the previous neighbour list, kept to reuse their memory at the next remap.
    spare: (Vec<PairHistory<N::State, T::State>>, Vec<f64>, Vec<f64>),
    /// Overlap guard: largest allowed overlap / smaller radius.
    max_overlap_ratio: f64,
    /// Energy dissipated by the contacts so far, J (summed per chunk of `CHUNK` pairs, then
    /// over the chunks in order, so it does not depend on the thread count).
    dissipated: f64,
    /// Whether the stage has evaluated once (the scene's forces at t = 0): from then on a pair
    /// that touches and did not at the last evaluation has just closed.
    started: bool,
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel> ContactStage<N, T, D> {
    pub fn new(law: ContactLaw<N, T, D>, max_overlap_ratio: f64) -> Self {
        Self {
            law,
            generation: u64::MAX,
            pairs: Vec::new(),
            history: Vec::new(),
            normal_force: Vec::new(),
            tangential_force: Vec::new(),
            pair_force: Vec::new(),
            chunk_sums: Vec::new(),
            spare: (Vec::new(), Vec::new(), Vec::new()),
            max_overlap_ratio,
            dissipated: 0.0,
            started: false,
        }
    }

    /// Takes the new neighbour list, carrying the history of pairs present in both (both lists
    /// are sorted, so this is one merge pass).
    fn remap(&mut self, new_pairs: &[[u32; 2]]) {
        let n = new_pairs.len();
        let (mut history, mut nf, mut tf) = std::mem::take(&mut self.spare);
        history.clear();
        history.resize(n, PairHistory::default());
        nf.clear();
        nf.resize(n, 0.0);
        tf.clear();
        tf.resize(n, 0.0);
        let (mut a, mut b) = (0, 0);
        while a < self.pairs.len() && b < n {
            match self.pairs[a].cmp(&new_pairs[b]) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    history[b] = self.history[a];
                    nf[b] = self.normal_force[a];
                    tf[b] = self.tangential_force[a];
                    a += 1;
                    b += 1;
                }
            }
        }
        self.pairs.clear();
        self.pairs.extend_from_slice(new_pairs);
        let old_history = std::mem::replace(&mut self.history, history);
        let old_nf = std::mem::replace(&mut self.normal_force, nf);
        let old_tf = std::mem::replace(&mut self.tangential_force, tf);
        self.spare = (old_history, old_nf, old_tf);
        self.pair_force.resize(n, PairForce::default());
    }

    fn overlap_error(&self, world: &World) -> Error {
        let p = &world.particles;
        let (mut worst, mut at) = (0.0, 0);
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let ov = p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm();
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

impl<N: NormalModel, T: TangentialModel, D: DampingModel> ForceStage for ContactStage<N, T, D> {
    fn add_forces(&mut self, world: &mut World, kept: &Kept) -> Result<()> {
        // which kernel: decided once per step, not per pair
        if kept.is_kept() {
            self.run_pairs::<true>(world, kept)
        } else {
            self.run_pairs::<false>(world, kept)
        }
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel> Ledger for ContactStage<N, T, D> {
    fn potential_energy(&self, world: &World) -> f64 {
        self.stored_energy(world)
    }

    fn dissipated_energy(&self) -> f64 {
        self.dissipated
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel> ContactForces for ContactStage<N, T, D> {
    fn view(&self) -> ContactView<'_> {
        ContactView { pairs: &self.pairs, normal_force: &self.normal_force, tangential_force: &self.tangential_force }
    }
}

impl<N: NormalModel, T: TangentialModel, D: DampingModel> ContactStage<N, T, D> {
    /// One step of every candidate pair, with the kernel for `HALF` (see [`pair_kernel`]). Not
    /// inlined: each kernel is its own function, laid out on its own, so the predicted
    /// kernel's extra code does not slow the velocity-Verlet one.
    #[inline(never)]
    fn run_pairs<const HALF: bool>(&mut self, world: &mut World, kept: &Kept) -> Result<()> {
        if self.generation != world.neighbors.generation {
            let pairs = std::mem::take(&mut world.neighbors.pairs);
            self.remap(&pairs);
            world.neighbors.pairs = pairs;
            self.generation = world.neighbors.generation;
        }
        let law = self.law;
        let input = Inputs { particles: &world.particles, kept, dt: world.dt, started: self.started };
        self.started = true;
        let (force, torque) = (&mut world.force, &mut world.torque);
        let n_chunks = self.pairs.len().div_ceil(CHUNK);
        // The pairs' chunks up to `fused` are computed and scattered in one pass, in pair order;
        // those after it are computed into `pair_force` (by the other threads, while the first
        // runs) and scattered after, in pair order: every particle gets the same additions in
        // the same order on any thread count, and the energy sums are per chunk, added in chunk
        // order.
        let fused = if world.threads <= 1 || n_chunks < 2 {
            n_chunks
        } else {
            // the one-pass share that balances the two: computing alone and storing a pair's
            // force costs about 1.1 times computing and scattering it in one pass (N = 20,000)
            let t = world.threads as f64;
            (((n_chunks as f64) / (1.0 + (t - 1.0) / 1.1)).round() as usize).clamp(1, n_chunks)
        };
        let split = (fused * CHUNK).min(self.pairs.len());
        let (pairs_a, pairs_b) = self.pairs.split_at(split);
        let (history_a, history_b) = self.history.split_at_mut(split);
        let (nf_a, nf_b) = self.normal_force.split_at_mut(split);
        let (tf_a, tf_b) = self.tangential_force.split_at_mut(split);
        let pair_force_b = &mut self.pair_force[split..];
        let mut sums_b = std::mem::take(&mut self.chunk_sums);
        let mut stored = |sums: &mut Vec<(f64, f64)>| {
            pairs_b
                .par_chunks(CHUNK)
                .zip(history_b.par_chunks_mut(CHUNK))
                .zip(nf_b.par_chunks_mut(CHUNK))
                .zip(tf_b.par_chunks_mut(CHUNK))
                .zip(pair_force_b.par_chunks_mut(CHUNK))
                .map(|((((pairs, history), nf), tf), out)| {
                    let (mut m, mut d) = (0.0f64, 0.0);
                    for k in 0..pairs.len() {
                        out[k] = pair_kernel::<N, T, D, HALF>(&law, &input, pairs[k], &mut history[k], &mut nf[k], &mut tf[k], &mut m, &mut d);
                    }
                    (m, d)
                })
                .collect_into_vec(sums);
        };
        let (mut max_ratio, mut dissipated) = if pairs_b.is_empty() {
            sums_b.clear();
            one_pass::<N, T, D, HALF>(&law, &input, pairs_a, history_a, nf_a, tf_a, force, torque)
        } else {
            rayon::join(|| one_pass::<N, T, D, HALF>(&law, &input, pairs_a, history_a, nf_a, tf_a, force, torque), || stored(&mut sums_b)).0
        };
        for &(m, d) in &sums_b {
            max_ratio = max_ratio.max(m);
            dissipated += d;
        }
        for (&[i, j], pf) in pairs_b.iter().zip(pair_force_b.iter()) {
            if pf.touching {
                scatter(force, torque, i as usize, j as usize, pf, T::ROTATES);
            }
        }
        self.chunk_sums = sums_b;
        self.dissipated += dissipated;
        world.monitor.max_overlap_ratio = max_ratio;
        if max_ratio > world.monitor.max_overlap_ratio_run {
            world.monitor.max_overlap_ratio_run = max_ratio;
        }
        if !(max_ratio <= self.max_overlap_ratio) {
            return Err(self.overlap_error(world));
        }
        Ok(())
    }

    /// Energy in the contact springs, J.
    fn stored_energy(&self, world: &World) -> f64 {
        let p = &world.particles;
        let mut e = 0.0;
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let overlap = p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm();
            let h = &self.history[k];
            if self.law.normal.engaged(overlap, &h.normal) {
                e += self.law.normal.elastic_energy(overlap, &h.normal);
                e += self.law.tangential.elastic_energy(&h.tangential);
            }
        }
        e
    }
}

/// The pairs computed and scattered in one pass, in pair order; returns the largest overlap
/// ratio and the energy dissipated, summed per chunk of `CHUNK` pairs and then over the chunks
/// in order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn one_pass<N: NormalModel, T: TangentialModel, D: DampingModel, const HALF: bool>(
    law: &ContactLaw<N, T, D>,
    input: &Inputs<'_>,
    pairs: &[[u32; 2]],
    history: &mut [PairHistory<N::State, T::State>],
    normal_force: &mut [f64],
    tangential_force: &mut [f64],
    force: &mut [crate::Vec2],
    torque: &mut [f64],
) -> (f64, f64) {
    let (mut max_ratio, mut dissipated) = (0.0f64, 0.0);
    for start in (0..pairs.len()).step_by(CHUNK) {
        let mut chunk = 0.0;
        for k in start..(start + CHUNK).min(pairs.len()) {
            let pf = pair_kernel::<N, T, D, HALF>(law, input, pairs[k], &mut history[k], &mut normal_force[k], &mut tangential_force[k], &mut max_ratio, &mut chunk);
            if pf.touching {
                let [i, j] = pairs[k];
                scatter(force, torque, i as usize, j as usize, &pf, T::ROTATES);
            }
        }
        dissipated += chunk;
    }
    (max_ratio, dissipated)
}

#[inline(always)]
fn scatter(force: &mut [crate::Vec2], torque: &mut [f64], i: usize, j: usize, pf: &PairForce, rotates: bool) {
    force[i] -= pf.force;
    force[j] += pf.force;
    if rotates {
        torque[i] += pf.torque_i;
        torque[j] += pf.torque_j;
    }
}

/// Summary of the chosen law, for `check` and the time-step estimate.
#[derive(Debug, Clone, Copy)]
pub struct LawSummary {
    /// Stiffest normal branch, N/m.
    pub normal_stiffness: f64,
    pub tangential_stiffness: f64,
    pub normal_damping: f64,
    pub tangential_damping: f64,
    pub rotates: bool,
    pub description: &'static str,
}

/// Builds the contact stage the case asks for: one monomorphised [`ContactStage`] per
/// combination of sub-models.
pub fn build_contact_stage(c: &ContactSection, max_overlap_ratio: f64) -> (Box<dyn ContactForces>, LawSummary) {
    fn finish<N: NormalModel, T: TangentialModel, D: DampingModel>(
        law: ContactLaw<N, T, D>,
        max_overlap_ratio: f64,
    ) -> (Box<dyn ContactForces>, LawSummary) {
        let summary = LawSummary {
            normal_stiffness: law.normal.max_stiffness(),
            tangential_stiffness: law.tangential.stiffness(),
            normal_damping: law.damping.normal_coefficient(),
            tangential_damping: if T::ROTATES { law.damping.tangential() } else { 0.0 },
            rotates: T::ROTATES,
            description: N::NAME,
        };
        (Box::new(ContactStage::new(law, max_overlap_ratio)), summary)
    }
    fn with_damping<N: NormalModel, T: TangentialModel>(
        n: N,
        t: T,
        c: &ContactSection,
        m: f64,
    ) -> (Box<dyn ContactForces>, LawSummary) {
        match c.damping {
            DampingLaw::None {} => finish(ContactLaw { normal: n, tangential: t, damping: Undamped }, m),
            DampingLaw::Dashpot { normal, tangential } => {
                finish(ContactLaw { normal: n, tangential: t, damping: Dashpot { normal, tangential } }, m)
            }
        }
    }
    fn with_tangential<N: NormalModel>(n: N, c: &ContactSection, m: f64) -> (Box<dyn ContactForces>, LawSummary) {
        match c.tangential {
            TangentialLaw::None {} => with_damping(n, Frictionless, c, m),
            TangentialLaw::Coulomb { stiffness, friction } => with_damping(n, CoulombSpring { stiffness, friction }, c, m),
            TangentialLaw::Stick { stiffness } => with_damping(n, StickSpring { stiffness }, c, m),
        }
    }
    match c.normal {
        NormalLaw::Linear { stiffness } => with_tangential(LinearSpring { stiffness }, c, max_overlap_ratio),
        NormalLaw::LinearBonded { stiffness } => with_tangential(BondedLinear { stiffness }, c, max_overlap_ratio),
        NormalLaw::Hysteretic { stiffness, unloading_ratio } => {
            with_tangential(WaltonBraun { loading: stiffness, unloading: stiffness * unloading_ratio }, c, max_overlap_ratio)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangential_plastic_and_touching_history_follow_a_contact_across_rebuilds() {
        let law = ContactLaw {
            normal: WaltonBraun { loading: 1.0, unloading: 4.0 },
            tangential: CoulombSpring { stiffness: 1.0, friction: 0.5 },
            damping: Undamped,
        };
        let mut stage = ContactStage::new(law, 0.1);
        stage.remap(&[[0, 1], [0, 2], [1, 3]]);
        for (h, (n, (t, touching))) in stage.history.iter_mut().zip([1.0, 2.0, 3.0].into_iter().zip([10.0, 20.0, 30.0].into_iter().zip([true, true, false]))) {
            (h.normal, h.tangential, h.touching) = (n, t, touching);
        }
        // [0, 2] leaves, [0, 3] and [2, 3] arrive; [0, 1] and [1, 3] keep their history.
        stage.remap(&[[0, 1], [0, 3], [1, 3], [2, 3]]);
        assert_eq!(stage.pairs, vec![[0, 1], [0, 3], [1, 3], [2, 3]]);
        assert_eq!(stage.history.iter().map(|h| h.normal).collect::<Vec<_>>(), vec![1.0, 0.0, 3.0, 0.0]);
        assert_eq!(stage.history.iter().map(|h| h.tangential).collect::<Vec<_>>(), vec![10.0, 0.0, 30.0, 0.0]);
        // a carried pair keeps whether it touched (else its next evaluation would take it for a
        // new contact and reset its spring); an arriving one has not touched
        assert_eq!(stage.history.iter().map(|h| h.touching).collect::<Vec<_>>(), vec![true, false, false, false]);
    }
}
