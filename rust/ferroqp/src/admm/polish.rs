//! Solution polishing: guess the active set from the ADMM iterate, solve the equality-
//! constrained QP on it by a regularized KKT factorization with iterative refinement, and
//! let the caller keep the result only if it is better.

use super::constraints::Constraints;
use crate::linalg::SparseLdl;
use crate::matrix::{CscMatrix, Matrix};

/// Which bound of a row the guess makes active.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Active {
    Inactive,
    Lower,
    Upper,
}

/// OSQP's guess: a row is active at a bound when its multiplier outweighs its slack there.
pub(crate) fn guess_active(z: &[f64], y: &[f64], l: &[f64], u: &[f64], out: &mut [Active]) {
    for i in 0..z.len() {
        out[i] = if l[i] == u[i] || z[i] - l[i] < -y[i] {
            Active::Lower
        } else if u[i] - z[i] < y[i] {
            Active::Upper
        } else {
            Active::Inactive
        };
    }
}

/// `order` (over `[x; rows]`) restricted to `x` and the active rows, renumbered as the reduced
/// KKT matrix numbers them: variables first, then the active rows in row order.
fn restrict_order(order: &[usize], n: usize, active: &[Active]) -> Vec<usize> {
    let mut index = vec![usize::MAX; active.len()];
    let mut k = n;
    for (r, a) in active.iter().enumerate() {
        if *a != Active::Inactive {
            index[r] = k;
            k += 1;
        }
    }
    order
        .iter()
        .filter_map(|&i| {
            if i < n {
                Some(i)
            } else {
                Some(index[i - n]).filter(|&v| v != usize::MAX)
            }
        })
        .collect()
}

/// A polished primal-dual point, in the scaled space.
pub(crate) struct Polished {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// Entries of each row of Ā, as (column, value) lists.
fn rows_of(cons: &Constraints, n: usize) -> Vec<Vec<(usize, f64)>> {
    let m = cons.m();
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); cons.rows()];
    match &cons.a {
        Matrix::Dense(d) => {
            for (i, row) in rows.iter_mut().enumerate().take(m) {
                row.extend(
                    d.row(i)
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| **v != 0.0)
                        .map(|(j, v)| (j, *v)),
                );
            }
        }
        Matrix::Sparse(s) => {
            for j in 0..n {
                for (i, v) in s.col(j) {
                    rows[i].push((j, v));
                }
            }
        }
    }
    for (k, (&j, &c)) in cons.box_var.iter().zip(&cons.box_coef).enumerate() {
        rows[m + k].push((j, c));
    }
    rows
}

