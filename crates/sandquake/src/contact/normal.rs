//! Normal contact sub-models: the elastic part of the normal force as a function of overlap.

/// A normal force law. `State` is the per-contact history it needs (`()` for none, so an elastic
/// scene stores no plastic state).
pub trait NormalModel: Copy + Send + Sync + 'static + serde::Serialize + serde::de::DeserializeOwned {
    type State: super::history::HistoryValue + Send + Sync + 'static;
    /// Name used in reports.
    const NAME: &'static str;
    /// Elastic normal force, N (before damping and the no-tension clamp), at `overlap` m > 0.
    fn elastic_force(&self, overlap: f64, state: &mut Self::State) -> f64;
    /// Whether the pair interacts: touching (`overlap > 0`), or held by this model's state.
    #[inline(always)]
    fn engaged(&self, overlap: f64, _state: &Self::State) -> bool {
        overlap > 0.0
    }
    /// Total normal force, N, from the elastic and the damping part: no tension by default.
    #[inline(always)]
    fn total_force(&self, elastic: f64, damping: f64, _state: &Self::State) -> f64 {
        (elastic + damping).max(0.0)
    }
    /// Elastic energy stored at `overlap`, J (for energy balances).
    fn elastic_energy(&self, overlap: f64, state: &Self::State) -> f64;
    /// Energy dissipated by plastic flow between the history `before` and `after` a force
    /// evaluation, J (0 for an elastic law).
    #[inline(always)]
    fn plastic_dissipation(&self, _before: &Self::State, _after: &Self::State) -> f64 {
        0.0
    }
    /// Stiffest branch, N/m: what bounds the time step.
    fn max_stiffness(&self) -> f64;
}

/// Linear spring, F = k delta.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct LinearSpring {
    /// Stiffness, N/m.
    pub stiffness: f64,
}

impl NormalModel for LinearSpring {
    type State = ();
    const NAME: &'static str = "linear";
    #[inline(always)]
    fn elastic_force(&self, overlap: f64, _: &mut ()) -> f64 {
        self.stiffness * overlap
    }
    fn elastic_energy(&self, overlap: f64, _: &()) -> f64 {
        0.5 * self.stiffness * overlap * overlap
    }
    fn max_stiffness(&self) -> f64 {
        self.stiffness
    }
}

/// Walton-Braun hysteretic spring ("nonlinear inelastic" in the paper): loading along
/// k1 delta while the overlap grows past its largest value so far; unloading and reloading along
/// k2 (delta - delta_p), with the plastic overlap delta_p = delta_max (1 - k1/k2). Without a
/// dashpot, a head-on collision has restitution sqrt(k1/k2).
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct WaltonBraun {
    /// Loading stiffness k1, N/m.
    pub loading: f64,
    /// Unloading/reloading stiffness k2 > k1, N/m.
    pub unloading: f64,
}

impl NormalModel for WaltonBraun {
    /// Largest overlap reached in this contact, m.
    type State = f64;
    const NAME: &'static str = "hysteretic";
    #[inline(always)]
    fn elastic_force(&self, overlap: f64, max_overlap: &mut f64) -> f64 {
        if overlap >= *max_overlap {
            *max_overlap = overlap;
            self.loading * overlap
        } else {
            let plastic = *max_overlap * (1.0 - self.loading / self.unloading);
            (self.unloading * (overlap - plastic)).max(0.0)
        }
    }
    /// Loading from delta_max to delta_max' along k1 takes 1/2 k1 (delta_max'^2 - delta_max^2),
    /// of which the unloading branch stores 1/2 k1^2/k2 times the same: the rest is lost.
    #[inline(always)]
    fn plastic_dissipation(&self, before: &f64, after: &f64) -> f64 {
        0.5 * self.loading * (1.0 - self.loading / self.unloading) * (after * after - before * before)
    }
    fn elastic_energy(&self, overlap: f64, max_overlap: &f64) -> f64 {
        // Energy recoverable along the unloading branch from the current state.
        let plastic = max_overlap * (1.0 - self.loading / self.unloading);
        let e = (overlap - plastic).max(0.0);
        0.5 * self.unloading * e * e
    }
    fn max_stiffness(&self) -> f64 {
        self.unloading
    }
}

/// Linear spring that, once two grains touch, also carries tension: the contact never opens.
/// With a [`super::tangential::StickSpring`] this is the paper's "complete elasticity" of
/// cases 4 and 5 read as an elastic solid (dense sand that does not rearrange). A pair that
/// drifts apart by more than the Verlet skin leaves the list and the bond is gone.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct BondedLinear {
    /// Stiffness in compression and tension, N/m.
    pub stiffness: f64,
}

impl NormalModel for BondedLinear {
    /// Whether the pair has touched (and so is bonded).
    type State = bool;
    const NAME: &'static str = "linear_bonded";
    #[inline(always)]
    fn elastic_force(&self, overlap: f64, bonded: &mut bool) -> f64 {
        *bonded = true;
        self.stiffness * overlap
    }
    #[inline(always)]
    fn engaged(&self, overlap: f64, bonded: &bool) -> bool {
        *bonded || overlap > 0.0
    }
    #[inline(always)]
    fn total_force(&self, elastic: f64, damping: f64, _: &bool) -> f64 {
        elastic + damping
    }
    fn elastic_energy(&self, overlap: f64, _: &bool) -> f64 {
        0.5 * self.stiffness * overlap * overlap
    }
    fn max_stiffness(&self) -> f64 {
        self.stiffness
    }
}
