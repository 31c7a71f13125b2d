//! The force of one candidate pair under a contact law, with its history and its bookings in
//! the energy ledger: the kernel every monomorphised [`super::stage::ContactStage`] loops over.

use super::damping::DampingModel;
use super::law::ContactLaw;
use super::normal::NormalModel;
use super::tangential::TangentialModel;
use crate::lanes::{Lanes, MAX_LANES};
use crate::particles::Particles;
use crate::world::{Kept, PeriodicCell};
use crate::Vec2;

/// What the kernel reads besides the pair's own state: the particles (positions, velocities,
/// radii, inverse masses), the integrator's kept velocities, the time step, s, and whether the
/// stage has evaluated before (the scene's forces at t = 0 are its first evaluation); in a
/// periodic cell, the cell and each pair's image of j (the neighbour list's).
#[derive(Clone, Copy)]
pub(super) struct Inputs<'a> {
    pub(super) particles: &'a Particles,
    pub(super) kept: &'a Kept,
    pub(super) dt: f64,
    pub(super) started: bool,
    pub(super) cell: Option<&'a PeriodicCell>,
    pub(super) images: &'a [[i8; 2]],
}

impl Inputs<'_> {
    /// The branch from i to j of pair `k` and the relative velocity of the cell's homogeneous
    /// flow at it (L d), m and m/s; with `PERIODIC` false (no cell) the branch alone.
    #[inline(always)]
    fn branch<const PERIODIC: bool>(&self, k: usize, i: usize, j: usize) -> (Vec2, Option<Vec2>) {
        let p = self.particles;
        let d = p.position[j] - p.position[i];
        if PERIODIC {
            let cell = self.cell.expect("a periodic kernel runs with its cell");
            let d = d + cell.shift(self.images[k]);
            (d, Some(cell.velocity_gradient * d))
        } else {
            (d, None)
        }
    }
}

/// What the kernel needs of a pair's geometry and relative motion: computed as the kernel
/// asks for it, one pair at a time ([`ScalarGeometry`]), or beforehand for a few pairs at once
/// in SIMD lanes ([`LaneGeometry`]), to the same bits.
pub(super) trait PairGeometry {
    /// The radii of i and j, m.
    fn radii(&self) -> (f64, f64);
    /// Whether the two disks are apart (the branch at least as long as the radii's sum).
    fn separated(&self) -> bool;
    /// The unit normal from i to j, the overlap (m) and the overlap over the smaller radius.
    fn contact(&self) -> (Vec2, f64, f64);
    /// The approach and slip rates at the particles' velocities, m/s ([`rates`]), along `n`,
    /// which must be [`Self::contact`]'s normal (the lanes computed theirs along it and ignore
    /// the argument).
    fn rates(&self, n: Vec2) -> (f64, f64);
    /// The same at the velocities the kicks move between ([`kicked_rates`]).
    fn kicked_rates(&self, n: Vec2) -> (f64, f64);
}

/// A pair's geometry computed as the kernel asks for it: the branch now, the rest only when
/// the pair touches (or must book its opening).
pub(super) struct ScalarGeometry<'a, const HALF: bool> {
    input: &'a Inputs<'a>,
    i: usize,
    j: usize,
    ri: f64,
    rj: f64,
    d: Vec2,
    flow: Option<Vec2>,
    dist2: f64,
    rotates: bool,
}

impl<'a, const HALF: bool> ScalarGeometry<'a, HALF> {
    /// Pair `k`, `pair`, of `input`, under a law that rotates or not.
    #[inline(always)]
    pub(super) fn new<const PERIODIC: bool>(input: &'a Inputs<'a>, k: usize, pair: [u32; 2], rotates: bool) -> Self {
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        let p = input.particles;
        let (d, flow) = input.branch::<PERIODIC>(k, i, j);
        ScalarGeometry { input, i, j, ri: p.radius[i], rj: p.radius[j], d, flow, dist2: d.norm_squared(), rotates }
    }
}

