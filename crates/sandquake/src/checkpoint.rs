//! Checkpoints: a simulation's whole state as bytes, and the simulation again from them, bit for
//! bit, so a run resumed from a checkpoint gives the same numbers as one never stopped, on any
//! thread count.
//!
//! What a checkpoint holds: the scene spec (without its ground motion: the step's motion is kept
//! with the step), what the simulation knows of its scene ([`crate::scene::SceneInfo`] but the
//! stage names and the law summary, which come from the rebuilt stages), the world (particles,
//! forces of the last evaluation, the neighbour list, the ground, the clock, the monitor), every
//! stage of the step with its own state (the broad phase's reference positions, the contact
//! histories, the pore network with its faces' tracked angles, water and ledgers, the ground
//! motion and its work, the integrator's kept velocities, the walls' dashpots) and the start of
//! the energy ledger. Left out: scratch that every step writes afresh before reading it (the
//! BVH workspace, the parallel paths' per-face buffers, the implicit solver's vectors: its CG
//! starts from zero), and the thread count, which no result depends on.
//!
//! The bytes are [`MAGIC`], then four CBOR items (RFC 8949: self-describing, readable with any
//! CBOR library, e.g. Python's `cbor2`): who wrote it (version and source hash), the state, the
//! contact stage, the integrator; then an 8-byte check sum of all before it: a checkpoint torn
//! by a crash mid-write is refused, never resumed.

use crate::error::{Error, Result};
use crate::forces::{Gravity, WaterAcceleration};
use crate::frame::WallShear;
use crate::pore::PoreStage;
use crate::scene::{SceneInfo, SceneSpec};
use crate::step::{Shaking, World};
use crate::broad_phase::VerletBroadPhase;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The first bytes of every checkpoint: "sandquake checkpoint", and the layout's number (bumped
/// whenever the sequence of items changes, so an older checkpoint is refused by name instead of
/// misread).
pub const MAGIC: &[u8; 8] = b"SQCKPT02";

/// The first item of a checkpoint: who wrote it. Read before anything else, so a checkpoint of
/// another build is refused by name, not by a field that does not fit.
#[derive(Serialize, Deserialize)]
pub(crate) struct Head {
    pub version: String,
    /// [`crate::SOURCE_HASH`] of the build that wrote it.
    pub source: String,
}

impl Head {
    pub(crate) fn this_build() -> Self {
        Self { version: crate::VERSION.into(), source: crate::SOURCE_HASH.into() }
    }

    /// Refuses a checkpoint written by another build.
    pub(crate) fn check(&self) -> Result<()> {
        if self.version != crate::VERSION || self.source != crate::SOURCE_HASH {
            return Err(Error::Checkpoint(format!(
                "written by sandquake {} (source {}), this is {} (source {}): a checkpoint resumes with the build that wrote it",
                self.version,
                self.source,
                crate::VERSION,
                crate::SOURCE_HASH
            )));
        }
        Ok(())
    }
}

/// Appends `value` to `out` as one CBOR item.
pub fn write_cbor<T: Serialize + ?Sized>(out: &mut Vec<u8>, value: &T) -> Result<()> {
    ciborium::ser::into_writer(value, out).map_err(|e| Error::Checkpoint(format!("cannot encode the state: {e}")))
}

/// Reads one CBOR item from the front of `input` (advancing it); `what` names it in the error.
pub fn read_cbor<T: DeserializeOwned>(input: &mut &[u8], what: &str) -> Result<T> {
    ciborium::de::from_reader(input).map_err(|e| Error::Checkpoint(format!("{what} cannot be read ({e}): the checkpoint is damaged")))
}

/// `value` as CBOR.
pub fn to_cbor<T: Serialize>(value: &T) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    write_cbor(&mut out, value)?;
    Ok(out)
}

/// A `T` from the CBOR `bytes`; `what` names it in the error.
pub fn from_cbor<T: DeserializeOwned>(mut bytes: &[u8], what: &str) -> Result<T> {
    read_cbor(&mut bytes, what)
}

/// A 64-bit check sum of `bytes` (FNV-1a over 8-byte words, then the tail): detects a torn or
/// damaged checkpoint, not an adversary.
pub fn checksum(bytes: &[u8]) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        h = (h ^ u64::from_le_bytes(w.try_into().expect("8 bytes"))).wrapping_mul(PRIME);
        h ^= h >> 29;
    }
    for &b in words.remainder() {
        h = (h ^ b as u64).wrapping_mul(PRIME);
    }
    h ^ bytes.len() as u64
}

/// A buffer that starts a sealed blob: [`MAGIC`], then the items [`write_cbor`] appends.
pub fn begin() -> Vec<u8> {
    MAGIC.to_vec()
}

