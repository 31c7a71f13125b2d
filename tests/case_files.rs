//! Bad case files fail naming the file, the line, the key and what is allowed, before any work
//! (every shipped case file passes `check`: tests/case_file_checks.rs).

use sandquake::case::Case;
use sandquake::Error;
use std::path::{Path, PathBuf};

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases")
}

/// A copy of case 2 with one line replaced, checked from the cases/paper directory.
fn variant(old: &str, new: &str) -> Result<Case, Error> {
    variant_of("case2.toml", old, new)
}

fn expect_key(r: Result<Case, Error>, want_key: &str, want_msg: &str) {
    match r {
        Err(Error::Case { file, key, message, .. }) => {
            assert_eq!(file, "bad.toml");
            assert_eq!(key, want_key, "{message}");
            assert!(message.contains(want_msg), "`{message}` should contain `{want_msg}`");
        }
        other => panic!("expected a case error for {want_key}, got {other:?}"),
    }
}

#[test]
fn a_wrong_key_or_value_is_named() {
    expect_key(variant("stiffness = 1.4e5", "stiffnes = 1.4e5"), "contact.normal.stiffnes", "unknown field");
    expect_key(variant("stiffness = 1.4e5", "stiffness = -1.4e5"), "contact.normal.stiffness", "positive");
    expect_key(variant("model = \"hysteretic\"", "model = \"plastic\""), "contact.normal.model", "hysteretic");
    expect_key(variant("friction = 0.5", "friction = 20.0"), "contact.tangential.friction", "[0, 10]");
    expect_key(variant("dt = 1.0e-6", "dt = \"fast\""), "simulation.dt", "auto");
    expect_key(variant("frequency = 50.0", "frequency = \"50 Hz\""), "motion.frequency", "");
    expect_key(variant("file = \"packing.toml\"", "file = \"missing.toml\""), "packing.file", "missing.toml");
}

/// A copy of paper case `name` with one line replaced, checked from the cases/paper directory.
fn variant_of(name: &str, old: &str, new: &str) -> Result<Case, Error> {
    let base = cases_dir().join("paper");
    let text = std::fs::read_to_string(base.join(name)).unwrap();
    assert!(text.contains(old), "{old}");
    Case::from_toml(&text.replacen(old, new, 1), "bad.toml", &base)
}

/// The error's key, line, column and message.
fn located(r: Result<Case, Error>) -> (String, usize, usize, String) {
    match r {
        Err(Error::Case { file, key, location: Some(l), message }) => {
            assert_eq!(file, "bad.toml");
            (key, l.line, l.column, message)
        }
        other => panic!("expected a located case error, got {other:?}"),
    }
}

#[test]
fn a_misspelt_key_under_a_commented_header_is_named_with_its_line_and_the_near_key() {
    // case 1's `[water]                     # saturated: ...` header carries a comment
    let text = std::fs::read_to_string(cases_dir().join("paper/case1.toml")).unwrap();
    let line = text.lines().position(|l| l.starts_with("bulk_modulus")).unwrap() + 1;
    let (key, l, c, message) = located(variant_of("case1.toml", "bulk_modulus = ", "bulk_modulu = "));
    assert_eq!((key.as_str(), l, c), ("water.bulk_modulu", line, 1));
    assert!(message.contains("did you mean `bulk_modulus`?"), "{message}");
    // and the error's text leads with file:line:column
    let e = variant_of("case1.toml", "bulk_modulus = ", "bulk_modulu = ").unwrap_err().to_string();
    assert!(e.starts_with(&format!("bad.toml:{line}:1: key `water.bulk_modulu`")), "{e}");
}

