use super::*;
use crate::rng::SplitMix64;

/// The masses of quartz disks of radius `r` as spheres, kg.
fn masses(r: &[f64]) -> Vec<f64> {
    r.iter().map(|r| 2700.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r).collect()
}

fn settings(ew: f64) -> NetworkSettings {
    NetworkSettings::grounds(ew)
}

/// Each pore's water changed by a factor drawn from 1 +- `spread` / 2 (`seed`): pressures of
/// both signs; and the forces and stress on them.
fn unevenly(net: &mut CellPores, spread: f64, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    for w in net.water.iter_mut() {
        *w *= 1.0 + spread * (rng.uniform() - 0.5);
    }
    let mut force = vec![Vec2::zeros(); net.radius.len()];
    net.evaluate(&mut force).unwrap();
}

/// `n` disks of radius 0.8-1.25 mm placed at random without overlap at solid fraction `phi`
/// (at most 0.45: random sequential placement jams near 0.55) in a sheared cell (so the faces
/// the triangles cross are not the axes), some of them outside it by up to a fifth of the cell
/// (as a grain is between wraps).
fn gas(n: usize, phi: f64, seed: u64) -> (Vec<Vec2>, Vec<f64>, Matrix2<f64>) {
    tilted_gas(n, phi, seed, 0.3)
}

/// [`gas`] in a cell whose top is moved by `tilt` of its width.
fn tilted_gas(n: usize, phi: f64, seed: u64, tilt: f64) -> (Vec<Vec2>, Vec<f64>, Matrix2<f64>) {
    let mut rng = SplitMix64::new(seed);
    let r: Vec<f64> = (0..n).map(|_| (1.0e-3 * (0.15 * rng.normal()).exp()).clamp(0.8e-3, 1.25e-3)).collect();
    let area: f64 = r.iter().map(|r| std::f64::consts::PI * r * r).sum::<f64>() / phi;
    let l = area.sqrt();
    let h = Matrix2::new(l, tilt * l, 0.0, l);
    let inv = h.try_inverse().unwrap();
    let mut x: Vec<Vec2> = Vec::new();
    for i in 0..n {
        'place: loop {
            let s = Vec2::new(rng.uniform() * 1.4 - 0.2, rng.uniform() * 1.4 - 0.2);
            let p = h * s;
            for (j, q) in x.iter().enumerate() {
                let d = inv * (p - q);
                let d = h * Vec2::new(d.x - d.x.round(), d.y - d.y.round());
                if d.norm() < r[i] + r[j] + 1e-6 {
                    continue 'place;
                }
            }
            x.push(p);
            break;
        }
    }
    (x, r, h)
}

/// A denser state: a 16 x 16 triangular lattice of spacing 2.2 mm, each disk of radius 0.8-1.0
/// mm moved by up to 0.04 mm each way (no two overlap), the whole moved across the cell's
/// faces: solid fraction about 0.6, gaps of 0.1-0.6 mm, so pores of one to a few triangles.
fn jittered_lattice(seed: u64) -> (Vec<Vec2>, Vec<f64>, Matrix2<f64>) {
    let mut rng = SplitMix64::new(seed);
    let (n, a) = (16usize, 2.2e-3);
    let h = Matrix2::new(n as f64 * a, 0.0, 0.0, n as f64 * a * 3f64.sqrt() / 2.0);
    let (mut x, mut r) = (Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..n {
            let p = Vec2::new((i as f64 + 0.5 * (j % 2) as f64) * a, j as f64 * a * 3f64.sqrt() / 2.0);
            let jitter = Vec2::new(rng.uniform() - 0.5, rng.uniform() - 0.5) * 0.08e-3;
            x.push(p + jitter + Vec2::new(-0.13, 0.21).component_mul(&h.diagonal()));
            r.push(0.8e-3 + 0.2e-3 * rng.uniform());
        }
    }
    (x, r, h)
}

#[test]
fn the_periodic_network_tiles_the_cell_and_its_void_is_the_cells_less_the_grains() {
    for (seed, phi) in [(1, 0.45), (2, 0.6)] {
        let (x, r, h) = if phi < 0.5 { gas(300, phi, seed) } else { jittered_lattice(seed) };
        let net = CellPores::seal(settings(2.4e3), &x, &r, &masses(&r), h).unwrap();
        assert_eq!(net.triangles(), 2 * x.len(), "a torus: twice as many triangles as grains");
        let cell = h.determinant();
        let grains: f64 = r.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let polygon: f64 = net.polygon.iter().sum();
        assert!((polygon - cell).abs() < 1e-12 * cell, "phi {phi}: triangles cover {polygon:e} of {cell:e} m^2");
        assert!((net.void_area() - (cell - grains)).abs() < 1e-11 * cell, "phi {phi}: void {:e}, cell less grains {:e}", net.void_area(), cell - grains);
        // the same grains moved by a lattice vector and through a face make the same network
        let shifted: Vec<Vec2> = x.iter().map(|p| p + h * Vec2::new(0.37, -0.61)).collect();
        let other = CellPores::seal(settings(2.4e3), &shifted, &r, &masses(&r), h).unwrap();
        assert_eq!((other.pores(), other.faces()), (net.pores(), net.faces()), "phi {phi}");
        let mut a = net.area.clone();
        let mut b = other.area.clone();
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        for (a, b) in a.iter().zip(&b) {
            assert!((a - b).abs() < 1e-12 * cell, "pore areas {a:e} and {b:e}");
        }
        assert!(net.pores() > 10 && net.pores() < net.triangles());
    }
}

