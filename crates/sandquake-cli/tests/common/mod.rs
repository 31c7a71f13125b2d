//! What the restart tests share: the paper's case files, an output's status, and the
//! comparison of two output files bit for bit.

#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};

pub fn case(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/paper").join(name)
}

/// Every dataset under `group` (recursively), by path.
pub fn datasets(g: &hdf5::Group, prefix: &str, out: &mut Vec<String>) {
    for name in g.member_names().unwrap() {
        let path = format!("{prefix}/{name}");
        if let Ok(sub) = g.group(&name) {
            datasets(&sub, &path, out);
        } else {
            out.push(path);
        }
    }
}

/// The series and snapshots of the two files are the same, bit for bit (integers compared
/// through f64, exact for the u8 and u32 datasets); so are the snapshots' attributes.
pub fn assert_same_output(a: &Path, b: &Path) {
    let (fa, fb) = (hdf5::File::open(a).unwrap(), hdf5::File::open(b).unwrap());
    for top in ["series", "snapshots"] {
        let (mut na, mut nb) = (Vec::new(), Vec::new());
        datasets(&fa.group(top).unwrap(), top, &mut na);
        datasets(&fb.group(top).unwrap(), top, &mut nb);
        assert_eq!(na, nb, "{top}: the files hold different datasets");
        for name in &na {
            let x: Vec<f64> = fa.dataset(name).unwrap().read_raw().unwrap();
            let y: Vec<f64> = fb.dataset(name).unwrap().read_raw().unwrap();
            assert_eq!(x.len(), y.len(), "{name}: {} against {} values", x.len(), y.len());
            if let Some(k) = x.iter().zip(&y).position(|(u, v)| u.to_bits() != v.to_bits()) {
                panic!("{name}: value {k} differs: {} against {}", x[k], y[k]);
            }
        }
    }
    let snaps = fa.group("snapshots").unwrap();
    for name in snaps.member_names().unwrap() {
        for attr in ["time", "step", "ground_displacement"] {
            let x: f64 = snaps.group(&name).unwrap().attr(attr).unwrap().read_scalar().unwrap();
            let y: f64 = fb.group("snapshots").unwrap().group(&name).unwrap().attr(attr).unwrap().read_scalar().unwrap();
            assert_eq!(x.to_bits(), y.to_bits(), "snapshot {name}: {attr}");
        }
    }
}

pub fn status(path: &Path) -> String {
    let f = hdf5::File::open(path).unwrap();
    f.attr("status").unwrap().read_scalar::<hdf5::types::VarLenUnicode>().unwrap().as_str().to_string()
}

/// Waits until the output a spawned run writes at `path` has grown past `bytes` (its first
/// samples are in it); fails after two minutes.
pub fn wait_for_output(path: &Path, bytes: u64) {
    let t0 = std::time::Instant::now();
    while !std::fs::metadata(path).map(|m| m.len() > bytes).unwrap_or(false) {
        assert!(t0.elapsed() < std::time::Duration::from_secs(120), "no output after 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}