#[test]
fn a_key_of_another_model_is_refused_by_the_schema() {
    // case 5's normal spring is linear_bonded: it has no unloading ratio
    let (key, _, _, message) = located(variant_of("case5.toml", "model = \"linear_bonded\"", "model = \"linear_bonded\"\nunloading_ratio = 4.0"));
    assert_eq!(key, "contact.normal.unloading_ratio");
    assert!(message.contains("unknown field `unloading_ratio`") && message.contains("model = \"linear_bonded\" takes `stiffness`"), "{message}");
    // a key the model needs and does not have
    let (key, _, _, message) = located(variant("friction = 0.5", "# no friction"));
    assert_eq!(key, "contact.tangential.friction");
    assert!(message.contains("missing field `friction`") && message.contains("model = \"coulomb\" requires"), "{message}");
    // a misspelt model
    let (key, _, _, message) = located(variant("model = \"hysteretic\"", "model = \"hysteretc\""));
    assert_eq!(key, "contact.normal.model");
    assert!(message.contains("did you mean `hysteretic`?"), "{message}");
    // a record's key under a sine motion
    let (key, _, _, message) = located(variant("frequency = 50.0", "frequency = 50.0\npeak = 3.0"));
    assert_eq!(key, "motion.peak");
    assert!(message.contains("unknown field `peak`"), "{message}");
}

#[test]
fn an_error_inside_an_inline_table_names_its_key_path() {
    let text = std::fs::read_to_string(cases_dir().join("paper/case2.toml")).unwrap();
    let a = text.find("[contact.normal]").unwrap();
    let b = text.find("[contact.tangential]").unwrap();
    let inline =
        text[..a].to_string() + "[contact]\nnormal = { model = \"hysteretic\", stiffness = 1.4e5, unloading_ratio = 4.0, stifness = 2.0 }\n" + &text[b..];
    let r = Case::from_toml(&inline, "bad.toml", &cases_dir().join("paper"));
    let (key, l, c, message) = located(r);
    let line = inline.lines().position(|l| l.starts_with("normal = {")).unwrap() + 1;
    assert_eq!(key, "contact.normal.stifness", "{message}");
    assert_eq!(l, line);
    assert_eq!(c, inline.lines().nth(line - 1).unwrap().find("stifness").unwrap() + 1);
}

#[test]
fn a_value_out_of_range_is_named_with_its_line() {
    let text = std::fs::read_to_string(cases_dir().join("paper/case2.toml")).unwrap();
    let line = text.lines().position(|l| l.starts_with("friction = ")).unwrap() + 1;
    let (key, l, c, message) = located(variant("friction = 0.5", "friction = 20.0"));
    assert_eq!((key.as_str(), l, c), ("contact.tangential.friction", line, 1));
    assert!(message.contains("[0, 10]"), "{message}");
}

#[test]
fn a_bad_case_leaves_an_existing_output_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let out = dir.join("keep.h5");
    std::fs::write(&out, b"previous results").unwrap();
    let base = cases_dir().join("paper");
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(base.join("case2.toml"))
        .unwrap()
        .replace("file = \"packing.toml\"", &format!("file = \"{}\"", base.join("packing.toml").display()));
    std::fs::write(&bad, text.replace("duration = 0.2 ", "duration = -0.2 ")).unwrap();
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), threads: 1, ..Default::default() };
    let err = sandquake_run::run(&bad, &opts, Default::default(), &mut sandquake_run::Silent).unwrap_err();
    assert!(err.to_string().contains("simulation.duration"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), b"previous results");
}

#[test]
fn convergence_reports_every_knob_against_the_finest_run() {
    use sandquake::case::{IntegratorName, PoreSolverName};
    let case = cases_dir().join("paper/case5.toml");
    let knobs = sandquake_run::convergence::Knobs {
        dts: vec![1e-6, 5e-7, 2.5e-7],
        integrators: vec![IntegratorName::VelocityVerlet, IntegratorName::SymplecticEuler],
        pore_solvers: vec![PoreSolverName::Explicit],
        rebuild_intervals: vec![],
        flow_intervals: vec![],
        horizon: 0.001,
        until: Some(0.002),
        sample_interval: 1e-4,
        reference_integrator: IntegratorName::VelocityVerlet,
    };
    let (rows, table) = sandquake_run::convergence::convergence(&case, &knobs).unwrap();
    assert_eq!(rows.len(), 6, "{table}"); // the reference + 2 + 3 (dry: no pore knobs)
    let err = |label: &str| rows.iter().find(|r| r.label == label).unwrap().position_error;
    // first order: symplectic Euler's error halves with dt; both fall with dt
    let (e1, e2) = (err("SymplecticEuler dt=1e-6"), err("SymplecticEuler dt=5e-7"));
    assert!(e1 > 1.5 * e2 && e2 > 0.0, "{table}");
    assert!(err("VelocityVerlet dt=1e-6") > err("VelocityVerlet dt=5e-7"), "{table}");
    assert!(sandquake_run::convergence::to_csv(&rows).lines().count() == 7);
}

