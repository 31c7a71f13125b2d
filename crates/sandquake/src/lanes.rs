//! SIMD lanes for the contact stage's pair kernel, in one small module: four f64 lanes on
//! AVX2, two on SSE2 (kept and tested, measured slower than scalar, so run only when asked),
//! and the scalar kernel otherwise (an x86-64 without AVX2, every other target, or when asked).
//! Chosen at run time ([`Simd::detect`], `SANDQUAKE_SIMD`). The lanes compute the
//! pairs' branch, distance, normal, overlap and relative velocities, and each pair's law (its
//! springs, slider, dashpots, history and ledger) then runs on its lane as in the scalar
//! kernel. (The pore faces' advance in the same lanes measured no faster and was not kept:
//! `docs/performance.md`.)
//!
//! Every operation here is the IEEE operation the scalar kernel does (add, subtract,
//! multiply, divide, square root, sign flip, the minimum of two positive numbers), lane by
//! lane, never fused: a lane's result is the scalar kernel's bit for bit. The lanes are plain
//! arrays the compiler turns into vector instructions inside the AVX2 kernel (checked in the
//! machine code: `vsqrtpd` and `vdivpd` on ymm registers); the minimum differs from
//! `f64::min` only on NaN and on zeros of either sign, which radii never are.

use std::sync::atomic::{AtomicU8, Ordering};

/// Which pair kernel the contact stage runs: the same bits whichever.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Simd {
    /// One pair at a time.
    Scalar,
    /// Two pairs' geometry at a time (SSE2, every x86-64 processor).
    Sse2,
    /// Four pairs' geometry at a time (AVX2).
    Avx2,
}

impl Simd {
    /// Every kernel, in the order of their width.
    pub const ALL: [Simd; 3] = [Simd::Scalar, Simd::Sse2, Simd::Avx2];

    /// The one a stage runs unless told otherwise: AVX2 where the processor has it, else the
    /// scalar kernel (the two-lane kernel measured slower than the scalar one,
    /// `docs/performance.md`; it is kept, tested and selectable).
    pub fn detect() -> Self {
        if Simd::Avx2.available() {
            Simd::Avx2
        } else {
            Simd::Scalar
        }
    }

    /// Whether this processor runs it.
    pub fn available(self) -> bool {
        match self {
            Simd::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Simd::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Its name in reports and in `SANDQUAKE_SIMD`.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Scalar => "scalar",
            Simd::Sse2 => "sse2",
            Simd::Avx2 => "avx2",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        Simd::ALL.into_iter().find(|l| l.name().eq_ignore_ascii_case(name))
    }
}

/// 0: not chosen yet; otherwise 1 + the place in [`Simd::ALL`] of the kernel in force.
static CHOSEN: AtomicU8 = AtomicU8::new(0);

fn encode(lanes: Simd) -> u8 {
    1 + Simd::ALL.iter().position(|&l| l == lanes).expect("every kernel is in Simd::ALL") as u8
}

/// The pair kernel every contact stage of this process runs: the one set by
/// [`set_simd`], else `SANDQUAKE_SIMD` (`scalar`, `sse2` or `avx2`), else
/// [`Simd::detect`]'s. A value of `SANDQUAKE_SIMD` that is none of those, or that this
/// processor does not run, is named on stderr and the default taken. The results are the same
/// bits whichever.
pub fn simd() -> Simd {
    match CHOSEN.load(Ordering::Relaxed) {
        c @ 1.. => Simd::ALL[c as usize - 1],
        0 => {
            let default = Simd::detect();
            let lanes = match std::env::var("SANDQUAKE_SIMD") {
                Ok(v) => match Simd::from_name(v.trim()) {
                    Some(l) if l.available() => l,
                    _ => {
                        eprintln!("warning: SANDQUAKE_SIMD={v} is not one of scalar, sse2, avx2 that this processor runs; running {}", default.name());
                        default
                    }
                },
                Err(_) => default,
            };
            CHOSEN.store(encode(lanes), Ordering::Relaxed);
            lanes
        }
    }
}

/// Sets the pair kernel of every contact stage of this process (for the identity tests and
/// for benchmarks). Refuses one this processor does not run.
pub fn set_simd(lanes: Simd) -> Result<(), String> {
    if !lanes.available() {
        return Err(format!("this processor does not run the {} pair kernel; it runs {}", lanes.name(), Simd::detect().name()));
    }
    CHOSEN.store(encode(lanes), Ordering::Relaxed);
    Ok(())
}

/// A vector of f64 lanes with the operations the pair geometry takes.
pub(crate) trait Lanes: Copy {
    const WIDTH: usize;
    /// The lanes `a[..WIDTH]`.
    fn load(a: &[f64; MAX_LANES]) -> Self;
    /// Writes the lanes to `out[..WIDTH]`.
    fn store(self, out: &mut [f64; MAX_LANES]);
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    fn neg(self) -> Self;
    fn sqrt(self) -> Self;
    /// The smaller of two positive, non-NaN lanes.
    fn min(self, o: Self) -> Self;
}

/// The most lanes any [`Lanes`] has.
pub(crate) const MAX_LANES: usize = 4;

/// `W` f64 lanes: each operation is the scalar one on every lane, written so the compiler
/// emits one vector instruction for it where the function it is inlined into may use the
/// vector unit (`#[target_feature(enable = "avx2")]` for four lanes; SSE2, the x86-64
/// baseline, for two). Being the scalar operation lane by lane, a lane's result is the scalar
/// kernel's bits whatever the compiler emits; Rust never fuses a multiply and an add.
#[derive(Clone, Copy)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))] // (only x86-64 runs the lane kernels)
pub(crate) struct F64s<const W: usize>([f64; W]);

/// Two lanes (SSE2).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) type F64x2 = F64s<2>;
/// Four lanes (AVX2).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) type F64x4 = F64s<4>;

impl<const W: usize> F64s<W> {
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut r = [0.0; W];
        for (r, (a, b)) in r.iter_mut().zip(self.0.iter().zip(&o.0)) {
            *r = f(*a, *b);
        }
        F64s(r)
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut r = [0.0; W];
        for (r, a) in r.iter_mut().zip(&self.0) {
            *r = f(*a);
        }
        F64s(r)
    }
}

