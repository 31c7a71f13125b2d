//! The cell's stress: the Love-Weber average of the contact forces over the cell, plus the
//! kinetic part of the grains' velocity fluctuations. Compression positive; 2D stresses, N/m
//! (a force per unit length of the cell's faces: divide by a thickness for pascals).

use crate::contact::ContactView;
use crate::world::World;
use nalgebra::Matrix2;

/// The cell's stress and what goes into it.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellStress {
    /// sum over contacts of f_j (x) d, the force on j times the branch from i to j, N m: the
    /// contacts' part of the stress times the area (compression positive).
    pub contact_moment: Matrix2<f64>,
    /// sum over grains of m v (x) v, kg m^2/s^2: the kinetic part times the area.
    pub kinetic_moment: Matrix2<f64>,
    /// The cell's area, m^2.
    pub area: f64,
    /// The contacts' affine stiffness, N/m, per component (sxx against eps_xx, syy against
    /// eps_yy, tau against gamma): what a servo divides its stress error by (see [`measure`]).
    pub stiffness: [f64; 3],
    /// The affine stiffness of the mean stress against an equal strain of both axes, N/m.
    pub bulk_stiffness: f64,
    /// Contacts carrying force.
    pub contacts: usize,
    /// The excess pressure of sealed water filling the cell's void, N/m (2D; compression
    /// positive; 0 without water): it adds to the normal stresses a boundary servo holds.
    pub pore_pressure: f64,
    /// The stress of a sealed pore network's water times the area, N m (compression positive,
    /// as `contact_moment`; zero without one: see `cell::pores`).
    #[serde(default)]
    pub water_moment: Matrix2<f64>,
}

impl CellStress {
    /// The full stress, compression positive, N/m: (contact + kinetic moments) / area.
    pub fn total(&self) -> Matrix2<f64> {
        (self.contact_moment + self.kinetic_moment) / self.area
    }

    /// (sxx, syy, tau) of the total stress, N/m: the normal stresses compression positive, and
    /// the shear stress tau = -(s_xy + s_yx) / 2, which is positive where a positive shear
    /// strain (the top moving in +x) has built it.
    pub fn components(&self) -> [f64; 3] {
        components_of(&self.total())
    }

    /// (sxx, syy, tau) of a pore network's water stress, N/m (zeros without one).
    pub fn water_components(&self) -> [f64; 3] {
        components_of(&(self.water_moment / self.area))
    }

    /// (sxx, syy, tau) of the total stress, N/m: [`Self::components`] (the grains' effective
    /// stress) plus the sealed water's pressure on the normal stresses and a pore network's
    /// water stress.
    pub fn total_components(&self) -> [f64; 3] {
        let [sxx, syy, tau] = self.components();
        let [wxx, wyy, wtau] = self.water_components();
        [sxx + self.pore_pressure + wxx, syy + self.pore_pressure + wyy, tau + wtau]
    }

    /// Mean stress p = (sxx + syy) / 2, N/m.
    pub fn mean(&self) -> f64 {
        let s = self.total();
        0.5 * (s[(0, 0)] + s[(1, 1)])
    }
}

/// (sxx, syy, tau) of a stress tensor `s` (compression positive): the normal stresses and
/// tau = -(s_xy + s_yx) / 2 (see [`CellStress::components`]).
fn components_of(s: &Matrix2<f64>) -> [f64; 3] {
    [s[(0, 0)], s[(1, 1)], -0.5 * (s[(0, 1)] + s[(1, 0)])]
}

/// Measures the cell stress of `world` (which must have a cell) from the contact list `view`
/// (the contact stage's last evaluation, with its images), with the stiffnesses
/// `normal_stiffness` and `tangential_stiffness` (N/m) for the servo's estimate. Sums in pair
/// and particle order: the same on any thread count.
///
/// The affine stiffness is the stress rate of the contacts' springs under a uniform strain
/// rate, each contact of branch d = |d| n moved by it: sum k_n n_x^4 |d|^2 / area for sxx
/// (likewise y), sum (k_n n_x^2 n_y^2 + k_t t_x^2 n_y^2) |d|^2 / area for the shear (a simple
/// shear moves j by gamma d_y along x), and (Kxx + Kyy + 2 sum k_n n_x^2 n_y^2 |d|^2 / area) / 2
/// for the mean stress against an equal strain of both axes.
pub fn measure(world: &World, view: ContactView<'_>, normal_stiffness: f64, tangential_stiffness: f64) -> CellStress {
    let cell = world.cell.expect("the cell stress needs a cell");
    let p = &world.particles;
    let mut contact = Matrix2::zeros();
    let mut stiffness = [0.0; 3];
    let mut cross = 0.0;
    let mut contacts = 0;
    for k in 0..view.pairs.len() {
        let (fnorm, ft) = (view.normal_force[k], view.tangential_force[k]);
        if fnorm == 0.0 && ft == 0.0 {
            continue;
        }
        let d = view.branch(p, Some(&cell), k);
        let len = d.norm();
        let n = d / len;
        let t = crate::Vec2::new(-n.y, n.x);
        let f = n * fnorm + t * ft;
        contact += f * d.transpose();
        contacts += 1;
        let l2 = len * len;
        stiffness[0] += normal_stiffness * (n.x * n.x) * (n.x * n.x) * l2;
        stiffness[1] += normal_stiffness * (n.y * n.y) * (n.y * n.y) * l2;
        cross += normal_stiffness * (n.x * n.x) * (n.y * n.y) * l2;
        // simple shear moves j by gamma d_y along x: normal stretch n_x d_y, tangential t_x d_y
        stiffness[2] += (normal_stiffness * (n.x * n.y) * (n.x * n.y) + tangential_stiffness * (t.x * n.y) * (t.x * n.y)) * l2;
    }
    let mut kinetic = Matrix2::zeros();
    for (v, m) in p.velocity.iter().zip(&p.mass) {
        kinetic += (v * v.transpose()) * *m;
    }
    let area = cell.area();
    let bulk_stiffness = 0.5 * (stiffness[0] + stiffness[1] + 2.0 * cross) / area;
    CellStress {
        contact_moment: contact,
        kinetic_moment: kinetic,
        area,
        stiffness: stiffness.map(|s| s / area),
        bulk_stiffness,
        contacts,
        pore_pressure: 0.0,
        water_moment: Matrix2::zeros(),
    }
}
