//! The model grounds of cases/ground/: the small (2,000-grain) loose and dense grounds start in
//! equilibrium, the loose one looser, and they are what their comments say.

mod common;

use std::path::Path;

fn small(name: &str) -> (sandquake::case::Case, sandquake::packing::PackingState) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../cases/ground/{name}.toml"));
    let case = sandquake::case::Case::from_path(&path).unwrap();
    let (packing, _) = sandquake_io::load_or_settle(&case, 2, |_, _| {}).unwrap();
    (case, packing)
}

#[test]
fn the_small_grounds_start_in_equilibrium_and_the_loose_one_is_looser() {
    let mut porosity = Vec::new();
    for name in ["small_loose_sine", "small_dense_sine"] {
        let (case, packing) = small(name);
        let bound = case.file.start.as_ref().expect("a ground case starts in equilibrium").unbalanced_force;
        let sim = sandquake_run::prepare::simulation(&case, &packing, 2).unwrap();
        let info = sim.info();
        eprintln!(
            "{name}: unbalanced force {:.3e} after {:.3} s of relaxation, porosity {:.4}",
            info.start_unbalanced_force,
            info.relaxed_for,
            sim.sample().porosity
        );
        assert!(info.start_unbalanced_force <= bound, "{name}: {:.3e}", info.start_unbalanced_force);
        // the time step is one the crowded grains are stable at (no dt warning)
        assert!(info.warnings.is_empty(), "{name}: {:?}", info.warnings);
        porosity.push(sim.sample().porosity);
    }
    assert!(porosity[0] > porosity[1] + 0.01, "loose {:.4} against dense {:.4}", porosity[0], porosity[1]);
}
