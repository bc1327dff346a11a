"""ferroqp: a quadratic-programming solver with a Rust core.

Solve ``min ½ xᵀPx + qᵀx`` subject to linear constraints with :func:`solve_qp` (qpsolvers
form, returns x), :func:`solve_problem` (returns a :class:`Solution` with duals and
diagnostics) or, for repeated solves as in MPC, a :class:`Solver` in canonical form
``l <= Ax <= u, lb <= x <= ub``. Importing ferroqp registers the backends ``"ferroqp"`` and
``"ferroqp_admm"``, ``"ferroqp_gpad"`` in qpsolvers when it is installed.
"""

from importlib import metadata as _metadata

from ._core import METHODS as _CORE_METHODS
from ._core import InvalidProblemError, InvalidSettingsError, default_settings, solve_qp
from ._solution import Solution
from ._solve import SOLVERS, solve_problem
from ._solver import Solver
from ._types import Problem, Result, Status

try:
    __version__: str = _metadata.version("ferroqp")
except _metadata.PackageNotFoundError:
    __version__ = "0.1.0"

#: Names of the methods the core implements, for ``Solver(method=...)``.
METHODS: tuple[str, ...] = tuple(_CORE_METHODS)

#: Default solver settings (OSQP names); any of them can be passed as a keyword argument.
SETTINGS_DEFAULTS: dict = default_settings()


def _register_qpsolvers() -> None:
    try:
        from ._qpsolvers import register

        register()
    except (ImportError, AttributeError, TypeError):
        pass  # qpsolvers is optional; skip it if missing or if its registry differs


_register_qpsolvers()

__all__ = [
    "METHODS",
    "SETTINGS_DEFAULTS",
    "SOLVERS",
    "InvalidProblemError",
    "InvalidSettingsError",
    "Problem",
    "Result",
    "Solution",
    "Solver",
    "Status",
    "__version__",
    "solve_problem",
    "solve_qp",
]
