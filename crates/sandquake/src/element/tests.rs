//! The element tests' checks against analytic solutions and independent runs.

use super::sample::{compress, prepare, random_gas, Compression, GasSpec};
use super::*;
use crate::case::{DampingLaw, NormalLaw, TangentialLaw};
use crate::cell::Drive;
use crate::particles::{Kind, MassModel};
use crate::Vec2;

fn spec(normal: NormalLaw, tangential: TangentialLaw, damping: DampingLaw, dt: f64) -> CellSpec {
    CellSpec {
        contact: ContactSection { normal, tangential, damping, rolling: Default::default() },
        integrator: IntegratorName::VelocityVerlet,
        step: StepSize::Fixed { dt, allow_unstable: false, reason: Some("a test's own step".into()) },
        skin: 1.0e-4,
        max_overlap: 0.2,
        max_step_displacement: 0.1,
    }
}

/// The Table 2 law of the grounds: hysteretic normal spring, Coulomb friction, dashpots.
fn ground_law() -> CellSpec {
    let mut s = spec(
        NormalLaw::Hysteretic { stiffness: 1.4e5, unloading_ratio: 4.0 },
        TangentialLaw::Coulomb { stiffness: 3.5e4, friction: 0.5 },
        DampingLaw::Dashpot { normal: 2.6, tangential: 0.6 },
        5.0e-7,
    );
    s.step = StepSize::Auto { safety: 0.5 };
    s
}

/// A square lattice of equal disks at spacing `a` (m), radius `r`, `n` by `n`, mapped by `map`.
fn lattice(n: usize, a: f64, r: f64, map: Matrix2<f64>) -> (Particles, Matrix2<f64>) {
    let mut pos = Vec::new();
    for iy in 0..n {
        for ix in 0..n {
            pos.push(map * Vec2::new((ix as f64 + 0.5) * a, (iy as f64 + 0.5) * a));
        }
    }
    let p = Particles::new(pos, vec![r; n * n], vec![Kind::Free; n * n], 2650.0, MassModel::Sphere).unwrap();
    (p, map * Matrix2::new(n as f64 * a, 0.0, 0.0, n as f64 * a))
}

/// The stress of a square lattice of linear springs (stiffness k, N/m; dashpot c, N s/m)
/// mapped by F and flowing at the velocity gradient L: each grain has one bond b = F a e_x and
/// one F a e_y, each of force k (2r - |b|) + c (approach rate) along it, over an area a^2 det F.
fn lattice_stress(a: f64, r: f64, k: f64, c: f64, f: Matrix2<f64>, l: Matrix2<f64>) -> Matrix2<f64> {
    let mut s = Matrix2::zeros();
    for e in [Vec2::new(a, 0.0), Vec2::new(0.0, a)] {
        let b = f * e;
        let n = b / b.norm();
        let approach = -(l * b).dot(&n);
        let force = k * (2.0 * r - b.norm()) + c * approach;
        s += n * force * b.transpose();
    }
    s / (a * a * f.determinant())
}

#[test]
fn lattice_of_linear_springs_under_affine_shear_gives_the_analytic_stress() {
    let (a, r, k) = (1.9e-3, 1.0e-3, 1.0e5);
    for c in [0.0, 0.5] {
        let mut s = spec(NormalLaw::Linear { stiffness: k }, TangentialLaw::None {}, DampingLaw::Dashpot { normal: c, tangential: 0.0 }, 2.0e-7);
        s.skin = 2.0e-4;
        // a pre-strained lattice (compressed, sheared), then sheared and compressed further at
        // constant rates: each grain's bonds balance, so the lattice deforms affinely
        let start = Matrix2::new(0.98, 0.05, 0.0, 0.99);
        let (p, h) = lattice(8, a, r, start);
        let rates = [0.3, -0.1, 2.0];
        let control = CellControl::new([Drive::Rate(rates[0]), Drive::Rate(rates[1]), Drive::Rate(rates[2])]);
        let mut test = ElementTest::new(p, h, s, control, 1).unwrap();
        test.step(2000).unwrap();
        let cell = *test.cell();
        let f = cell.h * h.try_inverse().unwrap() * start;
        let expected = lattice_stress(a, r, k, c, f, cell.velocity_gradient);
        let got = test.stress().contact_moment / test.stress().area;
        let err = (got - expected).norm() / expected.norm();
        assert!(err < 1e-10, "damping {c}: stress {got:?} against {expected:?}, relative error {err:e}");
        // and the shear stress carries the sign of the shear
        assert!(test.stress().components()[2] != 0.0);
    }
}

