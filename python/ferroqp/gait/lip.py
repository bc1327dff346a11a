"""Linear inverted pendulum (LIP) and its two discretizations.

The LIP relates CoM ``c`` and ZMP ``z`` along one horizontal axis: ``c̈ = η²(c − z)`` with
``η = √(g/h)``. IS-MPC drives it with the ZMP velocity (state ``[c, ċ, z]``); the Kajita
preview controller drives the cart-table form with the CoM jerk (state ``[c, ċ, c̈]``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .._core import zmp_velocity_model as _zmp_velocity_model
from ..mpc.models import GRAVITY

FloatArray = npt.NDArray[np.float64]


def eta_of(com_height: float, gravity: float = GRAVITY) -> float:
    """Pendulum frequency ``η = √(g/h)`` in 1/s."""
    if not com_height > 0:
        raise ValueError(f"com_height must be positive, got {com_height}")
    return math.sqrt(gravity / com_height)


def _check_dt(dt: float) -> None:
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")


def zmp_velocity_model(eta: float, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact discretization of ``[c, ċ, z]`` with ``ż`` held constant over ``dt``.

    Returns ``(A, B)`` with ``x⁺ = A x + B ż``.
    """
    _check_dt(dt)
    if not eta > 0:
        raise ValueError(f"eta must be positive, got {eta}")
    return _zmp_velocity_model(eta, dt)


def jerk_model(
    com_height: float, dt: float, gravity: float = GRAVITY
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Cart-table model: state ``[c, ċ, c̈]``, jerk input, ZMP output ``z = c − (h/g) c̈``.

    Returns ``(A, B, C)`` with ``x⁺ = A x + B u`` and ``z = C x``.
    """
    _check_dt(dt)
    if not com_height > 0:
        raise ValueError(f"com_height must be positive, got {com_height}")
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt**3 / 6, dt * dt / 2, dt])
    C = np.array([1.0, 0.0, -com_height / gravity])
    return A, B, C


def divergent_component(c: FloatArray | float, cdot: FloatArray | float, eta: float) -> FloatArray:
    """Unstable mode (DCM, capture point) ``x_u = c + ċ/η``."""
    return np.asarray(c, dtype=float) + np.asarray(cdot, dtype=float) / eta
