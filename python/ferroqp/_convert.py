"""Turning user input (numpy arrays, lists, scipy.sparse matrices) into core arguments.

The core only knows the canonical form ``l <= A x <= u, lb <= x <= ub``; this module also
validates the qpsolvers-form arguments ``G, h, A, b`` that the core never sees by name.
Contiguous float64 input is passed through without a copy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Union

import numpy as np
import numpy.typing as npt
import scipy.sparse as spa

from ._core import InvalidProblemError

FloatArray = npt.NDArray[np.float64]
Matrix = Union[FloatArray, spa.csc_matrix]
MatrixSpec = tuple  # ("dense", array) or ("csc", nrows, ncols, indptr, indices, data)


def problem_error(name: str, message: str) -> InvalidProblemError:
    """An :class:`InvalidProblemError` in the core's wording, naming argument ``name``."""
    return InvalidProblemError(f"invalid problem: argument `{name}`: {message}")


def _check_real(dtype: np.dtype, name: str) -> None:
    # dtype.kind rather than np.issubdtype: the same test (signed/unsigned integer, float)
    # at a fraction of the cost, which matters for small problems.
    if dtype.kind not in "iuf":
        raise problem_error(
            name, f"has dtype {dtype}; expected real (integer or floating-point) numbers"
        )


def _as_array(value: Any, name: str) -> np.ndarray:
    if type(value) is np.ndarray:
        _check_real(value.dtype, name)
        return value
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exn:
        raise problem_error(name, f"cannot be read as an array ({exn})") from exn
    _check_real(arr.dtype, name)
    return arr


def is_sparse(value: Any) -> bool:
    """True if ``value`` is a scipy.sparse matrix or array."""
    return not isinstance(value, np.ndarray) and spa.issparse(value)


