//! A step allocates nothing between rebuilds: dry and saturated scenes large enough for every
//! parallel path (contact tiles, per-grain loops, pore faces beside the contacts), on one
//! thread and on two. Counted by a global allocator that counts every allocation of this
//! process while a flag is up.

use sandquake::generated_scene;
use sandquake::simulation::Simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations of `steps` steps of `sim`, and whether a neighbour or pore rebuild fell in them.
fn allocations_over(sim: &mut Simulation, steps: u64) -> (usize, bool) {
    let rebuilds = |sim: &Simulation| (sim.world().monitor.rebuilds, sim.pores().map_or(0, |p| p.rebuilds));
    let before = rebuilds(sim);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    sim.step(steps).unwrap();
    COUNTING.store(false, Ordering::SeqCst);
    (ALLOCATIONS.load(Ordering::SeqCst), rebuilds(sim) != before)
}

#[test]
fn a_step_allocates_nothing_between_rebuilds() {
    // the counter counts
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let probe = std::hint::black_box(vec![0u8; 64]);
    COUNTING.store(false, Ordering::SeqCst);
    drop(probe);
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 1);
    let st = generated_scene::deposit(6000, 7);
    for saturated in [false, true] {
        for threads in [1, 2] {
            let spec = if saturated { generated_scene::saturated_spec(true) } else { generated_scene::spec(true) };
            let mut sim = Simulation::new(&st, spec, threads).unwrap();
            // warm up: the scratch buffers take their sizes in the first steps
            sim.step(20).unwrap();
            // a window of steps without a rebuild (the lists rebuild every few hundred steps)
            let mut checked = 0;
            for _ in 0..20 {
                let (allocations, rebuilt) = allocations_over(&mut sim, 10);
                if rebuilt {
                    continue;
                }
                assert_eq!(allocations, 0, "saturated {saturated}, {threads} threads: {allocations} allocations in 10 steps");
                checked += 1;
            }
            assert!(checked >= 5, "saturated {saturated}, {threads} threads: only {checked} windows without a rebuild");
        }
    }
}
