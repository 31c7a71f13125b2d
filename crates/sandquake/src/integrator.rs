//! Time integration: velocity Verlet (kick-drift-kick leapfrog, second order), its predicted
//! variant, or symplectic Euler (kick-drift with full steps, first order: the classic DEM
//! update).
//!
//! The step opens with [`Integrator::open`] (a kick with the forces of the last step, then a
//! full drift; frame particles that move with the ground are placed on it) and closes with
//! [`Integrator::close`] (velocity Verlet's second half kick with the new forces, then the
//! guard). Damping forces see the mid-step velocity, as in LAMMPS' `fix nve`: first-order
//! accurate, so with dashpots plain velocity Verlet is first order. With `PREDICT`
//! (`integrator = "velocity_verlet_predicted"`) the drift is followed by a predicted full-step
//! velocity v_half + dt/2 a_n, which the force stages see, and the closing kick starts again
//! from the kept v_half ([`Kept`]): the damping force is then second-order accurate, at a lower
//! stability limit (see [`crate::timestep`]). `ROTATES` is fixed by the scene: without a
//! tangential law, no rotation is integrated. Inverse masses come from the particle state, so a
//! particle held fixed (inverse mass and inertia zero) stays put with no test in the loops.

use crate::case::IntegratorName;
use crate::codec::{read_stage, write_stage, Checkpointed};
use crate::error::{Error, Result};
use crate::par;
use crate::particles::Particles;
use crate::world::{Kept, World};
use crate::Vec2;

/// The time integrator of a step.
pub trait Integrator: Checkpointed + Send + Sync {
    /// Opens the step: the kick with the last step's forces and the drift. Leaves in
    /// `particles.velocity` the velocities the force stages see (see [`crate::step`]).
    fn open(&mut self, world: &mut World);
    /// Closes the step: the closing kick and the guard on non-finite values and on particles
    /// crossing too much of their radius in one step; ground particles get the ground's own
    /// velocity back.
    fn close(&mut self, world: &mut World) -> Result<()>;
    /// The velocities kept apart from the particles' while the forces run (empty but for the
    /// predicted integrator).
    fn kept(&self) -> &Kept;
}

/// The checkpoint tag of an integrator: its case name and whether it rotates ("velocity_verlet",
/// "symplectic_euler/no_rotation").
fn tag(name: IntegratorName, rotates: bool) -> String {
    let name = match name {
        IntegratorName::VelocityVerlet => "velocity_verlet",
        IntegratorName::VelocityVerletPredicted => "velocity_verlet_predicted",
        IntegratorName::SymplecticEuler => "symplectic_euler",
    };
    if rotates {
        name.to_string()
    } else {
        format!("{name}/no_rotation")
    }
}

/// The integrator a scene asks for, compiled for whether it rotates.
pub fn build(name: IntegratorName, rotates: bool, p: &Particles, dt: f64, max_step_fraction: f64) -> Box<dyn Integrator> {
    let guard = Guard::new(p, dt, max_step_fraction);
    match (name, rotates) {
        (IntegratorName::VelocityVerlet, true) => Box::new(VelocityVerlet::<true, false> { guard, kept: Kept::default() }),
        (IntegratorName::VelocityVerlet, false) => Box::new(VelocityVerlet::<false, false> { guard, kept: Kept::default() }),
        (IntegratorName::VelocityVerletPredicted, true) => Box::new(VelocityVerlet::<true, true> { guard, kept: Kept::starting(p) }),
        (IntegratorName::VelocityVerletPredicted, false) => Box::new(VelocityVerlet::<false, true> { guard, kept: Kept::starting(p) }),
        (IntegratorName::SymplecticEuler, true) => Box::new(SymplecticEuler::<true> { guard, kept: Kept::default() }),
        (IntegratorName::SymplecticEuler, false) => Box::new(SymplecticEuler::<false> { guard, kept: Kept::default() }),
    }
}

impl Kept {
    /// The initial velocities, kept until the first drift sets the half-step ones.
    fn starting(p: &Particles) -> Self {
        Self { linear: p.velocity.clone(), angular: p.angular_velocity.clone() }
    }
}

/// Velocity Verlet; with `PREDICT` the force stages see predicted full-step velocities.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct VelocityVerlet<const ROTATES: bool, const PREDICT: bool> {
    guard: Guard,
    /// The half-step velocities (`PREDICT` only).
    kept: Kept,
}

