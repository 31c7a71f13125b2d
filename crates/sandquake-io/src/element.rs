//! The output file of an element test (schema in `docs/element-tests.md`): the cell's series,
//! the sample's preparation and what the test found, and the final state (the grains, the
//! cell, the contacts). Written whole at the end, to a temporary file beside the output that
//! then replaces it, so a run that fails leaves any earlier file as it was.

use crate::{beside, f64_attr, persist, string_attr, u64_attr, write_err};
use ndarray::{Array1, Array2};
use sandquake::case::element::ElementCase;
use sandquake::element::run::ElementRun;
use std::path::Path;

/// Writes the run's output to `path`: `steps_run` steps in `wall_time_s` s of wall time (a
/// sample from the cache took its preparation's steps before). With `checkpoint` (the run was
/// interrupted: [`sandquake::element::run::RunCheckpoint`] sealed) the file's `status` is "interrupted", its series
/// and final state are where the run stopped, and `/checkpoint/element` holds what `sandquake
/// resume` goes on from.
pub fn write_element_run(
    path: &Path,
    case: &ElementCase,
    run: &ElementRun,
    steps_run: u64,
    wall_time_s: f64,
    checkpoint: Option<&[u8]>,
) -> sandquake::Result<()> {
    let _writing = crate::Writing::start()?;
    let tmp = beside(path)?;
    let e = |err| write_err(path, err);
    let file = hdf5::File::create(tmp.path()).map_err(e)?;
    (|| -> hdf5::Result<()> {
        string_attr(&file, "case_toml", &case.text)?;
        let overrides: Vec<String> = case.overrides.iter().map(|o| o.to_string()).collect();
        string_attr(&file, "case_overrides", &overrides.join("\n"))?;
        string_attr(&file, "sandquake_version", sandquake::VERSION)?;
        string_attr(&file, "kind", "element_test")?;
        string_attr(&file, "status", if checkpoint.is_some() { "interrupted" } else { "finished" })?;
        let t = &run.test;
        let w = t.world();
        f64_attr(&file, "dt", t.dt())?;
        u64_attr(&file, "steps", w.step)?;
        u64_attr(&file, "steps_run", steps_run)?;
        f64_attr(&file, "time", w.time)?;
        f64_attr(&file, "wall_time_s", wall_time_s)?;
        let rate = if wall_time_s > 0.0 { w.particles.len() as f64 * steps_run as f64 / wall_time_s } else { 0.0 };
        f64_attr(&file, "particle_steps_per_s", rate)?;
        f64_attr(&file, "energy_error", t.energy_error())?;
        f64_attr(&file, "cell_work", t.cell_work())?;
        f64_attr(&file, "dissipated_energy", t.dissipated_energy())?;
        u64_attr(&file, "cell_flips", t.flips())?;
        let p = &run.prepared;
        f64_attr(&file, "preparation_friction", p.preparation_friction)?;
        f64_attr(&file, "compression_time", p.compression_time)?;
        f64_attr(&file, "equilibrium_time", p.equilibrium_time)?;
        f64_attr(&file, "void_ratio_prepared", p.void_ratio)?;
        f64_attr(&file, "mean_stress_prepared", p.mean_stress)?;
        f64_attr(&file, "unbalanced_force_prepared", p.unbalanced_force)?;
        f64_attr(&file, "coordination_prepared", p.coordination)?;
        let o = &run.outcome;
        f64_attr(&file, "sigma_v0", o.sigma_v0)?;
        f64_attr(&file, "cycles", o.cycles)?;
        f64_attr(&file, "cycles_to_ru", o.cycles_to_ru.unwrap_or(f64::NAN))?;
        f64_attr(&file, "cycles_to_strain", o.cycles_to_strain.unwrap_or(f64::NAN))?;
        f64_attr(&file, "max_inertial_number", o.max_inertial_number)?;
        u64_attr(&file, "fewest_steps_per_half_cycle", o.fewest_steps_per_half_cycle)?;
        string_attr(&file, "stopped", &o.stopped)?;
        if let Some(b) = &o.biaxial {
            f64_attr(&file, "lateral_stress", b.lateral_stress)?;
            f64_attr(&file, "lateral_error_mean", b.lateral_error_mean)?;
            f64_attr(&file, "lateral_error_mean_abs", b.lateral_error_mean_abs)?;
            f64_attr(&file, "peak_friction_angle", b.peak_friction_angle)?;
            f64_attr(&file, "peak_strain", b.peak_strain)?;
            f64_attr(&file, "critical_friction_angle", b.critical_friction_angle)?;
            f64_attr(&file, "critical_void_ratio", b.critical_void_ratio)?;
            f64_attr(&file, "critical_mean_stress", b.critical_mean_stress)?;
            f64_attr(&file, "critical_dilatancy", b.critical_dilatancy)?;
            f64_attr(&file, "max_dilatancy_angle", b.max_dilatancy_angle)?;
        }
        let g = file.create_group("series")?;
        let s = &run.samples;
        let col = |f: &dyn Fn(&sandquake::element::CellSample) -> f64| Array1::from(s.iter().map(f).collect::<Vec<_>>());
        let mat = |f: &dyn Fn(&sandquake::element::CellSample) -> [f64; 3]| {
            Array2::from_shape_vec((s.len(), 3), s.iter().flat_map(f).collect()).expect("three columns per sample")
        };
        g.new_dataset_builder().with_data(&col(&|x| x.time)).create("time")?;
        g.new_dataset_builder().with_data(&mat(&|x| x.stress)).create("cell_stress")?;
        g.new_dataset_builder().with_data(&mat(&|x| x.strain)).create("cell_strain")?;
        g.new_dataset_builder().with_data(&col(&|x| x.area)).create("cell_volume")?;
        g.new_dataset_builder().with_data(&col(&|x| x.void_ratio)).create("void_ratio")?;
        g.new_dataset_builder().with_data(&col(&|x| x.coordination)).create("coordination")?;
        g.new_dataset_builder().with_data(&col(&|x| x.unbalanced_force)).create("unbalanced_force")?;
        g.new_dataset_builder().with_data(&col(&|x| x.inertial_number)).create("inertial_number")?;
        // sealed water's pressure, or the pores' void-weighted mean excess pressure
        if let Some(modulus) = t.water().map(|w| w.modulus).or(t.network().map(|n| n.settings().bulk_modulus)) {
            g.new_dataset_builder().with_data(&col(&|x| x.pore_pressure)).create("pore_pressure")?;
            f64_attr(&file, "water_modulus", modulus)?;
        }
        if let Some(net) = t.network() {
            // the water's stress: the total stress is cell_stress plus this
            g.new_dataset_builder().with_data(&mat(&|x| x.water_stress)).create("water_stress")?;
            u64_attr(&file, "network_pores", net.pores() as u64)?;
            u64_attr(&file, "network_rebuilds", net.rebuilds)?;
            f64_attr(&file, "network_water_change", net.water_change())?;
            f64_attr(&file, "network_darcy_dissipation", net.darcy_dissipation())?;
        }
        // the final state: the grains, the cell's edges (columns), the contacts; the snapshots
        // the same, with the grains' velocities, named and laid out as a ground run's
        // (docs/output.md)
        let radius = &w.particles.radius;
        write_state(&file.create_group("final")?, &t.snapshot(), radius)?;
        if !run.snapshots.is_empty() {
            let g = file.create_group("snapshots")?;
            for (k, snap) in run.snapshots.iter().enumerate() {
                let s = g.create_group(&format!("{k:06}"))?;
                crate::f64_attr(&s, "time", snap.time)?;
                write_state(&s, snap, radius)?;
                s.new_dataset_builder().with_data(&two_columns(&snap.velocity)).create("velocity")?;
                s.new_dataset_builder().with_data(&Array1::from(snap.angular_velocity.clone())).create("angular_velocity")?;
                s.new_dataset_builder().with_data(&Array1::from(vec![0u8; radius.len()])).create("role")?;
            }
        }
        if let Some(bytes) = checkpoint {
            file.create_group("checkpoint")?.new_dataset_builder().with_data(&Array1::from(bytes.to_vec())).create("element")?;
        }
        file.flush()
    })()
    .map_err(e)?;
    drop(file);
    persist(tmp, path)
}

