//! The factory: the contact stage a case's `[contact]` section asks for, one monomorphised
//! [`ContactStage`] per combination of sub-models, and the law's summary for the time step.

use super::damping::{DampingModel, Dashpot, Undamped};
use super::forces::ContactForces;
use super::law::ContactLaw;
use super::normal::{BondedLinear, LinearSpring, NormalModel, WaltonBraun};
use super::stage::ContactStage;
use super::tangential::{CoulombSpring, Frictionless, StickSpring, TangentialModel};
use crate::case::{ContactSection, DampingLaw, NormalLaw, TangentialLaw};

/// Summary of the chosen law, for `check` and the time-step estimate.
#[derive(Debug, Clone, Copy, Default)]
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
    fn finish<N: NormalModel, T: TangentialModel, D: DampingModel>(law: ContactLaw<N, T, D>, max_overlap_ratio: f64) -> (Box<dyn ContactForces>, LawSummary) {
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
    fn with_damping<N: NormalModel, T: TangentialModel>(n: N, t: T, c: &ContactSection, m: f64) -> (Box<dyn ContactForces>, LawSummary) {
        match c.damping {
            DampingLaw::None {} => finish(ContactLaw { normal: n, tangential: t, damping: Undamped }, m),
            DampingLaw::Dashpot { normal, tangential } => finish(ContactLaw { normal: n, tangential: t, damping: Dashpot { normal, tangential } }, m),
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