/// The water's energy of `net` with its positions moved by `moved` and its basis by `basis`
/// (the topology kept).
fn energy_at(net: &CellPores, moved: impl Fn(&mut Vec<Vec2>, &mut Matrix2<f64>)) -> f64 {
    let mut n = net.clone();
    moved(&mut n.position, &mut n.basis);
    n.advance_edges();
    n.measure();
    n.energy()
}

#[test]
fn the_waters_forces_and_stress_are_minus_its_energys_gradient() {
    // the gradient force and the stress against central differences of the water's energy at
    // fixed topology: each grain moved by +-delta along x and y, the whole cell (grains and
    // lattice) strained by +-delta along each of the four components
    let (x, r, h) = jittered_lattice(7);
    let mut net = CellPores::seal(settings(2.4e3), &x, &r, &masses(&r), h).unwrap();
    // uneven water: pressures of both signs, up to a twentieth of E_w
    unevenly(&mut net, 0.1, 11);
    let mut force = vec![Vec2::zeros(); x.len()];
    net.evaluate(&mut force).unwrap();
    let delta = 1.0e-9;
    let scale = force.iter().fold(0.0f64, |a, f| a.max(f.norm()));
    for i in (0..x.len()).step_by(7) {
        for axis in 0..2 {
            let e = |sign: f64| {
                energy_at(&net, |p, _| {
                    p[i][axis] += sign * delta;
                })
            };
            let numeric = -(e(1.0) - e(-1.0)) / (2.0 * delta);
            assert!((force[i][axis] - numeric).abs() < 1e-5 * scale, "grain {i} axis {axis}: force {:e}, -dE/dx {numeric:e}", force[i][axis]);
        }
    }
    let area = h.determinant();
    let stress = net.moment() / area;
    let level = stress.norm();
    for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        let e = |sign: f64| {
            energy_at(&net, |p, basis| {
                let mut map = Matrix2::identity();
                map[(a, b)] += sign * delta / 1e-3;
                for y in p.iter_mut() {
                    *y = map * *y;
                }
                *basis = map * *basis;
            })
        };
        // compression positive: sigma = -(1 / V) dE / d eps
        let numeric = -(e(1.0) - e(-1.0)) / (2.0 * delta / 1e-3) / area;
        assert!((stress[(a, b)] - numeric).abs() < 1e-5 * level, "stress ({a}, {b}): {:e}, -dE/d eps / V {numeric:e}", stress[(a, b)]);
    }
    // a uniform pressure is that pressure on the diagonal, and pushes no grain
    let u = 37.0;
    let ew = net.settings.bulk_modulus;
    for (w, a) in net.water.iter_mut().zip(&net.area) {
        *w = a / (1.0 - u / ew);
    }
    let mut force = vec![Vec2::zeros(); x.len()];
    net.evaluate(&mut force).unwrap();
    let s = net.moment() / area;
    assert!((s - Matrix2::identity() * u).norm() < 1e-9 * u, "{s}");
    let f = force.iter().fold(0.0f64, |a, f| a.max(f.norm()));
    assert!(f < 1e-12 * u * 1e-3, "largest force {f:e} N under a uniform pressure");
}

#[test]
fn sealed_flow_keeps_the_water_levels_the_pressures_and_books_its_dissipation_to_first_order() {
    // at rest, Darcy flow between the pores levels an uneven field to the one pressure the
    // water and the void make together, the total water kept to round-off; the dissipation
    // booked (each update's -mu dW at its start) is what the water's energy lost, to first order
    // in the step
    let (x, r, h) = jittered_lattice(5);
    let mut sealed = CellPores::seal(settings(2.4e3), &x, &r, &masses(&r), h).unwrap();
    unevenly(&mut sealed, 0.05, 3);
    let rate = sealed.flow_rate_bound();
    let relax = |fraction: f64, steps: usize| {
        let mut net = sealed.clone();
        let total = net.total_water();
        let e0 = net.energy();
        for _ in 0..steps {
            net.flow(fraction / rate);
            net.update_pressure().unwrap();
        }
        let ew = net.settings.bulk_modulus;
        let common = ew * (1.0 - net.void_area() / total);
        let spread = net.pressure.iter().fold(0.0f64, |a, u| a.max((u - common).abs()));
        assert!(spread < 1e-6 * ew, "pressures within {spread:e} N/m of the common {common:e}");
        assert!((net.total_water() - total).abs() < 1e-14 * total * net.pores() as f64);
        let lost = e0 - net.energy();
        (net.darcy_dissipation() - lost) / lost
    };
    let coarse = relax(0.2, 20_000);
    let fine = relax(0.05, 80_000);
    assert!(fine.abs() < 0.03, "dissipation off by {fine:e} of the energy lost at a twentieth of the explicit limit");
    let order = (coarse / fine).log2() / 2.0;
    assert!((order - 1.0).abs() < 0.2, "first order: the error falls {:.2}-fold for a 4-fold smaller step ({coarse:e}, {fine:e})", coarse / fine);
}

