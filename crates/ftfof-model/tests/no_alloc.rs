//! Allocation in the inference forward pass, counted with a wrapping global allocator (this test
//! binary has a single test, so nothing else allocates concurrently).
//!
//! Once the workspace is warm, this crate allocates nothing; the only allocations left are
//! `matrixmultiply`'s own packing buffer, one per GEMM call (two GEMMs per step, one at t = 0),
//! independent of the batch size.

use ftfof_model::{Gru, GruWorkspace};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to the system allocator unchanged, only counting allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    let before = ALLOCS.load(Ordering::SeqCst);
    f();
    ALLOCS.load(Ordering::SeqCst) - before
}

#[test]
fn forward_allocates_only_gemm_packing_buffers() {
    let (f, h, b, t) = (5, 16, 8, 12);
    let model = Gru::init(f, h, 3).unwrap();
    let x: Vec<f32> = (0..b * t * f).map(|k| (k as f32 * 0.1).sin()).collect();
    let mut y = vec![0.0; b * t];
    let mut ws = GruWorkspace::new();
    model.forward(&x, b, t, &mut y, &mut ws).unwrap();
    let gemm_calls = 2 * t - 1;
    let n_full = count(|| model.forward(&x, b, t, &mut y, &mut ws).unwrap());
    assert!(
        n_full <= gemm_calls,
        "{n_full} allocations for {gemm_calls} GEMM calls"
    );
    // Not per row: a smaller batch in the same workspace allocates exactly as often.
    let n_one = count(|| {
        model
            .forward(&x[..f * t], 1, t, &mut y[..t], &mut ws)
            .unwrap()
    });
    assert_eq!(n_one, n_full);
    // The one-workspace parallel path runs on the calling thread, like `forward`.
    let mut one = [GruWorkspace::with_capacity(b, t, h, f)];
    let n_par = count(|| model.forward_parallel(&x, b, t, &mut y, &mut one).unwrap());
    assert_eq!(n_par, n_full);
}
