//! The cache of settled packings: one HDF5 file per packing file and settings hash, next to the
//! packing file in `.sandquake-cache/`. A case naming a packing reuses the settled state; a
//! change of any packing setting (or of the packing algorithm) changes the key and rebuilds it.

use crate::{read_err, string_attr, write_err};
use hdf5::types::VarLenUnicode;
use ndarray::{Array1, Array2};
use sandquake::case::Case;
use sandquake::packing::{self, PackingState, Role};
use sandquake::{Error, Result, Vec2};
use std::path::{Path, PathBuf};

/// Writes a packing state to `path`, with its key.
pub fn write_packing(path: &Path, state: &PackingState, key: &str, spec_toml: &str) -> Result<()> {
    let n = state.len();
    // a name of its own (tempfile), so concurrent settles of the same packing do not collide
    let tmp = crate::beside(path)?;
    (|| -> hdf5::Result<()> {
        let f = hdf5::File::create(tmp.path())?;
        string_attr(&f, "key", key)?;
        string_attr(&f, "packing_toml", spec_toml)?;
        let pos = Array2::from_shape_fn((n, 2), |(i, c)| state.position[i][c]);
        let vel = Array2::from_shape_fn((n, 2), |(i, c)| state.velocity[i][c]);
        f.new_dataset_builder().with_data(&pos).create("position")?;
        f.new_dataset_builder().with_data(&vel).create("velocity")?;
        f.new_dataset_builder().with_data(&Array1::from(state.angular_velocity.clone())).create("angular_velocity")?;
        f.new_dataset_builder().with_data(&Array1::from(state.radius.clone())).create("radius")?;
        let roles: Vec<u8> = state.role.iter().map(|r| *r as u8).collect();
        f.new_dataset_builder().with_data(&Array1::from(roles)).create("role")?;
        f.flush()
    })()
    .map_err(|e| write_err(path, e))?;
    crate::persist(tmp, path)
}

/// Reads a packing state and its key.
pub fn read_packing(path: &Path) -> Result<(PackingState, String)> {
    (|| -> hdf5::Result<(PackingState, String)> {
        let f = hdf5::File::open(path)?;
        let key: VarLenUnicode = f.attr("key")?.read_scalar()?;
        let pos: Array2<f64> = f.dataset("position")?.read_2d()?;
        let vel: Array2<f64> = f.dataset("velocity")?.read_2d()?;
        let ang: Vec<f64> = f.dataset("angular_velocity")?.read_raw()?;
        let rad: Vec<f64> = f.dataset("radius")?.read_raw()?;
        let role: Vec<u8> = f.dataset("role")?.read_raw()?;
        let n = rad.len();
        let role = role.iter().map(|c| Role::from_code(*c).ok_or_else(|| hdf5::Error::from("bad role code"))).collect::<hdf5::Result<Vec<_>>>()?;
        Ok((
            PackingState {
                position: (0..n).map(|i| Vec2::new(pos[[i, 0]], pos[[i, 1]])).collect(),
                velocity: (0..n).map(|i| Vec2::new(vel[[i, 0]], vel[[i, 1]])).collect(),
                angular_velocity: ang,
                radius: rad,
                role,
            },
            key.as_str().to_string(),
        ))
    })()
    .map_err(|e| read_err(path, e))
}

/// Where the settled state of a case's packing is cached.
pub fn cache_path(case: &Case) -> PathBuf {
    packing_cache_path(&case.packing_path, &case.packing)
}

/// Where the settled state of the packing file at `packing_path` is cached.
pub fn packing_cache_path(packing_path: &Path, packing: &sandquake::case::PackingFile) -> PathBuf {
    let dir = packing_path.parent().map(Path::to_path_buf).unwrap_or_default().join(".sandquake-cache");
    dir.join(format!("{}-{}.h5", packing.packing.name, packing::cache_key(packing)))
}

/// The settled packing of a case: from the cache when its key matches, otherwise dropped and
/// settled now and saved. Returns the state and whether it was built now.
pub fn load_or_settle(case: &Case, threads: usize, progress: impl FnMut(f64, f64)) -> Result<(PackingState, bool)> {
    let path = cache_path(case);
    let key = packing::cache_key(&case.packing);
    if path.exists() {
        if let Ok((state, k)) = read_packing(&path) {
            if k == key {
                return Ok((state, false));
            }
        }
    }
    let state = sandquake::settle::settle(&case.packing, threads, progress)?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::Output { path: dir.display().to_string(), message: format!("cannot create cache directory: {e}") })?;
    }
    let spec_toml = toml::to_string(&case.packing).unwrap_or_default();
    write_packing(&path, &state, &key, &spec_toml)?;
    Ok((state, true))
}
