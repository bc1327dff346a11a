//! Dense Cholesky: small matrices through this crate's kernels (`small`), larger ones through
//! faer's in-place kernels; the workspace is sized once, so refactoring and solving never
//! allocate.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::{factor, solve};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Conj, Mat, MatMut, MatRef, Par};

use super::small;
use crate::watch::{block_columns, Alarm, Watch};

/// Below this dimension faer's threading costs more than it saves.
const PARALLEL_MIN_DIM: usize = 384;
/// From this dimension on the factorization runs by panels of [`PANEL`] columns, polling the
/// watch between them (about 10⁸ flops of trailing update at n = 3000), so that a time limit
/// or Ctrl-C stops it; below it one call into faer takes a few milliseconds at most.
const PANELED_MIN_DIM: usize = 512;
const PANEL: usize = 128;
/// A factor of lower bandwidth `b ≥ 1` with `BAND_FACTOR·(b + 1) ≤ n` is applied by banded
/// loops (`2·n·b` flops) instead of the dense kernels (`n²`): a sparse P densified, such as
/// IS-MPC's ZMP-difference cost (`b = 1`), then costs O(n) per solve, and NNLS forms its `M`
/// the same way (0.9 → 0.2 ms at n = 332). The margin keeps the dense kernels, faster per
/// flop, wherever the band saves less, and with them the rounding the Maros–Meszaros results
/// at 1e-9 rest on (a factor of 8 took QGROW7, b = 29 at n = 301, to a gap of 7e-9). A
/// diagonal `L` keeps the dense kernels as well.
const BAND_FACTOR: usize = 32;

/// Why a factorization did not complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorError {
    /// The matrix is not positive definite.
    NotPositiveDefinite,
    /// The watch rang (time limit or interrupt) before the factor was complete.
    Alarm(Alarm),
}

/// Cholesky factor `M = L Lᵀ` of a dense symmetric positive-definite matrix.
pub struct DenseCholesky {
    n: usize,
    storage: Storage,
    par: Par,
    /// The factor's lower bandwidth when the solves use banded loops (set by `factor`).
    band: Option<usize>,
    /// With `band`, the reciprocals of L's diagonal (set by `factor`; empty otherwise, to
    /// spare small factors an allocation): a banded solve is a chain of dependent steps, and
    /// a division in each one doubled its latency.
    inv_diag: Vec<f64>,
}

/// Column-major storage of the matrix and its factor.
enum Storage {
    /// Up to [`small::SMALL_DIM`]: contiguous columns for the small kernels, with the
    /// reciprocals of L's diagonal (a plain allocation: faer's aligned one cost more than the
    /// factorization at n = 10).
    Small { l: Vec<f64>, inv_diag: Vec<f64> },
    /// Above it: faer's matrix and the scratch of its kernels.
    Large { l: Mat<f64>, buf: MemBuffer },
}

/// A copy of the factor with scratch of its own (faer's scratch buffer is not `Clone`).
impl Clone for DenseCholesky {
    fn clone(&self) -> Self {
        let mut copy = Self::new(self.n);
        match (&mut copy.storage, &self.storage) {
            (
                Storage::Small { l, inv_diag },
                Storage::Small {
                    l: l0,
                    inv_diag: d0,
                },
            ) => {
                l.copy_from_slice(l0);
                inv_diag.copy_from_slice(d0);
            }
            (Storage::Large { l, .. }, Storage::Large { l: l0, .. }) => l.copy_from(l0),
            _ => unreachable!("the storage kind follows the dimension"),
        }
        copy.band = self.band;
        copy.inv_diag.clone_from(&self.inv_diag);
        copy
    }
}

/// faer's threads from [`PARALLEL_MIN_DIM`] on, except inside a batch, whose threads are
/// busy with other problems (and whose answers must not depend on their number).
pub(crate) fn parallelism(dim: usize) -> Par {
    if dim >= PARALLEL_MIN_DIM && !crate::batch::in_batch() {
        Par::rayon(0)
    } else {
        Par::Seq
    }
}

