//! The checkpoint codec: values as CBOR items (RFC 8949: self-describing, readable with any
//! CBOR library, e.g. Python's `cbor2`) in a sealed blob: [`MAGIC`], the items, then an 8-byte
//! check sum of all before it, so a blob torn by a crash mid-write is refused, never read. A
//! leaf: it knows nothing of what it encodes. What a simulation's checkpoint holds is
//! [`crate::simulation::saved`]; a stage behind a trait object saves its own part through
//! [`Checkpointed`].

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The first bytes of every checkpoint: "sandquake checkpoint", and the layout's number (bumped
/// whenever the sequence of items changes, so an older checkpoint is refused by name instead of
/// misread).
pub const MAGIC: &[u8; 8] = b"SQCKPT03";

/// The first item of a checkpoint: who wrote it. Read before anything else, so a checkpoint of
/// another build is refused by name, not by a field that does not fit.
#[derive(Serialize, Deserialize)]
pub struct Head {
    pub version: String,
    /// [`crate::SOURCE_HASH`] of the build that wrote it.
    pub source: String,
}

impl Head {
    pub fn this_build() -> Self {
        Self { version: crate::VERSION.into(), source: crate::SOURCE_HASH.into() }
    }

    /// Refuses a checkpoint written by another build.
    pub fn check(&self) -> Result<()> {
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

/// A 64-bit check sum of `bytes` (XXH3-64): detects a torn or damaged checkpoint, not an
/// adversary.
pub fn checksum(bytes: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(bytes)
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

/// A stage behind a trait object (the contact law, the integrator) that saves its own part of a
/// checkpoint: its state as one item, tagged with [`Checkpointed::tag`], so a state goes back
/// only into a stage of the same kind.
pub trait Checkpointed {
    /// What kind of stage this is, stable across builds and compilers ("linear/coulomb/dashpot",
    /// "velocity_verlet"): the checkpoint's tag for the state.
    fn tag(&self) -> String;
    /// Appends the stage's whole state to a checkpoint ([`write_stage`]).
    fn save_state(&self, out: &mut Vec<u8>) -> Result<()>;
    /// Takes the state [`Self::save_state`] wrote from the front of `input` ([`read_stage`]);
    /// refuses another kind's.
    fn restore_state(&mut self, input: &mut &[u8]) -> Result<()>;
}

/// Appends a stage behind a trait object, tagged with its kind's name: a state goes back only
/// into a stage of the same kind (the same contact law, the same integrator).
pub fn write_stage<T: Serialize>(out: &mut Vec<u8>, name: &str, stage: &T) -> Result<()> {
    write_cbor(out, &(name, stage))
}

/// Reads the stage [`write_stage`] wrote, refused unless it is of the type named `name`.
pub fn read_stage<T: DeserializeOwned>(input: &mut &[u8], name: &str, what: &str) -> Result<T> {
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
