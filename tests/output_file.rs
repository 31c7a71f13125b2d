//! The HDF5 output: its schema (docs/output.md), and a readable file after a blow-up.

use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};

fn paper(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../cases/paper/{name}"))
}

/// A fresh temporary directory (removed when the test ends) and `name` in it.
fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    (dir, path)
}

fn attr_str(f: &hdf5::File, name: &str) -> String {
    let v: VarLenUnicode = f.attr(name).unwrap().read_scalar().unwrap();
    v.as_str().to_string()
}

#[test]
fn output_has_the_documented_schema() {
    let (_dir_out, out) = tmp("schema.h5");
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), until: Some(0.02), threads: 1, ..Default::default() };
    let report = sandquake_run::run(&paper("case2.toml"), &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    assert_eq!(report.steps, 20_000);
    let f = hdf5::File::open(&out).unwrap();
    assert!(attr_str(&f, "case_toml").contains("[contact.normal]"));
    assert_eq!(attr_str(&f, "sandquake_version"), sandquake::VERSION);
    assert_eq!(attr_str(&f, "status"), "complete");
    assert_eq!(f.attr("dt").unwrap().read_scalar::<f64>().unwrap(), 1.0e-6);
    assert_eq!(f.attr("steps").unwrap().read_scalar::<u64>().unwrap(), 20_000);
    assert!(f.attr("wall_time_s").unwrap().read_scalar::<f64>().unwrap() > 0.0);
    // 0.02 s at 1e-4 s: 201 samples including t = 0
    let t: Vec<f64> = f.dataset("series/time").unwrap().read_raw().unwrap();
    assert_eq!(t.len(), 201);
    assert!((t[200] - 0.02).abs() < 1e-12 && t[0] == 0.0);
    for name in ["input_acceleration", "porosity", "kinetic_energy", "coordination_number", "mean_normal_force"] {
        let d = f.dataset(&format!("series/{name}")).unwrap();
        assert_eq!(d.shape(), vec![201], "{name}");
    }
    assert_eq!(f.dataset("series/block_porosity").unwrap().shape(), vec![201, 6]);
    let a: Vec<f64> = f.dataset("series/input_acceleration").unwrap().read_raw().unwrap();
    let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak > 17.0 && peak < 19.0, "sine input peak {peak}");
    // snapshots at 0, 0.01 and the end (0.02)
    let snaps = f.group("snapshots").unwrap().member_names().unwrap();
    assert_eq!(snaps, vec!["000000", "000001", "000002"]);
    let s = f.group("snapshots/000001").unwrap();
    assert!((s.attr("time").unwrap().read_scalar::<f64>().unwrap() - 0.01).abs() < 1e-12);
    let n = 192 + 47;
    assert_eq!(s.dataset("position").unwrap().shape(), vec![n, 2]);
    assert_eq!(s.dataset("velocity").unwrap().shape(), vec![n, 2]);
    for name in ["angular_velocity", "radius", "role"] {
        assert_eq!(s.dataset(name).unwrap().shape(), vec![n], "{name}");
    }
    let ci: Vec<u32> = s.dataset("contact_i").unwrap().read_raw().unwrap();
    let cj: Vec<u32> = s.dataset("contact_j").unwrap().read_raw().unwrap();
    let fnorm: Vec<f64> = s.dataset("normal_force").unwrap().read_raw().unwrap();
    let ft: Vec<f64> = s.dataset("tangential_force").unwrap().read_raw().unwrap();
    assert!(ci.len() > 100 && ci.len() == cj.len() && ci.len() == fnorm.len() && ci.len() == ft.len());
    assert!(ci.iter().zip(&cj).all(|(i, j)| i < j && (*j as usize) < n));
    assert!(fnorm.iter().all(|f| *f > 0.0));
}

#[test]
fn a_blown_up_run_leaves_a_readable_file_with_the_diagnosis() {
    let (_dir_dir, dir) = tmp("blowup");
    std::fs::create_dir_all(&dir).unwrap();
    let case = dir.join("unstable.toml");
    let text = std::fs::read_to_string(paper("case2.toml"))
        .unwrap()
        .replace("file = \"packing.toml\"", &format!("file = \"{}\"", paper("packing.toml").display()))
        .replace("dt = 1.0e-6 ", "dt = 6.0e-6\nallow_unstable = true ");
    // without the equilibrium start, whose relaxation at this step would blow up before the
    // run (and its file) begins
    let start = text.find("[start]").unwrap();
    let end = start + text[start..].find("[motion]").unwrap();
    let text = format!("{}{}", &text[..start], &text[end..]);
    std::fs::write(&case, text).unwrap();
    let out = dir.join("unstable.h5");
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), threads: 1, ..Default::default() };
    let err = sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap_err();
    assert!(matches!(err, sandquake::Error::BlowUp { .. }), "{err}");
    let f = hdf5::File::open(&out).unwrap();
    assert_eq!(attr_str(&f, "status"), "blown_up");
    let msg = attr_str(&f, "error");
    assert!(msg.contains("step") && msg.contains("particle"), "{msg}");
    let steps = f.attr("steps").unwrap().read_scalar::<u64>().unwrap();
    assert!(steps < 200_000 / 6);
    let t: Vec<f64> = f.dataset("series/time").unwrap().read_raw().unwrap();
    assert!(!t.is_empty());
    assert!(f.group("snapshots").unwrap().member_names().unwrap().len() >= 2, "start and the failing state");
}

