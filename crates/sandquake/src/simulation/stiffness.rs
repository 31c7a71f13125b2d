//! The ground's small-strain stiffness as it stands ([`Simulation::ground_stiffness`]): the
//! static response of its contact network to a uniform body load, horizontal and vertical, by
//! a linear solve on the contacts' small-amplitude stiffness. What the similitude groups need:
//! the fundamental shear frequency (Rayleigh's quotient on the horizontal deflection), and
//! the skeleton's shear and constrained moduli.
//!
//! The linear model, at the current positions and contacts:
//! - each touching pair is a normal spring of the law's small-amplitude stiffness (the
//!   stiffest branch: the hysteretic law's unloading-reloading one, which a vibration follows
//!   after its first reversal) and a tangential spring k_t, zero where the contact slides
//!   (|F_t| at mu F_n); the preload's geometric stiffness (F / |d|, below 1e-3 of k_n here) and
//!   rolling resistance are left out;
//! - the grains have x, z and rotation; the floor is fixed; laminar wall particles move in x on
//!   their chain's springs (rigid walls are fixed);
//! - the grains with fewer than two springs (rattlers and what hangs on one contact), pruned
//!   until none is left, carry no load and count no mass; so do the grains of a mechanism (a
//!   grain rolling on sliding contacts) that a solve finds held only by the weak springs that
//!   keep the matrix definite: they are left out and the solve repeated; and so do the grains of
//!   a local soft mode (one grain's m |u|^2 above 25 times the mean: a grain between two almost
//!   opposite contacts on sliding ones), which would otherwise set Rayleigh's quotient alone;
//! - the water is drained (its stiffness left out): the skeleton's moduli, and a shear mode,
//!   which changes no volume to first order.
//!
//! Under a body load of a per unit mass, a uniform layer of depth H, shear modulus G and mass
//! per area rho has the mean displacement a rho H^2 / (3 G) (u = a rho (H z - z^2 / 2) / G):
//! G = a rho H^2 / (3 u_mean), and the same for the constrained modulus M from the vertical
//! load. The fundamental frequency is Rayleigh's estimate with the static deflection shape,
//! omega^2 = a sum m u_x / (sum m |u|^2 + I theta^2), which the exact mode's frequency lies
//! within a few tenths of a per cent of for a layer (and which needs no uniform G: the ground's
//! grows with depth). A mechanism of the contact network (grains that no spring holds, beyond
//! the pruning) is refused rather than reported as a soft ground.

use super::Simulation;
use crate::case::{TangentialLaw, WallModelName};
use crate::error::{Error, Result};
use crate::particles::Kind;
use crate::Vec2;

/// The ground's small-strain stiffness (see the module doc). Moduli in the model's 2D units,
/// N/m (force per unit length of a line: the 3D modulus times the thickness).
#[derive(Debug, Clone)]
pub struct GroundStiffness {
    /// Rayleigh's fundamental frequency of horizontal shaking, Hz.
    pub shear_frequency: f64,
    /// Effective shear modulus, N/m.
    pub shear_modulus: f64,
    /// Effective constrained (one-dimensional) modulus, N/m.
    pub constrained_modulus: f64,
    /// Ground depth, floor to surface, m.
    pub depth: f64,
    /// Mass per area of the grains that carry load, kg/m^2.
    pub mass_per_area: f64,
    /// Grains that carry load, and those left out (fewer than two springs, or in a mechanism
    /// the solve found: `mechanism_grains` of them).
    pub grains: usize,
    pub left_out: usize,
    pub mechanism_grains: usize,
    /// Contacts as springs, and those sliding (no tangential spring).
    pub springs: usize,
    pub sliding: usize,
    /// CG iterations of the horizontal and the vertical solve.
    pub iterations: [usize; 2],
}

/// One contact as springs: its two ends (grain dof index or none when fixed, wall dof index),
/// unit normal, radii and stiffnesses.
struct Spring {
    ends: [End; 2],
    n: Vec2,
    r: [f64; 2],
    kn: f64,
    kt: f64,
}

