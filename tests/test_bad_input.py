"""Bad problems and bad settings raise the documented errors naming the argument."""

import re

import ferroqp
import numpy as np
import pytest
import scipy.sparse as spa
from conftest import assert_close_x

InvalidProblem = ferroqp.InvalidProblemError
InvalidSettings = ferroqp.InvalidSettingsError


def _name(*names):
    """Regex matching any of the argument names as a whole word."""
    return r"\b(" + "|".join(re.escape(n) for n in names) + r")\b"


def base():
    """A valid 3-variable problem with every constraint kind."""
    return {
        "P": np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]]),
        "q": np.array([1.0, -2.0, 0.5]),
        "G": np.array([[1.0, 1.0, 0.0], [0.0, -1.0, 1.0]]),
        "h": np.array([1.0, 2.0]),
        "A": np.array([[1.0, -1.0, 1.0]]),
        "b": np.array([0.5]),
        "lb": np.array([-1.0, -2.0, -3.0]),
        "ub": np.array([1.0, 2.0, 3.0]),
    }


def with_(key, value, sparse=False):
    d = base()
    d[key] = value
    if sparse:
        for k in ("P", "G", "A"):
            if isinstance(d[k], np.ndarray) and d[k].ndim == 2:
                d[k] = spa.csc_matrix(d[k])
    return d


def _nan_at(M, i, j, v=np.nan):
    M = M.copy()
    M[i, j] = v
    return M


def _vec_with(v, i, x):
    v = v.copy()
    v[i] = x
    return v


B = base()
BAD_PROBLEMS = [
    # (id, key, bad value, names allowed in the message)
    ("P_nan", "P", _nan_at(B["P"], 0, 0), ("P",)),
    ("P_inf_offdiag", "P", _nan_at(_nan_at(B["P"], 0, 1, np.inf), 1, 0, np.inf), ("P",)),
    ("q_nan", "q", _vec_with(B["q"], 1, np.nan), ("q",)),
    ("q_inf", "q", _vec_with(B["q"], 2, np.inf), ("q",)),
    ("G_nan", "G", _nan_at(B["G"], 1, 2), ("G",)),
    ("G_inf", "G", _nan_at(B["G"], 0, 0, -np.inf), ("G",)),
    ("A_nan", "A", _nan_at(B["A"], 0, 1), ("A",)),
    ("A_inf", "A", _nan_at(B["A"], 0, 0, np.inf), ("A",)),
    ("h_nan", "h", _vec_with(B["h"], 0, np.nan), ("h",)),
    ("b_nan", "b", _vec_with(B["b"], 0, np.nan), ("b",)),
    ("b_inf", "b", _vec_with(B["b"], 0, np.inf), ("b",)),
    ("lb_nan", "lb", _vec_with(B["lb"], 0, np.nan), ("lb",)),
    ("ub_nan", "ub", _vec_with(B["ub"], 2, np.nan), ("ub",)),
    ("P_not_square", "P", np.ones((3, 2)), ("P",)),
    ("P_wrong_size", "P", np.eye(4), ("P", "q")),
    ("P_1d", "P", np.ones(3), ("P",)),
    ("q_wrong_len", "q", np.ones(4), ("q", "P")),
    ("q_2d", "q", np.ones((3, 2)), ("q",)),
    ("G_wrong_cols", "G", np.ones((2, 4)), ("G",)),
    ("h_wrong_len", "h", np.ones(3), ("h", "G")),
    ("A_wrong_cols", "A", np.ones((1, 2)), ("A",)),
    ("b_wrong_len", "b", np.ones(2), ("b", "A")),
    ("lb_wrong_len", "lb", np.zeros(2), ("lb",)),
    ("ub_wrong_len", "ub", np.ones(5), ("ub",)),
    ("P_not_symmetric", "P", np.array([[4.0, 2.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 2.0]]), ("P",)),
    ("P_indefinite", "P", np.diag([1.0, -1.0, 1.0]), ("P",)),
    ("P_negative_definite", "P", -np.eye(3), ("P",)),
    ("lb_gt_ub", "lb", np.array([-1.0, 2.5, -3.0]), ("lb", "ub")),
    ("G_without_h", "h", None, ("G", "h")),
    ("h_without_G", "G", None, ("G", "h")),
    ("A_without_b", "b", None, ("A", "b")),
]


# Every case dense; the matrix-valued cases also with scipy.sparse matrices.
QP_CASES = [pytest.param(*c[1:], False, id=c[0] + "-dense") for c in BAD_PROBLEMS] + [
    pytest.param(*c[1:], True, id=c[0] + "-sparse")
    for c in BAD_PROBLEMS
    if c[1] in ("P", "G", "A") and c[2] is not None and np.ndim(c[2]) == 2
]


