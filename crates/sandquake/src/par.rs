//! Loops over particles split across threads: a set of slices is halved recursively (the halves
//! run under `rayon::join`) down to pieces of at most a given length. The split points depend
//! only on the length, never on the thread count, so a reduction over the pieces is the same on
//! any number of threads.

/// Particles above which the per-particle loops (integrator, reset, gravity, displacement
/// check) run in parallel: at N = 4,096 a loop of a few nanoseconds a particle takes about as
/// long as waking a second thread (measured: `sandquake bench`, 2 threads, N = 2,000-20,000).
pub const PARALLEL_PARTICLES: usize = 4096;

/// Pieces of at most this many particles.
const PIECE: usize = 2048;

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

/// `work(slices, n)` over the first `len` entries of `slices`: on this thread when `parallel`
/// is false, else in pieces in parallel, the pieces' results combined by `join` (in index
/// order, pairwise by halves).
pub fn for_each<S: Cut, R: Send>(
    slices: S,
    len: usize,
    parallel: bool,
    work: &(impl Fn(S, usize) -> R + Sync),
    join: &(impl Fn(R, R) -> R + Sync),
) -> R {
    if !parallel || len <= PIECE {
        return work(slices, len);
    }
    let mid = len / 2;
    let (a, b) = slices.cut(mid);
    let (x, y) = rayon::join(|| for_each(a, mid, true, work, join), || for_each(b, len - mid, true, work, join));
    join(x, y)
}

/// Whether a loop over `n` particles with `threads` threads runs in parallel.
pub fn worth_it(n: usize, threads: usize) -> bool {
    threads > 1 && n >= PARALLEL_PARTICLES
}
