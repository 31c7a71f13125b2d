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
//! The bytes are [`MAGIC`], then the state as CBOR (RFC 8949: self-describing, readable with any
//! CBOR library, e.g. Python's `cbor2`), then an 8-byte check sum of both: a checkpoint torn by a
//! crash mid-write is refused, never resumed.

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
/// whenever a stage's state changes shape, so an older checkpoint is refused by name instead of
/// misread).
pub const MAGIC: &[u8; 8] = b"SQCKPT01";

/// The state of a stage behind a trait object (the contact law's, the integrator's), CBOR in
/// CBOR: a byte string inside the checkpoint.
#[derive(Debug, Clone, Default)]
pub struct Blob(pub Vec<u8>);

impl Serialize for Blob {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_bytes(&self.0)
    }
}

impl<'de> Deserialize<'de> for Blob {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Blob;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a byte string")
            }
            fn visit_bytes<E: serde::de::Error>(self, v: &[u8]) -> std::result::Result<Blob, E> {
                Ok(Blob(v.to_vec()))
            }
            fn visit_byte_buf<E: serde::de::Error>(self, v: Vec<u8>) -> std::result::Result<Blob, E> {
                Ok(Blob(v))
            }
        }
        d.deserialize_byte_buf(V)
    }
}

/// `value` as CBOR.
pub fn to_cbor<T: Serialize>(value: &T) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    ciborium::ser::into_writer(value, &mut out).map_err(|e| Error::Checkpoint(format!("cannot encode the state: {e}")))?;
    Ok(out)
}

/// A `T` from the CBOR `bytes`; `what` names it in the error.
pub fn from_cbor<T: DeserializeOwned>(bytes: &[u8], what: &str) -> Result<T> {
    ciborium::de::from_reader(bytes).map_err(|e| {
        Error::Checkpoint(format!("{what} does not fit this build of sandquake ({e}): a checkpoint resumes with the build that wrote it"))
    })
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

/// [`MAGIC`], the CBOR of `state`, and the check sum of both.
pub fn seal(cbor: Vec<u8>) -> Vec<u8> {
    let mut out = Vec::with_capacity(cbor.len() + 16);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&cbor);
    let sum = checksum(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// The CBOR inside a sealed checkpoint, refused when it is not one, is of another layout, or
/// its check sum does not match.
pub fn unseal(bytes: &[u8]) -> Result<&[u8]> {
    if bytes.len() < 16 || &bytes[..6] != &MAGIC[..6] {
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

/// What a checkpoint holds, borrowed from a running simulation (written) ...
#[derive(Serialize)]
pub(crate) struct SavedRef<'a> {
    pub version: &'a str,
    pub spec: &'a SceneSpec,
    pub info: &'a SceneInfo,
    pub world: &'a World,
    pub shaking: &'a Option<Shaking>,
    pub integrator: Blob,
    pub broad_phase: &'a VerletBroadPhase,
    pub gravity: &'a Option<Gravity>,
    pub shaken_water: &'a Option<WaterAcceleration>,
    pub contacts: Blob,
    pub pores: &'a Option<PoreStage>,
    pub walls: &'a Option<WallShear>,
    pub initial_energy: f64,
    pub energy_scale: f64,
    pub accelerating_water: Option<f64>,
}

/// ... and owned (read back): the same fields.
#[derive(Deserialize)]
pub(crate) struct Saved {
    pub version: String,
    pub spec: SceneSpec,
    pub info: SceneInfo,
    pub world: World,
    pub shaking: Option<Shaking>,
    pub integrator: Blob,
    pub broad_phase: VerletBroadPhase,
    pub gravity: Option<Gravity>,
    pub shaken_water: Option<WaterAcceleration>,
    pub contacts: Blob,
    pub pores: Option<PoreStage>,
    pub walls: Option<WallShear>,
    pub initial_energy: f64,
    pub energy_scale: f64,
    pub accelerating_water: Option<f64>,
}

/// A stage's state behind a trait object, with the name of its concrete type: a state goes
/// back only into a stage of the same type (the same contact law, the same integrator).
pub(crate) fn stage_state<T: Serialize>(name: &str, stage: &T) -> Result<Vec<u8>> {
    to_cbor(&(name, stage))
}

/// The stage [`stage_state`] wrote, refused unless it is of the type named `name`.
pub(crate) fn stage_from<T: DeserializeOwned>(name: &str, bytes: &[u8], what: &str) -> Result<T> {
    let (saved, stage): (String, T) = from_cbor(bytes, what)?;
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
