//! Contact damping sub-models.

/// Viscous damping of a contact.
pub trait DampingModel: Copy + Send + Sync + 'static + serde::Serialize + serde::de::DeserializeOwned {
    const NAME: &'static str;
    /// Whether it exerts any force at all.
    const DAMPS: bool;
    /// Normal dashpot force, N, at approach rate `rate` (m/s, positive when closing).
    fn normal(&self, rate: f64) -> f64;
    /// Tangential dashpot constant, N s/m.
    fn tangential(&self) -> f64;
    /// Normal dashpot constant, N s/m.
    fn normal_coefficient(&self) -> f64;
}

/// No damping.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Undamped;

impl DampingModel for Undamped {
    const NAME: &'static str = "none";
    const DAMPS: bool = false;
    #[inline(always)]
    fn normal(&self, _: f64) -> f64 {
        0.0
    }
    #[inline(always)]
    fn tangential(&self) -> f64 {
        0.0
    }
    fn normal_coefficient(&self) -> f64 {
        0.0
    }
}

/// Linear dashpots in parallel with the springs.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Dashpot {
    /// eta_n, N s/m.
    pub normal: f64,
    /// eta_t, N s/m.
    pub tangential: f64,
}

impl DampingModel for Dashpot {
    const NAME: &'static str = "dashpot";
    const DAMPS: bool = true;
    #[inline(always)]
    fn normal(&self, rate: f64) -> f64 {
        self.normal * rate
    }
    #[inline(always)]
    fn tangential(&self) -> f64 {
        self.tangential
    }
    fn normal_coefficient(&self) -> f64 {
        self.normal
    }
}
