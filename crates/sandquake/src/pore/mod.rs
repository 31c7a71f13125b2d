//! Pore water: the network of pores between the grains, their excess pressure, Darcy flow
//! between them, and the pressure forces on the grains (the paper's Section 2, MODEL.md's
//! reading of Eqs. 1-12).
//!
//! Each pore K holds water W_K (its area at zero excess pressure) and has area A_K (its polygon
//! minus the disk sectors at its corners). Its excess pressure is U_K = E_w (W_K - A_K) / W_K
//! (Eq. 1). Across a boundary edge to pore L water flows at q = K A_KL (U_K - U_L) / E_w with
//! A_KL = W_K W_L / (A_K + A_L) (Eqs. 8-10), and W_K changes by -q dt (Eq. 11). The permeability
//! K of an edge (Eq. 12) is k2 when its two disks are within epsilon_m of touching, k1 otherwise,
//! and k3 for an edge of the frame. The outside is a reservoir at U = 0 (A_KL = W_K there).
//! Pore K pushes on particle i with -U_K r_i times the integral of the outward normal over the
//! arc of i inside K (Eq. 3).
//!
//! Areas and forces are computed every step from the current positions on a fixed topology; the
//! triangulation is rebuilt every `rebuild_interval` steps, when a particle has moved more than
//! `rebuild_displacement` since the last rebuild, or at once when a triangle turns over.
//!
//! A step works on the pore *faces* only (see [`faces`]): the edges between two different pores
//! or a pore and the outside. Each keeps its direction angle, advanced every step by the small
//! rotation between its old and new direction (a series for asin of the normalised cross
//! product, exact to round-off for rotations below 1e-3 rad, atan2 beyond), so a step needs one
//! square root and one division per face and no trigonometric call. A pore's area is then a
//! constant fixed at the rebuild (from the exact, atan2, triangle voids) plus a sum over its
//! faces; the force and the Darcy flux of a face are one pressure difference each. Whether a
//! triangle has turned over is checked every step only for the triangles thin enough to do so
//! before the displacement rebuild (`2A <= d P + 4 d^2`, d = `rebuild_displacement`, P the
//! perimeter: no vertex moving less than d can change the sign of a thicker one).
//!
//! A rebuild maps the old pressure field onto the new pores (see [`remap`]).

mod conductance;
mod darcy;
pub mod diagnostics;
mod direct;
pub mod faces;
mod implicit;
mod limits;
pub mod network;
mod pcg;
mod remap;
pub mod seepage;
pub mod triangulation;

pub use crate::case::{Conductance, PoreSettings, PoreSolver, Preconditioner};
use crate::error::Result;
use crate::particles::Particles;
use crate::stage::{ForceStage, Ledger};
use crate::world::{Kept, World};
use crate::Vec2;
use conductance::{GapLinks, LinkLaw, PaperLinks};
pub use darcy::{coupling_area, darcy_transfer};
use faces::{FacePush, Faces};
use network::{Topology, OUTSIDE};
pub use pcg::pcg as conjugate_gradients;
use pcg::ImplicitScratch;

/// Pores or internal faces from which the pore stage's per-pore and per-face loops run in
/// parallel (below it, splitting costs more than it saves).
const PARALLEL_PORE_ITEMS: usize = 8192;

/// A pore triangle: its corners and its pore.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct PoreTriangle {
    /// Corner particles, counter-clockwise.
    v: [u32; 3],
    pore: u32,
}

