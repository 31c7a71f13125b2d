//! The frame's side walls as a laminar shear box.
//!
//! Each wall particle keeps its height and moves horizontally. It is tied to the wall particle
//! below it (the lowest to the end particle of the bottom row, which moves with the ground) by a
//! shear spring k_w and a dashpot eta_w acting on the horizontal relative displacement.

use crate::particles::{Kind, Particles};
use crate::stage::{ForceStage, Ledger};
use crate::world::{Kept, World};

/// One side wall: the bottom-row particle it stands on and its particles from bottom to top.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallChain {
    pub anchor: usize,
    pub members: Vec<usize>,
}

/// Finds the two wall chains from the particles' kinds and rest positions: wall particles left
/// and right of the middle, sorted by height, each anchored on the nearest ground particle below
/// its lowest member.
pub fn wall_chains(p: &Particles) -> Vec<WallChain> {
    let walls: Vec<usize> = p.walls().collect();
    if walls.is_empty() {
        return Vec::new();
    }
    let xs: Vec<f64> = p.ground().map(|i| p.rest_position[i].x).collect();
    let mid = if xs.is_empty() {
        walls.iter().map(|&i| p.rest_position[i].x).sum::<f64>() / walls.len() as f64
    } else {
        0.5 * (xs.iter().cloned().fold(f64::INFINITY, f64::min) + xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
    };
    let mut chains = Vec::new();
    for left in [true, false] {
        let mut members: Vec<usize> = walls.iter().copied().filter(|&i| (p.rest_position[i].x < mid) == left).collect();
        if members.is_empty() {
            continue;
        }
        members.sort_by(|&a, &b| p.rest_position[a].y.total_cmp(&p.rest_position[b].y));
        let low = p.rest_position[members[0]];
        let anchor = p.ground().filter(|&g| p.kind[g] == Kind::Ground && p.rest_position[g].y < low.y).min_by(|&a, &b| {
            let da = (p.rest_position[a] - low).norm();
            let db = (p.rest_position[b] - low).norm();
            da.total_cmp(&db)
        });
        if let Some(anchor) = anchor {
            chains.push(WallChain { anchor, members });
        }
    }
    chains
}

/// The shear springs of the laminar walls.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct WallShear {
    chains: Vec<WallChain>,
    /// k_w, N/m.
    stiffness: f64,
    /// eta_w, N s/m.
    damping: f64,
    /// Energy the wall dashpots have dissipated, J.
    dissipated: f64,
    /// Each link's dashpot force at the last evaluation, N (zero before the first), and its
    /// power at the velocities it was evaluated with, W: the work is re-booked at the step's
    /// full velocity at the next evaluation, as the contact stage does (see
    /// `contact::pair_kernel`).
    dashpot_force: Vec<f64>,
    dashpot_power: f64,
}

impl WallShear {
    pub fn new(chains: Vec<WallChain>, stiffness: f64, damping: f64) -> Self {
        let links = chains.iter().map(|c| c.members.len()).sum();
        Self { chains, stiffness, damping, dissipated: 0.0, dashpot_force: vec![0.0; links], dashpot_power: 0.0 }
    }
}

impl ForceStage for WallShear {
    fn add_forces(&mut self, world: &mut World, kept: &Kept) -> crate::Result<()> {
        let p = &world.particles;
        // the velocities the kicks move between: the particles' own, or the kept half-step
        // ones under the predicted integrator (whose particle velocities are predicted)
        let kicked = kept.kicked(&p.velocity);
        let (mut dissipated, mut power_next, mut power) = (0.0, 0.0, 0.0);
        let mut link = 0;
        for chain in &self.chains {
            let mut below = chain.anchor;
            for &m in &chain.members {
                let stretch = (p.position[m].x - p.position[below].x) - (p.rest_position[m].x - p.rest_position[below].x);
                let rate = p.velocity[m].x - p.velocity[below].x;
                let booked_rate = kicked[m].x - kicked[below].x;
                power_next += self.dashpot_force[link] * booked_rate;
                let dashpot = -self.damping * rate;
                let f = -self.stiffness * stretch + dashpot;
                world.force[m].x += f;
                world.force[below].x -= f;
                dissipated -= dashpot * booked_rate * world.dt;
                power += dashpot * booked_rate;
                self.dashpot_force[link] = dashpot;
                link += 1;
                below = m;
            }
        }
        dissipated -= 0.5 * (power_next - self.dashpot_power) * world.dt;
        self.dashpot_power = power;
        self.dissipated += dissipated;
        Ok(())
    }
}

impl Ledger for WallShear {
    fn dissipated_energy(&self) -> f64 {
        self.dissipated
    }
    fn potential_energy(&self, world: &World) -> f64 {
        let p = &world.particles;
        let mut e = 0.0;
        for chain in &self.chains {
            let mut below = chain.anchor;
            for &m in &chain.members {
                let s = (p.position[m].x - p.position[below].x) - (p.rest_position[m].x - p.rest_position[below].x);
                e += 0.5 * self.stiffness * s * s;
                below = m;
            }
        }
        e
    }
}

/// The internal region of the frame at rest (ground displacement zero), m.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameGeometry {
    /// Inner face of the left wall.
    pub inner_left: f64,
    /// Inner face of the right wall.
    pub inner_right: f64,
    /// Top of the bottom row.
    pub floor: f64,
}

impl FrameGeometry {
    /// From the frame particles of a packing (falls back to the grains' extent without a frame).
    pub fn of(p: &Particles) -> Self {
        let frame: Vec<usize> = (p.first_frame()..p.len()).collect();
        let pick = |idx: &[usize], f: &dyn Fn(usize) -> f64, max: bool| {
            idx.iter().map(|&i| f(i)).fold(if max { f64::NEG_INFINITY } else { f64::INFINITY }, |a, b| if max { a.max(b) } else { a.min(b) })
        };
        if frame.is_empty() {
            let all: Vec<usize> = p.free().collect();
            return Self {
                inner_left: pick(&all, &|i| p.rest_position[i].x - p.radius[i], false),
                inner_right: pick(&all, &|i| p.rest_position[i].x + p.radius[i], true),
                floor: pick(&all, &|i| p.rest_position[i].y - p.radius[i], false),
            };
        }
        Self {
            inner_left: pick(&frame, &|i| p.rest_position[i].x + p.radius[i], false),
            inner_right: pick(&frame, &|i| p.rest_position[i].x - p.radius[i], true),
            floor: pick(&frame, &|i| p.rest_position[i].y + p.radius[i], false),
        }
    }
}
