//! What the pore water adds to the time-step limits: its stiffness on the grains and the
//! explicit flow update's rate; and the count of Darcy links `check` reports.

use super::network::OUTSIDE;
use super::PoreStage;
use crate::particles::Particles;
use crate::Vec2;

impl PoreStage {
    /// Water stiffness felt by each particle, N/m: E_w sum over its pores of |S|^2 / A, with S
    /// the integral of r n over its arcs in the pore (what the pressure force is proportional to).
    pub fn particle_stiffness(&self, p: &Particles) -> Vec<f64> {
        let mut s: std::collections::BTreeMap<(u32, u32), Vec2> = Default::default();
        for t in &self.triangles {
            for (c, f) in Self::corner_integrals(t, p).into_iter().enumerate() {
                *s.entry((t.v[c], t.pore)).or_insert(Vec2::zeros()) += f;
            }
        }
        let mut k_w = vec![0.0; p.len()];
        let ew = self.settings.bulk_modulus;
        for ((v, pore), sv) in s {
            let a = self.pores.area[pore as usize];
            if a > 0.0 {
                k_w[v as usize] += ew * sv.norm_squared() / a;
            }
        }
        k_w
    }

    /// Number of Darcy links: the faces of the network, less the frame's when they are sealed.
    pub fn link_count(&self) -> usize {
        let f = &self.faces;
        (0..f.len()).filter(|&k| !f.frame[k] || self.settings.frame_permeable()).count()
    }

    /// Largest rate of the explicit pore-pressure update, 1/s: dt must stay below its inverse.
    pub fn flow_rate_bound(&self) -> f64 {
        let mut d = vec![0.0; self.topo.n_pores];
        self.for_each_link(true, |a, b, ka| {
            d[a as usize] += ka / self.pores.area[a as usize];
            if b != OUTSIDE {
                d[b as usize] += ka / self.pores.area[b as usize];
            }
        });
        d.into_iter().fold(0.0, f64::max)
    }
}