/// The pore-water stage.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct PoreStage {
    settings: PoreSettings,
    topo: Topology,
    triangles: Vec<PoreTriangle>,
    faces: Faces,
    /// Per pore: the area minus its faces' contributions, fixed at the rebuild, m^2.
    area_constant: Vec<f64>,
    /// Origin of the shoelace sums (the centroid at the rebuild), m.
    origin: Vec2,
    /// Pore triangles thin enough to turn over before a displacement rebuild.
    watch: Vec<u32>,
    /// Per pore: its area, water and excess pressure.
    pores: PoreWater,
    /// Per step: what the step writes before it reads it.
    scratch: StepScratch,
    /// Implicit solver scratch and statistics.
    implicit: ImplicitScratch,
    /// Positions (ground frame) at the last rebuild.
    reference: Vec<Vec2>,
    steps_since_rebuild: u64,
    inverted: bool,
    pub rebuilds: u64,
    /// The water's balance and energy.
    ledger: WaterLedger,
    /// What the conductance law's links are multiplied by: 1, or the Darcy option's factor
    /// ([`Self::impose_hydraulic_conductivity`]).
    conductance_scale: f64,
}

/// Per pore: area A (m^2), water W (m^2), excess pressure U (N/m).
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
struct PoreWater {
    area: Vec<f64>,
    water: Vec<f64>,
    pressure: Vec<f64>,
}

/// What the stage books of the water's balance and energy since the pores closed.
#[derive(Debug, Default, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct WaterLedger {
    /// Water that has left through the outside (flow and rebuild exchange), m^2.
    outflow: f64,
    /// Of which exchanged at rebuilds, m^2.
    rebuild_exchange: f64,
    /// Energy dissipated by Darcy flow, J: -sum over pores of mu dW per flow update, with
    /// mu = dE/dW = U (1 - U / 2 E_w) the derivative of the water's energy
    /// 1/2 E_w (W - A)^2 / W, so E + D changes only through the grains' work.
    darcy_dissipation: f64,
    /// Energy the rebuild mapping has added to the water (the pressure field is resampled), J.
    rebuild_energy: f64,
    /// Water when the pores closed, m^2.
    initial_water: f64,
    /// Work of the water's pressure on the faces' gap segments, J (see `end_step`): the
    /// part of the water's energy change that Eq. 3 hands to no grain, booked with the
    /// dissipation (negative: energy Eq. 3's force puts into the grains beyond what the water
    /// gave up).
    gap_work: f64,
    /// The gap-segment power at the last step's end, W (the trapezoid's other end).
    gap_power_last: f64,
}

/// What a step writes before it reads it.
#[derive(Default, serde::Serialize, serde::Deserialize)]
struct StepScratch {
    /// Per internal face: its area contribution this step, m^2 (the parallel path's).
    #[serde(skip)]
    contribution: Vec<f64>,
    /// Per internal face: its pressure force and Darcy transfer this step (the parallel
    /// path's).
    #[serde(skip)]
    face_push: Vec<(FacePush, f64)>,
    /// Water change of the current step, m^2.
    dwater: Vec<f64>,
    /// Per particle: the share of this step's pressure force that the faces' gap segments
    /// carry in the energy gradient and Eq. 3 leaves out, N (only with the gap-work booking).
    gap_force: Vec<Vec2>,
}

impl PoreStage {
    /// Builds the network on the current positions, with W = A (zero excess pressure).
    pub fn new(settings: PoreSettings, p: &Particles) -> Self {
        let mut s = Self {
            settings,
            topo: Topology::default(),
            triangles: Vec::new(),
            faces: Faces::default(),
            area_constant: Vec::new(),
            origin: Vec2::zeros(),
            watch: Vec::new(),
            pores: PoreWater::default(),
            scratch: StepScratch { gap_force: vec![Vec2::zeros(); p.len()], ..StepScratch::default() },
            implicit: ImplicitScratch::default(),
            reference: Vec::new(),
            steps_since_rebuild: 0,
            inverted: false,
            rebuilds: 0,
            ledger: WaterLedger::default(),
            conductance_scale: 1.0,
        };
        s.rebuild(p, 0.0);
        s
    }