@pytest.mark.parametrize("key,value,names,sparse", QP_CASES)
@pytest.mark.parametrize("method", ferroqp.METHODS)
def test_solve_qp_rejects_bad_problem(key, value, names, sparse, method):
    kwargs = with_(key, value, sparse=sparse)
    with pytest.raises(InvalidProblem, match=_name(*names)):
        ferroqp.solve_qp(**kwargs, solver=method)


@pytest.mark.parametrize(
    "key,value,names", [c[1:] for c in BAD_PROBLEMS], ids=[c[0] for c in BAD_PROBLEMS]
)
def test_solve_problem_rejects_bad_problem(key, value, names):
    kwargs = with_(key, value)
    with pytest.raises(InvalidProblem, match=_name(*names)):
        ferroqp.solve_problem(ferroqp.Problem(**kwargs), solver="admm")


def test_exception_classes_are_value_errors():
    assert issubclass(ferroqp.InvalidProblemError, ValueError)
    assert issubclass(ferroqp.InvalidSettingsError, ValueError)
    with pytest.raises(ValueError):
        ferroqp.solve_qp(**with_("P", np.diag([1.0, -1.0, 1.0])))


def test_infinite_h_is_allowed():
    kwargs = with_("h", np.array([np.inf, 2.0]))
    x = ferroqp.solve_qp(**kwargs, eps_abs=1e-8, eps_rel=0.0)
    assert x is not None