impl<const HALF: bool> PairGeometry for ScalarGeometry<'_, HALF> {
    #[inline(always)]
    fn radii(&self) -> (f64, f64) {
        (self.ri, self.rj)
    }
    #[inline(always)]
    fn separated(&self) -> bool {
        let reach = self.ri + self.rj;
        self.dist2 >= reach * reach
    }
    #[inline(always)]
    fn contact(&self) -> (Vec2, f64, f64) {
        let dist = self.dist2.sqrt();
        let n = self.d / dist;
        let overlap = (self.ri + self.rj) - dist;
        (n, overlap, overlap / self.ri.min(self.rj))
    }
    #[inline(always)]
    fn rates(&self, n: Vec2) -> (f64, f64) {
        let p = self.input.particles;
        rates(&p.velocity, &p.angular_velocity, self.i, self.j, n, self.ri, self.rj, self.rotates, self.flow)
    }
    #[inline(always)]
    fn kicked_rates(&self, n: Vec2) -> (f64, f64) {
        kicked_rates::<HALF>(self.input, self.i, self.j, n, self.ri, self.rj, self.rotates, self.flow)
    }
}

/// The geometry of up to [`MAX_LANES`] consecutive pairs, computed together in SIMD
/// lanes by [`LaneGeometry::compute`] with the scalar kernel's operations in its order, so
/// each lane holds the bits [`ScalarGeometry`] would give.
pub(super) struct LaneGeometry {
    ri: [f64; MAX_LANES],
    rj: [f64; MAX_LANES],
    dist2: [f64; MAX_LANES],
    nx: [f64; MAX_LANES],
    ny: [f64; MAX_LANES],
    overlap: [f64; MAX_LANES],
    ratio: [f64; MAX_LANES],
    approach: [f64; MAX_LANES],
    slip: [f64; MAX_LANES],
    kicked_approach: [f64; MAX_LANES],
    kicked_slip: [f64; MAX_LANES],
}

impl Default for LaneGeometry {
    fn default() -> Self {
        let z = [0.0; MAX_LANES];
        LaneGeometry { ri: z, rj: z, dist2: z, nx: z, ny: z, overlap: z, ratio: z, approach: z, slip: z, kicked_approach: z, kicked_slip: z }
    }
}

impl LaneGeometry {
    /// The geometry of pairs `k0 .. k0 + V::WIDTH` of `pairs`: the branch (with a periodic
    /// cell's image shift and homogeneous flow, taken per pair as the scalar kernel takes
    /// them), its length, normal, overlap and overlap ratio, and the rates at the particles'
    /// velocities and, with `HALF`, at the kept ones. A separated pair's lanes are computed too
    /// (what the kernel reads of them: the normal and kicked rates when it books an opening,
    /// everything when a bonded law holds the pair).
    #[inline(always)]
    pub(super) fn compute<V: Lanes, const HALF: bool, const PERIODIC: bool>(&mut self, input: &Inputs<'_>, pairs: &[[u32; 2]], k0: usize, rotates: bool) {
        let p = input.particles;
        let (mut i, mut j) = ([0usize; MAX_LANES], [0usize; MAX_LANES]);
        for l in 0..V::WIDTH {
            let [a, b] = pairs[k0 + l];
            (i[l], j[l]) = (a as usize, b as usize);
        }
        let ri = gather::<V>(&i, |k| p.radius[k]);
        let rj = gather::<V>(&j, |k| p.radius[k]);
        // the branch, and in a periodic cell the relative velocity of its homogeneous flow
        // (L d), each pair's as the scalar kernel takes them
        let (mut flow_x, mut flow_y) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
        let (dx, dy) = if PERIODIC {
            let (mut x, mut y) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
            for l in 0..V::WIDTH {
                let (d, flow) = input.branch::<true>(k0 + l, i[l], j[l]);
                let flow = flow.expect("a periodic branch has its flow");
                (x[l], y[l], flow_x[l], flow_y[l]) = (d.x, d.y, flow.x, flow.y);
            }
            (V::load(&x), V::load(&y))
        } else {
            let dx = gather::<V>(&j, |k| p.position[k].x).sub(gather::<V>(&i, |k| p.position[k].x));
            let dy = gather::<V>(&j, |k| p.position[k].y).sub(gather::<V>(&i, |k| p.position[k].y));
            (dx, dy)
        };
        // (nalgebra's norm_squared: 0 + (x x + y y), the same bits as x x + y y)
        let dist2 = dx.mul(dx).add(dy.mul(dy));
        let dist = dist2.sqrt();
        let nx = dx.div(dist);
        let ny = dy.div(dist);
        let overlap = ri.add(rj).sub(dist);
        let ratio = overlap.div(ri.min(rj));
        ri.store(&mut self.ri);
        rj.store(&mut self.rj);
        dist2.store(&mut self.dist2);
        nx.store(&mut self.nx);
        ny.store(&mut self.ny);
        overlap.store(&mut self.overlap);
        ratio.store(&mut self.ratio);
        let flow = if PERIODIC { Some((V::load(&flow_x), V::load(&flow_y))) } else { None };
        let (n, radii) = ((nx, ny), (ri, rj));
        (self.approach, self.slip) = lane_rates::<V>(&p.velocity, &p.angular_velocity, &i, &j, n, radii, rotates, flow);
        if HALF {
            (self.kicked_approach, self.kicked_slip) = lane_rates::<V>(&input.kept.linear, &input.kept.angular, &i, &j, n, radii, rotates, flow);
        }
    }

