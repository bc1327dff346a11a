//! The dot product of the active-set loops. A plain `zip().map().sum()` is a serial chain
//! of dependent additions (the compiler may not reassociate floating point), so it runs at
//! one add per cycle; four independent accumulators let it vectorize.

#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let i = 4 * c;
        acc[0] += a[i] * b[i];
        acc[1] += a[i + 1] * b[i + 1];
        acc[2] += a[i + 2] * b[i + 2];
        acc[3] += a[i + 3] * b[i + 3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for i in 4 * chunks..n {
        s += a[i] * b[i];
    }
    s
}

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
    fn matches_the_naive_sum() {
        for n in 0..11 {
            let a: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
            let b: Vec<f64> = (0..n).map(|i| 2.0 - i as f64).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((super::dot(&a, &b) - naive).abs() <= 1e-12 * (1.0 + naive.abs()));
        }
    }

    #[test]
    fn mat_t_vec_is_one_dot_per_column() {
        for (n, cols) in [(0, 3), (3, 0), (1, 1), (7, 5), (33, 9)] {
            let m: Vec<f64> = (0..n * cols).map(|i| (i as f64).sin()).collect();
            let x: Vec<f64> = (0..n).map(|i| 1.0 - 0.1 * i as f64).collect();
            let mut out = vec![f64::NAN; cols];
            super::mat_t_vec(&m, n, cols, &x, &mut out);
            for c in 0..cols {
                let naive = super::dot(&m[c * n..(c + 1) * n], &x);
                assert!((out[c] - naive).abs() <= 1e-12 * (1.0 + naive.abs()));
            }
        }
    }
}