def test_sparse_nonsymmetric_pattern_rejected():
    # Only an upper-triangular entry: not symmetric as a full matrix.
    P = spa.csc_matrix(np.array([[2.0, 1.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]))
    with pytest.raises(InvalidProblem, match=_name("P")):
        ferroqp.solve_qp(**{**base(), "P": P})


def test_sparse_explicit_nan_rejected():
    P = spa.csc_matrix(base()["P"])
    P.data[0] = np.nan
    with pytest.raises(InvalidProblem, match=_name("P")):
        ferroqp.solve_qp(**{**base(), "P": P})


# ----------------------------------------------------------------------------
# Canonical-form Solver
# ----------------------------------------------------------------------------


def canonical():
    d = base()
    A = np.vstack([d["G"], d["A"]])
    l = np.array([-np.inf, -np.inf, 0.5])
    u = np.array([1.0, 2.0, 0.5])
    return {"P": d["P"], "q": d["q"], "A": A, "l": l, "u": u, "lb": d["lb"], "ub": d["ub"]}


BAD_CANONICAL = [
    ("l_gt_u", "l", np.array([-np.inf, 3.0, 0.5]), ("l", "u")),
    ("l_nan", "l", np.array([-np.inf, np.nan, 0.5]), ("l",)),
    ("u_nan", "u", np.array([1.0, np.nan, 0.5]), ("u",)),
    ("l_wrong_len", "l", np.zeros(2), ("l", "A")),
    ("u_wrong_len", "u", np.zeros(4), ("u", "A")),
    ("A_wrong_cols", "A", np.ones((3, 2)), ("A",)),
    ("A_nan", "A", _nan_at(np.vstack([B["G"], B["A"]]), 2, 2), ("A",)),
    ("P_indefinite", "P", np.diag([1.0, 1.0, -1.0]), ("P",)),
    ("lb_gt_ub", "ub", np.array([1.0, -2.5, 3.0]), ("lb", "ub")),
    ("q_nan", "q", np.array([np.nan, 0.0, 0.0]), ("q",)),
]


@pytest.mark.parametrize(
    "key,value,names", [c[1:] for c in BAD_CANONICAL], ids=[c[0] for c in BAD_CANONICAL]
)
@pytest.mark.parametrize("method", ferroqp.METHODS)
def test_solver_rejects_bad_problem(key, value, names, method):
    kwargs = canonical()
    kwargs[key] = value
    with pytest.raises(InvalidProblem, match=_name(*names)):
        ferroqp.Solver(**kwargs, method=method).solve()


def test_update_rejects_bad_vectors():
    s = ferroqp.Solver(**canonical())
    with pytest.raises(InvalidProblem, match=_name("q")):
        s.update(q=np.ones(5))
    with pytest.raises(InvalidProblem, match=_name("l", "u")):
        s.update(l=np.array([-np.inf, 5.0, 0.5]))  # l > u on row 1
    with pytest.raises(InvalidProblem, match=_name("q")):
        s.update(q=np.array([np.nan, 0.0, 0.0]))
    # still usable after rejected updates
    assert s.solve().status == "solved"


# ----------------------------------------------------------------------------
# Settings
# ----------------------------------------------------------------------------

BAD_SETTINGS = [
    ("eps_abs", -1.0),
    ("eps_rel", -1e-3),
    ("eps_prim_inf", -1.0),
    ("eps_dual_inf", -1.0),
    ("max_iter", 0),
    ("max_iter", -5),
    ("alpha", 2.5),
    ("alpha", 0.0),
    ("rho", 0.0),
    ("rho", -1.0),
    ("sigma", 0.0),
    ("time_limit", -1.0),
    ("scaling", -1),
    ("foo_bar", 1),
]


@pytest.mark.parametrize("name,value", BAD_SETTINGS, ids=[f"{k}={v}" for k, v in BAD_SETTINGS])
@pytest.mark.parametrize("method", ferroqp.METHODS)
def test_solve_qp_rejects_bad_setting(name, value, method):
    with pytest.raises(InvalidSettings, match=_name(name)):
        ferroqp.solve_qp(**base(), solver=method, **{name: value})


@pytest.mark.parametrize("name,value", BAD_SETTINGS, ids=[f"{k}={v}" for k, v in BAD_SETTINGS])
def test_solver_rejects_bad_setting(name, value):
    with pytest.raises(InvalidSettings, match=_name(name)):
        ferroqp.Solver(**canonical(), **{name: value}).solve()


def test_solve_problem_rejects_bad_setting():
    with pytest.raises(InvalidSettings, match=_name("eps_abs")):
        ferroqp.solve_problem(ferroqp.Problem(**base()), eps_abs=-1.0)


# ----------------------------------------------------------------------------
# Conversions that must be accepted
# ----------------------------------------------------------------------------


def _reference_x():
    return ferroqp.solve_qp(**base(), eps_abs=1e-9, eps_rel=0.0, max_iter=100_000)


def test_float32_and_int_arrays_are_accepted():
    x_ref = _reference_x()
    assert x_ref is not None
    d = base()
    kwargs = {
        "P": d["P"].astype(np.float32),
        "q": d["q"].astype(np.float32),
        "G": d["G"].astype(np.int64),
        "h": d["h"].astype(np.int32),
        "A": d["A"].astype(np.float32),
        "b": d["b"].astype(np.float32),
        "lb": d["lb"].astype(np.int64),
        "ub": d["ub"].astype(np.int64),
    }
    x = ferroqp.solve_qp(**kwargs, eps_abs=1e-9, eps_rel=0.0, max_iter=100_000)
    assert x is not None
    assert np.asarray(x).dtype == np.float64
    # the data are exactly representable in float32/int, so same answer
    assert_close_x(x, x_ref, tol=1e-6)


def test_integer_identity_P_accepted():
    x = ferroqp.solve_qp(np.eye(3, dtype=int), np.array([1, -2, 3]), eps_abs=1e-9, eps_rel=0.0)
    np.testing.assert_allclose(x, [-1.0, 2.0, -3.0], atol=1e-7)


def test_sparse_formats_and_noncontiguous_arrays_accepted():
    x_ref = _reference_x()
    d = base()
    P_csr = spa.csr_matrix(d["P"])
    G_coo = spa.coo_matrix(d["G"])
    A_fortran = np.asfortranarray(d["A"])
    q_strided = np.repeat(d["q"], 2)[::2]
    x = ferroqp.solve_qp(
        P_csr,
        q_strided,
        G_coo,
        d["h"],
        A_fortran,
        d["b"],
        d["lb"],
        d["ub"],
        eps_abs=1e-9,
        eps_rel=0.0,
        max_iter=100_000,
    )
    assert x is not None
    assert_close_x(x, x_ref, tol=1e-6)


def test_inputs_are_not_modified():
    d = base()
    copies = {k: v.copy() for k, v in d.items()}
    ferroqp.solve_qp(**d, eps_abs=1e-6)
    for k in d:
        np.testing.assert_array_equal(d[k], copies[k], err_msg=k)


# ----------------------------------------------------------------------------
# Catalogue classes not covered above (see RELIABILITY.md)
# ----------------------------------------------------------------------------


def test_empty_problem_rejected():
    with pytest.raises(InvalidProblem, match=_name("P")):
        ferroqp.solve_qp(np.zeros((0, 0)), np.zeros(0))


@pytest.mark.parametrize("dtype", [np.complex128, bool, object])
@pytest.mark.parametrize("key", ["P", "q", "G", "lb"])
def test_unsupported_dtypes_rejected(key, dtype):
    d = base()
    d[key] = d[key].astype(dtype)
    with pytest.raises(InvalidProblem, match=_name(key)):
        ferroqp.solve_qp(**d)


def test_unsorted_and_duplicate_sparse_indices_are_canonicalized():
    d = base()
    x_ref = _reference_x()
    # P[0, 0] = 4 split into 1 + 3 (a duplicate), rows stored out of order.
    dense = d["P"]
    indptr, indices, data = [0], [], []
    for j in range(3):
        rows = [i for i in range(3) if dense[i, j] != 0][::-1]
        for i in rows:
            if (i, j) == (0, 0):
                indices += [0, 0]
                data += [1.0, 3.0]
            else:
                indices.append(i)
                data.append(dense[i, j])
        indptr.append(len(indices))
    P = spa.csc_matrix((data, indices, indptr), shape=(3, 3))
    assert not P.has_canonical_format
    x = ferroqp.solve_qp(
        P,
        d["q"],
        d["G"],
        d["h"],
        d["A"],
        d["b"],
        d["lb"],
        d["ub"],
        eps_abs=1e-9,
        eps_rel=0.0,
        max_iter=100_000,
    )
    assert_close_x(x, x_ref, tol=1e-6)
    # the caller's matrix is left as it was
    assert not P.has_canonical_format


def test_update_with_changed_sparsity_pattern_rejected():
    P = spa.csc_matrix(base()["P"])
    s = ferroqp.Solver(P, base()["q"])
    with pytest.raises(InvalidProblem, match=_name("P")):
        s.update(P=spa.csc_matrix(np.eye(3)))


def test_strided_and_fortran_input_solve_like_contiguous():
    """The dense fast path of solve_qp reads any float64 layout (views, Fortran order)."""
    d = base()
    # Make both rows of G active, so that a G read in the wrong order changes the answer.
    free = ferroqp.solve_qp(**{**d, "G": None, "h": None}, eps_abs=1e-10, eps_rel=0.0)
    d["h"] = d["G"] @ free - 0.1
    odd = dict(d)
    odd["P"] = np.asfortranarray(d["P"])
    odd["G"] = np.asfortranarray(d["G"])  # not symmetric: Fortran order must be read as such
    odd["A"] = np.repeat(d["A"], 2, axis=1)[:, ::2]
    odd["lb"] = np.repeat(d["lb"], 2)[::2]
    assert odd["G"].flags.f_contiguous and not odd["G"].flags.c_contiguous
    assert not odd["A"].flags.c_contiguous and not odd["lb"].flags.c_contiguous
    for method in ferroqp.METHODS:
        ref = ferroqp.solve_qp(**d, solver=method, eps_abs=1e-10, eps_rel=0.0)
        x = ferroqp.solve_qp(**odd, solver=method, eps_abs=1e-10, eps_rel=0.0)
        np.testing.assert_array_equal(x, ref)
        assert np.all(np.abs(d["G"] @ x - d["h"]) < 1e-6), method  # active as intended
    # A non-symmetric P in Fortran order is read in its logical order, so it is rejected.
    skew = np.asfortranarray(base()["P"] + np.triu(np.ones((3, 3)), 1))
    with pytest.raises(InvalidProblem, match=_name("P")):
        ferroqp.solve_qp(**{**d, "P": skew})


def test_fast_path_names_the_block_of_a_bad_entry():
    d = base()
    d["A"] = _nan_at(d["A"], 0, 2)
    with pytest.raises(InvalidProblem, match=r"`A`"):
        ferroqp.solve_qp(**d)
    d = base()
    d["G"] = _nan_at(d["G"], 1, 0, np.inf)
    with pytest.raises(InvalidProblem, match=r"`G`"):
        ferroqp.solve_qp(**d)


def test_unhashable_solver_name_is_a_settings_error():
    with pytest.raises(ferroqp.InvalidSettingsError, match="solver"):
        ferroqp.solve_qp(**base(), solver=["nnls"])


@pytest.mark.parametrize("method", ferroqp.METHODS)
def test_misaligned_arrays_are_read_as_their_values(method):
    # numpy allows float64 arrays at odd addresses; the core reads an aligned copy of them.
    kwargs = base()
    aligned = ferroqp.solve_qp(**kwargs, solver=method, eps_abs=1e-9, eps_rel=0.0)
    for key in ("q", "h", "P"):
        value = kwargs[key]
        buf = bytearray(value.nbytes + 1)
        odd = np.frombuffer(buf, dtype=np.float64, offset=1, count=value.size)
        odd = odd.reshape(value.shape)
        odd[...] = value
        assert not odd.flags.aligned
        x = ferroqp.solve_qp(**{**kwargs, key: odd}, solver=method, eps_abs=1e-9, eps_rel=0.0)
        np.testing.assert_array_equal(x, aligned)