#[test]
fn saturated_output_has_the_pore_datasets_and_a_closed_water_balance() {
    let (_dir_out, out) = tmp("saturated.h5");
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), until: Some(0.01), threads: 1, ..Default::default() };
    sandquake_run::run(&paper("case1.toml"), &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let t: Vec<f64> = f.dataset("series/time").unwrap().read_raw().unwrap();
    assert_eq!(f.dataset("series/block_excess_pore_pressure").unwrap().shape(), vec![t.len(), 6]);
    let water: Vec<f64> = f.dataset("series/total_water").unwrap().read_raw().unwrap();
    let outflow: Vec<f64> = f.dataset("series/water_outflow").unwrap().read_raw().unwrap();
    let umax: Vec<f64> = f.dataset("series/max_excess_pore_pressure").unwrap().read_raw().unwrap();
    assert_eq!((water.len(), outflow.len(), umax.len()), (t.len(), t.len(), t.len()));
    for k in 0..t.len() {
        assert!((water[k] + outflow[k] - water[0]).abs() < 1e-12 * water[0], "water balance at sample {k}");
    }
    assert!(f.attr("pore_rebuilds").unwrap().read_scalar::<u64>().unwrap() >= 10);
    // the water's work on the open gaps is written and, booked, closes the energy balance
    let gap_work = f.attr("pore_gap_work").unwrap().read_scalar::<f64>().unwrap();
    let residual = f.attr("energy_residual_relative").unwrap().read_scalar::<f64>().unwrap();
    assert!(gap_work != 0.0 && gap_work.is_finite() && residual.abs() < 1e-3, "gap work {gap_work:e}, residual {residual:e}");
    let s = f.group("snapshots/000001").unwrap();
    let area: Vec<f64> = s.dataset("pore_area").unwrap().read_raw().unwrap();
    let p = area.len();
    assert!(p > 100 && area.iter().all(|a| *a > 0.0));
    for name in ["pore_water", "pore_pressure"] {
        assert_eq!(s.dataset(name).unwrap().shape(), vec![p], "{name}");
    }
    assert_eq!(s.dataset("pore_centroid").unwrap().shape(), vec![p, 2]);
    let offsets: Vec<u32> = s.dataset("pore_polygon_offsets").unwrap().read_raw().unwrap();
    let vertices: Vec<u32> = s.dataset("pore_polygon_vertices").unwrap().read_raw().unwrap();
    assert_eq!(offsets.len(), p + 1);
    assert_eq!(*offsets.last().unwrap() as usize, vertices.len());
    assert!(offsets.windows(2).all(|w| w[1] >= w[0] + 3), "every pore has at least three corners");
    // a dry run has none of them
    let (_dir_dry, dry) = tmp("dry.h5");
    let opts = sandquake_run::RunOptions { output: Some(dry.clone()), until: Some(0.001), threads: 1, ..Default::default() };
    sandquake_run::run(&paper("case2.toml"), &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let f = hdf5::File::open(&dry).unwrap();
    assert!(f.dataset("series/total_water").is_err() && f.dataset("snapshots/000000/pore_area").is_err());
}

#[test]
fn a_configured_block_grid_writes_one_column_per_block_and_the_blocks_tile_the_ground() {
    let (dir, out) = tmp("blocks.h5");
    let text =
        std::fs::read_to_string(paper("case1.toml")).unwrap().replace("file = \"packing.toml\"", &format!("file = \"{}\"", paper("packing.toml").display()));
    let case = dir.path().join("blocks.toml");
    std::fs::write(&case, text.replace("[output]\n", "[output]\nblocks = { rows = 4, columns = 3 } # twelve blocks\n")).unwrap();
    let opts = sandquake_run::RunOptions { output: Some(out.clone()), until: Some(0.005), threads: 1, ..Default::default() };
    sandquake_run::run(&case, &opts, Default::default(), &mut sandquake_run::Silent).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let g = f.group("series").unwrap();
    assert_eq!((g.attr("block_rows").unwrap().read_scalar::<u64>().unwrap(), g.attr("block_columns").unwrap().read_scalar::<u64>().unwrap()), (4, 3));
    let porosity: Vec<f64> = f.dataset("series/porosity").unwrap().read_raw().unwrap();
    let blocks = f.dataset("series/block_porosity").unwrap();
    assert_eq!(blocks.shape(), vec![porosity.len(), 12]);
    assert_eq!(f.dataset("series/block_excess_pore_pressure").unwrap().shape(), vec![porosity.len(), 12]);
    // twelve blocks of equal area tile the region: their mean porosity is the whole region's
    let b: Vec<f64> = blocks.read_raw().unwrap();
    for (t, n) in porosity.iter().enumerate() {
        let mean = b[12 * t..12 * (t + 1)].iter().sum::<f64>() / 12.0;
        assert!((mean - n).abs() < 1e-12, "sample {t}: blocks {mean} against the region {n}");
    }
}
