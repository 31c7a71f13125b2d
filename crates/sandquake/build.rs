//! Gives the core a hash of its own source (`SANDQUAKE_SOURCE_HASH`): a checkpoint names the
//! source it was written by, and resumes only with the same (a state whose meaning changed with
//! the code must not be read as if it had not). Every `.rs` file under `src/` counts, by its
//! path relative to the crate (with `/`) and its bytes; an untracked scratch file there counts
//! too.

use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
    for e in entries {
        let p = e.unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display())).path();
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    collect(&root.join("src"), &mut files);
    let mut named: Vec<(String, PathBuf)> =
        files.into_iter().map(|p| (p.strip_prefix(&root).expect("under the crate").to_string_lossy().replace('\\', "/"), p)).collect();
    named.sort();
    // XXH3-64 over each file's relative path, a zero byte and its contents, in path order
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for (name, path) in &named {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        h.update(name.as_bytes());
        h.update(&[0]);
        h.update(&bytes);
    }
    let h = h.digest();
    println!("cargo:rustc-env=SANDQUAKE_SOURCE_HASH={h:016x}");
    println!("cargo:rerun-if-changed=src");
}
