//! Tangential contact sub-models.

/// A tangential force law with its per-contact history.
pub trait TangentialModel: Copy + Send + Sync + 'static + serde::Serialize + serde::de::DeserializeOwned {
    type State: super::history::HistoryValue + Send + Sync + 'static;
    const NAME: &'static str;
    /// Whether this law produces torque; without it the scene integrates no rotation.
    const ROTATES: bool;
    /// Whether it can slip (dissipate without a dashpot).
    const SLIPS: bool;
    /// Tangential force on the second particle of the pair along the tangent t, N, given the
    /// tangential velocity `slip_rate` (m/s) of its contact point relative to the first (what
    /// the dashpot sees), the rate `spring_rate` (m/s) the spring is stretched at over the step
    /// (the same for velocity Verlet and symplectic Euler; the half-step velocity's, consistent
    /// with the drift, for the predicted integrator, whose `slip_rate` is predicted), the
    /// tangential dashpot `damping` (N s/m), the normal force (N) and the step `dt` (s). Adds
    /// the energy the dashpot and the Coulomb slider dissipate over the step to `dissipated`, J,
    /// booked as -g slip_rate dt, and returns (force, g): g is the part of the force whose work
    /// that booking stands for (the dashpot while sticking, the whole capped force while
    /// slipping), so the stage can book it again at the step's full velocity.
    #[allow(clippy::too_many_arguments)]
    fn force(
        &self,
        slip_rate: f64,
        spring_rate: f64,
        damping: f64,
        normal_force: f64,
        dt: f64,
        was_slipping: bool,
        state: &mut Self::State,
        dissipated: &mut f64,
    ) -> (f64, f64);
    /// Whether the last evaluation slipped, from the tangential and normal force it gave (N):
    /// a slipping evaluation returns the cap itself, so the history needs no flag.
    #[inline(always)]
    fn slipped(&self, _tangential_force: f64, _normal_force: f64) -> bool {
        false
    }
    /// A contact's history at the instant it closes: the law over a step of no length, from the
    /// slip rate (m/s), dashpot (N s/m) and normal force then (N; its dashpot's alone, the spring
    /// starting at zero). Returns the tangential force just after the touch and its spring's
    /// part, N: the dashpot's and none, or, where the law slips at first touch, the Coulomb cap
    /// and the spring's reset on slip, which the spring takes at once (the energy that puts in
    /// it is booked against `dissipated`, J, by [`Self::force`]). Without this the reset would
    /// wait for the first evaluation and the spring would miss its stretch since the touch, and
    /// the touch's share of the window would be given the dashpot's force instead of the cap: two
    /// first-order errors in every contact that slips as it closes and then sticks.
    #[inline(always)]
    fn at_touch(&self, slip_rate: f64, damping: f64, normal_force: f64, state: &mut Self::State, dissipated: &mut f64) -> (f64, f64) {
        let (force, _) = self.force(slip_rate, 0.0, damping, normal_force, 0.0, false, state, dissipated);
        (force, force + damping * slip_rate)
    }
    /// Energy in the tangential spring, J.
    fn elastic_energy(&self, state: &Self::State) -> f64;
    /// Energy to book as dissipated when the contact opens, J, from its history and the slip
    /// rate (m/s) the last drift moved it at: what its spring holds, and, for a spring that was
    /// sticking, the end of its sticking spell (see [`CoulombSpring`]).
    #[inline(always)]
    fn opened(&self, state: &Self::State, _slip_rate: f64, _dt: f64, _was_slipping: bool) -> f64 {
        self.elastic_energy(state)
    }
    /// Stiffness, N/m (0 for none).
    fn stiffness(&self) -> f64;
}

/// No tangential force at all.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Frictionless;

impl TangentialModel for Frictionless {
    type State = ();
    const NAME: &'static str = "none";
    const ROTATES: bool = false;
    const SLIPS: bool = false;
    #[inline(always)]
    fn force(&self, _: f64, _: f64, _: f64, _: f64, _: f64, _: bool, _: &mut (), _: &mut f64) -> (f64, f64) {
        (0.0, 0.0)
    }
    #[inline(always)]
    fn at_touch(&self, _: f64, _: f64, _: f64, _: &mut (), _: &mut f64) -> (f64, f64) {
        (0.0, 0.0) // (no dashpot either: the default's force + damping slip would not hold)
    }
    fn elastic_energy(&self, _: &()) -> f64 {
        0.0
    }
    fn stiffness(&self) -> f64 {
        0.0
    }
}

