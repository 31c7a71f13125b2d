//! Checkpoints in an HDF5 file (`/checkpoint`): two slots, written in turn, so a checkpoint torn
//! by a crash mid-write is never the only one. Each slot holds the simulation's sealed state
//! ([`sandquake::Simulation::checkpoint`]) as `state_K` and the run driver's sealed plan as
//! `run_K` (u8 datasets), with attributes `step`, `time` (s), `bytes` and `complete` (1 once
//! both are written and flushed). The latest complete slot whose check sums match is the one
//! read.

use crate::{locked_by_another, read_err, scalar_attr, write_err};
use sandquake::codec::unseal;
use sandquake::{Error, Result};
use std::path::Path;

const GROUP: &str = "checkpoint";
/// Chunk of the slots' datasets, bytes.
const CHUNK: usize = 1 << 18;

/// One stored checkpoint: the simulation's sealed state and the run's sealed plan (empty for a
/// checkpoint saved alone, [`save_file`]).
#[derive(Debug, Clone)]
pub struct Stored {
    pub state: Vec<u8>,
    pub run: Vec<u8>,
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    /// The horizon of a simulation saved alone, s (its `run()`'s default end).
    pub duration: Option<f64>,
    /// Why later slots were passed over (torn, damaged): empty when this is the latest.
    pub skipped: Vec<String>,
}

fn slot_meta(g: &hdf5::Group, k: usize) -> Option<(u64, bool)> {
    let ds = g.dataset(&format!("state_{k}")).ok()?;
    let step = ds.attr("step").ok()?.read_scalar::<u64>().ok()?;
    let complete = ds.attr("complete").ok()?.read_scalar::<u8>().ok()? == 1;
    Some((step, complete))
}

/// The complete slots, as (step, slot), latest first.
fn complete_slots(g: &hdf5::Group) -> Vec<(u64, usize)> {
    let mut slots: Vec<(u64, usize)> = (0..2).filter_map(|k| slot_meta(g, k).filter(|m| m.1).map(|m| (m.0, k))).collect();
    slots.sort_by(|a, b| b.cmp(a));
    slots
}

fn write_bytes(g: &hdf5::Group, name: &str, bytes: &[u8]) -> hdf5::Result<hdf5::Dataset> {
    let ds = match g.dataset(name) {
        Ok(ds) => ds,
        Err(_) => g.new_dataset::<u8>().shape((0..,)).chunk((CHUNK,)).create(name)?,
    };
    ds.resize((bytes.len(),))?;
    if !bytes.is_empty() {
        ds.write_raw(bytes)?;
    }
    Ok(ds)
}

/// Flushes `file` and asks the system to put what was written on the disk (an HDF5 flush
/// alone leaves it in the page cache, in any order).
fn flush_to_disk(file: &hdf5::File, path: &Path) -> hdf5::Result<()> {
    file.flush()?;
    std::fs::File::open(path).and_then(|f| f.sync_data()).map_err(|e| hdf5::Error::from(format!("cannot sync {}: {e}", path.display())))
}

/// Writes a checkpoint into `file`, into the slot not holding the latest complete one: the slot
/// is marked incomplete and put on the disk, written and put on the disk, then marked complete
/// and put on the disk.
pub fn write(file: &hdf5::File, path: &Path, state: &[u8], run: &[u8], step: u64, time: f64) -> Result<()> {
    let _writing = crate::Writing::start()?;
    (|| -> hdf5::Result<()> {
        let g = match file.group(GROUP) {
            Ok(g) => g,
            Err(_) => file.create_group(GROUP)?,
        };
        let k = match complete_slots(&g).first() {
            Some(&(_, latest)) => 1 - latest,
            None => 0,
        };
        if let Ok(ds) = g.dataset(&format!("state_{k}")) {
            scalar_attr(&ds, "complete", &0u8)?;
            flush_to_disk(file, path)?;
        }
        let ds = write_bytes(&g, &format!("state_{k}"), state)?;
        write_bytes(&g, &format!("run_{k}"), run)?;
        scalar_attr(&ds, "step", &step)?;
        scalar_attr(&ds, "time", &time)?;
        scalar_attr(&ds, "bytes", &(state.len() as u64))?;
        flush_to_disk(file, path)?;
        scalar_attr(&ds, "complete", &1u8)?;
        flush_to_disk(file, path)
    })()
    .map_err(|e| write_err(path, e))
}

/// Marks every complete slot of a checkpoint later than `step` incomplete: the one a run
/// resumes from is then the latest, and the next checkpoint goes into the other slot, never
/// over it (a later slot was passed over as torn or damaged, and the output has been cut back
/// to `step` anyway).
pub fn drop_newer(file: &hdf5::File, path: &Path, step: u64) -> Result<()> {
    let _writing = crate::Writing::start()?;
    (|| -> hdf5::Result<()> {
        let Ok(g) = file.group(GROUP) else { return Ok(()) };
        for k in 0..2 {
            if slot_meta(&g, k).is_some_and(|(s, complete)| complete && s > step) {
                let ds = g.dataset(&format!("state_{k}"))?;
                scalar_attr(&ds, "complete", &0u8)?;
            }
        }
        flush_to_disk(file, path)
    })()
    .map_err(|e| write_err(path, e))
}

