//! Disk-disk contact forces, composed from named sub-models.
//!
//! A contact law is a [`ContactLaw`] of a normal model ([`normal`]), a tangential model
//! ([`tangential`]) and a damping model ([`damping`]). [`ContactStage`] is generic over the
//! three, so each combination the case file chooses is compiled into its own loop, with no
//! per-pair test of what the scene fixed at build time. [`build_contact_stage`] picks the
//! combination from the case.

pub mod damping;
pub mod normal;
pub mod tangential;

use crate::case::{ContactSection, DampingLaw, NormalLaw, TangentialLaw};
use crate::error::{Error, Result};
use crate::step::{ContactForces, ContactView, ForceStage, Kept, Ledger, World};
use crate::Vec2;
use damping::{Dashpot, DampingModel, Undamped};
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

/// Force of one pair: on j it is `force`, on i `-force`; torques on i and j.
#[derive(Debug, Clone, Copy, Default)]
struct PairForce {
    force: Vec2,
    torque_i: f64,
    torque_j: f64,
    /// Whether the pair touches (a separated pair has nothing to scatter).
    touching: bool,
}

/// The dissipative part of a pair's last force (the dashpots; the whole tangential force while
/// slipping), N, along the normal and the tangent, and its power at the velocities it was
/// evaluated with, W: what the next evaluation needs to book its work at the full-step
/// velocity (see [`pair_kernel`]).
#[derive(Debug, Clone, Copy, Default)]
struct DissipativeState {
    normal: f64,
    tangential: f64,
    power: f64,
}

