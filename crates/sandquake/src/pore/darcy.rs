//! The Darcy flux between two pores or a pore and the outside (Eqs. 8-10): the one
//! implementation, and its checks against Eqs. 6-7.

use super::network::OUTSIDE;

/// The Darcy transfer of Eqs. 8-11 across one link, m^2: `scale` K A_ab (U_a - U_b), with K the
/// link's permeability (1/s), A_ab its coupling area ([`coupling_area`], Eq. 10) and U_a - U_b
/// the pressure difference (N/m). With `scale` = dt / E_w it is the water that moves from a to
/// b in a time dt (the explicit flow); with `scale` = 1 and a unit difference it is K A_ab, the
/// implicit solver's link conductance times E_w. With K dt = 1 one step moves exactly the W' of
/// Eq. 7, which makes the two pressures equal (Eq. 6). The one implementation of the flux law:
/// the face loop, the implicit solver and the unit tests all call it.
#[inline(always)]
pub fn darcy_transfer(scale: f64, permeability: f64, coupling_area: f64, pressure_difference: f64) -> f64 {
    scale * permeability * coupling_area * pressure_difference
}

/// A_ab of Eq. 10 between pore `a` and pore `b` or the [`OUTSIDE`] (m^2): W_a W_b / (A_a + A_b),
/// or W_a to the outside.
#[inline(always)]
pub fn coupling_area(water: &[f64], area: &[f64], a: u32, b: u32) -> f64 {
    let a = a as usize;
    if b == OUTSIDE {
        water[a]
    } else {
        water[a] * water[b as usize] / (area[a] + area[b as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pressures of two pores of water `w` and area `a`, N/m (Eq. 1).
    fn pressures(ew: f64, w: &[f64; 2], a: &[f64; 2]) -> (f64, f64) {
        (ew * (w[0] - a[0]) / w[0], ew * (w[1] - a[1]) / w[1])
    }

    #[test]
    fn one_step_with_k_dt_one_equalises_two_pores_as_eq_6_7() {
        // Eq. 6-9: with K dt = 1 the transfer A_KL I_KL is the W' that makes U_K = U_L.
        let ew = 2.4e3;
        let (mut w, a) = ([1.3e-7, 0.9e-7], [1.2e-7, 1.0e-7]);
        let (uk, ul) = pressures(ew, &w, &a);
        let w_prime = (a[1] * w[0] - a[0] * w[1]) / (a[0] + a[1]); // Eq. 7
        let (k, dt) = (1.0, 1.0);
        let q = darcy_transfer(dt / ew, k, coupling_area(&w, &a, 0, 1), uk - ul);
        assert!((q - w_prime).abs() < 1e-12 * w_prime.abs(), "{q} vs {w_prime}");
        w[0] -= q;
        w[1] += q;
        let (uk2, ul2) = pressures(ew, &w, &a);
        assert!((uk2 - ul2).abs() < 1e-9 * uk.abs().max(ul.abs()), "{uk2} vs {ul2}");
        assert!(uk > ul && uk2 < uk && ul2 > ul);
    }

    #[test]
    fn small_steps_relax_two_pores_to_the_common_pressure() {
        let ew = 2.4e3;
        let (mut w, a) = ([1.3e-7, 1.0e-7], [1.2e-7, 1.0e-7]);
        let total = w[0] + w[1];
        // K dt = 0.01 per step; the pair relaxes at about K/2: 10,000 steps are 50 time constants
        for _ in 0..10_000 {
            let (uk, ul) = pressures(ew, &w, &a);
            let q = darcy_transfer(1.0e-5 / ew, 1.0e3, coupling_area(&w, &a, 0, 1), uk - ul);
            w[0] -= q;
            w[1] += q;
        }
        // common pressure of the pair with its total water: W/A equal for both (Eq. 6)
        let u_common = ew * (1.0 - (a[0] + a[1]) / total);
        assert!(u_common > 50.0);
        let (uk, ul) = pressures(ew, &w, &a);
        assert!((uk - u_common).abs() < 1e-9 * u_common.abs());
        assert!((ul - u_common).abs() < 1e-9 * u_common.abs());
        assert!((w[0] + w[1] - total).abs() < 1e-13 * total, "water is conserved to round-off");
    }

    #[test]
    fn the_outside_couples_through_the_pores_water() {
        // Eq. 10 to the reservoir: A_ab = W_a, so the transfer is dt K W_a U_a / E_w
        let (w, a) = ([2.0e-7], [1.5e-7]);
        let (ew, k, dt, u) = (2.4e3, 7.0, 1.0e-6, 30.0);
        let q = darcy_transfer(dt / ew, k, coupling_area(&w, &a, 0, OUTSIDE), u);
        assert!((q - dt * k * w[0] * u / ew).abs() < 1e-15 * q.abs());
    }
}