/// The latest complete checkpoint in `file` whose check sums match, with why later ones were
/// passed over (`Stored::skipped`); when there is none, why each slot was (empty: the file has
/// no complete slot).
fn read_latest(file: &hdf5::File) -> std::result::Result<Stored, Vec<String>> {
    let mut skipped = Vec::new();
    let Ok(g) = file.group(GROUP) else { return Err(skipped) };
    for (step, k) in complete_slots(&g) {
        let read = || -> std::result::Result<Stored, String> {
            let ds = g.dataset(&format!("state_{k}")).map_err(|e| e.to_string())?;
            let state: Vec<u8> = ds.read_raw().map_err(|e| e.to_string())?;
            let run: Vec<u8> = g.dataset(&format!("run_{k}")).and_then(|d| d.read_raw()).map_err(|e| e.to_string())?;
            unseal(&state).map_err(|e| e.to_string())?;
            if !run.is_empty() {
                unseal(&run).map_err(|e| e.to_string())?;
            }
            let time = ds.attr("time").and_then(|a| a.read_scalar::<f64>()).map_err(|e| e.to_string())?;
            let duration = g.attr("duration").and_then(|a| a.read_scalar::<f64>()).ok();
            Ok(Stored { state, run, step, time, duration, skipped: Vec::new() })
        };
        match read() {
            Ok(s) => return Ok(Stored { skipped, ..s }),
            Err(e) => skipped.push(format!("slot {k} (step {step}): {e}")),
        }
    }
    Err(skipped)
}

/// `e`, from opening `path`, as the core's I/O error; a refused lock (another process has the
/// file) as `locked`, which says who may hold it and what to do.
pub(crate) fn open_error(path: &Path, e: hdf5::Error, locked: &str, for_writing: bool) -> Error {
    match (locked_by_another(path, for_writing), for_writing) {
        (true, false) => Error::Input { path: path.display().to_string(), message: locked.into() },
        (true, true) => Error::Output { path: path.display().to_string(), message: locked.into() },
        (false, false) => read_err(path, e),
        (false, true) => write_err(path, e),
    }
}

/// The latest checkpoint of the file at `path` (a run's output or a [`save_file`]), refused
/// with what to do when it has none.
pub fn read_file(path: &Path) -> Result<Stored> {
    let file = hdf5::File::open(path).map_err(|e| {
        open_error(path, e, "the file is open for writing in another process (a run still writing it?): wait for it to end, or stop it (Ctrl-C, SIGTERM: it writes a checkpoint), then resume", false)
    })?;
    read_latest(&file).map_err(|skipped| {
        Error::Checkpoint(if skipped.is_empty() {
            format!("{}: no checkpoint in the file (a run writes one when interrupted, and with --checkpoint-interval every so often)", path.display())
        } else {
            format!("{}: no whole checkpoint: {}", path.display(), skipped.join("; "))
        })
    })
}

/// The bytes the rest of a run will add to its output at `path`: `rows` series rows and
/// `snapshots` snapshots at the sizes the file has (a row's width from `/series`, a snapshot's
/// from the last one), and the checkpoint slots it does not have yet at `state_bytes` each.
pub fn rest_bytes(path: &Path, rows: u64, snapshots: u64, state_bytes: usize) -> Result<u64> {
    let file = hdf5::File::open(path).map_err(|e| read_err(path, e))?;
    (|| -> hdf5::Result<u64> {
        let series = file.group("series")?;
        let mut row = 0usize;
        for name in series.member_names()? {
            let ds = series.dataset(&name)?;
            row += ds.shape().iter().skip(1).product::<usize>() * ds.dtype()?.size();
        }
        let snaps = file.group("snapshots")?;
        let last = snaps.member_names()?.into_iter().max();
        let mut snapshot = 0usize;
        if let Some(last) = last {
            let g = snaps.group(&last)?;
            for name in g.member_names()? {
                let ds = g.dataset(&name)?;
                snapshot += ds.size() * ds.dtype()?.size();
            }
        }
        let slots = file.group(GROUP).map(|g| (0..2).filter(|k| g.dataset(&format!("state_{k}")).is_ok()).count()).unwrap_or(0);
        Ok(rows * row as u64 + snapshots * snapshot as u64 + (2 - slots.min(2)) as u64 * state_bytes as u64)
    })()
    .map_err(|e| read_err(path, e))
}

/// Saves `state` alone as an HDF5 file at `path` (`/checkpoint`, one slot; `duration`, s, the
/// horizon of the simulation's `run()`, as the group's attribute), written beside it and
/// renamed over it, so `path` is always a whole checkpoint or what it was before.
pub fn save_file(path: &Path, state: &[u8], step: u64, time: f64, duration: Option<f64>) -> Result<()> {
    let tmp = crate::beside(path)?;
    let at = tmp.path().to_path_buf();
    let file = hdf5::File::create(&at).map_err(|e| write_err(&at, e))?;
    crate::string_attr(&file, "sandquake_version", sandquake::VERSION)
        .map_err(|e| write_err(&at, e))
        .and_then(|_| write(&file, &at, state, &[], step, time))
        .and_then(|_| match duration {
        Some(d) => file.group(GROUP).and_then(|g| scalar_attr(&g, "duration", &d)).and_then(|_| file.flush()).map_err(|e| write_err(&at, e)),
        None => Ok(()),
    })?;
    drop(file);
    // (on an error above, the temporary file is removed when `tmp` drops)
    crate::persist(tmp, path)
}
