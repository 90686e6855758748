//! After warm-up a solver step allocates nothing: a counting global allocator watches 200
//! steps of the dam-break bench scene (SPH and eSPH, one and two threads, including
//! neighbour rebuilds and reorders).

use esph::bench::{bench_config, bench_method, bench_scene};
use esph::method::Simulation;
use esph::smoothing::Stretch;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_allocate_nothing_after_warm_up() {
    let stretch = Stretch {
        gain: 100.0,
        a_max: 1.8,
    };
    for threads in [1, 2] {
        for method in [bench_method(None), bench_method(Some(stretch))] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let counted = pool.install(|| {
                let mut sim = Simulation::new(method, bench_scene(0.05), bench_config()).unwrap();
                // Warm-up: buffers grow to their working size (the flow spreads, lists grow).
                for _ in 0..600 {
                    sim.step().unwrap();
                }
                let before = ALLOCATIONS.load(Ordering::SeqCst);
                for _ in 0..200 {
                    sim.step().unwrap();
                }
                ALLOCATIONS.load(Ordering::SeqCst) - before
            });
            // Lists may still grow now and then as the flow compresses (amortised doubling;
            // 1 was measured); a per-step allocation would count ≥ 200.
            assert!(
                counted <= 5,
                "{} with {threads} threads: {counted} allocations in 200 steps",
                method.name()
            );
        }
    }
}