/// N x 2 rows of `v`.
fn two_columns(v: &[[f64; 2]]) -> Array2<f64> {
    Array2::from_shape_vec((v.len(), 2), v.iter().flatten().copied().collect()).expect("two columns")
}

/// Writes into `g` the grains of `snap` (`position`, and `radius`, m), its cell (`cell`, the
/// edges as columns, m) and its contacts (`contact_i`, `contact_j`, `contact_image` in cell
/// periods, `normal_force`, `tangential_force`, N).
fn write_state(g: &hdf5::Group, snap: &sandquake::element::CellSnapshot, radius: &[f64]) -> hdf5::Result<()> {
    g.new_dataset_builder().with_data(&two_columns(&snap.position)).create("position")?;
    g.new_dataset_builder().with_data(&Array1::from(radius.to_vec())).create("radius")?;
    g.new_dataset_builder().with_data(&Array2::from_shape_vec((2, 2), snap.cell.to_vec()).expect("2 x 2")).create("cell")?;
    g.new_dataset_builder().with_data(&Array1::from(snap.contact_i.clone())).create("contact_i")?;
    g.new_dataset_builder().with_data(&Array1::from(snap.contact_j.clone())).create("contact_j")?;
    let images = snap.contact_image.iter().flat_map(|m| [m[0] as i32, m[1] as i32]).collect();
    g.new_dataset_builder().with_data(&Array2::from_shape_vec((snap.contact_image.len(), 2), images).expect("2")).create("contact_image")?;
    g.new_dataset_builder().with_data(&Array1::from(snap.normal_force.clone())).create("normal_force")?;
    g.new_dataset_builder().with_data(&Array1::from(snap.tangential_force.clone())).create("tangential_force")?;
    Ok(())
}