#[test]
fn estimate_error_is_the_dt_against_dt_half_comparison_and_lands_in_the_output() {
    use sandquake::case::IntegratorName;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let out = dir.join("case1.h5");
    let case = cases_dir().join("paper/case1.toml");
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), until: Some(0.003), threads: 1, estimate_error: Some(0.002), ..Default::default() };
    sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let attr = |name: &str| f.attr(name).unwrap_or_else(|_| panic!("attribute {name}")).read_scalar::<f64>().unwrap();
    assert_eq!(attr("error_estimate_window_s"), 0.002);
    let (position, pressure, relative) = (attr("error_estimate_position"), attr("error_estimate_pressure"), attr("error_estimate_pressure_relative"));
    assert!(attr("error_estimate_porosity") >= 0.0 && attr("error_estimate_wall_time_s") > 0.0);
    // an honest, small, non-zero difference: dt = 1e-6 s moves grains by well under a
    // thousandth of a radius over 2 ms against dt/2, and the pressures by a few per cent
    assert!(position > 0.0 && position < 1e-3, "{position}");
    assert!(pressure > 0.0 && relative > 0.0 && relative < 0.5, "{pressure} N/m, {relative}");
    // the same comparison as `sandquake convergence` with dt/2 as its reference, to the bit
    let knobs = sandquake_run::convergence::Knobs {
        dts: vec![1e-6, 5e-7],
        integrators: vec![IntegratorName::VelocityVerlet],
        pore_solvers: vec![],
        rebuild_intervals: vec![],
        flow_intervals: vec![],
        horizon: 0.002,
        until: Some(0.002),
        sample_interval: 1e-4,
        reference_integrator: IntegratorName::VelocityVerlet,
    };
    let (rows, table) = sandquake_run::convergence::convergence(&case, &knobs).unwrap();
    let row = rows.iter().find(|r| r.label == "VelocityVerlet dt=1e-6").unwrap();
    assert_eq!(row.position_error, position, "{table}");
    assert_eq!(row.pressure_error, relative, "{table}");
    // a window that is no whole number of steps is snapped to one (the run and its dt/2 shadow
    // then end at the same time)
    let out2 = dir.join("case1_odd.h5");
    let opts = sandquake_run::RunOptions { output: Some(out2.clone()), until: Some(0.002), threads: 1, estimate_error: Some(0.0013334), ..Default::default() };
    sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let window = hdf5::File::open(&out2).unwrap().attr("error_estimate_window_s").unwrap().read_scalar::<f64>().unwrap();
    assert!((window - 1333.0e-6).abs() < 1e-15, "{window}");
}

#[test]
fn a_start_shorter_than_the_saturated_relaxation_is_refused_before_any_work() {
    // case 1 relaxes 0.02 s under buoyant weight before its pores close; a [start] that may
    // relax only 0.01 s could never end
    let start = "max_time = 1.0              # s of relaxation at most";
    expect_key(variant_of("case1.toml", start, "max_time = 0.01"), "start.max_time", "water.initial_relaxation");
    expect_key(variant_of("case1.toml", start, "max_time = 1.0\nunbalanced_force_ = 2.0"), "start.unbalanced_force_", "unknown field");
    expect_key(variant_of("case1.toml", "unbalanced_force = 1.0e-3", "unbalanced_force = 2.0"), "start.unbalanced_force", "got 2");
    expect_key(variant_of("case1.toml", start, "max_time = 1.0\nbound = 1e-3"), "start.bound", "unknown field");
}