    pub fn settings(&self) -> &PoreSettings {
        &self.settings
    }
    /// Faces between two pores of grains (the step's hot loop; the parallel advance runs from
    /// `PARALLEL_PORE_ITEMS` = 8,192 of them).
    pub fn internal_faces(&self) -> usize {
        self.faces.internal
    }
    pub fn topology(&self) -> &Topology {
        &self.topo
    }
    /// Pore areas A, m^2.
    pub fn area(&self) -> &[f64] {
        &self.pores.area
    }
    /// Pore water W, m^2.
    pub fn water(&self) -> &[f64] {
        &self.pores.water
    }
    /// Excess pore pressures U, N/m.
    pub fn pressure(&self) -> &[f64] {
        &self.pores.pressure
    }
    /// Total water in the pores, m^2.
    pub fn total_water(&self) -> f64 {
        self.pores.water.iter().sum()
    }
    /// Water that has left to the outside so far, m^2 (negative: came in), by flow and by
    /// rebuilds.
    pub fn outflow(&self) -> f64 {
        self.ledger.outflow
    }
    /// Water balance residual: (water now + outflow - water at the start) / water at the start.
    /// Round-off only, by construction; a run reports it as its water-balance error.
    pub fn water_balance_residual(&self) -> f64 {
        (self.total_water() + self.ledger.outflow - self.ledger.initial_water) / self.ledger.initial_water
    }

    /// The part of [`Self::outflow`] exchanged at rebuilds of an open scene, m^2.
    pub fn rebuild_exchange(&self) -> f64 {
        self.ledger.rebuild_exchange
    }