/// Where the prepared sample of the element case at `case_path` is cached: next to the case in
/// `.sandquake-cache/`, named by the case's stem and the hash of what makes its sample
/// ([`sandquake::element::run::sample_key_text`]) and of the source that makes it.
pub fn sample_cache_path(case_path: &Path, case: &ElementCase) -> std::path::PathBuf {
    let text = sandquake::element::run::sample_key_text(case);
    let key = sandquake::codec::checksum(format!("{}\n{text}", sandquake::SOURCE_HASH).as_bytes());
    crate::directory_of(case_path).join(".sandquake-cache").join(format!("sample-{key:016x}.cbor"))
}

/// The cached sample at `path`, on `threads` threads; none when there is none or it cannot be
/// read (a damaged file, another build's), and the caller makes it afresh.
pub fn load_sample(path: &Path, threads: usize) -> Option<(sandquake::element::ElementTest, sandquake::element::sample::Prepared)> {
    let bytes = std::fs::read(path).ok()?;
    let (prepared, state): (sandquake::element::sample::Prepared, Vec<u8>) = sandquake::codec::from_cbor(&bytes, "a cached sample").ok()?;
    let test = sandquake::element::ElementTest::restore(&state, threads).ok()?;
    Some((test, prepared))
}

/// Keeps the sample `test` made as `prepared` at `path` (written beside and moved in place, so
/// two runs making the same sample do not collide).
pub fn store_sample(path: &Path, test: &sandquake::element::ElementTest, prepared: &sandquake::element::sample::Prepared) -> sandquake::Result<()> {
    let dir = crate::directory_of(path);
    std::fs::create_dir_all(dir)
        .map_err(|e| sandquake::Error::Output { path: dir.display().to_string(), message: format!("cannot create the cache directory: {e}") })?;
    let bytes = sandquake::codec::to_cbor(&(prepared, test.checkpoint()?))?;
    let tmp = beside(path)?;
    std::fs::write(tmp.path(), bytes).map_err(|e| write_err(path, e))?;
    persist(tmp, path)
}

/// Whether the HDF5 file at `path` is an element test's output (its `kind` attribute).
pub fn is_element_output(path: &Path) -> bool {
    let Ok(file) = hdf5::File::open(path) else { return false };
    file.attr("kind").and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>()).map(|k| k.as_str() == "element_test").unwrap_or(false)
}

/// The case text (`case_toml`, overrides applied) and the checkpoint of the interrupted element
/// run whose output is `path`.
pub fn read_element_checkpoint(path: &Path) -> sandquake::Result<(String, sandquake::element::run::RunCheckpoint)> {
    let e = |err: hdf5::Error| sandquake::Error::Checkpoint(format!("{}: {err}", path.display()));
    let file = hdf5::File::open(path).map_err(e)?;
    let text: hdf5::types::VarLenUnicode = file.attr("case_toml").and_then(|a| a.read_scalar()).map_err(e)?;
    let Ok(data) = file.dataset("checkpoint/element") else {
        return Err(sandquake::Error::Checkpoint(format!(
            "{}: no checkpoint in the file: the element test ran to its end (an interrupted one keeps a checkpoint to resume from)",
            path.display()
        )));
    };
    let bytes: Vec<u8> = data.read_raw().map_err(e)?;
    let inner = sandquake::codec::unseal(&bytes)?;
    let checkpoint: sandquake::element::run::RunCheckpoint = sandquake::codec::from_cbor(inner, "an element run's checkpoint")?;
    Ok((text.as_str().to_string(), checkpoint))
}
