//! The matrix–vector kernel of the active-set loops (their dot products are
//! [`crate::matrix::dot`], four accumulators that vectorize).

/// `out = Mᵀx` for `M` stored column-major `n × cols` in `m`: one dot product per column,
/// through faer's matrix–vector kernel, which dispatches to the CPU's SIMD width at run time
/// (the loops of this crate are compiled for the baseline target).
pub(super) fn mat_t_vec(m: &[f64], n: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    if n == 0 || cols == 0 {
        out[..cols].fill(0.0);
        return;
    }
    let a = faer::MatRef::from_column_major_slice(&m[..n * cols], n, cols);
    let x = faer::MatRef::from_column_major_slice(&x[..n], n, 1);
    let out = faer::MatMut::from_column_major_slice_mut(&mut out[..cols], cols, 1);
    faer::linalg::matmul::matmul(
        out,
        faer::Accum::Replace,
        a.transpose(),
        x,
        1.0,
        faer::Par::Seq,
    );
}

#[cfg(test)]
mod tests {
    #[test]
    fn mat_t_vec_is_one_dot_per_column() {
        for (n, cols) in [(0, 3), (3, 0), (1, 1), (7, 5), (33, 9)] {
            let m: Vec<f64> = (0..n * cols).map(|i| (i as f64).sin()).collect();
            let x: Vec<f64> = (0..n).map(|i| 1.0 - 0.1 * i as f64).collect();
            let mut out = vec![f64::NAN; cols];
            super::mat_t_vec(&m, n, cols, &x, &mut out);
            for c in 0..cols {
                let naive = crate::matrix::dot(&m[c * n..(c + 1) * n], &x);
                assert!((out[c] - naive).abs() <= 1e-12 * (1.0 + naive.abs()));
            }
        }
    }
}