    /// Sets the water of every pore, m^2.
    pub fn set_water(&mut self, water: &[f64]) -> Result<()> {
        if water.len() != self.pores.water.len() {
            return Err(crate::Error::InvalidArgument(format!("{} pores, got {} values", self.pores.water.len(), water.len())));
        }
        if let Some(k) = water.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(crate::Error::InvalidArgument(format!("pore {k}: water must be a positive area in m^2, got {}", water[k])));
        }
        self.pores.water.copy_from_slice(water);
        self.implicit.forget_guess();
        let _ = self.update_pressure();
        Ok(())
    }

    /// Sets the excess pressure of every pore (N/m) by setting its water.
    pub fn set_pressure(&mut self, pressure: &[f64]) -> Result<()> {
        if pressure.len() != self.pores.water.len() {
            return Err(crate::Error::InvalidArgument(format!("{} pores, got {} values", self.pores.water.len(), pressure.len())));
        }
        let ew = self.settings.bulk_modulus;
        if let Some(k) = pressure.iter().position(|u| !(u.is_finite() && *u < ew)) {
            return Err(crate::Error::InvalidArgument(format!("pore {k}: pressure must be finite and below E_w = {ew} N/m, got {}", pressure[k])));
        }
        for ((w, a), u) in self.pores.water.iter_mut().zip(&self.pores.area).zip(pressure) {
            *w = a / (1.0 - u / ew);
        }
        self.implicit.forget_guess();
        let _ = self.update_pressure();
        Ok(())
    }

    /// U = E_w (W - A) / W for every pore; returns false if some pore has lost its water
    /// (W <= 0) or its pressure is not finite.
    fn update_pressure(&mut self) -> bool {
        self.update_pressure_on(1)
    }

    /// [`Self::update_pressure`], in parallel pieces on a large network with `threads` > 1.
    fn update_pressure_on(&mut self, threads: usize) -> bool {
        let ew = self.settings.bulk_modulus;
        let n = self.pores.pressure.len();
        crate::par::for_each(
            (&mut self.pores.pressure[..], &self.pores.water[..], &self.pores.area[..]),
            n,
            if n >= PARALLEL_PORE_ITEMS { threads } else { 1 },
            &|(pressure, water, area), n| {
                let mut ok = true;
                for k in 0..n {
                    let (w, a) = (water[k], area[k]);
                    pressure[k] = ew * (w - a) / w;
                    ok &= w > 0.0 && pressure[k].is_finite();
                }
                ok
            },
            &|a, b| a & b,
        )
    }

    /// The diagnosis when [`Self::update_pressure`] failed.
    fn pressure_error(&self, step: u64, time: f64) -> crate::Error {
        let k = (0..self.pores.water.len()).find(|&k| !(self.pores.water[k] > 0.0 && self.pores.pressure[k].is_finite())).unwrap_or(0);
        crate::Error::BlowUp {
            step: step + 1,
            time,
            particle: self.triangles.iter().find(|t| t.pore as usize == k).map(|t| t.v[0] as usize).unwrap_or(0),
            quantity: format!("water of pore {k} (m^2; its pressure {:e} N/m)", self.pores.pressure[k]),
            value: self.pores.water[k],
            limit: 0.0,
            hint: match self.settings.solver {
                PoreSolver::Implicit { .. } => "The pore collapsed under the grains (its water is gone although every implicit solve converged): look at the grains around it (`sandquake.results`), or lower dt.".into(),
                PoreSolver::Explicit => "The pore-flow update is unstable (see the explicit flow limit in `sandquake check`: lower dt or flow_interval) or the pore collapsed.".into(),
            },
        }
    }

    /// Pore areas on the current positions: advances every face and sums its contributions
    /// (see [`faces`]); sets the turned-over flag from the watched triangles.
    ///
    /// With `threads` > 1 on a large network the internal faces advance in parallel (each its
    /// own) and their contributions are then added in face order: the same sums as one thread.
    fn update_areas(&mut self, p: &Particles, threads: usize) {
        self.pores.area.copy_from_slice(&self.area_constant);
        let (f, area, o) = (&mut self.faces, &mut self.pores.area, self.origin);
        if threads > 1 && f.internal >= PARALLEL_PORE_ITEMS {
            let contribution = &mut self.scratch.contribution;
            contribution.resize(f.internal, 0.0); // every entry is written below
            f.advance_internal_in_parallel(p, o, contribution);
            for (c, &[l, r]) in contribution.iter().zip(&f.sides) {
                area[l as usize] += c;
                area[r as usize] -= c;
            }
        } else {
            for k in 0..f.internal {
                let c = f.advance(k, p, o);
                let [l, r] = f.sides[k];
                area[l as usize] += c;
                area[r as usize] -= c;
            }
        }
        for k in f.internal..f.len() {
            let c = f.advance(k, p, o);
            f.add_across(k, c, area);
        }
        let mut inverted = false;
        for &t in &self.watch {
            let [x0, x1, x2] = self.triangles[t as usize].v.map(|v| p.position[v as usize]);
            inverted |= (x1 - x0).perp(&(x2 - x0)) <= 0.0;
        }
        self.inverted = inverted;
    }

    /// r times the integral of the outward normal over each corner's arc of a pore triangle,
    /// on the current positions.
    fn corner_integrals(t: &PoreTriangle, p: &Particles) -> [Vec2; 3] {
        let x = t.v.map(|v| p.position[v as usize]);
        let r = t.v.map(|v| p.radius[v as usize]);
        let dir = |a: usize, b: usize| (x[b] - x[a]).normalize();
        let (u01, u12, u20) = (dir(0, 1), dir(1, 2), dir(2, 0));
        // corner v0 spans from u01 to -u20; v1 from u12 to -u01; v2 from u20 to -u12
        let arc = |from: Vec2, to: Vec2, r: f64| Vec2::new(to.y - from.y, from.x - to.x) * r;
        [arc(u01, -u20, r[0]), arc(u12, -u01, r[1]), arc(u20, -u12, r[2])]
    }

    /// Pressure forces (Eq. 3) on the face particles and, with `FLOW`, the explicit Darcy
    /// fluxes of this step's W, A and U over `dt` into `dwater` (and `outflow`).
    ///
    /// With `GRADIENT` the grains are pushed by the water energy's gradient instead (see
    /// [`Faces::face_push`]).
    ///
    /// With `GAP` the gap segments' shares go to `gap_force` (see `end_step`).
    fn push_and_flow<const FLOW: bool, const GAP: bool, const GRADIENT: bool, L: LinkLaw>(&mut self, force: &mut [Vec2], law: L, threads: usize) {
        let (f, u, w, a) = (&self.faces, &self.pores.pressure, &self.pores.water, &self.pores.area);
        if FLOW {
            self.scratch.dwater.clear();
            self.scratch.dwater.resize(w.len(), 0.0);
        }
        let dwater = &mut self.scratch.dwater;
        let gap_force = &mut self.scratch.gap_force;
        if GAP {
            gap_force.iter_mut().for_each(|g| *g = Vec2::zeros());
        }
        let n = f.internal;
        if threads > 1 && n >= PARALLEL_PORE_ITEMS {
            // each face's force and transfer computed in parallel; then the forces added to the
            // grains and the transfers to the pores, each in face order (the same sums as one
            // thread), the two at once
            use rayon::prelude::*;
            const CHUNK: usize = 4096;
            let out = &mut self.scratch.face_push;
            out.resize(n, Default::default()); // every entry is written below
            out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
                for (m, o) in out.iter_mut().enumerate() {
                    let k = c * CHUNK + m;
                    let [l, r] = f.sides[k].map(|x| x as usize);
                    let du = u[l] - u[r];
                    let q = if FLOW { law.grain_transfer(f, k, w, a, [l as u32, r as u32], du) } else { 0.0 };
                    *o = (f.face_push::<GAP, GRADIENT>(k, du), q);
                }
            });
            let out = &self.scratch.face_push;
            rayon::join(
                || {
                    for ((fp, _), &ends) in out.iter().zip(&f.ends) {
                        fp.add::<GAP>(ends, force, gap_force);
                    }
                },
                || {
                    if FLOW {
                        for (&(_, q), &[l, r]) in out.iter().zip(&f.sides) {
                            dwater[l as usize] -= q;
                            dwater[r as usize] += q;
                        }
                    }
                },
            );
        } else {
            for k in 0..n {
                let [l, r] = f.sides[k].map(|x| x as usize);
                let du = u[l] - u[r];
                f.push_face::<GAP, GRADIENT>(k, du, force, gap_force);
                if FLOW {
                    let q = law.grain_transfer(f, k, w, a, [l as u32, r as u32], du);
                    dwater[l] -= q;
                    dwater[r] += q;
                }
            }
        }
        let mut outflow = 0.0;
        for k in f.internal..f.len() {
            let [l, r] = f.sides[k];
            let pressure = |x: u32| if x == OUTSIDE { 0.0 } else { u[x as usize] };
            let du = pressure(l) - pressure(r);
            f.push_face::<GAP, GRADIENT>(k, du, force, gap_force);
            if FLOW {
                let Some(q) = law.outer_transfer(f, k, w, a, [l, r], du) else {
                    continue;
                };
                if l == OUTSIDE {
                    outflow -= q;
                } else {
                    dwater[l as usize] -= q;
                }
                if r == OUTSIDE {
                    outflow += q;
                } else {
                    dwater[r as usize] += q;
                }
            }
        }
        if FLOW {
            self.ledger.outflow += outflow;
            self.move_water();
        }
    }

    /// [`Self::push_and_flow`] with the case's pore force and gap-work booking (chosen once per
    /// step, not per face; the gradient force hands the gap work to the grains: nothing to book).
    fn push_with_flow<const FLOW: bool>(&mut self, force: &mut [Vec2], dt: f64, threads: usize) {
        let s = &self.settings;
        match s.conductance {
            Conductance::Paper { open, contact, frame } => {
                let law = PaperLinks { dt_ew: dt / s.bulk_modulus, contact_gap: s.contact_gap, open, contact, frame };
                self.push_with_law::<FLOW, _>(force, law, threads)
            }
            Conductance::Poiseuille(gap) | Conductance::Darcy { gap, .. } => {
                let law = GapLinks::new(&gap, self.conductance_scale, dt, s.bulk_modulus);
                self.push_with_law::<FLOW, _>(force, law, threads)
            }
        }
    }

    /// [`Self::push_with_flow`] with its conductance law chosen.
    fn push_with_law<const FLOW: bool, L: LinkLaw>(&mut self, force: &mut [Vec2], law: L, threads: usize) {
        if self.settings.gradient_force {
            self.push_and_flow::<FLOW, false, true, L>(force, law, threads)
        } else if self.settings.books_gap_work() {
            self.push_and_flow::<FLOW, true, false, L>(force, law, threads)
        } else {
            self.push_and_flow::<FLOW, false, false, L>(force, law, threads)
        }
    }

    /// Visits the Darcy links: (pore, other pore or [`OUTSIDE`], K A_ab in m^2/s) of every face
    /// that carries flow (the frame's only when its law lets it, and only with `frame`), in
    /// face order, on the current gaps, W and A.
    fn for_each_link(&self, frame: bool, visit: impl FnMut(u32, u32, f64)) {
        let s = &self.settings;
        match s.conductance {
            Conductance::Paper { open, contact, frame: k3 } => {
                self.links_by(frame, PaperLinks { dt_ew: 0.0, contact_gap: s.contact_gap, open, contact, frame: k3 }, visit)
            }
            Conductance::Poiseuille(gap) | Conductance::Darcy { gap, .. } => {
                self.links_by(frame, GapLinks::new(&gap, self.conductance_scale, 0.0, s.bulk_modulus), visit)
            }
        }
    }

    fn links_by<L: LinkLaw>(&self, frame: bool, law: L, mut visit: impl FnMut(u32, u32, f64)) {
        let f = &self.faces;
        let (w, area) = (&self.pores.water, &self.pores.area);
        for k in (0..f.len()).filter(|&k| frame || !f.frame[k]) {
            let [l, r] = f.sides[k];
            let (a, b) = if l == OUTSIDE { (r, l) } else { (l, r) };
            if let Some(ka) = law.link(f, k, w, area, a, b) {
                visit(a, b, ka);
            }
        }
    }

    /// The conductance of a link of K A_ab `ka` (m^2/s): K A_ab / E_w, the water (m^2) it
    /// carries per second per unit pressure difference (N/m), m^3/(N s).
    fn conductance(&self, ka: f64) -> f64 {
        ka / self.settings.bulk_modulus
    }

    /// The factor the conductance law's links are multiplied by (1, or the Darcy option's).
    pub fn conductance_scale(&self) -> f64 {
        self.conductance_scale
    }

    /// W += dW for every pore, booking the energy the flow dissipates (see `darcy_dissipation`).
    fn move_water(&mut self) {
        let half_inv_ew = 0.5 / self.settings.bulk_modulus;
        let mut dissipated = 0.0;
        for ((w, d), u) in self.pores.water.iter_mut().zip(&self.scratch.dwater).zip(&self.pores.pressure) {
            dissipated -= u * (1.0 - u * half_inv_ew) * d;
            *w += d;
        }
        self.ledger.darcy_dissipation += dissipated;
    }

    /// Energy of the water, J: sum of 1/2 E_w (W - A)^2 / W.
    pub fn water_energy(&self) -> f64 {
        let ew = self.settings.bulk_modulus;
        self.pores.water.iter().zip(&self.pores.area).map(|(w, a)| 0.5 * ew * (w - a) * (w - a) / w).sum()
    }

    /// Energy dissipated by Darcy flow so far, J.
    pub fn darcy_dissipation(&self) -> f64 {
        self.ledger.darcy_dissipation
    }

    /// Work of the water on the faces' open-gap segments so far, J (see `gap_work`).
    pub fn gap_work(&self) -> f64 {
        self.ledger.gap_work
    }

    /// Energy the rebuild mapping has added to the water so far, J (booked in the energy
    /// balance as an exchange, like the water of `rebuild_exchange`).
    pub fn rebuild_energy(&self) -> f64 {
        self.ledger.rebuild_energy
    }
}

