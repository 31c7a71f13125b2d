//! The links' conductance laws ([`crate::case::Conductance`]), each its own kernel in the face
//! loop: the paper's Eq. 12 ([`PaperLinks`]) and plane Poiseuille flow through the gap
//! ([`GapLinks`], also the Darcy option's, scaled).
//!
//! Every law gives, for a face between pores a and b (or a and the [`OUTSIDE`]), its "K A_ab"
//! (m^2/s): E_w times the water it carries per second per unit pressure difference. The
//! explicit flow moves `dt / E_w` times that times the pressure difference; the implicit solver,
//! the seepage solve and the stability limits take it as it is.

use super::darcy::{coupling_area, darcy_transfer};
use super::faces::Faces;
use super::network::OUTSIDE;
use crate::case::{half_inverse_reduced_radius, shape_factor, GapConductance};

/// A conductance law in the face loop.
pub(super) trait LinkLaw: Sync {
    /// Water moved from `l` to `r` (`sides`) across internal grain face `k` over the flow
    /// step, m^2, for the pressure difference `du` = U_l - U_r (N/m); `w` and `a` the pores'
    /// water and area, m^2.
    fn grain_transfer(&self, f: &Faces, k: usize, w: &[f64], a: &[f64], sides: [u32; 2], du: f64) -> f64;

    /// The same across an outer face (the free surface or the frame: `l` or `r` may be the
    /// outside); none when the face carries no flow.
    fn outer_transfer(&self, f: &Faces, k: usize, w: &[f64], a: &[f64], sides: [u32; 2], du: f64) -> Option<f64>;

    /// K A_ab of face `k` between pore `a` and pore `b` or the [`OUTSIDE`], m^2/s; none when
    /// the face carries no flow.
    fn link(&self, f: &Faces, k: usize, w: &[f64], area: &[f64], a: u32, b: u32) -> Option<f64>;
}

/// Eq. 12: k2 within epsilon_m, k1 beyond, k3 through the frame (1/s), times A_ab of Eq. 10.
pub(super) struct PaperLinks {
    /// Flow step over E_w, s m/N.
    pub dt_ew: f64,
    /// epsilon_m, m.
    pub contact_gap: f64,
    /// k1, k2, k3, 1/s.
    pub open: f64,
    pub contact: f64,
    pub frame: f64,
}

impl PaperLinks {
    #[inline(always)]
    fn permeability(&self, f: &Faces, k: usize) -> f64 {
        if f.frame[k] {
            self.frame
        } else {
            f.grain_permeability(k, self.contact_gap, self.open, self.contact)
        }
    }
}

impl LinkLaw for PaperLinks {
    #[inline(always)]
    fn grain_transfer(&self, f: &Faces, k: usize, w: &[f64], a: &[f64], [l, r]: [u32; 2], du: f64) -> f64 {
        darcy_transfer(self.dt_ew, f.grain_permeability(k, self.contact_gap, self.open, self.contact), coupling_area(w, a, l, r), du)
    }

    #[inline(always)]
    fn outer_transfer(&self, f: &Faces, k: usize, w: &[f64], a: &[f64], [l, r]: [u32; 2], du: f64) -> Option<f64> {
        let perm = self.permeability(f, k);
        if perm == 0.0 {
            return None;
        }
        let akl = if l == OUTSIDE { coupling_area(w, a, r, l) } else { coupling_area(w, a, l, r) };
        Some(darcy_transfer(self.dt_ew, perm, akl, du))
    }

    #[inline(always)]
    fn link(&self, f: &Faces, k: usize, w: &[f64], area: &[f64], a: u32, b: u32) -> Option<f64> {
        let perm = self.permeability(f, k);
        (perm > 0.0).then(|| darcy_transfer(1.0, perm, coupling_area(w, area, a, b), 1.0))
    }
}

/// Plane Poiseuille flow through each face's gap ([`GapConductance`]), times a scale (1, or the
/// Darcy option's factor).
pub(super) struct GapLinks {
    /// Flow step, s.
    pub dt: f64,
    /// E_w, N/m (for K A_ab = E_w C).
    pub bulk_modulus: f64,
    /// scale / (4.5 pi mu t), 1/(Pa s m).
    pub coefficient: f64,
    /// a0, m.
    pub residual_aperture: f64,
    /// Whether the frame's faces carry flow.
    pub frame_flow: bool,
}

impl GapLinks {
    pub fn new(gap: &GapConductance, scale: f64, dt: f64, bulk_modulus: f64) -> Self {
        Self { dt, bulk_modulus, coefficient: scale * gap.coefficient(), residual_aperture: gap.residual_aperture, frame_flow: gap.frame_flow }
    }

    /// C of face `k`, m^3/(N s).
    #[inline(always)]
    fn conductance(&self, f: &Faces, k: usize) -> f64 {
        let [ri, rj] = f.radius[k];
        self.coefficient * shape_factor(f.gap[k], self.residual_aperture, half_inverse_reduced_radius(ri, rj))
    }

    /// Whether face `k` carries flow: every grain face, the frame's only with `frame_flow`.
    #[inline(always)]
    fn carries(&self, f: &Faces, k: usize) -> bool {
        self.frame_flow || !f.frame[k]
    }
}

impl LinkLaw for GapLinks {
    #[inline(always)]
    fn grain_transfer(&self, f: &Faces, k: usize, _w: &[f64], _a: &[f64], _sides: [u32; 2], du: f64) -> f64 {
        self.dt * self.conductance(f, k) * du
    }

    #[inline(always)]
    fn outer_transfer(&self, f: &Faces, k: usize, _w: &[f64], _a: &[f64], _sides: [u32; 2], du: f64) -> Option<f64> {
        self.carries(f, k).then(|| self.dt * self.conductance(f, k) * du)
    }

    #[inline(always)]
    fn link(&self, f: &Faces, k: usize, _w: &[f64], _area: &[f64], _a: u32, _b: u32) -> Option<f64> {
        // (a touching pair without a residual aperture carries nothing: no link)
        self.carries(f, k).then(|| self.bulk_modulus * self.conductance(f, k)).filter(|&ka| ka != 0.0)
    }
}