/// A column of ten grains touching each other and, across the cell's top and bottom faces, their
/// images, all moving along x at one speed and spinning in turn, in a cell 20 mm wide; the column
/// starts at `x` (m).
fn moving_column(x: f64) -> ElementTest {
    let (r, spacing, n) = (1.0e-3, 1.99e-3, 10);
    let pos = (0..n).map(|k| Vec2::new(x, (k as f64 + 0.5) * spacing)).collect();
    let mut p = Particles::new(pos, vec![r; n], vec![Kind::Free; n], 2650.0, MassModel::Sphere).unwrap();
    p.velocity = vec![Vec2::new(-0.2, 0.0); n];
    p.angular_velocity = (0..n).map(|k| if k % 2 == 0 { 3.0 } else { -2.0 }).collect();
    let mut s = spec(
        NormalLaw::Hysteretic { stiffness: 1.4e5, unloading_ratio: 4.0 },
        TangentialLaw::Coulomb { stiffness: 3.5e4, friction: 0.5 },
        DampingLaw::Dashpot { normal: 0.05, tangential: 0.01 },
        2.0e-7,
    );
    s.skin = 5.0e-5;
    ElementTest::new(p, Matrix2::new(0.02, 0.0, 0.0, n as f64 * spacing), s, CellControl::new([Drive::Held; 3]), 1).unwrap()
}

#[test]
fn a_column_crossing_a_periodic_face_keeps_its_momentum_and_its_contact_history() {
    // the same column, once started just right of the face x = 0, which it crosses at once, and
    // once in the middle of the cell, where nothing wraps: the contacts (those across the top
    // face too) must not tell them apart
    let mut across = moving_column(0.2e-3);
    let mut inside = moving_column(0.01);
    let momentum = |t: &ElementTest| t.world().particles.velocity.iter().zip(&t.world().particles.mass).map(|(v, m)| v * *m).sum::<Vec2>();
    let p0 = momentum(&across);
    let mut wrapped = false;
    for _ in 0..150 {
        across.step(100).unwrap();
        inside.step(100).unwrap();
        let (a, b) = (across.contacts(), inside.contacts());
        assert_eq!(a.pairs, b.pairs);
        assert_eq!(a.pairs.len(), 10, "each grain touches the next, the last the first's image");
        for k in 0..a.pairs.len() {
            assert!(b.normal_force[k] > 0.0 && b.tangential_force[k] != 0.0);
            let scale = b.normal_force[k];
            assert!((a.normal_force[k] - b.normal_force[k]).abs() < 1e-7 * scale, "normal {} against {}", a.normal_force[k], b.normal_force[k]);
            assert!(
                (a.tangential_force[k] - b.tangential_force[k]).abs() < 1e-7 * scale,
                "tangential {} against {}",
                a.tangential_force[k],
                b.tangential_force[k]
            );
        }
        let (va, vb) = (&across.world().particles.velocity, &inside.world().particles.velocity);
        for i in 0..10 {
            assert!((va[i] - vb[i]).norm() < 1e-9 * vb[i].norm());
        }
        wrapped |= across.world().particles.position[0].x > 0.01;
        assert!((momentum(&across) - p0).norm() < 1e-12 * p0.norm());
    }
    assert!(wrapped, "the column crossed the face and was wrapped");
    // the ledger closes (the cell is held: no work)
    let scale = across.kinetic_energy() + across.stored_energy() + across.dissipated_energy();
    assert!(across.energy_error().abs() < 1e-6 * scale, "ledger error {:e} of {scale:e}", across.energy_error());
}

fn small_gas(grains: usize, seed: u64) -> GasSpec {
    GasSpec { grains, radius_median: 1.0e-3, radius_log_sd: 0.15, radius_min: 0.8e-3, radius_max: 1.25e-3, solid_fraction: 0.3, seed }
}

#[test]
fn the_ledger_closes_with_rolling_resistance_and_converges_with_dt() {
    // the same cycle as the next test with Ai et al.'s rolling resistance (mu_r 0.1, eta_r 0.3)
    let mut law = ground_law();
    law.contact.rolling = crate::case::RollingLaw::ElasticPlastic { friction: 0.1, damping_ratio: 0.3 };
    let (coarse, fine, work) = ledger_over_a_cycle(law);
    assert!(coarse.abs() < 1e-3 * work, "ledger error {coarse:e} against the cycle's work {work:e}");
    assert!(fine.abs() < 0.6 * coarse.abs(), "the error converges: {coarse:e} at dt, {fine:e} at dt / 2 (of the work {work:e})");
}