/// Solves `min ½xᵀPx + qᵀx` s.t. the active rows at their bounds. `p` is the scaled P (full
/// dense or upper sparse). The regularized first solve is centred on the ADMM point
/// (`x0`, `y0`): where the active rows are dependent the multipliers are not unique, and
/// iterative refinement leaves that component where the first solve put it, so it stays near
/// ADMM's sign-correct multipliers instead of an arbitrary minimum-norm choice. Returns `None`
/// if the reduced KKT system is singular. `order`, the elimination order of a KKT matrix
/// over `[x; rows]` that contains this one (ADMM's), saves the fill-reducing ordering: the
/// reduced matrix is its principal submatrix on `x` and the active rows.
#[allow(clippy::too_many_arguments)]
pub(crate) fn polish(
    p: &Matrix,
    q: &[f64],
    cons: &Constraints,
    l: &[f64],
    u: &[f64],
    active: &[Active],
    (x0, y0): (&[f64], &[f64]),
    delta: f64,
    refine_iter: usize,
    order: Option<&[usize]>,
) -> Option<Polished> {
    let n = q.len();
    let rows = rows_of(cons, n);
    let act: Vec<usize> = (0..active.len())
        .filter(|&i| active[i] != Active::Inactive)
        .collect();
    let na = act.len();
    let dim = n + na;
    let p_up = match p {
        Matrix::Sparse(s) => s.clone(),
        Matrix::Dense(d) => CscMatrix::from_dense(d).upper_triangle(),
    };
    // Upper triangle of K0 = [P, Aᵀ; A, 0] and of the regularized Kδ = K0 + diag(δI, −δI).
    let mut colptr = vec![0];
    let mut rowind = Vec::with_capacity(p_up.nnz() + n + na);
    let mut k0 = Vec::with_capacity(p_up.nnz() + n + na);
    let mut reg = Vec::with_capacity(p_up.nnz() + n + na);
    for j in 0..n {
        let mut has_diag = false;
        for (i, v) in p_up.col(j) {
            rowind.push(i);
            k0.push(v);
            reg.push(if i == j { v + delta } else { v });
            has_diag |= i == j;
        }
        if !has_diag {
            rowind.push(j);
            k0.push(0.0);
            reg.push(delta);
        }
        colptr.push(rowind.len());
    }
    for (k, &r) in act.iter().enumerate() {
        for &(j, v) in &rows[r] {
            rowind.push(j);
            k0.push(v);
            reg.push(v);
        }
        rowind.push(n + k);
        k0.push(0.0);
        reg.push(-delta);
        colptr.push(rowind.len());
    }
    let kreg = CscMatrix::new("KKT", dim, dim, colptr, rowind, reg).ok()?;
    let (mut ldl, map) = match order {
        Some(order) => SparseLdl::analyze_ordered(&kreg, restrict_order(order, n, active)),
        None => SparseLdl::analyze(&kreg),
    };
    for (&slot, &v) in map.iter().zip(kreg.values()) {
        ldl.values_mut()[slot] = v;
    }
    ldl.factor().ok()?;
    let mut rhs = vec![0.0; dim];
    for j in 0..n {
        rhs[j] = -q[j];
    }
    for (k, &r) in act.iter().enumerate() {
        rhs[n + k] = if active[r] == Active::Upper {
            u[r]
        } else {
            l[r]
        };
    }
    let mut sol = rhs.clone();
    for j in 0..n {
        sol[j] += delta * x0[j];
    }
    for (k, &r) in act.iter().enumerate() {
        sol[n + k] -= delta * y0[r];
    }
    ldl.solve(&mut sol);
    // Iterative refinement against the unregularized system removes the δ bias.
    let mut res = vec![0.0; dim];
    let mut best = f64::INFINITY;
    for _ in 0..refine_iter.max(1) * 4 {
        res.copy_from_slice(&rhs);
        for j in 0..dim {
            for t in kreg.colptr()[j]..kreg.colptr()[j + 1] {
                let i = kreg.rowind()[t];
                let v = k0[t];
                res[i] -= v * sol[j];
                if i != j {
                    res[j] -= v * sol[i];
                }
            }
        }
        let norm = res.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
        if !norm.is_finite() || norm >= 0.9 * best || norm == 0.0 {
            break;
        }
        best = norm;
        ldl.solve(&mut res);
        for (s, d) in sol.iter_mut().zip(&res) {
            *s += d;
        }
    }
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut y = vec![0.0; active.len()];
    for (k, &r) in act.iter().enumerate() {
        y[r] = sol[n + k];
    }
    sol.truncate(n);
    Some(Polished { x: sol, y })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::DenseMatrix;
    use crate::test_util::{close, sparse};

    #[test]
    fn a_given_order_gives_the_same_point_as_amd() {
        #[rustfmt::skip]
        let p = DenseMatrix::new("P", 4, 4, vec![
            4.0, -1.0, 0.0, 0.0,
            -1.0, 4.0, -1.0, 0.0,
            0.0, -1.0, 4.0, -1.0,
            0.0, 0.0, -1.0, 4.0,
        ]).unwrap();
        let p = Matrix::Sparse(CscMatrix::from_dense(&p).upper_triangle());
        let a = sparse(
            3,
            4,
            &[1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0],
        );
        let cons = Constraints::new(a, vec![3]);
        let (l, u) = ([0.5, -1e20, -1e20, -0.25], [1e20, 1e20, 0.8, 1e20]);
        let active = [
            Active::Lower,
            Active::Inactive,
            Active::Upper,
            Active::Lower,
        ];
        let q = [1.0, -2.0, 0.5, 0.0];
        let start = ([0.0; 4], [0.0; 4]);
        let run = |order| {
            polish(
                &p,
                &q,
                &cons,
                &l,
                &u,
                &active,
                (&start.0, &start.1),
                1e-7,
                3,
                order,
            )
            .unwrap()
        };
        let reference = run(None);
        // Any order over [x; rows] restricts to a valid order of the reduced system.
        let order: Vec<usize> = (0..8).rev().collect();
        assert_eq!(
            restrict_order(&order, 4, &active),
            vec![6, 5, 4, 3, 2, 1, 0]
        );
        let given = run(Some(&order));
        close(&given.x, &reference.x, 1e-12);
        close(&given.y, &reference.y, 1e-12);
        // The active rows hold at their bounds.
        assert!((reference.x[0] + reference.x[1] - 0.5).abs() < 1e-9);
        assert!((reference.x[2] + reference.x[3] - 0.8).abs() < 1e-9);
        assert!((reference.x[3] + 0.25).abs() < 1e-9);
    }
}
