//! Loops over particles split across threads: a set of slices is cut into one piece per thread
//! (the pieces run under `rayon::join`). For loops whose every entry is computed on its own, with
//! at most an order-free reduction (a logical and or or), so the cut changes no number.

/// Particles from which the per-particle loops (integrator, reset, gravity, displacement
/// checks) run in parallel: below it, splitting costs more than it saves (the measurement is
/// in `docs/notes/measurement-log.md`, "The parallel thresholds").
pub const PARALLEL_PARTICLES: usize = 4096;

/// Slices that can be cut at an index (an empty one stays empty: a loop that does not use an
/// array passes it empty).
pub trait Cut: Sized + Send {
    fn cut(self, at: usize) -> (Self, Self);
}

impl<T: Send> Cut for &mut [T] {
    fn cut(self, at: usize) -> (Self, Self) {
        let at = at.min(self.len());
        self.split_at_mut(at)
    }
}

impl<T: Sync> Cut for &[T] {
    fn cut(self, at: usize) -> (Self, Self) {
        self.split_at(at.min(self.len()))
    }
}

macro_rules! cut_tuple {
    ($($name:ident),+) => {
        impl<$($name: Cut),+> Cut for ($($name,)+) {
            #[allow(non_snake_case)]
            fn cut(self, at: usize) -> (Self, Self) {
                let ($($name,)+) = self;
                $(let $name = $name.cut(at);)+
                (($($name.0,)+), ($($name.1,)+))
            }
        }
    };
}
cut_tuple!(A, B);
cut_tuple!(A, B, C);
cut_tuple!(A, B, C, D);
cut_tuple!(A, B, C, D, E);
cut_tuple!(A, B, C, D, E, F);
cut_tuple!(A, B, C, D, E, F, G);
cut_tuple!(A, B, C, D, E, F, G, H);
cut_tuple!(A, B, C, D, E, F, G, H, I);

/// `work(slices, n)` over the first `len` entries of `slices`, cut into `pieces` about equal
/// pieces run in parallel (one piece: on this thread), their results combined by `join`. The
/// pieces follow the thread count, so `work` must give the same numbers whatever the cut (each
/// entry on its own) and `join` must not depend on the order (a logical and, say).
pub fn for_each<S: Cut, R: Send>(slices: S, len: usize, pieces: usize, work: &(impl Fn(S, usize) -> R + Sync), join: &(impl Fn(R, R) -> R + Sync)) -> R {
    if pieces <= 1 || len < 2 {
        return work(slices, len);
    }
    let left = pieces / 2;
    let mid = len * left / pieces;
    let (a, b) = slices.cut(mid);
    let (x, y) = rayon::join(|| for_each(a, mid, left, work, join), || for_each(b, len - mid, pieces - left, work, join));
    join(x, y)
}

/// Pieces for a loop over `n` particles with `threads` threads: one each, or one in all below
/// [`PARALLEL_PARTICLES`].
pub fn pieces(n: usize, threads: usize) -> usize {
    if n >= PARALLEL_PARTICLES {
        threads.max(1)
    } else {
        1
    }
}
