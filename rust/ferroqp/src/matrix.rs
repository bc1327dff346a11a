//! Dense (row-major) and compressed-sparse-column matrices, with the products the
//! solvers need. Construction validates; products never allocate.

use crate::error::{Error, Result};

/// Row-major dense matrix, the layout of a C-contiguous numpy array.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseMatrix {
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
}

/// Compressed sparse column matrix with sorted, unique row indices in each column.
#[derive(Debug, Clone, PartialEq)]
pub struct CscMatrix {
    nrows: usize,
    ncols: usize,
    colptr: Vec<usize>,
    rowind: Vec<usize>,
    values: Vec<f64>,
}

/// A matrix argument: dense or sparse.
#[derive(Debug, Clone, PartialEq)]
pub enum Matrix {
    Dense(DenseMatrix),
    Sparse(CscMatrix),
}

/// True if every entry is finite: `x·0` is NaN exactly for ±inf and NaN, and sixteen
/// independent sums of it vectorize (a short-circuiting scan does not).
pub fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 16];
    let mut chunks = v.chunks_exact(16);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x * 0.0;
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|x| x * 0.0).sum();
    acc.iter().sum::<f64>() + tail == 0.0
}

fn check_finite(arg: &'static str, values: &[f64]) -> Result<()> {
    if all_finite(values) {
        return Ok(());
    }
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(Error::problem(
            arg,
            format!(
                "contains a non-finite value ({}) at stored entry {k}",
                values[k]
            ),
        )),
    }
}

impl DenseMatrix {
    /// Wraps row-major `data` of shape `nrows × ncols`; rejects non-finite entries.
    pub fn new(arg: &'static str, nrows: usize, ncols: usize, data: Vec<f64>) -> Result<Self> {
        if data.len() != nrows * ncols {
            return Err(Error::problem(
                arg,
                format!("has {} values, expected {nrows}×{ncols}", data.len()),
            ));
        }
        check_finite(arg, &data)?;
        Ok(Self { nrows, ncols, data })
    }

    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self {
            nrows,
            ncols,
            data: vec![0.0; nrows * ncols],
        }
    }
    pub fn nrows(&self) -> usize {
        self.nrows
    }
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    pub fn data(&self) -> &[f64] {
        &self.data
    }
    pub fn data_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.ncols + j]
    }
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.ncols..(i + 1) * self.ncols]
    }
    #[inline]
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.data[i * self.ncols..(i + 1) * self.ncols]
    }
}

impl CscMatrix {
    /// Wraps CSC arrays; rejects inconsistent pointers, out-of-range, unsorted or duplicate
    /// row indices, and non-finite values.
    pub fn new(
        arg: &'static str,
        nrows: usize,
        ncols: usize,
        colptr: Vec<usize>,
        rowind: Vec<usize>,
        values: Vec<f64>,
    ) -> Result<Self> {
        if colptr.len() != ncols + 1 || colptr[0] != 0 {
            return Err(Error::problem(arg, "column pointer array is malformed"));
        }
        let nnz = colptr[ncols];
        if rowind.len() != nnz || values.len() != nnz {
            return Err(Error::problem(
                arg,
                "row index and value arrays must both have the length given by the column pointers",
            ));
        }
        for j in 0..ncols {
            let (s, e) = (colptr[j], colptr[j + 1]);
            if e < s || e > nnz {
                return Err(Error::problem(
                    arg,
                    "column pointers must be non-decreasing",
                ));
            }
            let rows = &rowind[s..e];
            if rows.iter().any(|&i| i >= nrows) {
                return Err(Error::problem(
                    arg,
                    format!("row index out of range in column {j}"),
                ));
            }
            if rows.windows(2).any(|w| w[0] >= w[1]) {
                return Err(Error::problem(
                    arg,
                    format!("row indices in column {j} are unsorted or duplicated"),
                ));
            }
        }
        check_finite(arg, &values)?;
        Ok(Self {
            nrows,
            ncols,
            colptr,
            rowind,
            values,
        })
    }