#[test]
fn a_block_grid_outside_one_to_a_hundred_is_refused_naming_its_key() {
    let grid = |g: &str| variant("snapshot_interval = 0.01    # s between snapshots", &format!("snapshot_interval = 0.01\nblocks = {g}"));
    expect_key(grid("{ rows = 0, columns = 2 }"), "output.blocks.rows", "[1, 100]");
    expect_key(grid("{ rows = 3, columns = 101 }"), "output.blocks.columns", "[1, 100]");
    expect_key(grid("{ rows = 3, colums = 2 }"), "output.blocks.colums", "unknown field");
    assert!(grid("{ rows = 4, columns = 3 }").is_ok());
}

#[test]
fn an_unwritable_output_is_refused_before_the_packing_is_settled() {
    // a packing of its own (no cache yet) and a case on it, in a fresh directory
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let base = cases_dir().join("paper");
    let packing = std::fs::read_to_string(base.join("packing.toml")).unwrap();
    std::fs::write(dir.join("packing.toml"), packing).unwrap();
    std::fs::copy(base.join("case2.toml"), dir.join("case2.toml")).unwrap();
    for (out, want) in [(dir.join("missing/out.h5"), "does not exist"), (dir.to_path_buf(), "is a directory")] {
        let opts = sandquake_run::RunOptions { output: Some(out.clone()), threads: 1, ..Default::default() };
        let err = sandquake_run::run(&dir.join("case2.toml"), &opts, Default::default(), &mut sandquake_run::Silent).unwrap_err();
        match &err {
            sandquake::Error::Output { path, message } => {
                assert_eq!(path, &out.display().to_string());
                assert!(message.contains(want), "{message}");
            }
            other => panic!("expected an output error naming the output, got {other:?}"),
        }
    }
    // nothing was settled: no cache beside the packing
    assert!(!dir.join(".sandquake-cache").exists(), "the packing was settled before the output was checked");
}

#[test]
fn check_reads_a_packing_file_as_a_packing_file() {
    let text = sandquake_cli::check(&cases_dir().join("stress/packing_dense.toml"), &[]).unwrap();
    assert!(text.starts_with("packing file ") && text.contains(": ok"), "{text}");
    assert!(text.contains("192 (dense)") && text.contains("17 bottom particles"), "{text}");
    // and a bad one is refused naming its key
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    let good = std::fs::read_to_string(cases_dir().join("stress/packing_dense.toml")).unwrap();
    std::fs::write(&bad, good.replace("particles = 192", "particles = 192\ncolour = 3")).unwrap();
    match sandquake_cli::check(&bad, &[]) {
        Err(sandquake::Error::Case { key, .. }) => assert_eq!(key, "packing.colour"),
        other => panic!("expected a case error, got {other:?}"),
    }
}

#[test]
fn the_output_size_estimate_is_near_the_written_file_and_a_disk_too_small_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("case1.h5");
    let case = Case::from_path(&cases_dir().join("paper/case1.toml")).unwrap();
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), until: Some(0.02), threads: 1, ..Default::default() };
    sandquake_run::run(&cases_dir().join("paper/case1.toml"), &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let written = std::fs::metadata(&out).unwrap().len() as f64;
    let estimate = sandquake_io::preflight::estimated_output_bytes(&case, 0.02) as f64;
    eprintln!("case 1, 0.02 s: estimated {estimate:.0} B, written {written:.0} B");
    // an estimate for a disk check, from the case alone: within a factor of 1.5 either way
    assert!(estimate / written > 1.0 / 1.5 && estimate / written < 1.5, "{estimate} against {written}");
    let err = sandquake_io::preflight::check_output_space(&out, u64::MAX / 4).unwrap_err();
    assert!(err.to_string().contains("free some space") && err.to_string().contains("output.snapshot_interval"), "{err}");
    assert!(sandquake_io::preflight::check_output_space(&out, 1000).is_ok());
}