def as_vector(value: Any, name: str) -> FloatArray:
    """A 1-D contiguous float64 array from shape ``(k,)``, ``(k, 1)`` or ``(1, k)`` input."""
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.ndim == 1
        and value.flags.c_contiguous
    ):
        return value
    if is_sparse(value):
        value = value.toarray()
    arr = _as_array(value, name)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.ndim != 1:
        raise problem_error(name, f"must be a vector, got an array of shape {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def _canonical_csc(value: Any, name: str) -> spa.csc_matrix:
    _check_real(value.dtype, name)
    csc = spa.csc_matrix(value)  # shares the arrays of a CSC input
    if csc.dtype != np.float64:
        csc = csc.astype(np.float64)
    if not csc.has_canonical_format:
        csc = csc.copy()  # never sort or merge the caller's arrays in place
        csc.sum_duplicates()  # also sorts the indices
    return csc


def as_matrix(value: Any, name: str, *, sparse: bool, allow_row: bool = False) -> Matrix:
    """A C-contiguous float64 array, or a canonical float64 CSC matrix if ``sparse``.

    A 1-D input is read as a single row when ``allow_row`` (as qpsolvers does for G and A).
    """
    if is_sparse(value):
        if value.ndim != 2:
            raise problem_error(name, f"must be a 2-D matrix, got shape {value.shape}")
        if not sparse:
            value = value.toarray()
    else:
        value = _as_array(value, name)
        if value.ndim == 1 and allow_row:
            value = value.reshape(1, -1)
        if value.ndim != 2:
            raise problem_error(name, f"must be a 2-D matrix, got an array of shape {value.shape}")
    if sparse:
        return _canonical_csc(value, name)
    return np.ascontiguousarray(value, dtype=np.float64)


def matrix_spec(M: Matrix) -> MatrixSpec:
    """The core's matrix spec of a matrix returned by :func:`as_matrix`."""
    if isinstance(M, np.ndarray):
        return ("dense", M)
    return (
        "csc",
        M.shape[0],
        M.shape[1],
        M.indptr.astype(np.int64),
        M.indices.astype(np.int64),
        M.data,
    )


def _values(M: Matrix) -> np.ndarray:
    return M if isinstance(M, np.ndarray) else M.data


def _check_constraint_matrix(M: Matrix, name: str, n: int) -> None:
    if M.shape[1] != n:
        raise problem_error(name, f"has {M.shape[1]} columns, expected n = {n} (the length of `q`)")
    if not np.all(np.isfinite(_values(M))):
        raise problem_error(name, "contains NaN or infinite entries")


def _check_rhs(v: FloatArray, name: str, rows: int, matrix: str) -> None:
    if v.shape[0] != rows:
        raise problem_error(
            name, f"has length {v.shape[0]}, expected {rows} (the number of rows of `{matrix}`)"
        )
    if np.any(np.isnan(v)):
        raise problem_error(name, "contains NaN")


def _check_pair(M: Any, v: Any, matrix: str, vector: str) -> None:
    if M is not None and v is None:
        raise problem_error(vector, f"`{matrix}` was given without `{vector}`")
    if M is None and v is not None:
        raise problem_error(matrix, f"`{vector}` was given without `{matrix}`")


def check_size(q: FloatArray) -> int:
    """The number of variables ``n = len(q)``; an empty problem is an error naming P."""
    if q.shape[0] == 0:
        raise problem_error("P", "the problem has no variables (n = 0)")
    return q.shape[0]


@dataclass
class CanonicalQP:
    """A qpsolvers-form QP mapped onto the core's canonical form.

    The rows of ``A`` are ``[G; A_eq]``: the first ``m_ineq`` duals belong to ``G x <= h``
    and the next ``m_eq`` to ``A_eq x = b``.
    """

    P: Matrix
    q: FloatArray
    A: Matrix | None
    l: FloatArray | None
    u: FloatArray | None
    lb: FloatArray | None
    ub: FloatArray | None
    m_ineq: int
    m_eq: int


def from_qpsolvers_form(
    P: Any, q: Any, G: Any, h: Any, A: Any, b: Any, lb: Any, ub: Any
) -> CanonicalQP:
    """Validate qpsolvers-form data and stack it as ``[-inf; b] <= [G; A] x <= [h; b]``.

    ``P = None`` means a zero cost matrix (a linear program). If any of P, G, A is sparse,
    all matrices are built as CSC; otherwise they stay dense.
    """
    _check_pair(G, h, "G", "h")
    _check_pair(A, b, "A", "b")
    q = as_vector(q, "q")
    n = check_size(q)
    sparse = any(is_sparse(M) for M in (P, G, A))
    if P is None:
        P = spa.csc_matrix((n, n)) if sparse else np.zeros((n, n))
    else:
        P = as_matrix(P, "P", sparse=sparse)

    rows: list[Matrix] = []
    lower: list[FloatArray] = []
    upper: list[FloatArray] = []
    m_ineq = m_eq = 0
    if G is not None:
        G = as_matrix(G, "G", sparse=sparse, allow_row=True)
        _check_constraint_matrix(G, "G", n)
        h = as_vector(h, "h")
        m_ineq = G.shape[0]
        _check_rhs(h, "h", m_ineq, "G")
        if np.any(h == -np.inf):
            raise problem_error("h", "contains -inf: `G x <= -inf` can never hold")
        rows.append(G)
        lower.append(np.full(m_ineq, -np.inf))
        upper.append(h)
    if A is not None:
        A = as_matrix(A, "A", sparse=sparse, allow_row=True)
        _check_constraint_matrix(A, "A", n)
        b = as_vector(b, "b")
        m_eq = A.shape[0]
        _check_rhs(b, "b", m_eq, "A")
        if not np.all(np.isfinite(b)):
            raise problem_error("b", "contains infinite entries")
        rows.append(A)
        lower.append(b)
        upper.append(b)

    stacked: Matrix | None = None
    if len(rows) == 1:
        stacked = rows[0]
    elif rows:
        stacked = _canonical_csc(spa.vstack(rows, format="csc"), "A") if sparse else np.vstack(rows)
    return CanonicalQP(
        P=P,
        q=q,
        A=stacked,
        l=np.concatenate(lower) if len(lower) > 1 else (lower[0] if lower else None),
        u=np.concatenate(upper) if len(upper) > 1 else (upper[0] if upper else None),
        lb=None if lb is None else as_vector(lb, "lb"),
        ub=None if ub is None else as_vector(ub, "ub"),
        m_ineq=m_ineq,
        m_eq=m_eq,
    )


def optional_vector(value: Any, name: str) -> FloatArray | None:
    """:func:`as_vector`, passing ``None`` through."""
    return None if value is None else as_vector(value, name)