    pub fn nrows(&self) -> usize {
        self.nrows
    }
    pub fn ncols(&self) -> usize {
        self.ncols
    }
    pub fn nnz(&self) -> usize {
        self.values.len()
    }
    pub fn colptr(&self) -> &[usize] {
        &self.colptr
    }
    pub fn rowind(&self) -> &[usize] {
        &self.rowind
    }
    pub fn values(&self) -> &[f64] {
        &self.values
    }
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }
    /// Same dimensions and sparsity pattern.
    pub fn same_pattern(&self, other: &CscMatrix) -> bool {
        self.nrows == other.nrows
            && self.ncols == other.ncols
            && self.colptr == other.colptr
            && self.rowind == other.rowind
    }
    /// `(row, value)` pairs of column `j`.
    #[inline]
    pub fn col(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.colptr[j]..self.colptr[j + 1];
        self.rowind[r.clone()]
            .iter()
            .copied()
            .zip(self.values[r].iter().copied())
    }

    /// The upper triangle (including the diagonal) of a square matrix.
    pub fn upper_triangle(&self) -> CscMatrix {
        let mut colptr = Vec::with_capacity(self.ncols + 1);
        let mut rowind = Vec::new();
        let mut values = Vec::new();
        colptr.push(0);
        for j in 0..self.ncols {
            for (i, v) in self.col(j) {
                if i <= j {
                    rowind.push(i);
                    values.push(v);
                }
            }
            colptr.push(rowind.len());
        }
        CscMatrix {
            nrows: self.nrows,
            ncols: self.ncols,
            colptr,
            rowind,
            values,
        }
    }

    /// Transpose, with sorted indices.
    pub fn transpose(&self) -> CscMatrix {
        let mut count = vec![0usize; self.nrows + 1];
        for &i in &self.rowind {
            count[i + 1] += 1;
        }
        for i in 0..self.nrows {
            count[i + 1] += count[i];
        }
        let colptr = count.clone();
        let mut next = count;
        let mut rowind = vec![0; self.nnz()];
        let mut values = vec![0.0; self.nnz()];
        for j in 0..self.ncols {
            for (i, v) in self.col(j) {
                let k = next[i];
                rowind[k] = j;
                values[k] = v;
                next[i] += 1;
            }
        }
        CscMatrix {
            nrows: self.ncols,
            ncols: self.nrows,
            colptr,
            rowind,
            values,
        }
    }

    /// Builds a CSC matrix holding every entry of a dense one (of its upper triangle when
    /// `upper`), zeros included, so that later value updates keep the same pattern.
    pub fn from_dense_all(d: &DenseMatrix, upper: bool) -> CscMatrix {
        Self::collect_dense(d, upper, true)
    }

    /// Builds a CSC matrix from a dense one, dropping exact zeros.
    pub fn from_dense(d: &DenseMatrix) -> CscMatrix {
        Self::collect_dense(d, false, false)
    }

    fn collect_dense(d: &DenseMatrix, upper: bool, keep_zeros: bool) -> CscMatrix {
        let mut colptr = Vec::with_capacity(d.ncols + 1);
        let mut rowind = Vec::new();
        let mut values = Vec::new();
        colptr.push(0);
        for j in 0..d.ncols {
            let rows = if upper { (j + 1).min(d.nrows) } else { d.nrows };
            for i in 0..rows {
                let v = d.get(i, j);
                if keep_zeros || v != 0.0 {
                    rowind.push(i);
                    values.push(v);
                }
            }
            colptr.push(rowind.len());
        }
        CscMatrix {
            nrows: d.nrows,
            ncols: d.ncols,
            colptr,
            rowind,
            values,
        }
    }
}