/// The history a candidate pair carries from one evaluation to the next (and across
/// neighbour-list rebuilds, while the pair stays listed).
#[derive(Debug, Clone, Copy, Default)]
struct PairHistory<NS: Copy + Default, TS: Copy + Default> {
    /// The normal model's (the hysteretic spring's plastic overlap; `()` for a linear one).
    normal: NS,
    /// The tangential model's (the spring's stretch; `()` without a tangential law).
    tangential: TS,
    /// The dissipative part of its last force, for the energy ledger.
    dissipative: DissipativeState,
    /// Whether it touched at the last evaluation (a pair that touches now and did not then has
    /// just closed; kept under the predicted integrator only, see [`pair_kernel`]).
    touching: bool,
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
            max_overlap_ratio,
            dissipated: 0.0,
            started: false,
        }
    }

    /// Takes the new neighbour list, carrying the history of pairs present in both (both lists
    /// are sorted, so this is one merge pass).
    fn remap(&mut self, new_pairs: &[[u32; 2]]) {
        let n = new_pairs.len();
        let mut history = vec![PairHistory::default(); n];
        let mut nf = vec![0.0; n];
        let mut tf = vec![0.0; n];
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
        self.history = history;
        self.normal_force = nf;
        self.tangential_force = tf;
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

/// Force of one candidate pair; updates its history. Returns the pair force and records normal
/// and tangential force magnitudes. Pairs not touching have their history reset. Adds the
/// energy the contact dissipates over the step (dashpots at the approach rate, plastic flow,
/// Coulomb slip, and the tangential spring's energy when the contact opens) to `dissipated`, J.
///
/// Each dissipative force g is booked at the velocity it is evaluated with (-g v dt), but both
/// integrators change the kinetic energy by exactly g (v_eval + v_next)/2 dt, with v_next the
/// velocity of the next evaluation (velocity Verlet: v_(n+1/2) and v_(n+3/2), whose mean is
/// v_(n+1); symplectic Euler: v_n and v_(n+1)). The difference is O(dt) per unit time and
/// systematic: a heavily damped scene's ledger would not close (a third of the energy turned
/// over at 0.9 of the stability limit). So the next evaluation re-books the pair's last g at
/// the mean velocity, from its [`DissipativeState`], and the dissipated energy is the
/// integrator's own (the direction of g is taken at the new evaluation: an O(dt^2) difference).
///
/// With `HALF` (the predicted velocity-Verlet integrator) the particles' velocities are the
/// predicted full-step ones, which the dashpots see, and the tangential spring is stretched at
/// the rate of the kept half-step velocities ([`Kept`]), the one the drift
/// moved the particles with, so the spring stays consistent with the positions.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // 10: the law, the state it reads, the pair's own state, the sums it adds to
fn pair_kernel<N: NormalModel, T: TangentialModel, D: DampingModel, const HALF: bool>(
    law: &ContactLaw<N, T, D>,
    world: &World,
    kept: &Kept,
    pair: [u32; 2],
    history: &mut PairHistory<N::State, T::State>,
    normal_force: &mut f64,
    tangential_force: &mut f64,
    max_ratio: &mut f64,
    dissipated: &mut f64,
    started: bool,
) -> PairForce {
    let PairHistory { normal: normal_state, tangential: tangential_state, dissipative: last, touching } = history;
    let dissipative = D::DAMPS || T::SLIPS;
    let p = &world.particles;
    let (i, j) = (pair[0] as usize, pair[1] as usize);
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let d = p.position[j] - p.position[i];
    let reach = ri + rj;
    let dist2 = d.norm_squared();
    // Cheap rejection of separated pairs; a bonded model may still hold them.
    if dist2 >= reach * reach && !law.normal.engaged(-1.0, normal_state) {
        // the pair just opened if its spring holds energy or it left a dissipative force
        let stored = T::ROTATES && law.tangential.elastic_energy(tangential_state) != 0.0;
        let booked = dissipative && (last.normal != 0.0 || last.tangential != 0.0);
        if stored || booked {
            let (approach, slip) = kicked_rates::<HALF>(world, kept, i, j, d / dist2.sqrt(), ri, rj, T::ROTATES);
            if stored {
                *dissipated += law.tangential.opened(tangential_state, slip, world.dt, law.tangential.slipped(*tangential_force, *normal_force));
            }
            if booked {
                // re-book its last dissipative force, and forget it
                rebook(last, approach, slip, 0.0, 0.0, world.dt, dissipated);
            }
        }
        *normal_state = N::State::default();
        *tangential_state = T::State::default();
        *normal_force = 0.0;
        *tangential_force = 0.0;
        if HALF {
            *touching = false; // (only the predicted integrator resolves contact onsets)
        }
        return PairForce::default();
    }
    let dist = dist2.sqrt();
    let n = d / dist;
    let overlap = reach - dist;
    let ratio = overlap / ri.min(rj);
    if ratio > *max_ratio {
        *max_ratio = ratio;
    }
    let (approach, slip) = rates(&p.velocity, &p.angular_velocity, i, j, n, ri, rj, T::ROTATES);
    // the rates the kicks move between: the same, or the kept half-step ones under HALF
    let (kicked_approach, kicked_slip) = if HALF { kicked_rates::<HALF>(world, kept, i, j, n, ri, rj, T::ROTATES) } else { (approach, slip) };
    let history = *normal_state;
    // With HALF (the predicted integrator), a contact that closed during the last step gets the
    // share of the dashpot impulse it was closed for: the dashpots switch on with a jump
    // (c v at first touch), and a whole step of it is an O(dt) impulse error per contact event,
    // which caps the scheme at first order in a granular assembly. The kicks spread the force
    // at t_n over [t_n - dt/2, t_n + dt/2]; the contact began at t_c = t_n - overlap / approach,
    // within the last step, so it has been closed for overlap / approach + dt/2 of the time the
    // force now stands for. That share runs from 1/2 to 3/2: above 1 when the contact began in
    // the first half of the step, whose [t_c, t_n - dt/2] the last evaluation (before the
    // touch) could not cover; capping it at 1 lost c v dt/8 per contact on average, a
    // first-order error. Its tangential spring has been stretched only since t_c, not over the
    // whole step (the fraction `closed_for` of it). A new contact is one that did not touch at the last
    // evaluation (not one without force: a contact held at zero force by the no-tension clamp,
    // or in the hysteretic spring's plastic gap, is closed all along), and not at the scene's
    // first evaluation (`started` false: a pair overlapping at t = 0 is in contact from the
    // start, not since a step that never was).
    let new_contact = HALF && started && !*touching && approach > 0.0;
    let closed_for = if new_contact { (overlap / (approach * world.dt)).min(1.0) } else { 1.0 };
    let onset = if new_contact {
        // the dashpot stops the approach at the rate lambda = c (1/m_i + 1/m_j) (along the
        // normal: a wall particle moves in x only, a ground one not at all): over the closed
        // time tau its impulse is c v (1 - e^(-lambda tau)) / lambda, which is c v tau to first
        // order and saturates at the pair's momentum where lambda dt is not small. The share is
        // so in (0, 3/2], and (1/2, 3/2] as lambda dt goes to 0.
        let tau = (closed_for + 0.5) * world.dt;
        let lambda = law.damping.normal_coefficient() * (along_normal_inv_mass(p, i, n) + along_normal_inv_mass(p, j, n));
        if lambda > 0.0 { -(-lambda * tau).exp_m1() / (lambda * world.dt) } else { closed_for + 0.5 }
    } else {
        1.0
    };
    if HALF {
        *touching = true;
    }
    let fel = law.normal.elastic_force(overlap, normal_state);
    let dashpot = law.damping.normal(approach);
    // The contact's force now (what its Coulomb cap and the tangential spring's history
    // follow), and the force the kicks apply, with a new contact's dashpot share: the share is
    // an impulse over the window, not a force of the contact, and had it entered the cap or the
    // spring's reset on slip it would have left a dt-independent error in the spring's history.
    let force_now = law.normal.total_force(fel, dashpot, normal_state);
    let fnorm = if new_contact { law.normal.total_force(fel, dashpot * onset, normal_state) } else { force_now };
    // (whether the last evaluation slipped, from the forces it left, before they are replaced;
    // a pair that slipped at its touch reads as slipping: it left no force, and a zero cap)
    let was_slipping = T::ROTATES && law.tangential.slipped(*tangential_force, *normal_force);
    *normal_force = force_now;
    // the dashpot's share of the force actually applied (after the no-tension clamp)
    let damping_force = fnorm - fel;
    *dissipated += damping_force * approach * world.dt + law.normal.plastic_dissipation(&history, normal_state);
    // the tangential force and its dissipative part (none without a tangential law); the spring
    // is stretched at the kicked slip rate, over the part of the step the pair was in contact
    let (ft, gt) = if T::ROTATES {
        let spring_rate = if HALF { kicked_slip * closed_for } else { slip };
        // the history at the touch (its slip there, against the dashpots' forces alone),
        // which the stretch since then adds to, and the tangential force the touch switched on
        let (at_touch, spring_at_touch) = if new_contact {
            law.tangential.at_touch(slip, law.damping.tangential(), law.normal.total_force(0.0, dashpot, normal_state), tangential_state, dissipated)
        } else {
            (0.0, 0.0)
        };
        let (ft, gt) = law.tangential.force(slip, spring_rate, law.damping.tangential(), force_now, world.dt, was_slipping, tangential_state, dissipated);
        *tangential_force = ft;
        if new_contact {
            // the share of the window of the force the touch switched on, as for the normal
            // dashpot, booked at the rate it is evaluated with like the part `force` booked
            let extra = (onset - 1.0) * at_touch;
            *dissipated -= extra * slip * world.dt;
            if spring_at_touch != 0.0 && !law.tangential.slipped(ft, force_now) {
                // a spring that took its reset at the touch and now sticks: its sticking spell
                // began at the touch, not at an evaluation, and the kicks give the grains half a
                // step of its force where it has worked for `closed_for` of one (against the
                // start the law books, half of `closed_for`)
                *dissipated += spring_at_touch * kicked_slip * world.dt * 0.5 * (closed_for - 1.0);
            }
            (ft + extra, gt + extra)
        } else {
            (ft, gt)
        }
    } else {
        (0.0, 0.0)
    };
    if dissipative {
        if HALF {
            // book at the velocities the kicks move between (the half-step ones), not the
            // predicted ones the forces were evaluated with
            *dissipated += (damping_force * (kicked_approach - approach) - gt * (kicked_slip - slip)) * world.dt;
        }
        rebook(last, kicked_approach, kicked_slip, damping_force, gt, world.dt, dissipated);
    }
    if T::ROTATES {
        let t = Vec2::new(-n.y, n.x);
        PairForce { force: n * fnorm + t * ft, torque_i: -ft * ri, torque_j: -ft * rj, touching: true }
    } else {
        PairForce { force: n * fnorm, touching: true, ..PairForce::default() }
    }
}

/// Inverse mass of particle `k` along the unit normal `n`, 1/kg, as the integrator moves it: a
/// grain freely, a laminar wall particle in x only, a ground particle not at all.
#[inline(always)]
fn along_normal_inv_mass(p: &crate::particles::Particles, k: usize, n: Vec2) -> f64 {
    if k < p.walls().start {
        p.inv_mass[k]
    } else if k < p.ground().start {
        p.inv_mass[k] * n.x * n.x
    } else {
        0.0
    }
}

/// Approach rate (m/s, positive closing) and, when the law `rotates` (a constant of the law, so
/// the test folds away), slip rate of the contact point of j relative to i along the tangent
/// (-n_y, n_x) (m/s; 0 without), from velocities `v`, `w`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rates(v: &[Vec2], w: &[f64], i: usize, j: usize, n: Vec2, ri: f64, rj: f64, rotates: bool) -> (f64, f64) {
    let dv = v[j] - v[i];
    let slip = if rotates { dv.dot(&Vec2::new(-n.y, n.x)) - w[j] * rj - w[i] * ri } else { 0.0 };
    (-dv.dot(&n), slip)
}

