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
use kernel::{pair_kernel, PairForce, PairHistory};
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
        let started = self.started;
        self.started = true;
        let mut max_ratio = 0.0f64;
        let mut dissipated = 0.0;
        if world.threads <= 1 || self.pairs.len() < 2 * CHUNK {
            // Sequential: compute and scatter in one pass, in pair order.
            for start in (0..self.pairs.len()).step_by(CHUNK) {
                let mut chunk = 0.0;
                for k in start..(start + CHUNK).min(self.pairs.len()) {
                    let pf = pair_kernel::<N, T, D, HALF>(
                        &law,
                        world,
                        kept,
                        self.pairs[k],
                        &mut self.history[k],
                        &mut self.normal_force[k],
                        &mut self.tangential_force[k],
                        &mut max_ratio,
                        &mut chunk,
                        started,
                    );
                    if !pf.touching {
                        continue;
                    }
                    let [i, j] = self.pairs[k];
                    scatter(world, i as usize, j as usize, &pf, T::ROTATES);
                }
                dissipated += chunk;
            }
        } else {
            // Parallel: pair forces in chunks, then the same scatter in pair order, so the sums
            // are bit-identical to the sequential path.
            let w: &World = world;
            let mut chunks = std::mem::take(&mut self.chunk_sums);
            self
                .pairs
                .par_chunks(CHUNK)
                .zip(self.history.par_chunks_mut(CHUNK))
                .zip(self.normal_force.par_chunks_mut(CHUNK))
                .zip(self.tangential_force.par_chunks_mut(CHUNK))
                .zip(self.pair_force.par_chunks_mut(CHUNK))
                .map(|((((pairs, history), nf), tf), out)| {
                    let (mut m, mut d) = (0.0f64, 0.0);
                    for k in 0..pairs.len() {
                        out[k] = pair_kernel::<N, T, D, HALF>(&law, w, kept, pairs[k], &mut history[k], &mut nf[k], &mut tf[k], &mut m, &mut d, started);
                    }
                    (m, d)
                })
                .collect_into_vec(&mut chunks);
            for &(m, d) in &chunks {
                max_ratio = max_ratio.max(m);
                dissipated += d;
            }
            self.chunk_sums = chunks;
            for (k, pf) in self.pair_force.iter().enumerate().filter(|(_, pf)| pf.touching) {
                let [i, j] = self.pairs[k];
                scatter(world, i as usize, j as usize, pf, T::ROTATES);
            }
        }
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

#[inline(always)]
fn scatter(world: &mut World, i: usize, j: usize, pf: &PairForce, rotates: bool) {
    world.force[i] -= pf.force;
    world.force[j] += pf.force;
    if rotates {
        world.torque[i] += pf.torque_i;
        world.torque[j] += pf.torque_j;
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
