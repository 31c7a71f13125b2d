//! Physical water: the links' conductance by plane Poiseuille flow through the gaps, against its
//! closed form and an independent quadrature; the network moving water across every face by it
//! (an oracle rebuilt from the topology); the Darcy option reproducing its imposed hydraulic
//! conductivity in the seepage solve; and the case file refusing what does not belong.
//! (Real water through a shaken case with the implicit solver: cases/stress/real_water_poiseuille
//! in tests/stress_cases.rs, water kept to 1e-12.)

mod common;

use sandquake::case::{Case, Conductance, GapConductance};
use sandquake::pore::network::OUTSIDE;
use sandquake::pore::PoreStage;
use sandquake::stage::ForceStage;
use sandquake::world::{Kept, World};
use sandquake::{Error, Vec2};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases")
}

/// Water at 20 C over a slab of one grain diameter, touching grains left 1 um apart.
fn water_gap() -> GapConductance {
    GapConductance { viscosity: 1.0e-3, thickness: 2.0e-3, residual_aperture: 1.0e-6, frame_flow: false }
}

/// 1 / (12 mu t int dx / h(x)^3), m^3/(N s): the lubrication conductance by composite Simpson
/// on x in [-X, X] for the aperture `h` (m), X = `reach` (m), `n` intervals: the definition the
/// closed form integrates, done by brute force.
fn quadrature_conductance(g: &GapConductance, h: impl Fn(f64) -> f64, reach: f64, n: usize) -> f64 {
    let dx = 2.0 * reach / n as f64;
    let f = |x: f64| 1.0 / h(x).powi(3);
    let mut sum = f(-reach) + f(reach);
    for k in 1..n {
        sum += f(-reach + k as f64 * dx) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    let integral = sum * dx / 3.0;
    1.0 / (12.0 * g.viscosity * g.thickness * integral)
}

#[test]
fn a_single_gaps_conductance_is_its_closed_form() {
    let g = water_gap();
    for &(gap, ri, rj) in &[(1.0e-4, 1.0e-3, 1.0e-3), (2.0e-5, 0.8e-3, 1.2e-3), (3.0e-4, 1.0e-3, 0.6e-3), (0.0, 1.0e-3, 1.0e-3), (-2.0e-6, 1.0e-3, 1.0e-3)] {
        let closed = g.of_gap(gap, ri, rj);
        // the closed form as written in the docs: h0^(5/2) / (4.5 pi mu t sqrt(2 R*))
        let rs = ri * rj / (ri + rj);
        let h0 = g.residual_aperture + f64::max(gap, 0.0);
        let formula = h0.powf(2.5) / (4.5 * PI * g.viscosity * g.thickness * (2.0 * rs).sqrt());
        assert!((closed / formula - 1.0).abs() < 1e-12, "gap {gap}: {closed:e} vs {formula:e}");
        // brute force over the parabolic profile h0 + x^2 / (2 R*): the tails beyond 3,000
        // widths sqrt(2 R* h0) hold below 1e-16 of the integral
        let width = (2.0 * rs * h0).sqrt();
        let brute = quadrature_conductance(&g, |x| h0 + x * x / (2.0 * rs), 3000.0 * width, 2_000_000);
        assert!((closed / brute - 1.0).abs() < 1e-6, "gap {gap}: closed {closed:e} vs quadrature {brute:e}");
        eprintln!("gap {gap:e} m, r {ri:e} {rj:e} m: C = {closed:.6e} m^3/(N s), quadrature {brute:.6e}");
    }
    // the lubrication form against the two circles' exact profile, integrated across the
    // smaller disk (beyond it the channel is open): within 3 % where h0 / R* = 1e-3, and
    // farther where the gap is wide, the limit docs/real-sand.md states
    let (ri, rj) = (1.0e-3, 1.0e-3);
    let exact = |gap: f64| {
        let h0 = g.residual_aperture + gap;
        let profile = |x: f64| h0 + (ri - (ri * ri - x * x).max(0.0).sqrt()) + (rj - (rj * rj - x * x).max(0.0).sqrt());
        quadrature_conductance(&g, profile, 0.999 * ri, 2_000_000)
    };
    let near = g.of_gap(5.0e-7, ri, rj) / exact(5.0e-7);
    let wide = g.of_gap(2.0e-4, ri, rj) / exact(2.0e-4);
    eprintln!("closed form over the exact circles' profile: {near:.4} at h0 = 1.5e-6 m, {wide:.4} at h0 = 2e-4 m");
    assert!((near - 1.0).abs() < 0.03, "{near}");
    assert!(wide < near, "the lubrication form leaves out the open channel's rest: {wide} vs {near}");
    // water follows the viscosity and the thickness as 1 / (mu t)
    let twice = GapConductance { viscosity: 2.0e-3, ..g };
    assert!((g.of_gap(1e-4, ri, rj) / twice.of_gap(1e-4, ri, rj) - 2.0).abs() < 1e-12);
}

/// Paper case 1's packing with its network built by `conductance`, W = A, and the world it
/// stands in (grains still).
fn network(conductance: Conductance) -> (World, PoreStage) {
    let (_, packing) = common::paper_case("case1");
    let world = common::pore::world_of(&packing);
    let mut settings = common::pore::settings(0.0, 0.0, 0.0);
    settings.conductance = conductance;
    let stage = PoreStage::new(settings, &world.particles);
    (world, stage)
}

#[test]
fn the_network_moves_water_across_every_face_by_its_gaps_conductance() {
    for frame_flow in [false, true] {
        water_moves_as_the_oracle_says(GapConductance { frame_flow, ..water_gap() });
    }
}

/// The oracle: each triangulation edge between two different pores (or a pore and the
/// outside), found again from the topology, carries C(gap) (U_a - U_b) by the closed form on
/// the current positions; the frame's own edges carry nothing unless `g.frame_flow`.
fn water_moves_as_the_oracle_says(g: GapConductance) {
    let (mut world, mut stage) = network(Conductance::Poiseuille(g));
    let n = stage.area().len();
    // a smooth field with structure, well below E_w, and one pore at a negative pressure
    let c = stage.centroids(&world.particles);
    let u: Vec<f64> = (0..n).map(|k| 100.0 * (1.0 + (c[k].x * 700.0).sin() * (c[k].y * 300.0).cos()) - if k == 3 { 250.0 } else { 0.0 }).collect();
    stage.set_pressure(&u).unwrap();
    let (w0, u0) = (stage.water().to_vec(), stage.pressure().to_vec());
    let topo = stage.topology().clone();
    let first_frame = world.particles.first_frame();
    let mut sides: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
    for (k, &t) in topo.pore_triangles.iter().enumerate() {
        for s in 0..3 {
            sides.entry(topo.side_edge[k][s]).or_default().push(topo.triangle_pore[t as usize]);
        }
    }
    let p = &world.particles;
    let dt = 1.0e-9;
    let mut expected = vec![0.0; n];
    let mut faces = 0;
    for (e, pores) in &sides {
        let [i, j] = topo.edges[*e as usize].map(|v| v as usize);
        let (a, b) = (pores[0], *pores.get(1).unwrap_or(&OUTSIDE));
        if a == b || (!g.frame_flow && i >= first_frame && j >= first_frame) {
            continue;
        }
        faces += 1;
        let gap = (p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j];
        let pressure = |x: u32| if x == OUTSIDE { 0.0 } else { u0[x as usize] };
        let q = dt * g.of_gap(gap, p.radius[i], p.radius[j]) * (pressure(a) - pressure(b));
        expected[a as usize] -= q;
        if b != OUTSIDE {
            expected[b as usize] += q;
        }
    }
    assert!(faces > n, "{faces} faces for {n} pores");
    // the production stage, one explicit flow step of dt (positions unchanged)
    world.dt = dt;
    world.force.fill(Vec2::zeros());
    stage.add_forces(&mut world, &Kept::default()).unwrap();
    let scale = expected.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for k in 0..n {
        let got = stage.water()[k] - w0[k];
        assert!((got - expected[k]).abs() < 1e-9 * scale, "pore {k}: {got:e} vs {:e}", expected[k]);
    }
    eprintln!("frame flow {}: {faces} faces, {n} pores: the stage's water change matches the oracle to 1e-9 of the largest ({scale:e} m^2)", g.frame_flow);
}

/// `name` (a case under cases/) with its paper permeabilities replaced by `[water.conductance]`
/// with `conductance` (TOML lines), read as a case file from its own directory.
fn with_conductance(name: &str, conductance: &str) -> Result<Case, Error> {
    let path = cases_dir().join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let kept: Vec<&str> = text.lines().filter(|l| !l.starts_with("permeability_")).collect();
    let text = format!("{}\n\n[water.conductance]\n{conductance}\n", kept.join("\n"));
    Case::from_toml(&text, "bad.toml", path.parent().unwrap())
}

#[test]
fn the_darcy_option_reproduces_its_conductivity_in_the_seepage_solve() {
    let gap = "viscosity = 1.0e-3\nthickness = 2.0e-3\nresidual_aperture = 1.0e-6";
    let build = |model: &str, extra: &str| {
        let case = with_conductance("ground/small_loose_sine", &format!("model = \"{model}\"\n{gap}\n{extra}")).unwrap();
        let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
        let sim = sandquake_run::prepare::simulation(&case, &packing, 2).unwrap();
        (case, sim)
    };
    let (_, poiseuille) = build("poiseuille", "");
    let k_poiseuille = poiseuille.hydraulic_conductivity(&poiseuille.seepage(1.0).unwrap()).unwrap();
    for target in [1.0e-3, 4.0e-2] {
        let (case, sim) = build("darcy", &format!("hydraulic_conductivity = {target:e}"));
        let pores = sim.pores().unwrap();
        // Darcy's law recomputed from the seepage's raw flux and gradient: the superficial
        // velocity v = Q t / (w t) = inflow / w (m/s) over the head gradient
        // i = -(dU/dz) / (t rho_w g) (U = p t), with rho_w, g and t read from the case
        let unit_weight = case.checked.water.unwrap().density * case.checked.material.gravity;
        let Conductance::Darcy { gap, .. } = pores.settings().conductance else { panic!("not the Darcy option") };
        let region = sandquake::diagnostics::region(&sim.world().particles, &sim.info().geometry, 0.0);
        for head in [1.0, 3.0] {
            let s = sim.seepage(head).unwrap();
            let k = sim.hydraulic_conductivity(&s).unwrap();
            let v_over_i = (s.inflow / (region.x1 - region.x0)) / (-s.gradient / (gap.thickness * unit_weight));
            eprintln!(
                "imposed {target:e} m/s: seepage at head {head} N/m gives {k:.9e} m/s, v / i {v_over_i:.9e} (factor {:.4e} on the Poiseuille links, which give {k_poiseuille:.4e})",
                pores.conductance_scale()
            );
            assert!((k / target - 1.0).abs() < 1e-6, "{k:e} vs {target:e}");
            // the seepage's D takes the mean of in- and outflow, steady to 1e-9
            // (tests/verification.rs): v / i from the inflow alone is K to that
            assert!((v_over_i / target - 1.0).abs() < 1e-6, "v / i {v_over_i:e} vs {target:e}");
        }
        // the factor is the flow's too: every link, and so the explicit rate, scaled by it
        let ratio = pores.flow_rate_bound() / poiseuille.pores().unwrap().flow_rate_bound();
        assert!((ratio / pores.conductance_scale() - 1.0).abs() < 1e-12, "{ratio:e} vs {:e}", pores.conductance_scale());
    }
}

#[test]
fn a_conductance_law_refuses_what_does_not_belong_to_it() {
    let key = |r: Result<Case, Error>| match r {
        Err(Error::Case { key, message, location, .. }) => {
            assert!(location.is_some(), "{key}: {message} has no line");
            (key, message)
        }
        other => panic!("expected a case error, got {other:?}"),
    };
    let gap = "viscosity = 1.0e-3\nthickness = 2.0e-3\nresidual_aperture = 1.0e-6";
    // the paper's permeabilities beside a physical law
    let text = std::fs::read_to_string(cases_dir().join("paper/case1.toml")).unwrap();
    let r = Case::from_toml(&format!("{text}\n[water.conductance]\nmodel = \"poiseuille\"\n{gap}\n"), "bad.toml", &cases_dir().join("paper"));
    let (k, m) = key(r);
    assert_eq!(k, "water.permeability_open", "{m}");
    assert!(m.contains("[water.conductance]"), "{m}");
    // a key of the Darcy option in the Poiseuille law, an unknown model, a missing key, a
    // residual aperture as wide as a pore gap
    let (k, m) = key(with_conductance("paper/case1", &format!("model = \"poiseuille\"\n{gap}\nhydraulic_conductivity = 1e-3")));
    assert!(k.starts_with("water.conductance") && m.contains("unknown field"), "{k}: {m}");
    let (k, m) = key(with_conductance("paper/case1", &format!("model = \"kozeny\"\n{gap}")));
    assert!(k.starts_with("water.conductance") && m.contains("poiseuille") && m.contains("darcy"), "{k}: {m}");
    let (k, m) = key(with_conductance("paper/case1", "model = \"poiseuille\"\nviscosity = 1.0e-3\nthickness = 2.0e-3"));
    assert!(k.starts_with("water.conductance") && m.contains("residual_aperture"), "{k}: {m}");
    let (k, m) = key(with_conductance("paper/case1", "model = \"poiseuille\"\nviscosity = 1.0e-3\nthickness = 2.0e-3\nresidual_aperture = 1.0e-3"));
    assert_eq!(k, "water.conductance.residual_aperture", "{m}");
    let (k, _) = key(with_conductance("paper/case1", "model = \"poiseuille\"\nviscosity = -1.0e-3\nthickness = 2.0e-3\nresidual_aperture = 1.0e-6"));
    assert_eq!(k, "water.conductance.viscosity");
    // and a well-formed one is read
    let case = with_conductance("paper/case1", &format!("model = \"darcy\"\nhydraulic_conductivity = 1e-3\n{gap}")).unwrap();
    let water = case.checked.water.unwrap().network.unwrap();
    assert!(matches!(water.conductance, Conductance::Darcy { hydraulic_conductivity, .. } if hydraulic_conductivity == 1e-3));
}

/// A prototype's properties, as a `[prototype]` table: 4 m of sand, V_s 150 m/s, a 1 Hz motion.
const PROTOTYPE: &str = "[prototype]\nname = \"a 4 m loose sand\"\ndepth = 4.0\nshear_wave_velocity = 150.0\nconstrained_modulus = 1.0e8\nporosity = 0.4\ngrain_diameter = 2.0e-4\nhydraulic_conductivity = 1.0e-4\nfrequency = 1.0\npeak_acceleration = 1.5\n";

#[test]
fn check_prints_a_prototypes_groups_beside_the_models() {
    let paper = cases_dir().join("paper");
    let text = std::fs::read_to_string(paper.join("case1.toml")).unwrap();
    let text = text.replace("file = \"packing.toml\"", &format!("file = \"{}\"", paper.join("packing.toml").display()));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case1_prototype.toml");
    std::fs::write(&path, format!("{text}\n{PROTOTYPE}")).unwrap();
    let report = sandquake_cli::check(&path, &[]).unwrap();
    // the table's row: the last line that starts with the group's name (the model's own line
    // comes first)
    let line = |name: &str| report.lines().rev().find(|l| l.trim_start().starts_with(name)).unwrap_or_else(|| panic!("{name}: {report}")).to_string();
    assert!(report.contains("a 4 m loose sand"), "{report}");
    // the prototype's f0 / f is V_s / 4H over f = 9.375; a_max / g 1.5 / 9.81
    let cols = |l: String| l.split_whitespace().map(str::to_string).collect::<Vec<_>>();
    let f = cols(line("f0 / f  "));
    let proto: f64 = f[f.len() - 2].parse().unwrap();
    assert!((proto - 9.375).abs() < 1e-3, "{report}");
    let a = cols(line("a_max / g  "));
    let proto: f64 = a[a.len() - 2].parse().unwrap();
    assert!((proto - 1.5 / 9.81).abs() < 1e-4, "{report}");
    assert!(report.contains("model / prototype"), "{report}");
    // a prototype key out of range is refused with its name
    let r = Case::from_toml(&format!("{text}\n{}", PROTOTYPE.replace("porosity = 0.4", "porosity = 1.4")), "bad.toml", &paper);
    assert!(matches!(r, Err(Error::Case { ref key, .. }) if key == "prototype.porosity"), "{r:?}");
    let r = Case::from_toml(&format!("{text}\n{PROTOTYPE}density = 2.0\n"), "bad.toml", &paper);
    assert!(matches!(r, Err(Error::Case { ref key, ref message, .. }) if key.starts_with("prototype") && message.contains("unknown field")), "{r:?}");
}

/// The 2,000-grain ground with real water (E_w = 2.2e9 Pa over t = 2 mm), a Darcy K of 1e-3
/// m/s and the implicit solver with `preconditioner` (and any further water keys).
fn real_water_ground(preconditioner: &str, extra: &str) -> Case {
    let case = with_conductance(
        "ground/small_loose_sine",
        "model = \"darcy\"\nhydraulic_conductivity = 1.0e-3\nviscosity = 1.0e-3\nthickness = 2.0e-3\nresidual_aperture = 1.0e-6",
    )
    .unwrap();
    let text = case
        .text
        .replace("bulk_modulus = 2.4e3", "bulk_modulus = 4.4e6")
        .replace("pore_solver = \"explicit\"", &format!("pore_solver = \"implicit\"\nsolver_preconditioner = \"{preconditioner}\"\n{extra}"));
    assert!(text.contains("bulk_modulus = 4.4e6") && text.contains("pore_solver = \"implicit\""));
    Case::from_toml(&text, "bad.toml", &cases_dir().join("ground")).unwrap()
}

/// Real water on the 2,000-grain ground with the Jacobi preconditioner and the implicit
/// solver's default cap (500 CG iterations): the first solve (from zero: no warm start yet)
/// needs about 19,000. The run stops at that solve, before any water moves, with a diagnosis
/// that names the cap and the preconditioner.
#[test]
fn an_implicit_solve_stopped_at_its_cap_stops_the_run_naming_the_cap() {
    let case = real_water_ground("jacobi", "");
    let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
    // (the first solve is the initial force evaluation's, when the simulation is made)
    match sandquake_run::prepare::simulation(&case, &packing, 2).and_then(|mut sim| sim.step(200).map(|_| sim)) {
        Err(Error::BlowUp { step, quantity, hint, value, limit, .. }) => {
            eprintln!("step {step}: {quantity} {value:e} (limit {limit:e}): {hint}");
            assert_eq!(step, 1, "stopped at the first solve");
            assert!(quantity.contains("residual of the implicit pore solve") && value > limit, "{quantity}");
            assert!(
                hint.contains("stopped at its cap of 500 CG iterations") && hint.contains("solver_max_iterations") && hint.contains("lagged_cholesky"),
                "{hint}"
            );
        }
        other => panic!("expected the solve to stop the run with the cap named, got {:?}", other.map(|sim| sim.pores().unwrap().solver_stats())),
    }
}

/// The same ground with the default lagged Cholesky preconditioner: 1,000 shaken steps with no
/// solve at its cap, a few CG iterations per solve (the factor of an earlier step's matrix is
/// nearly exact, and many solves meet the tolerance from the warm start alone: measured 0.50),
/// the factor renewed as the gaps change (2 factorisations), the water conserved. (Jacobi needs about 19,000 iterations for the first solve and 225 for the
/// warm-started ones after it.)
#[test]
fn real_water_on_a_ground_runs_with_the_lagged_cholesky_preconditioner_in_a_few_iterations() {
    let case = real_water_ground("lagged_cholesky", "");
    let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
    let mut sim = sandquake_run::prepare::simulation(&case, &packing, 1).unwrap();
    sim.step(1000).unwrap();
    let p = sim.pores().unwrap();
    let (solves, iterations, capped) = p.solver_stats();
    let (factorizations, refused) = p.factor_stats();
    eprintln!(
        "lagged Cholesky: {solves} solves, {:.2} iterations per solve, {factorizations} factorisations, water {:e}",
        iterations as f64 / solves as f64,
        p.water_balance_residual()
    );
    assert!(!refused && capped == 0 && solves >= 1000);
    assert!((iterations as f64) < 4.0 * solves as f64, "{iterations} iterations in {solves} solves");
    assert!(factorizations >= 1 && factorizations < solves / 4, "{factorizations} factorisations in {solves} solves");
    assert!(p.water_balance_residual().abs() < 1e-12);
}

/// The lagged Cholesky and the Jacobi preconditioners solve the same equations: on the paper's
/// box with real water (the stress case), both at a tolerance of 1e-13 of the right side's norm,
/// the pressures of the water after a few steps agree to near round-off amplified by E_w / W (a water
/// difference of 1e-16 of a pore's is 4e-10 N/m at E_w = 4.4e6 N/m): measured 4e-10 of the largest
/// pressure after two steps, 3e-8 after twenty (the grains' paths part a little more each step:
/// bounds 1e-8 and 1e-7). A solve stopped at 1e-6 differs by 2e-5 and 6e-6: the bounds can fail.
#[test]
fn the_lagged_cholesky_and_jacobi_preconditioners_give_the_same_pressures() {
    let path = cases_dir().join("stress/real_water_poiseuille.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let run = |preconditioner: &str, tolerance: f64, steps: u64| {
        let t = text.replace(
            "pore_solver = \"implicit\"",
            &format!(
                "pore_solver = \"implicit\"\nsolver_preconditioner = \"{preconditioner}\"\nsolver_tolerance = {tolerance:e}\nsolver_max_iterations = 100000"
            ),
        );
        let case = Case::from_toml(&t, "stress.toml", path.parent().unwrap()).unwrap();
        let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
        let mut sim = sandquake_run::prepare::simulation(&case, &packing, 1).unwrap();
        sim.step(steps).unwrap();
        // the pressures of the water the last solve left (a step's pressures are those at its
        // start): U = E_w (W - A) / W on the step's areas
        let p = sim.pores().unwrap();
        let ew = p.settings().bulk_modulus;
        let u: Vec<f64> = p.water().iter().zip(p.area()).map(|(w, a)| ew * (w - a) / w).collect();
        (u, p.solver_stats())
    };
    for (steps, bound) in [(2, 1e-8), (20, 1e-7)] {
        let (chol, sc) = run("lagged_cholesky", 1e-13, steps);
        let (jacobi, sj) = run("jacobi", 1e-13, steps);
        let (loose, _) = run("lagged_cholesky", 1e-6, steps);
        let largest = jacobi.iter().fold(0.0f64, |m, u| m.max(u.abs()));
        let diff = |a: &[f64]| a.iter().zip(&jacobi).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        eprintln!(
            "{steps} steps: largest pressure {largest:e} N/m; lagged Cholesky {:e} from Jacobi (1e-6: {:e}); iterations {sc:?} against {sj:?}",
            diff(&chol),
            diff(&loose)
        );
        assert!(largest > 0.0 && diff(&chol) < bound * largest, "{:e} of {largest:e}", diff(&chol));
        assert!(diff(&loose) > bound * largest, "the tolerance shows");
    }
}