    /// Lane `l`'s pair.
    #[inline(always)]
    pub(super) fn lane<const HALF: bool>(&self, l: usize) -> LaneAt<'_, HALF> {
        LaneAt { lanes: self, l }
    }
}

/// The lanes `of(at[l])`.
#[inline(always)]
fn gather<V: Lanes>(at: &[usize; MAX_LANES], of: impl Fn(usize) -> f64) -> V {
    let mut a = [0.0; MAX_LANES];
    for l in 0..V::WIDTH {
        a[l] = of(at[l]);
    }
    V::load(&a)
}

/// [`rates`] in lanes: the approach rate -(dv . n) and, when the law rotates,
/// dv . (-n_y, n_x) - w_j r_j - w_i r_i, from velocities `v`, `w` of the pairs `i`, `j`, with
/// the cell's flow added to dv where there is one; m/s.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lane_rates<V: Lanes>(
    v: &[Vec2],
    w: &[f64],
    i: &[usize; MAX_LANES],
    j: &[usize; MAX_LANES],
    (nx, ny): (V, V),
    (ri, rj): (V, V),
    rotates: bool,
    flow: Option<(V, V)>,
) -> ([f64; MAX_LANES], [f64; MAX_LANES]) {
    let mut dvx = gather::<V>(j, |k| v[k].x).sub(gather::<V>(i, |k| v[k].x));
    let mut dvy = gather::<V>(j, |k| v[k].y).sub(gather::<V>(i, |k| v[k].y));
    if let Some((fx, fy)) = flow {
        dvx = dvx.add(fx);
        dvy = dvy.add(fy);
    }
    let (mut approach, mut slip) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    dvx.mul(nx).add(dvy.mul(ny)).neg().store(&mut approach);
    if rotates {
        let (wi, wj) = (gather::<V>(i, |k| w[k]), gather::<V>(j, |k| w[k]));
        dvx.mul(ny.neg()).add(dvy.mul(nx)).sub(wj.mul(rj)).sub(wi.mul(ri)).store(&mut slip);
    }
    (approach, slip)
}

/// One lane of a [`LaneGeometry`].
pub(super) struct LaneAt<'a, const HALF: bool> {
    lanes: &'a LaneGeometry,
    l: usize,
}

