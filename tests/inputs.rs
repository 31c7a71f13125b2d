//! Inputs: the accelerogram of case 7, and the packing cache.

use sandquake::case::{Case, PackingFile};
use sandquake::ground_motion::GroundMotion;
use std::path::Path;

fn paper_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/paper")
}

#[test]
fn el_centro_is_compressed_scaled_and_does_not_drift() {
    let case = Case::from_path(&paper_dir().join("case7.toml")).unwrap();
    let m = GroundMotion::from_case(&case.file.motion, &case.base_dir, &case.path).unwrap();
    // 5 s of record at 0.02 s, compressed x25: 0.2 s of shaking
    assert!((m.end() - 0.2).abs() < 1e-12, "{}", m.end());
    // the record's peak (-0.31882 g at 2.02 s) lands at 2.02/25 = 0.0808 s, scaled to 18 m/s^2
    // (before the baseline correction exactly; after it, within the correction's size)
    assert!((m.input_peak - 18.0).abs() < 1e-9, "{}", m.input_peak);
    // 0.55 m/s^2 here: the window cuts the record mid-shaking (the least-squares linear correction)
    assert!(m.correction_peak < 0.05 * 18.0, "baseline correction {}", m.correction_peak);
    let at_peak = m.state(2.02 / 25.0);
    assert!((at_peak.acceleration.abs() - 18.0).abs() <= m.correction_peak, "{at_peak:?}");
    assert!(at_peak.acceleration < 0.0, "the record's peak is negative");
    // one sample before: the record's value at 2.00 s scaled by the same factor
    let scale = 18.0 / (0.31882 * 9.80665);
    let before = m.state(2.00 / 25.0).acceleration;
    let expected = scale * (-0.27372) * 9.80665; // record line "2.00,-0.27372"
    assert!((before - expected).abs() <= m.correction_peak, "{before} vs {expected}");
    let end = m.state(0.25);
    assert!(end.velocity.abs() < 1e-12 && end.displacement.abs() < 1e-12, "{end:?}");
    // the real record moves ~0.2 m in 5 s; scaled by 18/3.13 and compressed 25x in time that is
    // ~2 mm (measured 2.4 mm): bounded, no drift
    assert!(m.peak_displacement() < 5e-3, "bounded: {}", m.peak_displacement());
}

#[test]
fn packing_cache_is_reused_and_rebuilt_when_a_setting_changes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let text = std::fs::read_to_string(paper_dir().join("packing.toml")).unwrap().replace("particles = 192 ", "particles = 40 ");
    let mut spec: PackingFile = sandquake::case::parse_toml(&text, "p").unwrap();
    spec.settle.min_time = 0.05;
    std::fs::write(dir.join("packing.toml"), toml::to_string(&spec).unwrap()).unwrap();
    let case_text = std::fs::read_to_string(paper_dir().join("case2.toml")).unwrap();
    let case = Case::from_toml(&case_text, "c.toml", &dir).unwrap();
    let (first, built) = sandquake_io::load_or_settle(&case, 1, |_, _| {}).unwrap();
    assert!(built);
    assert_eq!(first.len(), 40 + 47);
    let (again, built) = sandquake_io::load_or_settle(&case, 1, |_, _| {}).unwrap();
    assert!(!built, "second load comes from the cache");
    assert_eq!(first, again);
    // settling is deterministic: a fresh settle of the same spec gives the same state
    assert_eq!(sandquake::settle::settle(&case.packing, 1, |_, _| {}).unwrap(), first);
    spec.packing.seed += 1;
    std::fs::write(dir.join("packing.toml"), toml::to_string(&spec).unwrap()).unwrap();
    let case = Case::from_toml(&case_text, "c.toml", &dir).unwrap();
    let (other, built) = sandquake_io::load_or_settle(&case, 1, |_, _| {}).unwrap();
    assert!(built, "a changed seed rebuilds");
    assert_ne!(other.position, first.position);
}
