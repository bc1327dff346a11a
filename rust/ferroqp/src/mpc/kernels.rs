//! Row-major dense kernels for the block recursions. Tiny products (a few outputs by a few
//! states) are plain loops; products along a whole block row of S (the O(N²) part of
//! assembly) and the per-step nx×nx-by-nx×nu ones go to faer's GEMM, whose SIMD kernels
//! are picked at run time (plain loops compile for baseline x86-64), which measured faster.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// A row-major m×n view with row stride `ld`. Built as the transpose of a column-major
/// view: faer 0.24.4's `MatMut::from_row_major_slice_with_stride_mut` swaps the strides.
fn row_major_mut(c: &mut [f64], m: usize, n: usize, ld: usize) -> MatMut<'_, f64> {
    MatMut::from_column_major_slice_with_stride_mut(c, n, m, ld).transpose_mut()
}

/// `c += a·b` with `a` m×k, `b` k×n.
pub(super) fn mm_acc(c: &mut [f64], a: &[f64], b: &[f64], m: usize, k: usize, n: usize) {
    for i in 0..m {
        let ci = &mut c[i * n..(i + 1) * n];
        for p in 0..k {
            let aip = a[i * k + p];
            if aip != 0.0 {
                for (cv, bv) in ci.iter_mut().zip(&b[p * n..(p + 1) * n]) {
                    *cv += aip * bv;
                }
            }
        }
    }
}

/// `c (+)= a·b` (`accum`) with `a` m×k contiguous and `b`, `c` (k×n, m×n) stored with row
/// strides `ldb`, `ldc`: how block rows of a larger matrix are written in place.
#[allow(clippy::too_many_arguments)]
pub(super) fn mm_ld(
    c: &mut [f64],
    ldc: usize,
    a: &[f64],
    b: &[f64],
    ldb: usize,
    m: usize,
    k: usize,
    n: usize,
    accum: Accum,
) {
    gemm_ld(
        c,
        ldc,
        MatRef::from_row_major_slice(&a[..m * k], m, k),
        b,
        ldb,
        n,
        accum,
    );
}

/// `c (+)= a·b` through faer's GEMM (`a` m×k as a view, `b` k×n and `c` m×n row-major with
/// row strides `ldb`, `ldc`).
fn gemm_ld(
    c: &mut [f64],
    ldc: usize,
    a: MatRef<'_, f64>,
    b: &[f64],
    ldb: usize,
    n: usize,
    accum: Accum,
) {
    let (m, k) = (a.nrows(), a.ncols());
    matmul(
        row_major_mut(c, m, n, ldc),
        accum,
        a,
        MatRef::from_row_major_slice_with_stride(b, k, n, ldb),
        1.0,
        Par::Seq,
    );
}

/// `c = a·b` with `a` m×k, `b` k×n.
pub(super) fn mm(c: &mut [f64], a: &[f64], b: &[f64], m: usize, k: usize, n: usize) {
    c[..m * n].fill(0.0);
    mm_acc(c, a, b, m, k, n);
}

/// `c += aᵀ·b` with `a` k×m, `b` k×n.
pub(super) fn mtm_acc(c: &mut [f64], a: &[f64], b: &[f64], m: usize, k: usize, n: usize) {
    for p in 0..k {
        let bp = &b[p * n..(p + 1) * n];
        for i in 0..m {
            let api = a[p * m + i];
            if api != 0.0 {
                for (cv, bv) in c[i * n..(i + 1) * n].iter_mut().zip(bp) {
                    *cv += api * bv;
                }
            }
        }
    }
}

/// `c (+)= aᵀ·b` (`accum`) with `a` k×m contiguous and `b`, `c` (k×n, m×n) stored with row
/// strides `ldb`, `ldc`.
#[allow(clippy::too_many_arguments)]
pub(super) fn mtm_ld(
    c: &mut [f64],
    ldc: usize,
    a: &[f64],
    b: &[f64],
    ldb: usize,
    m: usize,
    k: usize,
    n: usize,
    accum: Accum,
) {
    gemm_ld(
        c,
        ldc,
        MatRef::from_row_major_slice(&a[..k * m], k, m).transpose(),
        b,
        ldb,
        n,
        accum,
    );
}

/// `y += a·x` with `a` m×n.
pub(super) fn mv_acc(y: &mut [f64], a: &[f64], x: &[f64], m: usize, n: usize) {
    for i in 0..m {
        y[i] += a[i * n..(i + 1) * n]
            .iter()
            .zip(x)
            .map(|(p, q)| p * q)
            .sum::<f64>();
    }
}

/// `y += aᵀ·x` with `a` m×n.
pub(super) fn mtv_acc(y: &mut [f64], a: &[f64], x: &[f64], m: usize, n: usize) {
    for i in 0..m {
        let xi = x[i];
        if xi != 0.0 {
            for (yv, av) in y[..n].iter_mut().zip(&a[i * n..(i + 1) * n]) {
                *yv += av * xi;
            }
        }
    }
}

/// Adds the `r`×`c` block `b` (row-major) at block position (`i0`, `j0`) of the row-major
/// matrix `dst` with `ld` columns, scaled by `alpha`.
#[allow(clippy::too_many_arguments)]
pub(super) fn add_block(
    dst: &mut [f64],
    ld: usize,
    i0: usize,
    j0: usize,
    b: &[f64],
    r: usize,
    c: usize,
    alpha: f64,
) {
    for i in 0..r {
        let row = &mut dst[(i0 + i) * ld + j0..(i0 + i) * ld + j0 + c];
        for (d, s) in row.iter_mut().zip(&b[i * c..(i + 1) * c]) {
            *d += alpha * s;
        }
    }
}

/// Like [`add_block`] with the transpose of the `r`×`c` block `b` (so a `c`×`r` block).
#[allow(clippy::too_many_arguments)]
pub(super) fn add_block_t(
    dst: &mut [f64],
    ld: usize,
    i0: usize,
    j0: usize,
    b: &[f64],
    r: usize,
    c: usize,
    alpha: f64,
) {
    for i in 0..r {
        for j in 0..c {
            dst[(i0 + j) * ld + j0 + i] += alpha * b[i * c + j];
        }
    }
}