/// Symplectic Euler: a whole kick with the last forces, then the drift.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct SymplecticEuler<const ROTATES: bool> {
    guard: Guard,
    /// Always empty (the force stages see the velocities the kicks move between).
    kept: Kept,
}

impl<const ROTATES: bool, const PREDICT: bool> Integrator for VelocityVerlet<ROTATES, PREDICT> {
    fn open(&mut self, world: &mut World) {
        kick_drift::<ROTATES, PREDICT>(world, 0.5, &mut self.kept);
    }

    fn close(&mut self, world: &mut World) -> Result<()> {
        let half = 0.5 * world.dt;
        let p = &mut world.particles;
        let kept = &self.kept;
        let n = p.n_free();
        let slices = (
            &mut p.velocity[..n],
            &mut p.angular_velocity[..n],
            kept.linear.get(..n).unwrap_or_default(),
            kept.angular.get(..n).unwrap_or_default(),
            &world.force[..n],
            &world.torque[..n],
            &p.inv_mass[..n],
            &p.inv_inertia[..n],
            &self.guard.speed_limit2[..n],
        );
        let mut ok = par::for_each(
            slices,
            n,
            par::pieces(n, world.threads),
            &|(v, w, kv, kw, f, t, im, ii, limit2), n| {
                let mut ok = true;
                for i in 0..n {
                    if PREDICT {
                        v[i] = kv[i]; // back from the prediction to v_half
                    }
                    v[i] += f[i] * (half * im[i]);
                    if ROTATES {
                        if PREDICT {
                            w[i] = kw[i];
                        }
                        w[i] += t[i] * half * ii[i];
                    }
                    ok &= v[i].norm_squared() <= limit2[i];
                }
                ok
            },
            &|a, b| a & b,
        );
        for i in p.walls() {
            if PREDICT {
                p.velocity[i].x = kept.linear[i].x;
            }
            p.velocity[i].x += world.force[i].x * half * p.inv_mass[i];
            ok &= p.velocity[i].norm_squared() <= self.guard.speed_limit2[i];
        }
        restore_ground_velocity(p, world.ground.velocity);
        self.guard.verdict(ok, world)
    }

    fn kept(&self) -> &Kept {
        &self.kept
    }
}

impl<const ROTATES: bool, const PREDICT: bool> Checkpointed for VelocityVerlet<ROTATES, PREDICT> {
    fn tag(&self) -> String {
        tag(if PREDICT { IntegratorName::VelocityVerletPredicted } else { IntegratorName::VelocityVerlet }, ROTATES)
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<()> {
        write_stage(out, &self.tag(), self)
    }

    fn restore_state(&mut self, input: &mut &[u8]) -> Result<()> {
        *self = read_stage(input, &self.tag(), "integrator")?;
        Ok(())
    }
}

impl<const ROTATES: bool> Integrator for SymplecticEuler<ROTATES> {
    fn open(&mut self, world: &mut World) {
        kick_drift::<ROTATES, false>(world, 1.0, &mut self.kept);
    }

    fn close(&mut self, world: &mut World) -> Result<()> {
        restore_ground_velocity(&mut world.particles, world.ground.velocity);
        let p = &world.particles;
        let mut ok = true;
        for i in p.free().chain(p.walls()) {
            ok &= p.velocity[i].norm_squared() <= self.guard.speed_limit2[i];
        }
        self.guard.verdict(ok, world)
    }

    fn kept(&self) -> &Kept {
        &self.kept
    }
}

impl<const ROTATES: bool> Checkpointed for SymplecticEuler<ROTATES> {
    fn tag(&self) -> String {
        tag(IntegratorName::SymplecticEuler, ROTATES)
    }

    fn save_state(&self, out: &mut Vec<u8>) -> Result<()> {
        write_stage(out, &self.tag(), self)
    }