/// Ends a blob [`begin`] started: appends the check sum of everything before it.
pub fn finish(mut out: Vec<u8>) -> Vec<u8> {
    let sum = checksum(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// [`MAGIC`], the CBOR `cbor`, and the check sum of both.
pub fn seal(cbor: Vec<u8>) -> Vec<u8> {
    let mut out = begin();
    out.extend_from_slice(&cbor);
    finish(out)
}

/// The items inside a sealed blob, refused when it is not one, is of another layout, or its
/// check sum does not match.
pub fn unseal(bytes: &[u8]) -> Result<&[u8]> {
    if bytes.len() < 16 || bytes[..6] != MAGIC[..6] {
        return Err(Error::Checkpoint("not a sandquake checkpoint (it does not start with SQCKPT)".into()));
    }
    if &bytes[..8] != MAGIC {
        return Err(Error::Checkpoint(format!(
            "a checkpoint of layout {} (this build reads {}): resume it with the sandquake that wrote it",
            String::from_utf8_lossy(&bytes[6..8]),
            String::from_utf8_lossy(&MAGIC[6..8])
        )));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if checksum(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
        return Err(Error::Checkpoint("the checkpoint's check sum does not match: it was torn while written or damaged since".into()));
    }
    Ok(&body[8..])
}

/// What a checkpoint holds besides the stages behind trait objects (which follow it as items of
/// their own: the contact stage's, then the integrator's), borrowed from a running simulation
/// (written) ...
#[derive(Serialize)]
pub(crate) struct SavedRef<'a> {
    pub spec: &'a SceneSpec,
    pub info: &'a SceneInfo,
    pub world: &'a World,
    pub shaking: &'a Option<Shaking>,
    pub broad_phase: &'a VerletBroadPhase,
    pub gravity: &'a Option<Gravity>,
    pub shaken_water: &'a Option<WaterAcceleration>,
    pub pores: &'a Option<PoreStage>,
    pub walls: &'a Option<WallShear>,
    pub initial_energy: f64,
    pub energy_scale: f64,
    pub accelerating_water: Option<f64>,
}

/// ... and owned (read back): the same fields.
#[derive(Deserialize)]
pub(crate) struct Saved {
    pub spec: SceneSpec,
    pub info: SceneInfo,
    pub world: World,
    pub shaking: Option<Shaking>,
    pub broad_phase: VerletBroadPhase,
    pub gravity: Option<Gravity>,
    pub shaken_water: Option<WaterAcceleration>,
    pub pores: Option<PoreStage>,
    pub walls: Option<WallShear>,
    pub initial_energy: f64,
    pub energy_scale: f64,
    pub accelerating_water: Option<f64>,
}

/// Appends a stage behind a trait object, with the name of its concrete type: a state goes back
/// only into a stage of the same type (the same contact law, the same integrator).
pub(crate) fn write_stage<T: Serialize>(out: &mut Vec<u8>, name: &str, stage: &T) -> Result<()> {
    write_cbor(out, &(name, stage))
}

/// Reads the stage [`write_stage`] wrote, refused unless it is of the type named `name`.
pub(crate) fn read_stage<T: DeserializeOwned>(input: &mut &[u8], name: &str, what: &str) -> Result<T> {
    let (saved, stage): (String, T) = read_cbor(input, what)?;
    if saved != name {
        return Err(Error::Checkpoint(format!("the checkpoint's {what} is a {saved}, the scene's a {name}")));
    }
    Ok(stage)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cbor_keeps_every_float_bit_for_bit() {
        // ciborium writes a float in the shortest width that holds it exactly: what comes back
        // must be the same bits, signed zeros, subnormals and infinities included
        let v = vec![0.0, -0.0, 1.0 / 3.0, 1e-310, -5e-324, f64::MAX, f64::INFINITY, f64::NEG_INFINITY, 0.5, 65504.0, 1e-8, std::f64::consts::PI];
        let back: Vec<f64> = from_cbor(&to_cbor(&v).unwrap(), "test").unwrap();
        assert_eq!(v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), back.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    }

    #[test]
    fn a_torn_or_foreign_checkpoint_is_refused() {
        let sealed = seal(to_cbor(&vec![1.0f64; 100]).unwrap());
        assert!(unseal(&sealed).is_ok());
        let torn = &sealed[..sealed.len() - 9];
        assert!(unseal(torn).unwrap_err().to_string().contains("check sum"));
        let mut flipped = sealed.clone();
        flipped[40] ^= 1;
        assert!(unseal(&flipped).unwrap_err().to_string().contains("check sum"));
        let mut other = sealed.clone();
        other[7] = b'9';
        assert!(unseal(&other).unwrap_err().to_string().contains("layout 09"));
        assert!(unseal(b"HDF5 file and more bytes").unwrap_err().to_string().contains("not a sandquake checkpoint"));
    }
}