/// A sample of 300 grains in equilibrium at p0 = 1 N/m under `law`, then, from that one state,
/// one cycle of constant-volume shear (amplitude 0.01, period 0.05 s) at a quarter and at an
/// eighth of the stable step: the ledger's errors over the cycle at the two steps, and the
/// cycle's work, J.
fn ledger_over_a_cycle(law: CellSpec) -> (f64, f64, f64) {
    let compression = Compression { stress: 1.0, servo_time: 2.0e-3, max_rate: 20.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 2.0 };
    let (test, _) = prepare(&small_gas(300, 5), 2700.0, MassModel::Sphere, &law, 0.5, &compression, 1, None).unwrap();
    let compressed = test.checkpoint().unwrap();
    let cycle = |safety: f64| {
        let mut t = ElementTest::restore(&compressed, 1).unwrap();
        t.set_time_step(StepSize::Auto { safety }).unwrap();
        let (error, work, dissipated) = (t.energy_error(), t.cell_work(), t.dissipated_energy());
        t.set_control(CellControl::new([Drive::Held, Drive::Held, Drive::Sine { amplitude: 0.01, period: 0.05 }]));
        t.step((0.05 / t.dt()).round() as u64).unwrap();
        let work = t.cell_work() - work;
        let dissipated = t.dissipated_energy() - dissipated;
        assert!(dissipated > 0.5 * work, "the cycle dissipates: {dissipated:e} of {work:e}");
        (t.energy_error() - error, work)
    };
    let (coarse, work) = cycle(0.25);
    let (fine, _) = cycle(0.125);
    (coarse, fine, work)
}

#[test]
fn the_ledger_closes_with_the_cells_work_and_converges_with_dt() {
    // measured: -4.7e-10 J at a quarter of the stable step, -1.3e-10 J at an eighth, of a work of
    // 1.4e-4 J (second order); with rolling resistance (the test above) 2.8e-10 and 1.6e-10 J of
    // 2.3e-4 J (first order: its dashpot is booked at the velocity it is evaluated with)
    let (coarse, fine, work) = ledger_over_a_cycle(ground_law());
    assert!(coarse.abs() < 1e-3 * work, "ledger error {coarse:e} against the cycle's work {work:e}");
    assert!(fine.abs() < 0.5 * coarse.abs(), "the error converges: {coarse:e} at dt, {fine:e} at dt / 2 (of the work {work:e})");
}

#[test]
fn isotropic_compression_reaches_p0_within_one_percent_in_equilibrium() {
    let compression = Compression { stress: 1.0, servo_time: 2.0e-3, max_rate: 20.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 2.0 };
    let (test, prepared) = prepare(&small_gas(400, 3), 2700.0, MassModel::Sphere, &ground_law(), 0.5, &compression, 1, None).unwrap();
    assert!((test.stress().mean() - 1.0).abs() <= 0.01, "mean stress {}", test.stress().mean());
    assert!(test.unbalanced_force() <= 1.0e-3);
    assert!(prepared.void_ratio > 0.1 && prepared.void_ratio < 0.5, "{prepared:?}");
    // frictional disks jam near 3 contacts per grain (the isostatic number) once the rattlers,
    // counted here with none, are left out
    assert!(prepared.coordination > 2.5, "{prepared:?}");
}

#[test]
fn frictionless_preparation_is_denser_than_frictional() {
    let compression = Compression { stress: 1.0, servo_time: 2.0e-3, max_rate: 20.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 2.0 };
    let e = |mu: f64| prepare(&small_gas(400, 3), 2700.0, MassModel::Sphere, &ground_law(), mu, &compression, 1, None).unwrap().1.void_ratio;
    let (dense, loose) = (e(0.0), e(1.0));
    assert!(dense < loose - 0.02, "e at friction 0: {dense}, at 1: {loose}");
}

