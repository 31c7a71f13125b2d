//! A contact law: the normal, tangential and damping sub-models it is composed of.

/// A contact law: normal, tangential and damping sub-models.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct ContactLaw<N, T, D> {
    pub normal: N,
    pub tangential: T,
    pub damping: D,
}
