//! Time integration: velocity Verlet (kick-drift-kick leapfrog, second order) or symplectic
//! Euler (kick-drift with full steps, first order: the classic DEM update).
//!
//! The step opens with [`KickDrift`] (half kick with the forces of the last step, then a full
//! drift; frame particles that move with the ground are placed on it) and closes with
//! [`Kick`] (second half kick with the new forces, then the guard). Damping forces see the
//! mid-step velocity, as in LAMMPS' `fix nve`: first-order accurate, so with dashpots plain
//! velocity Verlet is first order. With `PREDICT` (`integrator = "velocity_verlet_predicted"`)
//! the drift is followed by a predicted full-step velocity v_half + dt/2 a_n, which the force
//! stages see, and the closing kick starts again from the kept v_half: the damping force is
//! then second-order accurate, at a lower stability limit (see [`crate::timestep`]).
//! `ROTATES` is fixed by the scene: without a tangential law, no rotation is integrated. Inverse
//! masses come from the particle state, so a particle held fixed (inverse mass and inertia zero)
//! stays put with no test in the loops.

use crate::error::{Error, Result};
use crate::particles::Particles;
use crate::stages::{Stage, World};
use crate::Vec2;

/// The opening of a step: a kick with the forces of the last step (half a step for velocity
/// Verlet, a whole one for symplectic Euler), then a full drift; particles moving with the
/// ground are placed on it.
pub struct KickDrift<const ROTATES: bool, const PREDICT: bool = false> {
    /// Fraction of the time step the kick spans: 0.5 (velocity Verlet) or 1 (symplectic Euler).
    kick: f64,
}

impl<const ROTATES: bool> KickDrift<ROTATES, false> {
    /// Velocity Verlet's first half.
    pub fn verlet() -> Self {
        Self { kick: 0.5 }
    }
    /// Symplectic Euler's whole step.
    pub fn euler() -> Self {
        Self { kick: 1.0 }
    }
}

impl<const ROTATES: bool> KickDrift<ROTATES, true> {
    /// Velocity Verlet's first half, leaving the predicted full-step velocity for the force
    /// stages (and v_half in [`World::half_step_velocity`] for the closing kick).
    pub fn predicted() -> Self {
        Self { kick: 0.5 }
    }
}

impl<const ROTATES: bool, const PREDICT: bool> Stage for KickDrift<ROTATES, PREDICT> {
    fn name(&self) -> &'static str {
        "integrate"
    }
    fn run(&mut self, world: &mut World) -> Result<()> {
        let dt = world.dt;
        let kick = self.kick * dt;
        let p = &mut world.particles;
        let half = &mut world.half_step_velocity;
        for i in p.free() {
            let dv = world.force[i] * (kick * p.inv_mass[i]);
            p.velocity[i] += dv;
            p.position[i] += p.velocity[i] * dt;
            if PREDICT {
                half.linear[i] = p.velocity[i];
                p.velocity[i] += dv;
            }
            if ROTATES {
                let dw = world.torque[i] * kick * p.inv_inertia[i];
                p.angular_velocity[i] += dw;
                p.rotation[i] += p.angular_velocity[i] * dt;
                if PREDICT {
                    half.angular[i] = p.angular_velocity[i];
                    p.angular_velocity[i] += dw;
                }
            }
        }
        for i in p.walls() {
            let dv = world.force[i].x * kick * p.inv_mass[i];
            p.velocity[i].x += dv;
            p.position[i].x += p.velocity[i].x * dt;
            if PREDICT {
                half.linear[i].x = p.velocity[i].x;
                p.velocity[i].x += dv;
            }
        }
        let g = world.ground;
        for i in p.ground() {
            let placed = p.rest_position[i] + Vec2::new(g.displacement, 0.0);
            // the rate the drift moved it at: what the free particles' velocities are in the
            // force stages (their drift velocities), so that a contact with the ground sees the
            // relative velocity of the relative displacement (a tangential spring's increment,
            // the ledger's bookings); the exact velocity at the step's end would be half a step
            // ahead of the grains', an O(dt) error in every ground contact's history while the
            // ground accelerates
            let drift_rate = (placed - p.position[i]) / dt;
            if PREDICT {
                // for the springs; the dashpots see the exact full-step velocity, as the free
                // particles' predicted ones
                half.linear[i] = drift_rate;
                p.velocity[i] = Vec2::new(g.velocity, 0.0);
            } else {
                p.velocity[i] = drift_rate;
            }
            p.position[i] = placed;
        }
        Ok(())
    }
}