impl ForceStage for PoreStage {
    fn add_forces(&mut self, world: &mut World, _kept: &Kept) -> Result<()> {
        self.prepare_in(world)?;
        self.push_and_move_water(world)
    }
}

impl PoreStage {
    /// Whether the network is large enough for its faces to run in parallel (and its
    /// geometry beside the contact stage).
    pub fn is_large(&self) -> bool {
        self.faces.internal >= PARALLEL_PORE_ITEMS
    }

    /// [`Self::prepare`] on the world's particles, in its current step.
    pub fn prepare_in(&mut self, world: &World) -> Result<()> {
        self.prepare(&world.particles, world.ground.displacement, world.step, world.time + world.dt, world.threads)
    }

    /// The first part of the stage, on the particles alone: the network rebuilt, or its areas
    /// and pressures on the current positions (in step `step`, ending at `time`, s: for a
    /// diagnosis).
    pub fn prepare(&mut self, p: &Particles, ground_displacement: f64, step: u64, time: f64, threads: usize) -> Result<()> {
        self.steps_since_rebuild += 1;
        let moved = crate::world::moved_beyond(p, ground_displacement, &self.reference, self.settings.rebuild_displacement, threads);
        let valid = if self.inverted || self.steps_since_rebuild >= self.settings.rebuild_interval || moved {
            self.rebuild(p, ground_displacement);
            self.pores.water.iter().zip(&self.pores.pressure).all(|(w, u)| *w > 0.0 && u.is_finite())
        } else {
            self.update_areas(p, threads);
            self.update_pressure_on(threads)
        };
        if !valid {
            return Err(self.pressure_error(step, time));
        }
        Ok(())
    }