fn cyclic_test(grains: usize, threads: usize) -> ElementTest {
    let (p, h) = random_gas(&small_gas(grains, 8), 2700.0, MassModel::Sphere).unwrap();
    let mut test = ElementTest::new(p, h, ground_law(), CellControl::new([Drive::Rate(20.0), Drive::Rate(20.0), Drive::Held]), threads).unwrap();
    test.step_until(2_000_000, |t| t.stress().mean() > 0.5).unwrap();
    test.set_control(CellControl::new([Drive::Held, Drive::Held, Drive::Cycles { amplitude: 0.1, rate: 1.0, half_period: 2.0e-3 }]));
    test
}

#[test]
fn constant_volume_cyclic_shear_keeps_the_cell_area_and_counts_reversals() {
    let mut test = cyclic_test(300, 1);
    let area = test.cell().area();
    test.step(60_000).unwrap();
    assert!((test.cell().area() - area).abs() <= 1e-12 * area);
    assert!(test.control().reversals[2] >= 2, "reversals {:?}", test.control().reversals);
}

#[test]
fn one_and_two_threads_and_a_resumed_checkpoint_are_bit_identical() {
    // 2,500 grains: three tiles of the contact stage, so two threads take the parallel path
    let mut one = cyclic_test(2500, 1);
    let mut two = cyclic_test(2500, 2);
    one.step(500).unwrap();
    two.step(500).unwrap();
    let bytes = one.checkpoint().unwrap();
    let mut resumed = ElementTest::restore(&bytes, 2).unwrap();
    one.step(500).unwrap();
    two.step(500).unwrap();
    resumed.step(500).unwrap();
    let bits = |t: &ElementTest| t.world().particles.position.iter().flat_map(|x| [x.x.to_bits(), x.y.to_bits()]).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(bits(&one), bits(&resumed));
    assert_eq!(one.stress(), resumed.stress());
    assert_eq!(one.cell(), resumed.cell());
    assert_eq!(one.energy_error().to_bits(), resumed.energy_error().to_bits());
}

#[test]
fn isotropic_compression_refuses_a_sample_not_done_in_time() {
    let (p, h) = random_gas(&small_gas(100, 1), 2700.0, MassModel::Sphere).unwrap();
    let mut test = ElementTest::new(p, h, ground_law(), CellControl::new([Drive::Held; 3]), 1).unwrap();
    let compression = Compression { stress: 1.0, servo_time: 2.0e-3, max_rate: 1.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 1.0e-3 };
    let err = compress(&mut test, &compression).unwrap_err().to_string();
    assert!(err.contains("not in equilibrium") && err.contains("max_time"), "{err}");
}

/// The compression's course (printed; run by hand): how the mean stress, the unbalanced force
/// and the strain rate approach p0.
#[test]
#[ignore]
fn compression_trace() {
    let servo: f64 = std::env::var("SERVO").ok().and_then(|s| s.parse().ok()).unwrap_or(2.0e-3);
    let mu: f64 = std::env::var("MU").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let n: usize = std::env::var("GRAINS").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let compression = Compression { stress: 0.6, servo_time: servo, max_rate: 20.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 5.0 };
    let (p, h) = random_gas(&small_gas(n, 2026), 2700.0, MassModel::Sphere).unwrap();
    let mut law = ground_law();
    law.contact = super::sample::with_friction(&law.contact, mu).unwrap();
    let mut test = ElementTest::new(p, h, law, CellControl::new([Drive::Held; 3]), 1).unwrap();
    let drive = Drive::MeanStress { target: 0.6, time: servo, max_rate: 20.0 };
    test.set_control(CellControl::new([drive, drive, Drive::Held]));
    let start = std::time::Instant::now();
    for k in 0..500 {
        test.step((0.01 / test.dt()) as u64).unwrap();
        let s = test.sample();
        println!(
            "t {:.2} p {:.4e} unbalanced {:.2e} rate {:.2e} e {:.4} z {:.2} I {:.1e} ({:.0} s)",
            s.time,
            0.5 * (s.stress[0] + s.stress[1]),
            s.unbalanced_force,
            test.state.rates[0],
            s.void_ratio,
            s.coordination,
            s.inertial_number,
            start.elapsed().as_secs_f64()
        );
        if compression.reached(&test) || k > 300 {
            break;
        }
    }
}

