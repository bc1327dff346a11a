//! The stacked constraint operator Ā = [A; E_box] used by ADMM: the user's rows followed by
//! one identity row per variable with a finite bound. Box rows are kept implicit, as an
//! index and a (scaled) coefficient, so they cost O(1) each in every product.

use crate::linalg::dense::parallelism;
use crate::linalg::{DenseCholesky, FactorError};
use crate::matrix::Matrix;
use crate::watch::{block_columns, Watch, COPY_PER_POLL};
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat};

#[derive(Debug, Clone)]
pub(crate) struct Constraints {
    /// The user's rows, scaled.
    pub a: Matrix,
    /// Variable index of each box row.
    pub box_var: Vec<usize>,
    /// Coefficient of each box row (1 before scaling).
    pub box_coef: Vec<f64>,
}

impl Constraints {
    pub fn new(a: Matrix, box_var: Vec<usize>) -> Self {
        let box_coef = vec![1.0; box_var.len()];
        Self {
            a,
            box_var,
            box_coef,
        }
    }
    /// Rows of A.
    pub fn m(&self) -> usize {
        self.a.nrows()
    }
    /// Rows of Ā.
    pub fn rows(&self) -> usize {
        self.a.nrows() + self.box_var.len()
    }
    /// `out = Ā x`.
    pub fn mul(&self, x: &[f64], out: &mut [f64]) {
        let m = self.m();
        self.a.mul_vec(x, &mut out[..m]);
        for ((o, &j), &c) in out[m..].iter_mut().zip(&self.box_var).zip(&self.box_coef) {
            *o = c * x[j];
        }
    }
    /// `out = Āᵀ y`.
    pub fn mul_t(&self, y: &[f64], out: &mut [f64]) {
        let m = self.m();
        self.a.mul_t_vec(&y[..m], out);
        for ((&yk, &j), &c) in y[m..].iter().zip(&self.box_var).zip(&self.box_coef) {
            out[j] += c * yk;
        }
    }
    /// ∞-norm of each column of Ā.
    pub fn col_inf_norms(&self, out: &mut [f64]) {
        self.a.col_inf_norms(false, out);
        for (&j, &c) in self.box_var.iter().zip(&self.box_coef) {
            out[j] = out[j].max(c.abs());
        }
    }
    /// ∞-norm of each row of Ā.
    pub fn row_inf_norms(&self, out: &mut [f64]) {
        let m = self.m();
        self.a.row_inf_norms(&mut out[..m]);
        for (o, &c) in out[m..].iter_mut().zip(&self.box_coef) {
            *o = c.abs();
        }
    }
    /// `Ā ← diag(e) Ā diag(d)`.
    pub fn scale(&mut self, e: &[f64], d: &[f64]) {
        let m = self.m();
        self.a.scale(&e[..m], d);
        for ((c, &j), &ek) in self.box_coef.iter_mut().zip(&self.box_var).zip(&e[m..]) {
            *c *= ek * d[j];
        }
    }
}

/// Forms and factors the dense normal matrix `P + shift·I + ĀᵀWĀ` of `cons` (Ā: the rows of A
/// and the implicit box rows, W = diag(`weights`) over both) into `chol`, with `weighted`
/// (m × n) as scratch for `√W A`: the condensed KKT system of ADMM and of the interior point.
pub(crate) fn factor_normal_form(
    chol: &mut DenseCholesky,
    weighted: &mut Mat<f64>,
    p: &Matrix,
    cons: &Constraints,
    shift: f64,
    weights: &[f64],
    watch: &Watch,
) -> Result<(), FactorError> {
    let (Matrix::Dense(pd), Matrix::Dense(ad)) = (p, &cons.a) else {
        unreachable!("the dense normal form is built only for dense data")
    };
    let (n, m) = (pd.nrows(), ad.nrows());
    let copy_rows = (COPY_PER_POLL / n.max(1)).max(1);
    for i in 0..m {
        let w = weights[i].sqrt();
        for (j, &v) in ad.row(i).iter().enumerate() {
            weighted[(i, j)] = w * v;
        }
        if i % copy_rows == 0 {
            watch.check().map_err(FactorError::Alarm)?;
        }
    }
    let par = parallelism(n.max(m));
    let mut mat = chol.matrix_mut();
    // By blocks of columns and of rows, polled between them: the whole product at
    // n = 3000, m = 6000 is 5·10¹⁰ flops, and eight full columns of it 2·10⁸.
    let block = block_columns(2 * n * m, n);
    for j in (0..n).step_by(block) {
        let cols = block.min(n - j);
        let rows_per_call = block_columns(2 * m * cols, n - j);
        // Columns j.. of the lower triangle: rows j.. of ĀᵀWĀ.
        for i in (j..n).step_by(rows_per_call) {
            let rows = rows_per_call.min(n - i);
            faer::linalg::matmul::matmul(
                mat.rb_mut().submatrix_mut(i, j, rows, cols),
                Accum::Replace,
                weighted.transpose().subrows(i, rows),
                weighted.as_ref().subcols(j, cols),
                1.0,
                par,
            );
            watch.check().map_err(FactorError::Alarm)?;
        }
    }
    for i in 0..n {
        for j in 0..=i {
            mat[(i, j)] += pd.get(i, j);
        }
        mat[(i, i)] += shift;
    }
    for (k, (&j, &c)) in cons.box_var.iter().zip(&cons.box_coef).enumerate() {
        mat[(j, j)] += weights[m + k] * c * c;
    }
    chol.factor(watch)
}
