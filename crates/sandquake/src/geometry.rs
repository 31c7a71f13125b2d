//! Exact plane geometry used by the diagnostics.

use std::f64::consts::PI;

/// Area of the disk of radius `r` centred at the origin inside the quadrant {X <= x, Z <= h}.
fn disk_quadrant_area(r: f64, x: f64, h: f64) -> f64 {
    // F(u) = integral of sqrt(r^2 - v^2) dv from -r to u
    let f = |u: f64| {
        let u = u.clamp(-r, r);
        let s = (r * r - u * u).max(0.0).sqrt();
        0.5 * (u * s + r * r * (u / r).clamp(-1.0, 1.0).asin()) + 0.25 * PI * r * r
    };
    let xc = x.clamp(-r, r);
    if h >= r {
        return 2.0 * f(xc);
    }
    if h <= -r {
        return 0.0;
    }
    let u_star = (r * r - h * h).max(0.0).sqrt();
    if h >= 0.0 {
        // integrand 2 s outside |u| < u*, h + s = 2 s - (s - h) inside
        let mut area = 2.0 * f(xc);
        if xc > -u_star {
            let b = xc.min(u_star);
            area -= (f(b) - h * b) - (f(-u_star) + h * u_star);
        }
        area
    } else if xc > -u_star {
        let b = xc.min(u_star);
        f(b) - f(-u_star) + h * (b + u_star)
    } else {
        0.0
    }
}

/// Area of the disk (centre `cx`, `cz`, radius `r`) inside the rectangle [x0, x1] x [z0, z1], m^2.
pub fn disk_rectangle_area(cx: f64, cz: f64, r: f64, x0: f64, x1: f64, z0: f64, z1: f64) -> f64 {
    if x1 <= x0 || z1 <= z0 {
        return 0.0;
    }
    // Fully inside: the common case.
    if cx - r >= x0 && cx + r <= x1 && cz - r >= z0 && cz + r <= z1 {
        return PI * r * r;
    }
    let q = |x: f64, z: f64| disk_quadrant_area(r, x - cx, z - cz);
    (q(x1, z1) - q(x0, z1) - q(x1, z0) + q(x0, z0)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(cx: f64, cz: f64, r: f64, x0: f64, x1: f64, z0: f64, z1: f64) -> f64 {
        // midpoint rule on a fine grid over the rectangle
        let n = 2000;
        let (dx, dz) = ((x1 - x0) / n as f64, (z1 - z0) / n as f64);
        let mut count = 0usize;
        for a in 0..n {
            let x = x0 + (a as f64 + 0.5) * dx;
            for b in 0..n {
                let z = z0 + (b as f64 + 0.5) * dz;
                if (x - cx).powi(2) + (z - cz).powi(2) <= r * r {
                    count += 1;
                }
            }
        }
        count as f64 * dx * dz
    }

    #[test]
    fn disk_rectangle_area_matches_grid_count() {
        let r = 1.0;
        let cases = [
            (0.0, 0.0, -2.0, 2.0, -2.0, 2.0),
            (0.3, -0.2, -0.5, 2.0, -2.0, 0.4),
            (0.0, 0.0, -0.3, 0.6, -0.9, -0.1),
            (1.5, 0.5, 0.0, 5.0, 0.0, 5.0),
            (-0.7, 0.9, -0.2, 0.2, 0.0, 3.0),
            (0.0, 0.0, 0.0, 3.0, 0.0, 3.0),
        ];
        for (cx, cz, x0, x1, z0, z1) in cases {
            let exact = disk_rectangle_area(cx, cz, r, x0, x1, z0, z1);
            let grid = brute(cx, cz, r, x0, x1, z0, z1);
            let tol = 2e-3 * (x1 - x0) * (z1 - z0) / 4.0 + 1e-4;
            assert!((exact - grid).abs() < tol, "{cx} {cz} [{x0},{x1}]x[{z0},{z1}]: {exact} vs {grid}");
        }
        assert!((disk_rectangle_area(0.0, 0.0, 1.0, 0.0, 9.0, 0.0, 9.0) - PI / 4.0).abs() < 1e-12);
    }
}