#[test]
fn a_rebuild_after_a_flip_and_wraps_finds_the_old_triangles_and_keeps_their_pressures() {
    // a cell tilted by 0.49 of its width, sheared by 0.02 more: the broad phase flips it (its
    // top edge less its bottom one) and wraps the grains into it; the rebuild must find the
    // triangles the small shear left as they were, their images in the new basis, and give
    // them their old pores' pressures
    let (x, r, h) = tilted_gas(300, 0.45, 9, 0.49);
    let mut net = CellPores::seal(settings(2.4e3), &x, &r, &masses(&r), h).unwrap();
    unevenly(&mut net, 0.05, 4);
    let water = net.total_water();
    let map = Matrix2::new(1.0, 0.02, 0.0, 1.0);
    let sheared = map * h;
    let flipped = Matrix2::from_columns(&[sheared.column(0).into_owned(), sheared.column(1) - sheared.column(0)]);
    let inv = flipped.try_inverse().unwrap();
    let wrapped: Vec<Vec2> = x
        .iter()
        .map(|p| {
            let q = map * p;
            let s = inv * q;
            q - flipped * Vec2::new(s.x.floor(), s.y.floor())
        })
        .collect();
    assert!(wrapped.iter().zip(&x).filter(|(a, b)| (*a - map * *b).norm() > 1e-9).count() > 30, "grains wrapped");
    net.follow(&wrapped, flipped, map);
    net.advance_edges();
    net.measure();
    // the pressures the rebuild maps: the sheared state's, before the new triangulation
    net.update_pressure().unwrap();
    // each triangle by its three grains and its centroid's place (m), found again by geometry:
    // the same grains, centroids a lattice vector apart
    let centroid = |n: &CellPores, t: usize| {
        (0..3)
            .map(|c| n.position[n.triangle_corners[t][c] as usize] + n.basis * Vec2::new(n.triangle_images[t][c][0] as f64, n.triangle_images[t][c][1] as f64))
            .sum::<Vec2>()
            / 3.0
    };
    let grains = |n: &CellPores, t: usize| {
        let mut g = n.triangle_corners[t];
        g.sort_unstable();
        g
    };
    let mut old: HashMap<[u32; 3], Vec<(Vec2, f64)>> = HashMap::new();
    for t in 0..net.triangles() {
        old.entry(grains(&net, t)).or_default().push((centroid(&net, t), net.pressure[net.triangle_pore[t] as usize]));
    }
    net.rebuild(&wrapped, flipped).unwrap();
    let old_pressure = |t: usize| {
        let c = centroid(&net, t);
        old.get(&grains(&net, t))?
            .iter()
            .find(|(o, _)| {
                let s = inv * (c - o);
                (s.x - s.x.round()).abs() < 1e-9 && (s.y - s.y.round()).abs() < 1e-9
            })
            .map(|&(_, u)| u)
    };
    let (found, total) = net.mapped_triangles;
    let present = (0..net.triangles()).filter(|&t| old_pressure(t).is_some()).count();
    assert_eq!(found as usize, present, "the rebuild found {found} of the {present} triangles that are still there (of {total})");
    assert!(found as f64 >= 0.9 * total as f64, "{found} of {total} triangles found");
    assert!((net.total_water() - water).abs() < 1e-14 * water * net.pores() as f64);
    // a new pore made of found triangles of one old pore has that pore's pressure (to the
    // uniform shift that keeps the water, E_w times the mapping's relative error)
    let mut same = 0;
    let shift = net.settings.bulk_modulus * 1e-3;
    for k in 0..net.pores() {
        let members: Vec<usize> = (0..net.triangles()).filter(|&t| net.triangle_pore[t] as usize == k).collect();
        let olds: Vec<f64> = members.iter().filter_map(|&t| old_pressure(t)).collect();
        if olds.len() == members.len() && olds.iter().all(|u| *u == olds[0]) {
            assert!((net.pressure[k] - olds[0]).abs() < shift, "pore {k}: {} against its old {}", net.pressure[k], olds[0]);
            same += 1;
        }
    }
    assert!(same as f64 > 0.5 * net.pores() as f64, "{same} of {} pores kept whole", net.pores());
}
