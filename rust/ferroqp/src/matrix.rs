//! Dense (row-major) and compressed-sparse-column matrices, with the products the
//! solvers need. Construction validates; products never allocate.

use crate::error::{Error, Result};
use crate::linalg::kernels::{axpy, dot};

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

    /// Builds a CSC matrix from arrays as a caller holds them (scipy's `indptr`, `indices`,
    /// `data`, or a transposed CSR): the structure is validated before anything reads it
    /// (`colptr` of length `ncols + 1`, starting at 0, non-decreasing, ending at most at the
    /// length of `rowind` and `values`; every row index below `nrows`), then the row indices
    /// are sorted within each column and duplicates summed, on a copy. Entries beyond
    /// `colptr[ncols]` are ignored, as scipy does.
    pub fn canonical(
        arg: &'static str,
        nrows: usize,
        ncols: usize,
        colptr: &[i64],
        rowind: &[i64],
        values: &[f64],
    ) -> Result<Self> {
        if colptr.len() != ncols + 1 {
            return Err(Error::problem(
                arg,
                format!(
                    "has a column pointer array (indptr) of length {}, expected {} (columns + 1)",
                    colptr.len(),
                    ncols + 1
                ),
            ));
        }
        if colptr[0] != 0 {
            return Err(Error::problem(
                arg,
                "column pointers (indptr) must start at 0",
            ));
        }
        if let Some(j) = colptr.windows(2).position(|w| w[1] < w[0]) {
            return Err(Error::problem(
                arg,
                format!("column pointers (indptr) decrease at column {j}"),
            ));
        }
        let nnz = colptr[ncols];
        if nnz as u64 > rowind.len().min(values.len()) as u64 {
            return Err(Error::problem(
                arg,
                format!(
                    "column pointers (indptr) end at {nnz}, past the {} stored indices and {} values",
                    rowind.len(),
                    values.len()
                ),
            ));
        }
        let nnz = nnz as usize;
        if let Some(k) = rowind[..nnz]
            .iter()
            .position(|&i| i < 0 || i as u64 >= nrows as u64)
        {
            return Err(Error::problem(
                arg,
                format!(
                    "row index {} at stored entry {k} is out of range for {nrows} rows",
                    rowind[k]
                ),
            ));
        }
        check_finite(arg, &values[..nnz])?;
        let mut out_ptr = Vec::with_capacity(ncols + 1);
        let mut out_ind = Vec::with_capacity(nnz);
        let mut out_val = Vec::with_capacity(nnz);
        out_ptr.push(0);
        let mut order: Vec<usize> = Vec::new();
        for j in 0..ncols {
            let (s, e) = (colptr[j] as usize, colptr[j + 1] as usize);
            order.clear();
            order.extend(s..e);
            if rowind[s..e].windows(2).any(|w| w[0] >= w[1]) {
                order.sort_by_key(|&k| rowind[k]);
            }
            for &k in &order {
                let i = rowind[k] as usize;
                if out_ind.len() > out_ptr[j] && *out_ind.last().expect("nonempty") == i {
                    *out_val.last_mut().expect("nonempty") += values[k];
                } else {
                    out_ind.push(i);
                    out_val.push(values[k]);
                }
            }
            out_ptr.push(out_ind.len());
        }
        // Duplicates summed to ±inf (1e308 + 1e308) are caught like any non-finite entry.
        check_finite(arg, &out_val)?;
        Ok(Self {
            nrows,
            ncols,
            colptr: out_ptr,
            rowind: out_ind,
            values: out_val,
        })
    }

    /// Builds a CSC matrix from coordinate triplets `(row[k], col[k], values[k])`, validated
    /// as [`CscMatrix::canonical`] validates its arrays (duplicates are summed).
    pub fn from_triplets(
        arg: &'static str,
        nrows: usize,
        ncols: usize,
        row: &[i64],
        col: &[i64],
        values: &[f64],
    ) -> Result<Self> {
        if row.len() != col.len() || row.len() != values.len() {
            return Err(Error::problem(
                arg,
                format!(
                    "has {} row indices, {} column indices and {} values; expected equal lengths",
                    row.len(),
                    col.len(),
                    values.len()
                ),
            ));
        }
        if let Some(k) = col.iter().position(|&j| j < 0 || j as u64 >= ncols as u64) {
            return Err(Error::problem(
                arg,
                format!(
                    "column index {} at stored entry {k} is out of range for {ncols} columns",
                    col[k]
                ),
            ));
        }
        let mut colptr = vec![0i64; ncols + 1];
        for &j in col {
            colptr[j as usize + 1] += 1;
        }
        for j in 0..ncols {
            colptr[j + 1] += colptr[j];
        }
        let mut next = colptr.clone();
        let (mut r, mut v) = (vec![0i64; row.len()], vec![0.0; row.len()]);
        for k in 0..row.len() {
            let slot = &mut next[col[k] as usize];
            r[*slot as usize] = row[k];
            v[*slot as usize] = values[k];
            *slot += 1;
        }
        Self::canonical(arg, nrows, ncols, &colptr, &r, &v)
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
    /// The pattern and the values at once, for writing values along the pattern.
    pub fn parts_mut(&mut self) -> (&[usize], &[usize], &mut [f64]) {
        (&self.colptr, &self.rowind, &mut self.values)
    }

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
    /// The diagonal entry `(j, j)` (0 where a sparse matrix stores none).
    pub(crate) fn diagonal(&self, j: usize) -> f64 {
        match self {
            Matrix::Dense(d) => d.get(j, j),
            Matrix::Sparse(s) => s.col(j).find(|&(i, _)| i == j).map_or(0.0, |(_, v)| v),
        }
    }

    /// Writes `Aᵀ` restricted to `rows` into the first `rows.len()` columns of `out` (n × ·,
    /// zeroed by the caller).
    pub(crate) fn gather_rows_t(&self, rows: &[usize], mut out: faer::MatMut<'_, f64>) {
        match self {
            Matrix::Dense(d) => {
                for (k, &i) in rows.iter().enumerate() {
                    for (j, &v) in d.row(i).iter().enumerate() {
                        out[(j, k)] = v;
                    }
                }
            }
            Matrix::Sparse(s) => {
                let mut pos = vec![usize::MAX; s.nrows()];
                for (k, &i) in rows.iter().enumerate() {
                    pos[i] = k;
                }
                for j in 0..out.nrows() {
                    for (i, v) in s.col(j) {
                        if pos[i] != usize::MAX {
                            out[(j, pos[i])] = v;
                        }
                    }
                }
            }
        }
    }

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

#[cfg(test)]
mod tests {
    #[test]
    fn canonical_csc_validates_before_reading_and_sorts() {
        use super::CscMatrix;
        let e = |p: &[i64], i: &[i64]| {
            CscMatrix::canonical("G", 3, 2, p, i, &[1.0; 4])
                .unwrap_err()
                .to_string()
        };
        assert!(e(&[0, 2], &[0, 1]).contains("length 2"));
        assert!(e(&[1, 2, 3], &[0, 1, 2]).contains("start at 0"));
        assert!(e(&[0, 3, 2], &[0, 1, 2]).contains("decrease"));
        assert!(e(&[0, 2, 9], &[0, 1, 2, 0]).contains("past"));
        assert!(e(&[0, 2, 3], &[0, 5, 1]).contains("out of range"));
        assert!(e(&[0, 2, 3], &[0, -1, 1]).contains("out of range"));
        // Unsorted with a duplicate in column 0: sorted and summed on the copy.
        let m = CscMatrix::canonical("G", 3, 2, &[0, 3, 4], &[2, 0, 2, 1], &[1.0, 2.0, 3.0, 4.0])
            .unwrap();
        assert_eq!(m.colptr(), &[0, 2, 3]);
        assert_eq!(m.rowind(), &[0, 2, 1]);
        assert_eq!(m.values(), &[2.0, 4.0, 4.0]);
        let t = CscMatrix::from_triplets(
            "G",
            3,
            2,
            &[2, 0, 2, 1],
            &[0, 0, 0, 1],
            &[1.0, 2.0, 3.0, 4.0],
        )
        .unwrap();
        assert_eq!(t, m);
        assert!(CscMatrix::from_triplets("G", 3, 2, &[0], &[2], &[1.0]).is_err());
        assert!(CscMatrix::from_triplets("G", 3, 2, &[0, 1], &[0], &[1.0]).is_err());
        let big = CscMatrix::canonical("P", 1, 1, &[0, 2], &[0, 0], &[1e308, 1e308]);
        assert!(big.unwrap_err().to_string().contains("non-finite"));
    }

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