impl<const HALF: bool> PairGeometry for LaneAt<'_, HALF> {
    #[inline(always)]
    fn radii(&self) -> (f64, f64) {
        (self.lanes.ri[self.l], self.lanes.rj[self.l])
    }
    #[inline(always)]
    fn separated(&self) -> bool {
        let reach = self.lanes.ri[self.l] + self.lanes.rj[self.l];
        self.lanes.dist2[self.l] >= reach * reach
    }
    #[inline(always)]
    fn contact(&self) -> (Vec2, f64, f64) {
        let (g, l) = (self.lanes, self.l);
        (Vec2::new(g.nx[l], g.ny[l]), g.overlap[l], g.ratio[l])
    }
    #[inline(always)]
    fn rates(&self, _: Vec2) -> (f64, f64) {
        (self.lanes.approach[self.l], self.lanes.slip[self.l])
    }
    #[inline(always)]
    fn kicked_rates(&self, _: Vec2) -> (f64, f64) {
        if HALF {
            (self.lanes.kicked_approach[self.l], self.lanes.kicked_slip[self.l])
        } else {
            (self.lanes.approach[self.l], self.lanes.slip[self.l])
        }
    }
}

/// Force of one pair: on j it is `force`, on i `-force`; torques on i and j.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct PairForce {
    pub(super) force: Vec2,
    pub(super) torque_i: f64,
    pub(super) torque_j: f64,
    /// Whether the pair touches (a separated pair has nothing to scatter).
    pub(super) touching: bool,
}

/// The dissipative part of a pair's last force (the dashpots; the whole tangential force while
/// slipping), N, along the normal and the tangent, and its power at the velocities it was
/// evaluated with, W: what the next evaluation needs to book its work at the full-step
/// velocity (see [`pair_kernel`]).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct DissipativeState {
    pub(super) normal: f64,
    pub(super) tangential: f64,
    pub(super) power: f64,
}