/// A drained biaxial compression's course (printed; run by hand): how well the lateral servo
/// holds its stress while the axial strain goes on.
#[test]
#[ignore]
fn biaxial_trace() {
    let env = |k: &str, d: f64| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
    let (servo, integral, rate, mu) = (env("SERVO", 2.0e-3), env("INTEGRAL", 2.0e-2), env("RATE", 0.2), env("MU", 0.5));
    let n = env("GRAINS", 300.0) as usize;
    let compression = Compression { stress: 0.6, servo_time: 2.0e-3, max_rate: 20.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 5.0 };
    let (mut test, prepared) = prepare(&small_gas(n, 2026), 2700.0, MassModel::Sphere, &ground_law(), mu, &compression, 1, None).unwrap();
    println!("{prepared:?}");
    let target = test.stress().components()[0];
    let lateral = Drive::Stress { target, time: servo, integral_time: integral, max_rate: 20.0 };
    test.set_control(CellControl::new([lateral, Drive::Rate(rate), Drive::Held]));
    let start = std::time::Instant::now();
    let mut worst: f64 = 0.0;
    let strain0 = test.strain();
    while test.strain()[1] - strain0[1] < env("STRAIN", 0.2) {
        let (mut sum, mut sum_abs, mut count) = (0.0, 0.0, 0.0);
        test.step_until((0.0025 / rate / test.dt()) as u64, |t| {
            let e = (t.stress().components()[0] - target) / target;
            sum += e;
            sum_abs += e.abs();
            count += 1.0;
            false
        })
        .unwrap();
        let s = test.sample();
        let err = sum / count;
        worst = worst.max(sum_abs / count);
        print!("mean |err| {:.2e} ", sum_abs / count);
        let sin_phi = (s.stress[1] - s.stress[0]) / (s.stress[1] + s.stress[0]);
        println!(
            "eps_a {:.4} sxx err {:+.2e} syy {:.4e} phi {:.1} eps_v {:+.4} e {:.4} z {:.2} I {:.1e} rate_x {:+.2e} ({:.0} s)",
            s.strain[1] - strain0[1],
            err,
            s.stress[1],
            sin_phi.asin().to_degrees(),
            s.strain[0] + s.strain[1] - strain0[0] - strain0[1],
            s.void_ratio,
            s.coordination,
            s.inertial_number,
            test.state.rates[0],
            start.elapsed().as_secs_f64()
        );
    }
    println!("worst window mean |lateral error| {worst:.2e}");
}

/// A triangular lattice of equal disks at spacing `a` (m), radius `r`, `nx` by `ny` (even)
/// rows, and its cell.
fn triangular_lattice(nx: usize, ny: usize, a: f64, r: f64) -> (Particles, Matrix2<f64>) {
    let row = a * 3f64.sqrt() / 2.0;
    let mut pos = Vec::new();
    for iy in 0..ny {
        for ix in 0..nx {
            let shift = if iy % 2 == 0 { 0.25 } else { 0.75 };
            pos.push(Vec2::new((ix as f64 + shift) * a, (iy as f64 + 0.5) * row));
        }
    }
    let p = Particles::new(pos, vec![r; nx * ny], vec![Kind::Free; nx * ny], 2650.0, MassModel::Sphere).unwrap();
    (p, Matrix2::new(nx as f64 * a, 0.0, 0.0, ny as f64 * row))
}

/// The stress (N/m, compression positive) of a triangular lattice of linear springs
/// (stiffness k, N/m) mapped by F: each grain has three bonds F a (1, 0), F a (1/2, sqrt 3 / 2),
/// F a (-1/2, sqrt 3 / 2) of force k (2r - |b|), over an area a^2 (sqrt 3 / 2) det F.
fn triangular_stress(a: f64, r: f64, k: f64, f: Matrix2<f64>) -> Matrix2<f64> {
    let h = 3f64.sqrt() / 2.0;
    let mut s = Matrix2::zeros();
    for e in [Vec2::new(a, 0.0), Vec2::new(0.5 * a, h * a), Vec2::new(-0.5 * a, h * a)] {
        let b = f * e;
        let n = b / b.norm();
        s += n * (k * (2.0 * r - b.norm())) * b.transpose();
    }
    s / (a * a * h * f.determinant())
}

/// An 8 x 8 triangular lattice at spacing `a` of disks of radius `r` (m) joined by linear
/// springs `k` (N/m) with normal dashpots `c` (N s/m), no friction, held; and its cell.
fn spring_lattice(a: f64, r: f64, k: f64, c: f64) -> (ElementTest, Matrix2<f64>) {
    let mut s = spec(NormalLaw::Linear { stiffness: k }, TangentialLaw::None {}, DampingLaw::Dashpot { normal: c, tangential: 0.0 }, 2.0e-7);
    s.skin = 2.0e-4;
    let (p, h0) = triangular_lattice(8, 8, a, r);
    (ElementTest::new(p, h0, s, CellControl::new([Drive::Held; 3]), 1).unwrap(), h0)
}