impl DenseCholesky {
    pub fn new(n: usize) -> Self {
        let par = parallelism(n);
        let storage = if n <= small::SMALL_DIM {
            Storage::Small {
                l: vec![0.0; n * n],
                inv_diag: vec![0.0; n],
            }
        } else {
            let req = factor::cholesky_in_place_scratch::<f64>(n, par, Default::default())
                .or(solve::solve_in_place_scratch::<f64>(n, 1, par));
            Storage::Large {
                l: Mat::zeros(n, n),
                buf: MemBuffer::new(req),
            }
        };
        Self {
            n,
            storage,
            par,
            band: None,
            inv_diag: Vec::new(),
        }
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Storage for the matrix to factor; only the lower triangle is read.
    pub fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        let n = self.n;
        match &mut self.storage {
            Storage::Small { l, .. } => MatMut::from_column_major_slice_mut(l, n, n),
            Storage::Large { l, .. } => l.as_mut(),
        }
    }

    /// The factor `L` after [`Self::factor`] (lower triangle; the upper part is stale).
    pub fn l(&self) -> MatRef<'_, f64> {
        match &self.storage {
            Storage::Small { l, .. } => MatRef::from_column_major_slice(l, self.n, self.n),
            Storage::Large { l, .. } => l.as_ref(),
        }
    }

    /// Column `j` of the storage.
    pub(crate) fn col(&self, j: usize) -> &[f64] {
        match &self.storage {
            Storage::Small { l, .. } => &l[j * self.n..(j + 1) * self.n],
            Storage::Large { l, .. } => l.col_as_slice(j),
        }
    }

    /// `L`'s lower bandwidth after [`Self::factor`] if the solves use banded loops (see
    /// [`BAND_FACTOR`]).
    pub fn band(&self) -> Option<usize> {
        self.band
    }

    /// The lower bandwidth of `L` after [`Self::factor`]: the largest `i − j` with
    /// `L[i, j] ≠ 0`.
    fn lower_bandwidth(&self) -> usize {
        let n = self.dim();
        (0..n)
            .map(|j| {
                let col = &self.col(j)[j..];
                col.iter().rposition(|&v| v != 0.0).unwrap_or(0)
            })
            .max()
            .unwrap_or(0)
    }

    /// Solves `L X = B` in place for `L` of lower bandwidth `bw` (see
    /// [`Self::lower_bandwidth`]) and `B` column-major `n × k`: about `2·n·bw` flops per
    /// column against the `n²` of a dense solve, from the columns' first nonzero row on.
    /// Eight columns at a time, so that their recurrences overlap in the pipeline.
    pub fn solve_l_banded(&self, bw: usize, b: &mut [f64]) {
        let n = self.dim();
        for block in b.chunks_mut(8 * n) {
            let first = block
                .chunks_exact(n)
                .filter_map(|c| c.iter().position(|&v| v != 0.0))
                .min();
            let Some(first) = first else { continue };
            for j in first..n {
                let col = self.col(j);
                let inv = match self.inv_diag.get(j) {
                    Some(&inv) => inv,
                    None => 1.0 / col[j],
                };
                let end = n.min(j + bw + 1);
                for x in block.chunks_exact_mut(n) {
                    let xj = x[j] * inv;
                    x[j] = xj;
                    for (xi, &lij) in x[j + 1..end].iter_mut().zip(&col[j + 1..end]) {
                        *xi -= lij * xj;
                    }
                }
            }
        }
    }

    /// Factors the matrix last written through [`Self::matrix_mut`], in place; large
    /// matrices by panels, with `watch` polled between them.
    pub fn factor(&mut self, watch: &Watch) -> Result<(), FactorError> {
        let n = self.n;
        self.band = None;
        let ok = match &mut self.storage {
            Storage::Small { l, inv_diag } => small::cholesky(l, n, n, inv_diag),
            Storage::Large { l, buf } if n < PANELED_MIN_DIM => factor::cholesky_in_place(
                l.as_mut(),
                Default::default(),
                self.par,
                MemStack::new(buf),
                Default::default(),
            )
            .is_ok(),
            Storage::Large { l, buf } => {
                paneled_cholesky(l.as_mut(), buf, self.par, watch)?;
                true
            }
        };
        if !ok {
            return Err(FactorError::NotPositiveDefinite);
        }
        let bw = self.lower_bandwidth();
        self.band = (bw >= 1 && BAND_FACTOR * (bw + 1) <= n).then_some(bw);
        self.inv_diag = match self.band {
            Some(_) => (0..n).map(|j| 1.0 / self.col(j)[j]).collect(),
            None => Vec::new(),
        };
        Ok(())
    }

    /// `1/L[j, j]` per column after [`Self::factor`] of a banded factor (see [`Self::band`]).
    pub(crate) fn inv_diag(&self) -> &[f64] {
        &self.inv_diag
    }

    /// `L x = b` in place by columns of the band.
    pub(crate) fn banded_l(&self, bw: usize, b: &mut [f64]) {
        let n = self.n;
        for j in 0..n {
            let col = self.col(j);
            let xj = b[j] * self.inv_diag[j];
            b[j] = xj;
            let end = n.min(j + bw + 1);
            for (bi, &lij) in b[j + 1..end].iter_mut().zip(&col[j + 1..end]) {
                *bi -= lij * xj;
            }
        }
    }

    /// `Lᵀ x = b` in place, each unknown from its column of the band.
    pub(crate) fn banded_lt(&self, bw: usize, b: &mut [f64]) {
        let n = self.n;
        for j in (0..n).rev() {
            let col = self.col(j);
            let end = n.min(j + bw + 1);
            let below: f64 = b[j + 1..end]
                .iter()
                .zip(&col[j + 1..end])
                .map(|(x, l)| x * l)
                .sum();
            b[j] = (b[j] - below) * self.inv_diag[j];
        }
    }

    /// Solves `L Lᵀ x = b` in place.
    pub fn solve(&mut self, b: &mut [f64]) {
        let n = self.n;
        if let Some(bw) = self.band {
            self.banded_l(bw, b);
            self.banded_lt(bw, b);
            return;
        }
        match &mut self.storage {
            Storage::Small { l, inv_diag } => {
                small::solve_l(l, n, n, inv_diag, b);
                small::solve_lt(l, n, n, inv_diag, b);
            }
            Storage::Large { l, buf } => {
                let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
                let stack = MemStack::new(buf);
                solve::solve_in_place_with_conj(l.as_ref(), Conj::No, rhs, self.par, stack);
            }
        }
    }

    /// Solves `Lᵀ x = b` in place (used to apply `L⁻ᵀ`).
    pub fn solve_lt(&mut self, b: &mut [f64]) {
        let n = self.n;
        if let Some(bw) = self.band {
            return self.banded_lt(bw, b);
        }
        match &self.storage {
            Storage::Small { l, inv_diag } => small::solve_lt(l, n, n, inv_diag, b),
            Storage::Large { l, .. } => {
                faer::linalg::triangular_solve::solve_upper_triangular_in_place(
                    l.as_ref().transpose(),
                    MatMut::from_column_major_slice_mut(b, n, 1),
                    self.par,
                )
            }
        }
    }

    /// Solves `L x = b` in place (used to apply `L⁻¹`).
    pub fn solve_l(&mut self, b: &mut [f64]) {
        let n = self.n;
        if let Some(bw) = self.band {
            return self.banded_l(bw, b);
        }
        match &self.storage {
            Storage::Small { l, inv_diag } => small::solve_l(l, n, n, inv_diag, b),
            Storage::Large { l, .. } => {
                faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                    l.as_ref(),
                    MatMut::from_column_major_slice_mut(b, n, 1),
                    self.par,
                )
            }
        }
    }
}