/// The history a candidate pair carries from one evaluation to the next (and across
/// neighbour-list rebuilds, while the pair stays listed).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct PairHistory<NS: Copy + Default, TS: Copy + Default> {
    /// The normal model's (the hysteretic spring's plastic overlap; `()` for a linear one).
    pub(super) normal: NS,
    /// The tangential model's (the spring's stretch; `()` without a tangential law).
    pub(super) tangential: TS,
    /// The dissipative part of its last force, for the energy ledger.
    pub(super) dissipative: DissipativeState,
    /// Whether it touched at the last evaluation (a pair that touches now and did not then has
    /// just closed; kept under the predicted integrator only, see [`pair_kernel`]).
    pub(super) touching: bool,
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
#[allow(clippy::too_many_arguments)] // 8: the law, what it reads, the pair's own state, the sums it adds to
pub(super) fn pair_kernel<N: NormalModel, T: TangentialModel, D: DampingModel, G: PairGeometry, const HALF: bool>(
    law: &ContactLaw<N, T, D>,
    input: &Inputs<'_>,
    pair: [u32; 2],
    geometry: &G,
    history: &mut PairHistory<N::State, T::State>,
    normal_force: &mut f64,
    tangential_force: &mut f64,
    max_ratio: &mut f64,
    dissipated: &mut f64,
) -> PairForce {
    let Inputs { particles: p, dt, started, .. } = *input;
    let PairHistory { normal: normal_state, tangential: tangential_state, dissipative: last, touching } = history;
    let dissipative = D::DAMPS || T::SLIPS;
    let (i, j) = (pair[0] as usize, pair[1] as usize);
    let (ri, rj) = geometry.radii();
    // Cheap rejection of separated pairs; a bonded model may still hold them.
    if geometry.separated() && !law.normal.engaged(-1.0, normal_state) {
        // the pair just opened if its spring holds energy or it left a dissipative force
        let stored = T::ROTATES && law.tangential.elastic_energy(tangential_state) != 0.0;
        let booked = dissipative && (last.normal != 0.0 || last.tangential != 0.0);
        if stored || booked {
            let (n, _, _) = geometry.contact();
            let (approach, slip) = geometry.kicked_rates(n);
            if stored {
                *dissipated += law.tangential.opened(tangential_state, slip, dt, law.tangential.slipped(*tangential_force, *normal_force));
            }
            if booked {
                // re-book its last dissipative force, and forget it
                rebook(last, approach, slip, 0.0, 0.0, dt, dissipated);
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
    let (n, overlap, ratio) = geometry.contact();
    if ratio > *max_ratio {
        *max_ratio = ratio;
    }
    let (approach, slip) = geometry.rates(n);
    // the rates the kicks move between: the same, or the kept half-step ones under HALF
    let (kicked_approach, kicked_slip) = if HALF { geometry.kicked_rates(n) } else { (approach, slip) };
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
    let closed_for = if new_contact { (overlap / (approach * dt)).min(1.0) } else { 1.0 };
    let onset = if new_contact {
        // the dashpot stops the approach at the rate lambda = c (1/m_i + 1/m_j) (along the
        // normal: a wall particle moves in x only, a ground one not at all): over the closed
        // time tau its impulse is c v (1 - e^(-lambda tau)) / lambda, which is c v tau to first
        // order and saturates at the pair's momentum where lambda dt is not small. The share is
        // so in (0, 3/2], and (1/2, 3/2] as lambda dt goes to 0.
        let tau = (closed_for + 0.5) * dt;
        let lambda = law.damping.normal_coefficient() * (along_normal_inv_mass(p, i, n) + along_normal_inv_mass(p, j, n));
        if lambda > 0.0 {
            -(-lambda * tau).exp_m1() / (lambda * dt)
        } else {
            closed_for + 0.5
        }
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
    *dissipated += damping_force * approach * dt + law.normal.plastic_dissipation(&history, normal_state);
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
        let (ft, gt) = law.tangential.force(slip, spring_rate, law.damping.tangential(), force_now, dt, was_slipping, tangential_state, dissipated);
        *tangential_force = ft;
        if new_contact {
            // the share of the window of the force the touch switched on, as for the normal
            // dashpot, booked at the rate it is evaluated with like the part `force` booked
            let extra = (onset - 1.0) * at_touch;
            *dissipated -= extra * slip * dt;
            if spring_at_touch != 0.0 && !law.tangential.slipped(ft, force_now) {
                // a spring that took its reset at the touch and now sticks: its sticking spell
                // began at the touch, not at an evaluation, and the kicks give the grains half a
                // step of its force where it has worked for `closed_for` of one (against the
                // start the law books, half of `closed_for`)
                *dissipated += spring_at_touch * kicked_slip * dt * 0.5 * (closed_for - 1.0);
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
            *dissipated += (damping_force * (kicked_approach - approach) - gt * (kicked_slip - slip)) * dt;
        }
        rebook(last, kicked_approach, kicked_slip, damping_force, gt, dt, dissipated);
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
/// (-n_y, n_x) (m/s; 0 without), from velocities `v`, `w`, plus the relative velocity `flow` of a
/// periodic cell's homogeneous flow (m/s) when there is one.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rates(v: &[Vec2], w: &[f64], i: usize, j: usize, n: Vec2, ri: f64, rj: f64, rotates: bool, flow: Option<Vec2>) -> (f64, f64) {
    let mut dv = v[j] - v[i];
    if let Some(flow) = flow {
        dv += flow;
    }
    let slip = if rotates { dv.dot(&Vec2::new(-n.y, n.x)) - w[j] * rj - w[i] * ri } else { 0.0 };
    (-dv.dot(&n), slip)
}

/// [`rates`] at the velocities the kicks move between: the kept half-step ones under `HALF`,
/// the particles' own otherwise.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kicked_rates<const HALF: bool>(input: &Inputs<'_>, i: usize, j: usize, n: Vec2, ri: f64, rj: f64, rotates: bool, flow: Option<Vec2>) -> (f64, f64) {
    let (h, p) = (input.kept, input.particles);
    if HALF {
        rates(&h.linear, &h.angular, i, j, n, ri, rj, rotates, flow)
    } else {
        rates(&p.velocity, &p.angular_velocity, i, j, n, ri, rj, rotates, flow)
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