impl<const W: usize> Lanes for F64s<W> {
    const WIDTH: usize = W;
    #[inline(always)]
    fn load(a: &[f64; MAX_LANES]) -> Self {
        let mut r = [0.0; W];
        r.copy_from_slice(&a[..W]);
        F64s(r)
    }
    #[inline(always)]
    fn store(self, out: &mut [f64; MAX_LANES]) {
        out[..W].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // the vector minimum's own rule (b where a < b fails), equal to f64::min on positive
        // non-NaN lanes
        self.zip(o, |a, b| if a < b { a } else { b })
    }
}

/// No lanes: a loop generic over [`Lanes`] takes its items one at a time, as the scalar code
/// does (its operations are never called).
#[derive(Clone, Copy)]
pub(crate) struct NoLanes;

impl Lanes for NoLanes {
    const WIDTH: usize = 1;
    fn load(_: &[f64; MAX_LANES]) -> Self {
        NoLanes
    }
    fn store(self, _: &mut [f64; MAX_LANES]) {}
    fn add(self, _: Self) -> Self {
        self
    }
    fn sub(self, _: Self) -> Self {
        self
    }
    fn mul(self, _: Self) -> Self {
        self
    }
    fn div(self, _: Self) -> Self {
        self
    }
    fn neg(self) -> Self {
        self
    }
    fn sqrt(self) -> Self {
        self
    }
    fn min(self, _: Self) -> Self {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane operation against the scalar one, bit for bit, on values that round; every
    /// operation called directly, so inside the AVX2 test it is compiled for AVX2.
    #[inline(always)]
    fn lanes_equal_scalar<V: Lanes>() {
        let a = [0.1, 3.0e-7, 1.0 / 3.0, 7.25e5];
        let b = [0.7, 2.9e-7, 5.0e-3, 1.0e-9];
        let (x, y) = (V::load(&a), V::load(&b));
        let mut out = [0.0; MAX_LANES];
        macro_rules! check {
            ($lane:expr, $scalar:expr) => {
                $lane.store(&mut out);
                for l in 0..V::WIDTH {
                    let (a, b) = (a[l], b[l]);
                    let _ = b;
                    assert_eq!(out[l].to_bits(), $scalar(a, b).to_bits(), "{}", stringify!($lane));
                }
            };
        }
        check!(x.add(y), |a: f64, b: f64| a + b);
        check!(x.sub(y), |a: f64, b: f64| a - b);
        check!(x.mul(y), |a: f64, b: f64| a * b);
        check!(x.div(y), |a: f64, b: f64| a / b);
        check!(x.neg(), |a: f64, _: f64| -a);
        check!(x.sqrt(), |a: f64, _: f64| a.sqrt());
        check!(x.min(y), |a: f64, b: f64| a.min(b));
    }

    #[test]
    fn two_lanes_give_the_scalar_bits() {
        lanes_equal_scalar::<F64x2>();
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn four_lanes_under_avx2_give_the_scalar_bits() {
        #[target_feature(enable = "avx2")]
        unsafe fn run() {
            lanes_equal_scalar::<F64x4>();
        }
        if Simd::Avx2.available() {
            unsafe { run() }
        }
    }
}
