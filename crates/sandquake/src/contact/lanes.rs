//! SIMD lanes for the pair kernel's geometry, in one small module: four f64 lanes on AVX2,
//! two on SSE2, and the scalar kernel where neither (every target but x86-64, or when asked).
//! Chosen at run time ([`PairLanes::detect`], `SANDQUAKE_PAIR_LANES`). The lanes compute the
//! pairs' branch, distance, normal, overlap and relative velocities; each pair's law (its
//! springs, slider, dashpots, history and ledger) then runs on its lane as in the scalar
//! kernel.
//!
//! Every operation here is the IEEE operation the scalar kernel does (add, subtract,
//! multiply, divide, square root, sign flip, the minimum of two positive numbers), lane by
//! lane, never fused: a lane's result is the scalar kernel's bit for bit. The lanes are plain
//! arrays the compiler turns into vector instructions inside the AVX2 kernel (checked in the
//! machine code: `vsqrtpd` and `vdivpd` on ymm registers); the minimum differs from
//! `f64::min` only on NaN and on zeros of either sign, which radii never are.

use std::sync::atomic::{AtomicU8, Ordering};

/// Which pair kernel a contact stage runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairLanes {
    /// One pair at a time.
    Scalar,
    /// Two pairs' geometry at a time (SSE2, every x86-64 processor).
    Sse2,
    /// Four pairs' geometry at a time (AVX2).
    Avx2,
}

impl PairLanes {
    /// The one a stage runs unless told otherwise: AVX2 where the processor has it, else the
    /// scalar kernel (the two-lane kernel measured slower than the scalar one,
    /// `docs/performance.md`; it is kept, tested and selectable).
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                return PairLanes::Avx2;
            }
        }
        PairLanes::Scalar
    }

    /// Whether this processor runs it.
    pub fn available(self) -> bool {
        match self {
            PairLanes::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            PairLanes::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            PairLanes::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Its name in reports and in `SANDQUAKE_PAIR_LANES`.
    pub fn name(self) -> &'static str {
        match self {
            PairLanes::Scalar => "scalar",
            PairLanes::Sse2 => "sse2",
            PairLanes::Avx2 => "avx2",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        [PairLanes::Scalar, PairLanes::Sse2, PairLanes::Avx2].into_iter().find(|l| l.name() == name)
    }
}

/// 0: not chosen yet; otherwise 1 + the [`PairLanes`] in force.
static CHOSEN: AtomicU8 = AtomicU8::new(0);

fn encode(lanes: PairLanes) -> u8 {
    match lanes {
        PairLanes::Scalar => 1,
        PairLanes::Sse2 => 2,
        PairLanes::Avx2 => 3,
    }
}

/// The pair kernel every contact stage of this process runs: the one set by
/// [`set_pair_lanes`], else `SANDQUAKE_PAIR_LANES` (`scalar`, `sse2` or `avx2`) when set to
/// one this processor runs, else [`PairLanes::detect`]'s. The results are the same bits
/// whichever.
pub fn pair_lanes() -> PairLanes {
    match CHOSEN.load(Ordering::Relaxed) {
        1 => PairLanes::Scalar,
        2 => PairLanes::Sse2,
        3 => PairLanes::Avx2,
        _ => {
            let asked = std::env::var("SANDQUAKE_PAIR_LANES").ok().and_then(|v| PairLanes::from_name(v.trim()));
            let lanes = asked.filter(|l| l.available()).unwrap_or_else(PairLanes::detect);
            CHOSEN.store(encode(lanes), Ordering::Relaxed);
            lanes
        }
    }
}

/// Sets the pair kernel of every contact stage of this process (for the identity tests and
/// for benchmarks). Refuses one this processor does not run.
pub fn set_pair_lanes(lanes: PairLanes) -> Result<(), String> {
    if !lanes.available() {
        return Err(format!("this processor does not run the {} pair kernel; it runs {}", lanes.name(), PairLanes::detect().name()));
    }
    CHOSEN.store(encode(lanes), Ordering::Relaxed);
    Ok(())
}

/// A vector of f64 lanes with the operations the pair geometry takes.
pub(super) trait Lanes: Copy {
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
pub(super) const MAX_LANES: usize = 4;

/// `W` f64 lanes: each operation is the scalar one on every lane, written so the compiler
/// emits one vector instruction for it where the function it is inlined into may use the
/// vector unit (`#[target_feature(enable = "avx2")]` for four lanes; SSE2, the x86-64
/// baseline, for two). Being the scalar operation lane by lane, a lane's result is the scalar
/// kernel's bits whatever the compiler emits; Rust never fuses a multiply and an add.
#[derive(Clone, Copy)]
pub(super) struct F64s<const W: usize>([f64; W]);

/// Two lanes (SSE2).
pub(super) type F64x2 = F64s<2>;
/// Four lanes (AVX2).
pub(super) type F64x4 = F64s<4>;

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

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane operation against the scalar one, bit for bit, on values that round.
    #[inline(always)]
    fn lanes_equal_scalar<V: Lanes>() {
        let a = [0.1, 3.0e-7, 1.0 / 3.0, 7.25e5];
        let b = [0.7, 2.9e-7, 5.0e-3, 1.0e-9];
        let (x, y) = (V::load(&a), V::load(&b));
        let mut out = [0.0; MAX_LANES];
        type Op<V> = (fn(V, V) -> V, fn(f64, f64) -> f64);
        let ops: [Op<V>; 7] = [
            (|x, y| x.add(y), |x, y| x + y),
            (|x, y| x.sub(y), |x, y| x - y),
            (|x, y| x.mul(y), |x, y| x * y),
            (|x, y| x.div(y), |x, y| x / y),
            (|x, _| x.neg(), |x, _| -x),
            (|x, _| x.sqrt(), |x, _| x.sqrt()),
            (|x, y| x.min(y), |x, y| x.min(y)),
        ];
        for (lane, scalar) in ops {
            lane(x, y).store(&mut out);
            for l in 0..V::WIDTH {
                assert_eq!(out[l].to_bits(), scalar(a[l], b[l]).to_bits());
            }
        }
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
        if PairLanes::Avx2.available() {
            unsafe { run() }
        }
    }
}