#[test]
fn the_stress_servo_holds_the_lateral_stress_of_an_elastic_lattice_under_axial_loading() {
    // a triangular lattice of linear springs deforms affinely (every grain is a centre of
    // symmetry); loaded along y at a constant rate with sxx held by the servo, its lateral
    // stretch must be the one that gives the held stress at the axial stretch, found here by
    // bisection on the lattice's analytic stress
    let (a, r, k) = (1.99e-3, 1.0e-3, 1.0e5);
    let (mut test, h0) = spring_lattice(a, r, k, 0.0);
    let target = test.stress().components()[0];
    assert!((target - triangular_stress(a, r, k, Matrix2::identity())[(0, 0)]).abs() < 1e-9 * target);
    let servo = Drive::Stress { target, time: 2.0e-5, integral_time: 5.0e-4, max_rate: 5.0 };
    // 0.2 % axial strain at 0.5 / s, then held
    test.set_control(CellControl::new([servo, Drive::Rate(0.5), Drive::Held]));
    test.step(20_000).unwrap();
    let ramp_error = test.stress().components()[0] / target - 1.0;
    test.set_control(CellControl::new([servo, Drive::Held, Drive::Held]));
    test.step(50_000).unwrap();
    let held_error = test.stress().components()[0] / target - 1.0;
    let f = test.cell().h * h0.try_inverse().unwrap();
    let sxx = |fxx: f64| triangular_stress(a, r, k, Matrix2::new(fxx, 0.0, 0.0, f[(1, 1)]))[(0, 0)];
    let (mut lo, mut hi) = (1.0, 1.01);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if sxx(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let lateral = 1.0 - 0.5 * (lo + hi);
    let axial = 1.0 - f[(1, 1)];
    assert!((axial - 0.002).abs() < 1e-5, "axial strain {axial}");
    // the proportional part alone lags here by K_aff time (lateral rate), 5.1e-4 of the
    // stress (measured); the integral part takes that away (1.3e-7 measured)
    assert!(ramp_error.abs() < 1e-5, "the lateral stress's error while the axis loads: {ramp_error:e}");
    assert!(held_error.abs() < 1e-8, "the lateral stress's error once held: {held_error:e}");
    assert!(((1.0 - f[(0, 0)]) - lateral).abs() < 1e-6 * lateral.abs(), "lateral strain {} against {lateral}", 1.0 - f[(0, 0)]);
    // a triangular lattice of central springs is isotropic with Poisson's ratio 1/3 (2D) but
    // for the prestress's share
    assert!((-lateral / axial - 1.0 / 3.0).abs() < 0.05, "Poisson's ratio {}", -lateral / axial);
}

#[test]
fn biaxial_outcome_reads_the_peak_the_critical_state_and_the_dilatancy() {
    // a made-up series: phi rises to 30 degrees at 3 %, holds to 5 % and falls to 20 from 10 %;
    // the sample contracts 0.5 % to 2 %, dilates at d eps_v / d eps_1 = -0.4 to 10 %, then
    // holds its volume
    let sample = |ea: f64| {
        let phi: f64 = if ea < 0.03 {
            30.0 * ea / 0.03
        } else if ea < 0.05 {
            30.0
        } else if ea < 0.1 {
            30.0 - 10.0 * (ea - 0.05) / 0.05
        } else {
            20.0
        };
        let s3 = 1.0;
        let sin = phi.to_radians().sin();
        let s1 = s3 * (1.0 + sin) / (1.0 - sin);
        let ev = if ea < 0.02 {
            0.25 * ea
        } else if ea < 0.1 {
            0.005 - 0.4 * (ea - 0.02)
        } else {
            0.005 - 0.4 * 0.08
        };
        CellSample {
            time: ea,
            stress: [s3, s1, 0.0],
            strain: [0.1 + ev - ea, 0.2 + ea, 0.0],
            area: 1.0,
            void_ratio: 0.2 + ev,
            coordination: 3.0,
            unbalanced_force: 0.0,
            inertial_number: 0.0,
            pore_pressure: 0.0,
            water_stress: [0.0; 3],
        }
    };
    let samples: Vec<CellSample> = (0..=2000).map(|k| sample(k as f64 * 1e-4)).collect();
    let o = super::run::biaxial_outcome(&samples, [0.1, 0.2, 0.0], 0.25, 0.2);
    // the running mean over 1 % of strain is 30 degrees where the window lies in the plateau
    assert!((o.peak_friction_angle - 30.0).abs() < 1e-9 && (0.035..=0.045).contains(&o.peak_strain), "{o:?}");
    assert!((o.critical_friction_angle - 20.0).abs() < 1e-9, "{o:?}");
    assert!(o.critical_dilatancy.abs() < 1e-9, "{o:?}");
    let psi = (0.4f64 / 2.4).asin().to_degrees();
    assert!((o.max_dilatancy_angle - psi).abs() < 1e-6, "{} against {psi}", o.max_dilatancy_angle);
    assert!((o.critical_mean_stress - 0.5 * (1.0 + samples[2000].stress[1])).abs() < 1e-9);
}

#[test]
fn sealed_water_takes_skemptons_share_of_an_isotropic_load() {
    // Skempton (1954): an undrained isotropic increment of total stress d sigma splits into
    // du = B d sigma with B = 1 / (1 + n K / M), K the skeleton's drained bulk modulus, n the
    // porosity, M the water's modulus (grains incompressible). The skeleton is a triangular
    // lattice of linear springs (elastic: a random packing creeps under a held stress, so its K
    // depends on when it is read); K is measured by the same increment drained, and M chosen
    // to make B about 1/2 and then 0.9.
    //
    // The same with the pore network sealed in the cell, E_w = M: its pores are the lattice's
    // identical triangles, so its pressure is uniform and B the same.
    let (lattice, _) = spring_lattice(1.99e-3, 1.0e-3, 1.0e5, 0.5);
    let bytes = lattice.checkpoint().unwrap();
    let load_by = |modulus: Option<f64>, network: bool| {
        let mut t = ElementTest::restore(&bytes, 1).unwrap();
        match (modulus, network) {
            (Some(m), true) => t.seal_network(network_settings(m)).unwrap(),
            _ => t.seal_water(modulus),
        }
        let s0 = t.stress().components();
        let (a0, d) = (t.cell().area(), 0.01 * t.stress().mean());
        let servo = |target: f64| Drive::Stress { target, time: 2.0e-5, integral_time: 5.0e-4, max_rate: 1.0 };
        t.set_control(CellControl::new([servo(s0[0] + d), servo(s0[1] + d), Drive::Held]));
        t.step(50_000).unwrap();
        let s = t.stress();
        let dp = s.mean() - 0.5 * (s0[0] + s0[1]);
        let total = 0.5 * (s.total_components()[0] + s.total_components()[1]) - 0.5 * (s0[0] + s0[1]);
        (dp, t.sample().pore_pressure, 1.0 - t.cell().area() / a0, total / d, t.void_ratio())
    };
    let load = |modulus: Option<f64>| load_by(modulus, false);
    let (dp, u, ev, reached, e) = load(None);
    assert_eq!(u, 0.0);
    assert!((reached - 1.0).abs() < 1e-6, "drained: the increment reached {reached}");
    let bulk = dp / ev;
    let porosity = e / (1.0 + e);
    for share in [1.0, 9.0] {
        let modulus = share * porosity * bulk;
        let (dp, u, _, reached, _) = load(Some(modulus));
        assert!((reached - 1.0).abs() < 1e-6, "undrained: the increment reached {reached}");
        let b = u / (u + dp);
        let expected = 1.0 / (1.0 + porosity * bulk / modulus);
        assert!((b - expected).abs() < 1e-3 * expected, "B = {b}, Skempton's {expected} (K {bulk:e} N/m, n {porosity})");
        let (dp, u, _, reached, _) = load_by(Some(modulus), true);
        assert!((reached - 1.0).abs() < 1e-6, "the network: the increment reached {reached}");
        let b = u / (u + dp);
        assert!((b - expected).abs() < 1e-3 * expected, "the network: B = {b}, Skempton's {expected} (K {bulk:e} N/m, n {porosity})");
    }
}

/// The grounds' pore settings with E_w `modulus` (N/m).
fn network_settings(modulus: f64) -> NetworkSettings {
    NetworkSettings::grounds(modulus)
}

#[test]
fn the_ledger_closes_with_a_sealed_pore_network_and_converges_with_dt() {
    // the cycle of the ledger test above with the paper's water (E_w 2.4e3 N/m) in a pore
    // network sealed in the cell: the water's energy, its Darcy dissipation and the cell's work
    // on it join the grains' ledger; first order (each flow update's dissipation is booked at
    // its start). Measured: 7.4e-10 J at a quarter of the stable step, 3.8e-10 J at an eighth,
    // of a work of 5.7e-4 J
    let compression = Compression { stress: 1.0, servo_time: 2.0e-3, max_rate: 20.0, tolerance: 0.01, unbalanced_force: 1.0e-3, max_time: 2.0 };
    let (test, _) = prepare(&small_gas(300, 5), 2700.0, MassModel::Sphere, &ground_law(), 0.5, &compression, 1, None).unwrap();
    let compressed = test.checkpoint().unwrap();
    let cycle = |safety: f64| {
        let mut t = ElementTest::restore(&compressed, 1).unwrap();
        t.set_time_step(StepSize::Auto { safety }).unwrap();
        t.seal_network(network_settings(2.4e3)).unwrap();
        let (error, work) = (t.energy_error(), t.cell_work());
        t.set_control(CellControl::new([Drive::Held, Drive::Held, Drive::Sine { amplitude: 0.01, period: 0.05 }]));
        t.step((0.05 / t.dt()).round() as u64).unwrap();
        let net = t.network().unwrap();
        assert!(net.darcy_dissipation() > 0.0 && net.water_change().abs() < 1e-12 * net.total_water(), "{} {}", net.darcy_dissipation(), net.water_change());
        // at constant volume the void and the water are constant in total: the pressures are
        // local, of both signs
        let largest = net.pressure().iter().fold(0.0f64, |a, u| a.max(u.abs()));
        assert!(largest > 1e-3, "the pores took load: largest |U| {largest:e} N/m");
        (t.energy_error() - error, t.cell_work() - work)
    };
    let (coarse, work) = cycle(0.25);
    let (fine, _) = cycle(0.125);
    assert!(coarse.abs() < 1e-3 * work, "ledger error {coarse:e} against the cycle's work {work:e}");
    assert!(fine.abs() < 0.6 * coarse.abs(), "the error converges: {coarse:e} at dt, {fine:e} at dt / 2 (of the work {work:e})");
}

#[test]
fn a_sealed_pore_network_resumes_from_a_checkpoint_bit_for_bit_on_any_thread_count() {
    // through rebuilds (every 200 steps here) and the wraps and flips of the broad phase
    let mut one = cyclic_test(300, 1);
    let settings = NetworkSettings { rebuild_interval: 200, ..network_settings(4.4e4) };
    one.seal_network(settings).unwrap();
    let mut two = ElementTest::restore(&one.checkpoint().unwrap(), 2).unwrap();
    one.step(500).unwrap();
    two.step(500).unwrap();
    let mut resumed = ElementTest::restore(&one.checkpoint().unwrap(), 2).unwrap();
    one.step(700).unwrap();
    two.step(700).unwrap();
    resumed.step(700).unwrap();
    let bits = |t: &ElementTest| {
        let mut b: Vec<u64> = t.world().particles.position.iter().flat_map(|x| [x.x.to_bits(), x.y.to_bits()]).collect();
        b.extend(t.network().unwrap().pressure().iter().map(|u| u.to_bits()));
        b
    };
    assert!(one.network().unwrap().rebuilds >= 6, "rebuilt {} times", one.network().unwrap().rebuilds);
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(bits(&one), bits(&resumed));
    assert_eq!(one.stress(), resumed.stress());
    assert_eq!(one.energy_error().to_bits(), resumed.energy_error().to_bits());
}

#[test]
fn a_pore_network_too_stiff_for_a_fixed_step_is_refused_and_leaves_the_test_as_it_was() {
    // the lattice's fixed step (2e-7 s) against water 1e4 times the springs: refused with the
    // limit named, the test unsealed and its step unchanged; a softer water is then sealed
    let (mut t, _) = spring_lattice(1.99e-3, 1.0e-3, 1.0e5, 0.5);
    let dt = t.dt();
    let err = t.seal_network(network_settings(1.0e9)).unwrap_err().to_string();
    assert!(err.contains("water stiffness on grain") && err.contains("dt"), "{err}");
    assert!(t.network().is_none());
    assert_eq!(t.dt(), dt);
    t.seal_network(network_settings(1.0e4)).unwrap();
    assert!(t.network().is_some() && t.dt() == dt);
}
