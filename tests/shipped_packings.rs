//! The settled packings ship with the repository, so that a fresh clone's first `check` or run
//! of a ground reads its packing instead of settling it (minutes for 10,000 grains). Each is the
//! packing cache's own file (`cases/*/.sandquake-cache/NAME-KEY.h5`), whose key hashes the
//! packing file's settings and the settling algorithm's version: a changed setting or algorithm
//! names another file, which the first use settles and which must then be committed.
//! - every packing file under `cases/` has the file of its current key tracked by git, and no
//!   other key of the same name is tracked (a stale one);
//! - the shipped state is what settling makes now: the paper's packing (239 grains) and the
//!   2,000-grain loose ground's, settled afresh, bit for bit (the 10,000-grain ones run the
//!   same code on more grains).

use sandquake::case::parse_packing_file;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap()
}

/// Every packing file under cases/ (a TOML file with a [settle] table), with its settings.
fn packing_files() -> Vec<(PathBuf, sandquake::case::PackingFile)> {
    let mut out = Vec::new();
    let mut dirs = vec![repo().join("cases")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                if !p.file_name().unwrap().to_string_lossy().starts_with('.') {
                    dirs.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "toml") {
                let text = std::fs::read_to_string(&p).unwrap();
                if text.lines().any(|l| l.trim_start().starts_with("[settle]")) {
                    let spec = parse_packing_file(&text, &p.display().to_string()).unwrap();
                    out.push((p, spec));
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn tracked(dir: &Path) -> Vec<String> {
    let o = Command::new("git")
        .arg("-C")
        .arg(repo())
        .args(["ls-files", "--"])
        .arg(dir)
        .output()
        .expect("git, to list the tracked files (the tests run in a git checkout)");
    assert!(o.status.success(), "git ls-files: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap().lines().map(|l| repo().join(l).display().to_string()).collect()
}

#[test]
fn every_packing_file_ships_the_settled_state_of_its_current_key_and_no_stale_one() {
    let packings = packing_files();
    assert!(packings.len() >= 7, "found {} packing files", packings.len());
    for (path, spec) in &packings {
        let cache = sandquake_io::packing_cache::packing_cache_path(path, spec);
        let files = tracked(cache.parent().unwrap());
        assert!(
            files.contains(&cache.display().to_string()),
            "{}: its settled state {} is not in the repository (a packing setting or the settling algorithm changed): run `sandquake check` on a case of it and commit the file",
            path.display(),
            cache.display()
        );
        let prefix = format!("{}-", spec.packing.name);
        let stale: Vec<&String> =
            files.iter().filter(|f| Path::new(f).file_name().unwrap().to_string_lossy().starts_with(&prefix) && **f != cache.display().to_string()).collect();
        assert!(stale.is_empty(), "{}: stale settled states tracked beside the current one: {stale:?} (git rm them)", path.display());
    }
}

/// (The shipped files were made on Linux on x86-64: the radii's log-normal draw goes through the
/// platform's exp, ln and cos, which another maths library may round otherwise.)
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
#[test]
fn a_shipped_packing_is_what_settling_makes_now() {
    for name in ["paper/packing.toml", "ground/packing_small_loose.toml"] {
        let path = repo().join("cases").join(name);
        let spec = parse_packing_file(&std::fs::read_to_string(&path).unwrap(), name).unwrap();
        let (shipped, key) = sandquake_io::read_packing(&sandquake_io::packing_cache::packing_cache_path(&path, &spec)).unwrap();
        assert_eq!(key, sandquake::packing::cache_key(&spec));
        let now = sandquake::settle::settle(&spec, 2, |_, _| {}).unwrap();
        assert!(
            now == shipped,
            "{name}: settling now gives another state than the shipped one: bump PACKING_ALGORITHM_VERSION where the settling changed, and commit the new file"
        );
    }
}