#[test]
fn a_missing_motion_record_is_refused_before_the_packing_is_settled() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let base = cases_dir().join("paper");
    std::fs::write(dir.join("packing.toml"), std::fs::read_to_string(base.join("packing.toml")).unwrap()).unwrap();
    let case = std::fs::read_to_string(base.join("case6.toml")).unwrap();
    let file = case.lines().find(|l| l.starts_with("file = ") && l.contains(".csv")).unwrap().to_string();
    std::fs::write(dir.join("case6.toml"), case.replace(&file, "file = \"missing.csv\"")).unwrap();
    let opts = sandquake_run::RunOptions { output: Some(dir.join("out.h5")), threads: 1, ..Default::default() };
    for err in [
        sandquake_run::run(&dir.join("case6.toml"), &opts, Default::default(), &mut sandquake_run::Silent).unwrap_err(),
        sandquake_cli::check(&dir.join("case6.toml"), &[]).unwrap_err(),
    ] {
        match &err {
            Error::Case { key, message, .. } => assert!(key == "motion.file" && message.contains("missing.csv"), "{key}: {message}"),
            other => panic!("expected a case error naming motion.file, got {other:?}"),
        }
    }
    assert!(!dir.join(".sandquake-cache").exists(), "the packing was settled before the motion was read");
    assert!(!dir.join("out.h5").exists());
}

/// `--set` on the shipped cases: a key set as if the file said so, the step switched either
/// way, and an error at the setting naming it (not a line of the file).
#[test]
fn an_override_sets_a_key_switches_the_step_and_an_error_names_it() {
    use sandquake::case::{Case, Override, StepSize};
    let set = |s: &str| Override::parse(s).unwrap();
    let dir = cases_dir();
    let auto = Case::from_path_with(&dir.join("paper/case2.toml"), &[set("simulation.dt=auto")]).unwrap();
    assert!(matches!(auto.checked.step, StepSize::Auto { safety } if safety == 0.5), "{:?}", auto.checked.step);
    let fixed = Case::from_path_with(&dir.join("stress/real_sand_dry.toml"), &[set("simulation.dt=5e-7")]).unwrap();
    assert_eq!(fixed.checked.step.fixed(), Some(5e-7));
    let shaken = Case::from_path_with(&dir.join("paper/case2.toml"), &[set("motion.amplitude=3.0"), set("output.layers=2")]).unwrap();
    assert!(matches!(shaken.file.motion, sandquake::case::MotionSection::Sine(ref s) if s.amplitude == 3.0));
    assert_eq!(shaken.file.output.layers, 2);
    assert_eq!(shaken.overrides.len(), 2);
    match Case::from_path_with(&dir.join("paper/case2.toml"), &[set("motion.amplitude=-3")]) {
        Err(sandquake::Error::Case { file, key, location, message }) => {
            assert_eq!(file, "--set motion.amplitude=-3");
            assert_eq!(key, "motion.amplitude");
            assert_eq!(location, None);
            assert!(message.contains(">= 0"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // an error elsewhere keeps the file's own line, though a setting added a line above it
    let text = std::fs::read_to_string(dir.join("paper/case2.toml")).unwrap().replace("frequency = 50.0", "frequency = -50.0");
    let line = text.lines().position(|l| l.starts_with("frequency")).unwrap() + 1;
    match Case::from_toml_with(&text, "case2.toml", &dir.join("paper"), &[set("simulation.allow_unstable=false"), set("motion.start=0.0")]) {
        Err(sandquake::Error::Case { file, key, location, .. }) => {
            assert_eq!((file.as_str(), key.as_str()), ("case2.toml", "motion.frequency"));
            assert_eq!(location.map(|l| l.line), Some(line), "the file's line of the key");
        }
        other => panic!("{other:?}"),
    }
}