/// A grain whose share of the deflection's kinetic measure (m |u|^2 + I theta^2) is above this
/// many times the mean share is in a local soft mode ([`Simulation::ground_stiffness`]): a
/// uniform layer's top grains hold 2.25 times the mean, a ground whose stiffness grows with
/// depth a few times more.
const LOCAL_MODE_SHARE: f64 = 25.0;

/// A static solve: the displacements and CG iterations, or the grains of a mechanism found.
type Solved = std::result::Result<(Vec<f64>, usize), Vec<usize>>;

#[derive(Clone, Copy)]
enum End {
    /// A grain: its x, z, rotation at 3 g, 3 g + 1, 3 g + 2.
    Grain(usize),
    /// A laminar wall particle: its x.
    Wall(usize),
    Fixed,
}

impl Simulation {
    /// The ground's small-strain stiffness as it stands (see the module doc). Refused without a
    /// contact in the ground or when a solve does not converge.
    pub fn ground_stiffness(&self) -> Result<GroundStiffness> {
        let p = &self.world.particles;
        let kn = self.info.law.normal_stiffness;
        let (kt, friction) = match self.spec.contact.tangential {
            TangentialLaw::None {} => (0.0, 0.0),
            TangentialLaw::Coulomb { stiffness, friction } => (stiffness, friction),
            TangentialLaw::Stick { stiffness } => (stiffness, f64::INFINITY),
        };
        let contacts = self.contacts();
        let touching: Vec<usize> = (0..contacts.pairs.len()).filter(|&k| contacts.normal_force[k] > 0.0).collect();
        // prune the grains with fewer than two springs (three without tangential springs: a
        // frictionless disk needs three to stand), until none is left
        let needed = if kt > 0.0 { 2 } else { 3 };
        let mut kept = vec![false; p.len()];
        for i in p.free() {
            kept[i] = true;
        }
        loop {
            let mut count = vec![0usize; p.len()];
            for &k in &touching {
                let [i, j] = contacts.pairs[k].map(|v| v as usize);
                let counts = |v: usize| p.kind[v] != Kind::Free || kept[v];
                if counts(i) && counts(j) {
                    count[i] += 1;
                    count[j] += 1;
                }
            }
            let mut changed = false;
            for i in p.free() {
                if kept[i] && count[i] < needed {
                    kept[i] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let laminar = self.spec.frame.walls == WallModelName::Laminar;
        let region = crate::diagnostics::region(p, &self.info.geometry, self.world.ground.displacement);
        let mut dropped = 0;
        for _round in 0..20 {
            let mut dof_of = vec![End::Fixed; p.len()];
            let mut grains = 0;
            let mut grain_of = Vec::new();
            for i in p.free() {
                if kept[i] {
                    dof_of[i] = End::Grain(grains);
                    grain_of.push(i);
                    grains += 1;
                }
            }
            let mut walls = 0;
            if laminar {
                for i in p.walls() {
                    dof_of[i] = End::Wall(3 * grains + walls);
                    walls += 1;
                }
            }
            if grains == 0 {
                return Err(Error::InvalidArgument("ground stiffness: no grain has two contacts".into()));
            }
            let n_dof = 3 * grains + walls;
            let mut springs = Vec::new();
            let mut sliding = 0;
            for &k in &touching {
                let [i, j] = contacts.pairs[k].map(|v| v as usize);
                let ends = [dof_of[i], dof_of[j]];
                if matches!(ends, [End::Fixed, End::Fixed]) || (p.kind[i] == Kind::Free && !kept[i]) || (p.kind[j] == Kind::Free && !kept[j]) {
                    continue;
                }
                let d = contacts.branch(p, None, k);
                let slides = contacts.tangential_force[k].abs() >= (1.0 - 1e-9) * friction * contacts.normal_force[k];
                sliding += slides as usize;
                springs.push(Spring { ends, n: d / d.norm(), r: [p.radius[i], p.radius[j]], kn, kt: if slides { 0.0 } else { kt } });
            }
            // the walls' chains: k_w between each member and the one below (the anchor fixed)
            let mut chain_links = Vec::new();
            if laminar {
                let kw = self.spec.frame.wall_shear_stiffness;
                for chain in crate::frame::wall_chains(p) {
                    let mut below = End::Fixed;
                    for &m in &chain.members {
                        chain_links.push((below, dof_of[m], kw));
                        below = dof_of[m];
                    }
                }
            }
            let apply = |u: &[f64], y: &mut [f64]| {
                y.iter_mut().for_each(|v| *v = 0.0);
                let disp = |e: End, u: &[f64]| match e {
                    End::Grain(g) => (Vec2::new(u[3 * g], u[3 * g + 1]), u[3 * g + 2]),
                    End::Wall(w) => (Vec2::new(u[w], 0.0), 0.0),
                    End::Fixed => (Vec2::zeros(), 0.0),
                };
                for s in &springs {
                    let (ui, ti) = disp(s.ends[0], u);
                    let (uj, tj) = disp(s.ends[1], u);
                    let t = Vec2::new(-s.n.y, s.n.x);
                    let du = uj - ui;
                    let dn = du.dot(&s.n);
                    let dt = du.dot(&t) - (s.r[0] * ti + s.r[1] * tj);
                    let f = s.n * (s.kn * dn) + t * (s.kt * dt);
                    let m = s.kt * dt;
                    for (e, sign, r) in [(s.ends[0], -1.0, s.r[0]), (s.ends[1], 1.0, s.r[1])] {
                        match e {
                            End::Grain(g) => {
                                y[3 * g] += sign * f.x;
                                y[3 * g + 1] += sign * f.y;
                                y[3 * g + 2] -= r * m;
                            }
                            End::Wall(w) => y[w] += sign * f.x,
                            End::Fixed => {}
                        }
                    }
                }
                for &(below, member, kw) in &chain_links {
                    let x = |e: End| if let End::Wall(w) = e { u[w] } else { 0.0 };
                    let f = kw * (x(member) - x(below));
                    if let End::Wall(w) = member {
                        y[w] += f;
                    }
                    if let End::Wall(w) = below {
                        y[w] -= f;
                    }
                }
            };
            // Jacobi preconditioner: the diagonal of K
            let mut diag = vec![0.0; n_dof];
            for s in &springs {
                let t = Vec2::new(-s.n.y, s.n.x);
                for (e, r) in [(s.ends[0], s.r[0]), (s.ends[1], s.r[1])] {
                    match e {
                        End::Grain(g) => {
                            diag[3 * g] += s.kn * s.n.x * s.n.x + s.kt * t.x * t.x;
                            diag[3 * g + 1] += s.kn * s.n.y * s.n.y + s.kt * t.y * t.y;
                            diag[3 * g + 2] += s.kt * r * r;
                        }
                        End::Wall(w) => diag[w] += s.kn * s.n.x * s.n.x + s.kt * t.x * t.x,
                        End::Fixed => {}
                    }
                }
            }
            for &(below, member, kw) in &chain_links {
                for e in [below, member] {
                    if let End::Wall(w) = e {
                        diag[w] += kw;
                    }
                }
            }
            // a floppy remainder (a grain turning freely on sliding contacts) is held by a spring
            // of 1e-9 of the stiffest (times r^2 on a rotation), so the matrix is definite; a solve
            // whose load this spring carries a noticeable share of is refused below
            let floor_k = 1e-9 * kn;
            let mut weak = vec![floor_k; n_dof];
            for i in p.free().filter(|&i| kept[i]) {
                if let End::Grain(g) = dof_of[i] {
                    weak[3 * g + 2] = floor_k * p.radius[i] * p.radius[i];
                }
            }
            for (d, w) in diag.iter_mut().zip(&weak) {
                *d += w;
            }
            let regularised = |u: &[f64], y: &mut [f64]| {
                apply(u, y);
                for k in 0..u.len() {
                    y[k] += weak[k] * u[k];
                }
            };
            let masses: Vec<(usize, f64)> = grain_of.iter().map(|&i| p.mass[i]).enumerate().collect();
            let solve = |axis: usize| -> Result<Solved> {
                let mut b = vec![0.0; n_dof];
                for &(g, m) in &masses {
                    b[3 * g + axis] = m; // a unit body acceleration, 1 m/s^2
                }
                let n = n_dof;
                let (mut x, mut r, mut z, mut d, mut q) = (vec![0.0; n], b, vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let cap = 50 * n + 1000;
                let i = match crate::pore::conjugate_gradients(regularised, &diag, [&mut x, &mut r, &mut z, &mut d, &mut q], 1e-10, cap) {
                    Some((i, true)) => i,
                    _ => return Err(Error::InvalidArgument(format!("ground stiffness: the static solve did not converge in {cap} iterations"))),
                };
                // the work of the load against what the weak springs hold of it
                let load: f64 = masses.iter().map(|&(g, m)| m * x[3 * g + axis]).sum();
                let held: f64 = x.iter().zip(&weak).map(|(u, w)| w * u * u).sum();
                if held > 1e-3 * load {
                    // the grains of the mechanism: those whose weak springs hold a share of it
                    let loose: Vec<usize> = (0..grains)
                        .filter(|&g| (0..3).map(|c| weak[3 * g + c] * x[3 * g + c] * x[3 * g + c]).sum::<f64>() > 1e-5 * load)
                        .map(|g| grain_of[g])
                        .collect();
                    if loose.is_empty() {
                        return Err(Error::InvalidArgument(format!(
                            "ground stiffness: {:.1} % of the load's work goes into a mechanism of the frame's walls",
                            100.0 * held / load
                        )));
                    }
                    return Ok(Err(loose));
                }
                Ok(Ok((x, i)))
            };
            let solved = match solve(0)? {
                Ok(x) => solve(1)?.map(|z| (x, z)),
                Err(loose) => Err(loose),
            };
            let ((ux, ix), (uz, iz)) = match solved {
                Ok(both) => both,
                Err(loose) => {
                    dropped += loose.len();
                    loose.into_iter().for_each(|i| kept[i] = false);
                    continue;
                }
            };
            // a local soft mode: a grain held by a nearly degenerate set of springs (two almost
            // opposite contacts, sliding) deflects far more than the skeleton around it and would
            // set Rayleigh's quotient alone; such grains rattle, not carry the ground's shear, and
            // are left out as a mechanism is
            // (each grain's share of u.M.u: both translations and the rotation)
            let energy =
                |u: &[f64], g: usize| masses[g].1 * (u[3 * g] * u[3 * g] + u[3 * g + 1] * u[3 * g + 1]) + p.inertia[grain_of[g]] * u[3 * g + 2] * u[3 * g + 2];
            let mut local: Vec<usize> = Vec::new();
            for u in [&ux, &uz] {
                let total: f64 = (0..grains).map(|g| energy(u, g)).sum();
                local.extend((0..grains).filter(|&g| energy(u, g) > LOCAL_MODE_SHARE / grains as f64 * total).map(|g| grain_of[g]));
            }
            if !local.is_empty() {
                local.sort_unstable();
                local.dedup();
                dropped += local.len();
                local.into_iter().for_each(|i| kept[i] = false);
                continue;
            }
            let depth = region.z1 - region.z0;
            let mass: f64 = masses.iter().map(|&(_, m)| m).sum();
            let mass_per_area = mass / region.area();
            let mean = |u: &[f64], axis: usize| masses.iter().map(|&(g, m)| m * u[3 * g + axis]).sum::<f64>() / mass;
            // u.M.u of the horizontal deflection: both translations and the rotation
            let kinetic = (0..grains).map(|g| energy(&ux, g)).sum::<f64>() / mass;
            let omega2 = mean(&ux, 0) / kinetic;
            return Ok(GroundStiffness {
                shear_frequency: omega2.sqrt() / (2.0 * std::f64::consts::PI),
                shear_modulus: mass_per_area * depth * depth / (3.0 * mean(&ux, 0)),
                constrained_modulus: mass_per_area * depth * depth / (3.0 * mean(&uz, 1)),
                depth,
                mass_per_area,
                grains,
                left_out: p.free().len() - grains,
                mechanism_grains: dropped,
                springs: springs.len(),
                sliding,
                iterations: [ix, iz],
            });
        }
        Err(Error::InvalidArgument("ground stiffness: the contact network still has a mechanism after twenty rounds of leaving out its loose grains".into()))
    }
}
