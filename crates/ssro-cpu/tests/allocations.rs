//! The SSRO pass allocates nothing per frame: after the first frame of a size, a
//! `CpuSsro` run over the same G-buffer size makes no heap allocation on any thread.
//!
//! Counted by a global allocator of this test binary. The binary holds this one test, so
//! that no other test allocates while it counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use ssro_core::ssro::VisibilityMap;
use ssro_core::{builtin, SsroConstants, SsroParams};
use ssro_cpu::{render_gbuffer_layers, CpuSsro, SceneBvh};

/// The system allocator, counting allocations and reallocations while `COUNTING` is set.
struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

impl Counting {
    fn count() {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
    }
}

// SAFETY: every call is passed on to `System` unchanged; the counter only observes.
// (`GlobalAlloc` is an unsafe trait: the workspace denies unsafe code elsewhere.)
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        Self::count();
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Self::count();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        Self::count();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f`, on every thread.
fn allocations_of(f: impl FnOnce()) -> usize {
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    f();
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCATIONS.load(Ordering::SeqCst)
}

#[test]
fn the_pass_allocates_nothing_after_the_first_frame_of_a_size() {
    // Not a multiple of a block's size, so that the edge blocks run too.
    let (w, h) = (317, 203);
    let b = builtin::scene("nave").unwrap();
    let cam = b.scene.default_camera(w, h).unwrap();
    let bvh = SceneBvh::build(&b.scene).unwrap();
    let g = render_gbuffer_layers(&bvh, &cam, true, None).unwrap();
    let params = SsroParams {
        radius: b.radius,
        ..SsroParams::default()
    };
    let c = SsroConstants::new(&params, &cam.projection()).unwrap();
    let second = SsroConstants::new(
        &SsroParams {
            second_layer: true,
            ..params
        },
        &cam.projection(),
    )
    .unwrap();
    let mut pass = CpuSsro::new();
    let mut out = VisibilityMap::default();
    // The counter sees allocations, on rayon's threads too: not a counter that reads
    // zero whatever happens.
    let boxes = allocations_of(|| {
        (0..64)
            .into_par_iter()
            .for_each(|i| drop(std::hint::black_box(Box::new(i))));
    });
    assert!(
        boxes >= 64,
        "64 boxes made on rayon's threads, {boxes} counted"
    );
    let first = allocations_of(|| pass.run(&g, &c, &mut out).unwrap());
    assert!(
        first > 0,
        "the first frame allocates its buffers, yet none was counted"
    );
    let expected = out.data.clone();
    assert!(
        expected.contains(&0) && expected.contains(&255),
        "both verdicts"
    );
    // Every later frame, whatever way it runs, on the storage the first (the skip's tiles
    // and the probes' guesses both on) made: the skip and the probes each off, and two
    // layers.
    for (skip, probes, c) in [
        (true, true, &c),
        (false, true, &c),
        (true, false, &c),
        (true, true, &second),
    ] {
        pass.skip_empty = skip;
        pass.probes = probes;
        for frame in 0..2 {
            let n = allocations_of(|| pass.run(&g, c, &mut out).unwrap());
            assert_eq!(
                n,
                0,
                "frame {frame} with skip {skip}, probes {probes}, second layer {}: {n} allocations",
                c.layer2 != 0
            );
        }
        if c.layer2 == 0 {
            assert_eq!(out.data, expected, "skip {skip}, probes {probes}");
        }
    }
}
