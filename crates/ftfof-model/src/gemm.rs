//! Safe wrapper over `matrixmultiply::sgemm` with bounds checked against the slices.

/// Row and column stride of a matrix view.
pub(crate) type Strides = (usize, usize);

/// `C ← alpha·A·B + beta·C` with `A` m×k, `B` k×n, `C` m×n, all given by strides into slices.
///
/// The bounds are checked (an out-of-range view is a bug of this crate, never bad user input,
/// because every public entry point validates shapes first).
#[allow(clippy::too_many_arguments)]
pub(crate) fn sgemm(
    m: usize,
    k: usize,
    n: usize,
    alpha: f32,
    a: &[f32],
    sa: Strides,
    b: &[f32],
    sb: Strides,
    beta: f32,
    c: &mut [f32],
    sc: Strides,
) {
    if m == 0 || n == 0 {
        return;
    }
    let last = |rows: usize, cols: usize, s: Strides| (rows - 1) * s.0 + (cols - 1) * s.1;
    assert!(last(m, n, sc) < c.len(), "gemm C view out of range");
    if k > 0 {
        assert!(last(m, k, sa) < a.len(), "gemm A view out of range");
        assert!(last(k, n, sb) < b.len(), "gemm B view out of range");
    }
    // SAFETY: every element addressed by the three views lies inside its slice (checked above),
    // and `c` is uniquely borrowed, so it does not alias `a` or `b`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            alpha,
            a.as_ptr(),
            sa.0 as isize,
            sa.1 as isize,
            b.as_ptr(),
            sb.0 as isize,
            sb.1 as isize,
            beta,
            c.as_mut_ptr(),
            sc.0 as isize,
            sc.1 as isize,
        );
    }
}