impl Matrix {
    pub fn nrows(&self) -> usize {
        match self {
            Matrix::Dense(d) => d.nrows(),
            Matrix::Sparse(s) => s.nrows(),
        }
    }
    pub fn ncols(&self) -> usize {
        match self {
            Matrix::Dense(d) => d.ncols(),
            Matrix::Sparse(s) => s.ncols(),
        }
    }
    pub fn is_dense(&self) -> bool {
        matches!(self, Matrix::Dense(_))
    }
    /// Values as stored (row-major for dense).
    pub fn values(&self) -> &[f64] {
        match self {
            Matrix::Dense(d) => d.data(),
            Matrix::Sparse(s) => s.values(),
        }
    }
    pub fn values_mut(&mut self) -> &mut [f64] {
        match self {
            Matrix::Dense(d) => d.data_mut(),
            Matrix::Sparse(s) => s.values_mut(),
        }
    }
    pub fn to_csc(&self) -> CscMatrix {
        match self {
            Matrix::Dense(d) => CscMatrix::from_dense(d),
            Matrix::Sparse(s) => s.clone(),
        }
    }

    /// `out = M x`.
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        match self {
            Matrix::Dense(d) => {
                for (i, o) in out.iter_mut().enumerate() {
                    *o = dot(d.row(i), x);
                }
            }
            Matrix::Sparse(s) => {
                out.fill(0.0);
                for (j, &xj) in x.iter().enumerate() {
                    if xj != 0.0 {
                        for (i, v) in s.col(j) {
                            out[i] += v * xj;
                        }
                    }
                }
            }
        }
    }

    /// `out = Mᵀ y`.
    pub fn mul_t_vec(&self, y: &[f64], out: &mut [f64]) {
        match self {
            Matrix::Dense(d) => {
                out.fill(0.0);
                for (i, &yi) in y.iter().enumerate() {
                    if yi != 0.0 {
                        axpy(yi, d.row(i), out);
                    }
                }
            }
            Matrix::Sparse(s) => {
                for (j, o) in out.iter_mut().enumerate() {
                    *o = s.col(j).map(|(i, v)| v * y[i]).sum();
                }
            }
        }
    }

    /// `out = P x` for a symmetric `P` stored as its upper triangle (sparse) or in full
    /// (dense).
    pub fn sym_mul_vec(&self, x: &[f64], out: &mut [f64]) {
        match self {
            Matrix::Dense(_) => self.mul_vec(x, out),
            Matrix::Sparse(s) => {
                out.fill(0.0);
                for j in 0..s.ncols() {
                    let xj = x[j];
                    let mut acc = 0.0;
                    for (i, v) in s.col(j) {
                        out[i] += v * xj;
                        if i != j {
                            acc += v * x[i];
                        }
                    }
                    out[j] += acc;
                }
            }
        }
    }

    /// Scales `M ← diag(left) M diag(right)`.
    pub fn scale(&mut self, left: &[f64], right: &[f64]) {
        match self {
            Matrix::Dense(d) => {
                for i in 0..d.nrows() {
                    let li = left[i];
                    for (v, r) in d.row_mut(i).iter_mut().zip(right) {
                        *v *= li * r;
                    }
                }
            }
            Matrix::Sparse(s) => {
                for j in 0..s.ncols {
                    for k in s.colptr[j]..s.colptr[j + 1] {
                        s.values[k] *= left[s.rowind[k]] * right[j];
                    }
                }
            }
        }
    }

    /// ∞-norm of each column, taking a symmetric upper-stored `P` into account when `sym`.
    pub fn col_inf_norms(&self, sym: bool, out: &mut [f64]) {
        out.fill(0.0);
        match self {
            Matrix::Dense(d) => {
                for i in 0..d.nrows() {
                    for (o, v) in out.iter_mut().zip(d.row(i)) {
                        *o = o.max(v.abs());
                    }
                }
            }
            Matrix::Sparse(s) => {
                for j in 0..s.ncols {
                    for (i, v) in s.col(j) {
                        out[j] = out[j].max(v.abs());
                        if sym && i != j {
                            out[i] = out[i].max(v.abs());
                        }
                    }
                }
            }
        }
    }

    /// ∞-norm of each row.
    pub fn row_inf_norms(&self, out: &mut [f64]) {
        out.fill(0.0);
        match self {
            Matrix::Dense(d) => {
                for (i, o) in out.iter_mut().enumerate() {
                    *o = d.row(i).iter().fold(0.0, |a: f64, v| a.max(v.abs()));
                }
            }
            Matrix::Sparse(s) => {
                for j in 0..s.ncols {
                    for (i, v) in s.col(j) {
                        out[i] = out[i].max(v.abs());
                    }
                }
            }
        }
    }
}