/// Second half of the velocity-Verlet step, followed by the guard on non-finite values and on
/// particles crossing too much of their radius in one step; the ground particles get the
/// ground's own velocity back.
pub struct Kick<const ROTATES: bool, const PREDICT: bool = false> {
    /// (max_step_displacement * r / dt)^2 per particle: the largest allowed squared speed.
    speed_limit2: Vec<f64>,
    max_step_fraction: f64,
}

impl<const ROTATES: bool, const PREDICT: bool> Kick<ROTATES, PREDICT> {
    pub fn new(p: &Particles, dt: f64, max_step_fraction: f64) -> Self {
        Self {
            speed_limit2: p.radius.iter().map(|r| (max_step_fraction * r / dt).powi(2)).collect(),
            max_step_fraction,
        }
    }

    fn diagnose(&self, world: &World) -> Error {
        let p = &world.particles;
        let bad = p
            .free()
            .chain(p.walls())
            .find(|&i| {
                !(p.velocity[i].norm_squared() <= self.speed_limit2[i]) || !p.position[i].iter().all(|v| v.is_finite())
            })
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

impl<const ROTATES: bool, const PREDICT: bool> Stage for Kick<ROTATES, PREDICT> {
    fn name(&self) -> &'static str {
        "integrate"
    }
    fn run(&mut self, world: &mut World) -> Result<()> {
        let half = 0.5 * world.dt;
        let p = &mut world.particles;
        let kept = &world.half_step_velocity;
        let mut ok = true;
        for i in p.free() {
            if PREDICT {
                p.velocity[i] = kept.linear[i]; // back from the prediction to v_half
            }
            p.velocity[i] += world.force[i] * (half * p.inv_mass[i]);
            if ROTATES {
                if PREDICT {
                    p.angular_velocity[i] = kept.angular[i];
                }
                p.angular_velocity[i] += world.torque[i] * half * p.inv_inertia[i];
            }
            ok &= p.velocity[i].norm_squared() <= self.speed_limit2[i];
        }
        for i in p.walls() {
            if PREDICT {
                p.velocity[i].x = kept.linear[i].x;
            }
            p.velocity[i].x += world.force[i].x * half * p.inv_mass[i];
            ok &= p.velocity[i].norm_squared() <= self.speed_limit2[i];
        }
        restore_ground_velocity(p, world.ground.velocity);
        if ok {
            Ok(())
        } else {
            Err(self.diagnose(world))
        }
    }
}

/// At the step's end the ground particles' velocity is the ground's own again (the force stages
/// saw their drift rate, see [`KickDrift`]): what outputs, samples and the energy ledger's
/// end-of-step bookings read (the next step's drift sets the drift rate again).
fn restore_ground_velocity(p: &mut Particles, ground_velocity: f64) {
    for i in p.ground() {
        p.velocity[i] = Vec2::new(ground_velocity, 0.0);
    }
}

/// The end of a symplectic-Euler step: the same guard as [`Kick`], without a kick, and the
/// ground particles' own velocity back.
pub struct EulerGuard {
    check: Kick<false>,
}

impl EulerGuard {
    pub fn new(p: &Particles, dt: f64, max_step_fraction: f64) -> Self {
        Self { check: Kick::new(p, dt, max_step_fraction) }
    }
}

impl Stage for EulerGuard {
    fn name(&self) -> &'static str {
        "integrate"
    }
    fn run(&mut self, world: &mut World) -> Result<()> {
        restore_ground_velocity(&mut world.particles, world.ground.velocity);
        let p = &world.particles;
        let mut ok = true;
        for i in p.free().chain(p.walls()) {
            ok &= p.velocity[i].norm_squared() <= self.check.speed_limit2[i];
        }
        if ok {
            Ok(())
        } else {
            Err(self.check.diagnose(world))
        }
    }
}