    fn restore_state(&mut self, input: &mut &[u8]) -> Result<()> {
        *self = read_stage(input, &self.tag(), "integrator")?;
        Ok(())
    }
}

/// The opening of a step: a kick of `fraction` of a step with the forces of the last step
/// (half for velocity Verlet, a whole one for symplectic Euler), then a full drift; particles
/// moving with the ground are placed on it.
#[inline(always)]
fn kick_drift<const ROTATES: bool, const PREDICT: bool>(world: &mut World, fraction: f64, kept: &mut Kept) {
    let dt = world.dt;
    let kick = fraction * dt;
    let p = &mut world.particles;
    let n = p.n_free();
    let slices = (
        &mut p.velocity[..n],
        &mut p.position[..n],
        &mut p.angular_velocity[..n],
        kept.linear.get_mut(..n).unwrap_or_default(),
        kept.angular.get_mut(..n).unwrap_or_default(),
        &world.force[..n],
        &world.torque[..n],
        &p.inv_mass[..n],
        &p.inv_inertia[..n],
    );
    par::for_each(
        slices,
        n,
        par::pieces(n, world.threads),
        &|(v, x, w, kv, kw, f, t, im, ii), n| {
            for i in 0..n {
                let dv = f[i] * (kick * im[i]);
                v[i] += dv;
                x[i] += v[i] * dt;
                if PREDICT {
                    kv[i] = v[i];
                    v[i] += dv;
                }
                if ROTATES {
                    let dw = t[i] * kick * ii[i];
                    w[i] += dw;
                    if PREDICT {
                        kw[i] = w[i];
                        w[i] += dw;
                    }
                }
            }
        },
        &|(), ()| (),
    );
    for i in p.walls() {
        let dv = world.force[i].x * kick * p.inv_mass[i];
        p.velocity[i].x += dv;
        p.position[i].x += p.velocity[i].x * dt;
        if PREDICT {
            kept.linear[i].x = p.velocity[i].x;
            p.velocity[i].x += dv;
        }
    }
    let g = world.ground;
    for i in p.ground() {
        let placed = p.rest_position[i] + Vec2::new(g.displacement, 0.0);
        // The rate the drift moved it at is what the free particles' velocities are in the
        // force stages (their drift velocities), so that a contact with the ground sees the
        // relative velocity of the relative displacement (a tangential spring's increment, the
        // ledger's bookings); the ground's velocity at the step's end is half a step ahead of
        // the grains'.
        let drift_rate = (placed - p.position[i]) / dt;
        if PREDICT {
            // for the springs; the dashpots see the exact full-step velocity, as the free
            // particles' predicted ones
            kept.linear[i] = drift_rate;
            p.velocity[i] = Vec2::new(g.velocity, 0.0);
        } else {
            p.velocity[i] = drift_rate;
        }
        p.position[i] = placed;
    }
}

/// At the step's end the ground particles' velocity is the ground's own again (the force stages
/// saw their drift rate): what outputs, samples and the energy ledger's end-of-step bookings
/// read (the next step's drift sets the drift rate again).
fn restore_ground_velocity(p: &mut Particles, ground_velocity: f64) {
    for i in p.ground() {
        p.velocity[i] = Vec2::new(ground_velocity, 0.0);
    }
}

/// The guard at a step's end: no particle may cross more than `max_step_fraction` of its
/// radius in one step, and nothing may be non-finite.
#[derive(serde::Serialize, serde::Deserialize)]
struct Guard {
    /// (max_step_displacement * r / dt)^2 per particle: the largest allowed squared speed.
    speed_limit2: Vec<f64>,
    max_step_fraction: f64,
}

impl Guard {
    fn new(p: &Particles, dt: f64, max_step_fraction: f64) -> Self {
        Self { speed_limit2: p.radius.iter().map(|r| (max_step_fraction * r / dt).powi(2)).collect(), max_step_fraction }
    }

    /// Ok when every particle passed (`ok`), else the diagnosis.
    fn verdict(&self, ok: bool, world: &World) -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(self.diagnose(world))
        }
    }

    fn diagnose(&self, world: &World) -> Error {
        let p = &world.particles;
        let bad = p
            .free()
            .chain(p.walls())
            .find(|&i| !(p.velocity[i].norm_squared() <= self.speed_limit2[i]) || !p.position[i].iter().all(|v| v.is_finite()))
            .unwrap_or(0);
        let v = p.velocity[bad].norm();
        let time = world.time + world.dt;
        if !v.is_finite() || !p.position[bad].iter().all(|x| x.is_finite()) {
            Error::BlowUp {
                step: world.step + 1,
                time,
                particle: bad,
                quantity: "velocity (non-finite)".into(),
                value: v,
                limit: f64::INFINITY,
                hint: format!("force = ({:e}, {:e}) N; check the time step against `sandquake check`.", world.force[bad].x, world.force[bad].y),
            }
        } else {
            Error::BlowUp {
                step: world.step + 1,
                time,
                particle: bad,
                quantity: "displacement in one step / radius".into(),
                value: v * world.dt / p.radius[bad],
                limit: self.max_step_fraction,
                hint: "The run is unstable or a force is far too large: lower dt (see `sandquake check`).".into(),
            }
        }
    }
}