    /// The second part: the pressure forces (Eq. 3) added to the grains and the Darcy flow
    /// (Eqs. 8-11), explicit (every flux from this step's W, A and U) or implicit, every
    /// `flow_interval` steps with that many time steps.
    pub fn push_and_move_water(&mut self, world: &mut World) -> Result<()> {
        let flow_step = world.step.is_multiple_of(self.settings.flow_interval);
        let dt = world.dt * self.settings.flow_interval as f64;
        if flow_step && self.settings.solver == PoreSolver::Explicit {
            self.push_with_flow::<true>(&mut world.force, dt, world.threads)
        } else {
            self.push_with_flow::<false>(&mut world.force, dt, world.threads)
        };
        if let (true, PoreSolver::Implicit { tolerance, max_iterations, preconditioner }) = (flow_step, self.settings.solver) {
            self.implicit_flow(dt, (tolerance, max_iterations, preconditioner), world.step, world.time + world.dt)?;
        }
        Ok(())
    }
}

impl PoreStage {
    /// Books the water's work on the faces' open-gap segments (Eq. 3's arc force, when the case
    /// asks for it: `water.ledger_gap_work`), after the step's closing kick. Eq. 3 pushes the
    /// grains only through their arcs, so this part of the change of the water's energy goes to
    /// no grain. Its power is sum_i gap_force_i . v_i (this step's pressures and positions),
    /// taken at the full-step velocities the closing kick left and integrated by the
    /// trapezoidal rule (at the drift velocities, half a step behind the positions and
    /// pressures, it would be first order).
    ///
    /// (The trapezoid's left end is the last step end's power: zero at the start, where every
    /// pore holds W = A and no pressure. After `set_pressure` or `set_water` between steps the
    /// next step's left end is the old field's: a one-step O(dt) term in the ledger.)
    pub fn end_step(&mut self, world: &World) {
        if self.settings.books_gap_work() {
            let power: f64 = self.scratch.gap_force.iter().zip(&world.particles.velocity).map(|(g, v)| g.dot(v)).sum();
            self.ledger.gap_work += 0.5 * world.dt * (self.ledger.gap_power_last + power);
            self.ledger.gap_power_last = power;
        }
    }
}

impl Ledger for PoreStage {
    fn potential_energy(&self, _world: &World) -> f64 {
        self.water_energy()
    }

    /// Darcy dissipation less the energy the rebuilds added (so that the balance stays closed
    /// across a rebuild), plus the work on the gap segments that Eq. 3 gives to no grain.
    fn dissipated_energy(&self) -> f64 {
        self.ledger.darcy_dissipation - self.ledger.rebuild_energy + self.ledger.gap_work
    }
}