/// `B ← L⁻¹ B` by blocks of columns ([`block_columns`]), polling `watch` between them; an
/// alarm leaves `B` partly solved.
pub(crate) fn solve_lower_blocked(
    l: MatRef<'_, f64>,
    mut b: MatMut<'_, f64>,
    watch: &Watch,
) -> Result<(), Alarm> {
    let (n, cols) = (b.nrows(), b.ncols());
    let block = block_columns(n * n, cols);
    for start in (0..cols).step_by(block) {
        let width = block.min(cols - start);
        solve_lower_triangular_in_place(l, b.rb_mut().subcols_mut(start, width), Par::Seq);
        watch.check()?;
    }
    Ok(())
}

/// Right-looking blocked Cholesky: each panel's diagonal block by faer, the block below it by
/// a triangular solve, the trailing matrix by a product per column block, with the watch
/// polled after each.
fn paneled_cholesky(
    mut a: MatMut<'_, f64>,
    buf: &mut MemBuffer,
    par: Par,
    watch: &Watch,
) -> Result<(), FactorError> {
    let n = a.nrows();
    for k in (0..n).step_by(PANEL) {
        let kb = PANEL.min(n - k);
        let rest = n - k - kb;
        let (mut diag, below) = a
            .rb_mut()
            .submatrix_mut(k, k, n - k, kb)
            .split_at_row_mut(kb);
        factor::cholesky_in_place(
            diag.rb_mut(),
            Default::default(),
            par,
            MemStack::new(buf),
            Default::default(),
        )
        .map_err(|_| FactorError::NotPositiveDefinite)?;
        if rest == 0 {
            break;
        }
        let (diag, below) = (diag.rb(), below);
        // L21 = A21 L11⁻ᵀ, that is L11 L21ᵀ = A21ᵀ.
        solve_lower_triangular_in_place(diag, below.transpose_mut(), par);
        let (l21, mut a22) = a
            .rb_mut()
            .submatrix_mut(k + kb, k, rest, kb + rest)
            .split_at_col_mut(kb);
        let l21 = l21.rb();
        for j in (0..rest).step_by(PANEL) {
            let jb = PANEL.min(rest - j);
            // Columns j..j + jb of the trailing matrix, from their diagonal down (the upper
            // part of the diagonal block is written too: it is never read).
            matmul(
                a22.rb_mut().submatrix_mut(j, j, rest - j, jb),
                Accum::Add,
                l21.submatrix(j, 0, rest - j, kb),
                l21.submatrix(j, 0, jb, kb).transpose(),
                -1.0,
                par,
            );
            if let Some(alarm) = watch.alarm() {
                return Err(FactorError::Alarm(alarm));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal matrix takes the banded solves; they agree with the known solution as
    /// the dense kernels do, for small and large storage.
    #[test]
    fn banded_factors_solve_as_dense_ones() {
        for n in [20, 300] {
            let mut c = DenseCholesky::new(n);
            for i in 0..n {
                c.matrix_mut()[(i, i)] = 4.0 + i as f64 / n as f64;
                if i + 1 < n {
                    c.matrix_mut()[(i + 1, i)] = -1.5;
                }
            }
            c.factor(&Watch::untimed()).unwrap();
            assert_eq!(c.band, (n >= 64).then_some(1));
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let mut b: Vec<f64> = (0..n)
                .map(|i| {
                    let d = 4.0 + i as f64 / n as f64;
                    let lo = if i > 0 { -1.5 * x[i - 1] } else { 0.0 };
                    let hi = if i + 1 < n { -1.5 * x[i + 1] } else { 0.0 };
                    d * x[i] + lo + hi
                })
                .collect();
            let mut halves = b.clone();
            c.solve(&mut b);
            c.solve_l(&mut halves);
            c.solve_lt(&mut halves);
            for i in 0..n {
                assert!((b[i] - x[i]).abs() < 1e-12, "n = {n}, {i}");
                assert!((halves[i] - x[i]).abs() < 1e-12, "n = {n}, {i}");
            }
        }
    }

    #[test]
    fn factors_and_solves() {
        let m = [[4.0, 2.0, 0.0], [2.0, 5.0, 1.0], [0.0, 1.0, 3.0]];
        let mut c = DenseCholesky::new(3);
        for i in 0..3 {
            for j in 0..3 {
                c.matrix_mut()[(i, j)] = m[i][j];
            }
        }
        c.factor(&Watch::untimed()).unwrap();
        let x = [1.0, -1.0, 2.0];
        let mut b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| m[i][j] * x[j]).sum())
            .collect();
        c.solve(&mut b);
        for (a, e) in b.iter().zip(&x) {
            assert!((a - e).abs() < 1e-12);
        }
    }

    #[test]
    fn banded_solve_matches_the_dense_one() {
        // A pentadiagonal SPD matrix: L has bandwidth 2; right-hand sides with leading zeros.
        let n = 40;
        let mut c = DenseCholesky::new(n);
        for i in 0..n {
            c.matrix_mut()[(i, i)] = 6.0 + (i % 3) as f64;
            for (d, v) in [(1, -2.0), (2, 0.5)] {
                if i >= d {
                    c.matrix_mut()[(i, i - d)] = v;
                    c.matrix_mut()[(i - d, i)] = v;
                }
            }
        }
        c.factor(&Watch::untimed()).unwrap();
        assert_eq!(c.lower_bandwidth(), 2);
        for first in [0, 7, 39] {
            let b: Vec<f64> = (0..n)
                .map(|i| {
                    if i < first {
                        0.0
                    } else {
                        (i as f64).sin() + 1.5
                    }
                })
                .collect();
            let mut banded = b.clone();
            c.solve_l_banded(2, &mut banded);
            let mut dense = b.clone();
            let rhs = MatMut::from_column_major_slice_mut(&mut dense, n, 1);
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(c.l(), rhs, Par::Seq);
            for (a, e) in banded.iter().zip(&dense) {
                assert!((a - e).abs() <= 1e-14 * (1.0 + e.abs()), "{a} vs {e}");
            }
        }
        let mut zero = vec![0.0; n];
        c.solve_l_banded(2, &mut zero);
        assert!(zero.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn rejects_indefinite() {
        let mut c = DenseCholesky::new(2);
        c.matrix_mut()[(0, 0)] = 1.0;
        c.matrix_mut()[(1, 0)] = 2.0;
        c.matrix_mut()[(0, 1)] = 2.0;
        c.matrix_mut()[(1, 1)] = 1.0;
        assert_eq!(
            c.factor(&Watch::untimed()),
            Err(FactorError::NotPositiveDefinite)
        );
    }

    #[test]
    fn paneled_factor_solves_and_stops_on_an_alarm() {
        // A diagonally dominant SPD matrix above the paneled size, not a multiple of PANEL.
        let n = PANELED_MIN_DIM + PANEL / 2 + 3;
        let entry = |i: usize, j: usize| {
            if i == j {
                n as f64
            } else {
                ((i * 7 + j * 7) % 13) as f64 / 13.0 - 0.5
            }
        };
        let mut c = DenseCholesky::new(n);
        for j in 0..n {
            for i in j..n {
                c.matrix_mut()[(i, j)] = entry(i, j);
            }
        }
        c.factor(&Watch::untimed()).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).cos()).collect();
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| entry(i.max(j), i.min(j)) * x[j]).sum())
            .collect();
        c.solve(&mut b);
        for (a, e) in b.iter().zip(&x) {
            assert!((a - e).abs() < 1e-10, "{a} vs {e}");
        }
        let rung = Watch::new(1e-9);
        std::thread::sleep(std::time::Duration::from_millis(1));
        assert_eq!(c.factor(&rung), Err(FactorError::Alarm(Alarm::TimeLimit)));
    }
}