/// [`rates`] at the velocities the kicks move between: the kept half-step ones under `HALF`,
/// the particles' own otherwise.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kicked_rates<const HALF: bool>(world: &World, kept: &Kept, i: usize, j: usize, n: Vec2, ri: f64, rj: f64, rotates: bool) -> (f64, f64) {
    let h = kept;
    let p = &world.particles;
    if HALF {
        rates(&h.linear, &h.angular, i, j, n, ri, rj, rotates)
    } else {
        rates(&p.velocity, &p.angular_velocity, i, j, n, ri, rj, rotates)
    }
}

/// At a pair's evaluation with approach rate `approach` and slip rate `slip` (m/s): books the
/// last dissipative force again at the mean of its evaluation's velocity and this one (its
/// power on the particles is -g_n approach + g_t slip, W), then keeps this evaluation's
/// dissipative force (`normal`, `tangential`, N; zero for a pair that opened) and its power.
#[inline(always)]
fn rebook(last: &mut DissipativeState, approach: f64, slip: f64, normal: f64, tangential: f64, dt: f64, dissipated: &mut f64) {
    let power = |normal: f64, tangential: f64| -normal * approach + tangential * slip;
    *dissipated -= 0.5 * (power(last.normal, last.tangential) - last.power) * dt;
    *last = DissipativeState { normal, tangential, power: power(normal, tangential) };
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
    /// inlined: each kernel is its own function, laid out on its own (inlined into `run`, the
    /// predicted kernel's extra code cost the velocity-Verlet one 12 %).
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
            let chunks: Vec<(f64, f64)> = self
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
                .collect();
            for (m, d) in chunks {
                max_ratio = max_ratio.max(m);
                dissipated += d;
            }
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