/// Incremental spring (Cundall-Strack) with a Coulomb cap |F_t| <= mu F_n. On slip the spring
/// is reset to the cap (as LAMMPS' gran/hooke/history does), so the history stays consistent.
///
/// The energy ledger books a sticking spring's work through its stored energy, 1/2 k s^2 on the
/// positions, and a slipping contact's through its force times the full-step velocity. The kicks
/// spread each evaluation's force over the half steps either side of it, so a spell of sticking
/// from evaluation a to b leaves, between the two bookings, G_b - G_(a-1), with
/// G_n = -k s_n u_(n+1/2) dt / 2 (u the drift's slip rate): half a step of the spring's work at
/// each end, a first-order term for every switch between sticking and slipping (and for a contact
/// that opens while its spring holds force). Each is booked at the switch; whether the last
/// evaluation slipped is read from the forces it left ([`TangentialModel::slipped`]).
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct CoulombSpring {
    /// N/m.
    pub stiffness: f64,
    /// Friction coefficient.
    pub friction: f64,
}

impl TangentialModel for CoulombSpring {
    /// Tangential spring extension, m.
    type State = f64;
    const NAME: &'static str = "coulomb";
    const ROTATES: bool = true;
    const SLIPS: bool = true;
    #[inline(always)]
    fn force(
        &self,
        slip_rate: f64,
        spring_rate: f64,
        damping: f64,
        normal_force: f64,
        dt: f64,
        was_slipping: bool,
        spring: &mut f64,
        dissipated: &mut f64,
    ) -> (f64, f64) {
        let before = *spring;
        let stretched = before + spring_rate * dt;
        let trial = -self.stiffness * stretched - damping * slip_rate;
        let cap = self.friction * normal_force.max(0.0);
        let slipping = trial.abs() > cap;
        // the end (or start) of a sticking spell: half a step of the spring's work on the
        // drift that leaves (enters) it, -G (+G) in the type's notes (no branch: a switch
        // is where the two flags differ)
        let spell_end = -self.stiffness * before * spring_rate * 0.5 * dt;
        *dissipated += spell_end * (was_slipping as u8 as f64 - slipping as u8 as f64);
        if slipping {
            let capped = cap.copysign(trial);
            let relaxed = -(capped + damping * slip_rate) / self.stiffness;
            // slipping: what the contact absorbs, -F slip dt, less what its spring keeps; the
            // whole force is the part booked by its work (re-booked at the full-step velocity)
            *dissipated += -capped * slip_rate * dt - 0.5 * self.stiffness * (relaxed * relaxed - before * before);
            *spring = relaxed;
            (capped, capped)
        } else {
            *dissipated += damping * slip_rate * slip_rate * dt;
            *spring = stretched;
            (trial, -damping * slip_rate)
        }
    }
    #[inline(always)]
    fn slipped(&self, tangential_force: f64, normal_force: f64) -> bool {
        tangential_force.abs() == self.friction * normal_force.max(0.0)
    }
    fn elastic_energy(&self, spring: &f64) -> f64 {
        0.5 * self.stiffness * spring * spring
    }
    #[inline(always)]
    fn opened(&self, spring: &f64, slip_rate: f64, dt: f64, was_slipping: bool) -> f64 {
        let end = if was_slipping { 0.0 } else { self.stiffness * spring * slip_rate * 0.5 * dt };
        self.elastic_energy(spring) + end
    }
    fn stiffness(&self) -> f64 {
        self.stiffness
    }
}

/// Incremental spring that never slips: the paper's "complete elasticity".
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct StickSpring {
    /// N/m.
    pub stiffness: f64,
}

impl TangentialModel for StickSpring {
    type State = f64;
    const NAME: &'static str = "stick";
    const ROTATES: bool = true;
    const SLIPS: bool = false;
    #[inline(always)]
    fn force(&self, slip_rate: f64, spring_rate: f64, damping: f64, _: f64, dt: f64, _: bool, spring: &mut f64, dissipated: &mut f64) -> (f64, f64) {
        *spring += spring_rate * dt;
        *dissipated += damping * slip_rate * slip_rate * dt;
        (-self.stiffness * *spring - damping * slip_rate, -damping * slip_rate)
    }
    fn elastic_energy(&self, spring: &f64) -> f64 {
        0.5 * self.stiffness * spring * spring
    }
    /// A sticking spell ends at the opening (see [`CoulombSpring`]).
    #[inline(always)]
    fn opened(&self, spring: &f64, slip_rate: f64, dt: f64, _: bool) -> f64 {
        self.elastic_energy(spring) + self.stiffness * spring * slip_rate * 0.5 * dt
    }
    fn stiffness(&self) -> f64 {
        self.stiffness
    }
}