#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four accumulators let the compiler vectorize without reassociating the caller's sum.
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let chunks = a.len() / 4;
    for c in 0..chunks {
        let k = 4 * c;
        acc[0] += a[k] * b[k];
        acc[1] += a[k + 1] * b[k + 1];
        acc[2] += a[k + 2] * b[k + 2];
        acc[3] += a[k + 3] * b[k + 3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for k in 4 * chunks..a.len() {
        s += a[k] * b[k];
    }
    s
}

#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (DenseMatrix, CscMatrix) {
        let d = DenseMatrix::new("A", 2, 3, vec![1.0, 0.0, 2.0, 0.0, 3.0, 4.0]).unwrap();
        let s = CscMatrix::from_dense(&d);
        (d, s)
    }

    #[test]
    fn dot_matches_the_naive_sum() {
        for n in 0..11 {
            let a: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
            let b: Vec<f64> = (0..n).map(|i| 2.0 - i as f64).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - naive).abs() <= 1e-12 * (1.0 + naive.abs()));
        }
    }

    #[test]
    fn dense_and_sparse_products_agree() {
        let (d, s) = sample();
        let (d, s) = (Matrix::Dense(d), Matrix::Sparse(s));
        let x = [1.0, -1.0, 0.5];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        d.mul_vec(&x, &mut a);
        s.mul_vec(&x, &mut b);
        assert_eq!(a, [2.0, -1.0]);
        assert_eq!(a, b);
        let y = [2.0, 1.0];
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        d.mul_t_vec(&y, &mut a);
        s.mul_t_vec(&y, &mut b);
        assert_eq!(a, [2.0, 3.0, 8.0]);
        assert_eq!(a, b);
    }

    #[test]
    fn symmetric_upper_product() {
        let full = DenseMatrix::new("P", 2, 2, vec![2.0, 1.0, 1.0, 3.0]).unwrap();
        let up = Matrix::Sparse(CscMatrix::from_dense(&full).upper_triangle());
        let mut out = [0.0; 2];
        up.sym_mul_vec(&[1.0, 2.0], &mut out);
        assert_eq!(out, [4.0, 7.0]);
    }

    #[test]
    fn transpose_round_trip() {
        let (_, s) = sample();
        assert_eq!(s.transpose().transpose(), s);
    }

    #[test]
    fn rejects_malformed_csc() {
        let e = CscMatrix::new("A", 2, 1, vec![0, 2], vec![1, 0], vec![1.0, 2.0]).unwrap_err();
        assert!(matches!(e, Error::InvalidProblem { arg: "A", .. }));
        let e = CscMatrix::new("A", 2, 1, vec![0, 2], vec![0, 0], vec![1.0, 2.0]).unwrap_err();
        assert!(e.to_string().contains("duplicated"));
        let e = CscMatrix::new("A", 2, 1, vec![0, 1], vec![5], vec![1.0]).unwrap_err();
        assert!(e.to_string().contains("out of range"));
        let e = CscMatrix::new("P", 1, 1, vec![0, 1], vec![0], vec![f64::NAN]).unwrap_err();
        assert!(e.to_string().contains("non-finite"));
        let e = DenseMatrix::new("G", 2, 2, vec![1.0; 3]).unwrap_err();
        assert!(matches!(e, Error::InvalidProblem { arg: "G", .. }));
    }
}
