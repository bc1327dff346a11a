"""MPC-shaped QP families for the benchmarks, in qpsolvers form.

Each family is a :class:`CondensedMPC`: a linear model condensed over a horizon into
``min ½UᵀPU + qᵀU  s.t.  GU ≤ h,  AU = b,  lb ≤ U ≤ ub`` where P, G, A are fixed and q, h, b
depend on the initial state and the time step (references and time-varying bounds). That is
exactly the parametric structure an MPC loop solves, so :meth:`CondensedMPC.sequence` yields
the receding-horizon sequence used for warm-start benchmarks.

Families (see :func:`standard_families`):

* ``lip_ismpc``: IS-MPC gait QP, LIP with ZMP-velocity input (state [c, ċ, z] per axis,
  δ = 0.01 s), both axes; ZMP inside the footstep boxes (single support) and a box moving
  between the feet (double support); the truncated-tail stability constraint as one equality
  per axis; cost ‖Ż‖² + a small ZMP-tracking term.
* ``lip_jerk``: Kajita-style cart-table model with jerk input, cost Q‖Z − Z_ref‖² + R‖U‖²
  (Q = 1, R = 1e-6) and the same ZMP boxes; δ = 0.01 s.
* ``double_integrator``: |u| ≤ 1, Q = I, R = 0.1 (Bemporad's course example).
* ``afti16``: AFTI-F16 aircraft (seed 001), Ts = 0.05 s ZOH, Δu weights 0.1, W_y = I, inputs
  ±25° (input-constrained; the soft pitch-angle limit belongs to the MPC layer), pitch
  reference 10°.
* ``random``: random stable systems, nx ≤ 12, nu ≤ 4, input bounds.
* ``balance``: a wheeled inverted pendulum (cart–pole linearization) with N = 50, n = 50
  and 100 inequality rows (|tilt| and |position| bounds over the horizon).

:class:`ISMPCWalk` is not condensed: it records the QPs the gait layer's
:class:`ferroqp.gait.ISMPC` itself solves (ZMP positions as variables, sparse structure,
optionally the footstep positions too) along a LIP-level walk.

Conventions: stacked inputs U = [u_0; …; u_{N−1}]; predicted states x_1…x_N.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.linalg as sla

__all__ = [
    "GRAVITY",
    "QP",
    "CondensedMPC",
    "FootstepPlan",
    "ISMPCWalk",
    "Window",
    "afti16",
    "balance",
    "double_integrator",
    "lip_walking",
    "prediction_matrices",
    "random_mpc",
    "standard_families",
    "zoh",
]

GRAVITY = 9.81


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization of ẋ = a x + b u."""
    nx, nu = b.shape
    m = np.zeros((nx + nu, nx + nu))
    m[:nx, :nx] = a
    m[:nx, nx:] = b
    e = sla.expm(m * dt)
    return e[:nx, :nx], e[:nx, nx:]


def prediction_matrices(a: np.ndarray, b: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """X = Sx x0 + Su U with X = [x_1; …; x_N]; Su is block lower triangular (A^{i−j} B)."""
    nx, nu = b.shape
    sx = np.zeros((n * nx, nx))
    su = np.zeros((n * nx, n * nu))
    power = np.eye(nx)
    blocks = []  # A^k B, k = 0..N-1
    ab = b.copy()
    for _ in range(n):
        blocks.append(ab)
        ab = a @ ab
    for i in range(n):
        power = a @ power
        sx[i * nx : (i + 1) * nx] = power
        for j in range(i + 1):
            su[i * nx : (i + 1) * nx, j * nu : (j + 1) * nu] = blocks[i - j]
    return sx, su


@dataclass
class QP:
    """One QP in qpsolvers form (dense)."""

    P: np.ndarray
    q: np.ndarray
    G: np.ndarray | None
    h: np.ndarray | None
    A: np.ndarray | None
    b: np.ndarray | None
    lb: np.ndarray | None
    ub: np.ndarray | None

    def problem(self):
        """The equivalent ``qpsolvers.Problem``."""
        import qpsolvers

        return qpsolvers.Problem(self.P, self.q, self.G, self.h, self.A, self.b, self.lb, self.ub)


@dataclass
class Window:
    """Time-varying data over one horizon: output references and constraint bounds."""

    y_ref: np.ndarray  # (N, ny)
    c_min: np.ndarray  # (N, nc)
    c_max: np.ndarray  # (N, nc)


@dataclass
class CondensedMPC:
    """A condensed linear MPC problem family.

    Cost Σ_k ‖C_y x_k − r_k‖²_{Q_y} + ‖u_k‖²_R, constraints c_min_k ≤ C_c x_k ≤ c_max_k for
    k = 1..N, u_min ≤ u_k ≤ u_max, and optional equalities E U = e0 + E_x x0.
    """

    name: str
    a: np.ndarray
    b: np.ndarray
    horizon: int
    c_y: np.ndarray
    q_y: np.ndarray
    r: np.ndarray
    window: Callable[[int], Window]
    c_c: np.ndarray | None = None
    u_min: np.ndarray | None = None
    u_max: np.ndarray | None = None
    eq: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (E, E_x, e0)
    x0: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = self.horizon
        nx, nu = self.b.shape
        self.sx, self.su = prediction_matrices(self.a, self.b, n)
        cy = np.kron(np.eye(n), self.c_y)
        qy = np.kron(np.eye(n), self.q_y)
        self._ysx = cy @ self.sx
        self._ysu = cy @ self.su
        self._w = qy
        p = self._ysu.T @ qy @ self._ysu + np.kron(np.eye(n), self.r)
        self.P = 0.5 * (p + p.T)
        if self.c_c is not None:
            cc = np.kron(np.eye(n), self.c_c)
            self._csx = cc @ self.sx
            self._csu = cc @ self.su
        if self.x0.size == 0:
            self.x0 = np.zeros(nx)
        self.nu = nu

    @property
    def n(self) -> int:
        """Number of QP variables."""
        return self.horizon * self.nu

    def qp(self, x0: np.ndarray, t: int = 0) -> QP:
        """The QP for initial state ``x0`` at time step ``t``."""
        w = self.window(t)
        y_free = self._ysx @ x0 - w.y_ref.reshape(-1)
        q = self._ysu.T @ self._w @ y_free
        g = h = None
        if self.c_c is not None:
            c_free = self._csx @ x0
            upper = w.c_max.reshape(-1) - c_free
            lower = c_free - w.c_min.reshape(-1)
            keep_u = np.isfinite(upper)
            keep_l = np.isfinite(lower)
            g = np.vstack([self._csu[keep_u], -self._csu[keep_l]])
            h = np.concatenate([upper[keep_u], lower[keep_l]])
        lb = ub = None
        if self.u_min is not None:
            lb = np.tile(self.u_min, self.horizon)
            ub = np.tile(self.u_max, self.horizon)
        a = b = None
        if self.eq is not None:
            e, e_x, e0 = self.eq
            a, b = e, e0 + e_x @ x0
        return QP(self.P, q, g, h, a, b, lb, ub)

    def step(self, x: np.ndarray, u_stack: np.ndarray) -> np.ndarray:
        """Applies the first move of ``u_stack`` to the model."""
        return self.a @ x + self.b @ u_stack[: self.nu]

    def sequence(
        self,
        steps: int,
        solve: Callable[[QP], np.ndarray | None],
        x0: np.ndarray | None = None,
    ) -> list[QP]:
        """Receding-horizon sequence: solve, apply the first move, shift, repeat.

        ``solve`` returns the stacked inputs (or None, in which case the previous plan is
        shifted). The plant is the model itself.
        """
        x = self.x0.copy() if x0 is None else np.asarray(x0, dtype=float)
        qps = []
        plan = np.zeros(self.n)
        for t in range(steps):
            qp = self.qp(x, t)
            qps.append(qp)
            u = solve(qp)
            plan = np.concatenate([plan[self.nu :], plan[-self.nu :]]) if u is None else u
            x = self.step(x, plan)
        return qps


@dataclass
class ISMPCWalk:
    """The QP sequence of :class:`ferroqp.gait.ISMPC` on a straight walk, closed at the LIP
    level: each tick's predicted next state is the next tick's initial state.

    The footstep plan comes from :func:`ferroqp.gait.plan_from_velocity` (as in
    :mod:`ferroqp.sim.walk`), starting at rest with the CoM and ZMP between the feet.
    ``auto_footsteps`` adds the next footstep positions as variables.
    """

    name: str
    auto_footsteps: bool
    delta: float = 0.01
    t_c: float = 1.6
    speed: float = 0.2
    com_height: float = 0.64

    def sequence(self, steps: int, solve: Callable[[QP], np.ndarray | None]) -> list[QP]:
        """The QPs of the first ``steps`` ticks (dense). ISMPC's own solver closes the loop,
        so ``solve`` is not called: it is there to match :meth:`CondensedMPC.sequence`."""
        from ..gait import ISMPC, plan_from_velocity

        plan = plan_from_velocity(self.speed, 0.0, 0.0, steps * self.delta + 4.0)
        mpc = ISMPC(
            plan,
            np.sqrt(GRAVITY / self.com_height),
            delta=self.delta,
            t_c=self.t_c,
            auto_footsteps=self.auto_footsteps,
        )
        state = np.zeros((2, 3))  # plan_from_velocity starts centred on the origin
        qps = []
        for k in range(steps):
            state = mpc.solve(k * self.delta, state).next_state
            p = mpc.last_qp()
            qps.append(QP(p.P.toarray(), p.q, p.G.toarray(), p.h, p.A.toarray(), p.b, None, None))
        return qps


def _lip_axis(eta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis LIP with ZMP-velocity input: state [c, ċ, z], c̈ = η²(c − z), ż = u."""
    a = np.array([[0.0, 1.0, 0.0], [eta**2, 0.0, -(eta**2)], [0.0, 0.0, 0.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    return zoh(a, b, dt)


def _cart_table_axis(height: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Cart-table model with jerk input: state [c, ċ, c̈]."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    return zoh(a, b, dt)


@dataclass
class FootstepPlan:
    """Straight walking: alternating feet, fixed step length and width (G1-sized feet)."""

    step_length: float = 0.2
    step_width: float = 0.2
    single_support: float = 0.4
    double_support: float = 0.1
    foot_half: tuple[float, float] = (0.085, 0.0275)
    start_walking: float = 0.5

    def foot(self, j: int) -> np.ndarray:
        """Position of footstep ``j`` (right foot first, at y < 0)."""
        return np.array([j * self.step_length, self.step_width / 2 * (1 if j % 2 else -1)])

    def zmp_box(self, time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre (T, 2) and half-size (T, 2) of the ZMP box at each time."""
        period = self.single_support + self.double_support
        centre = np.zeros((time.size, 2))
        half = np.tile(np.array(self.foot_half), (time.size, 1))
        for i, t in enumerate(time):
            if t < self.start_walking:
                # Standing between the feet: a box spanning both.
                half[i] = (self.foot_half[0], self.step_width / 2 + self.foot_half[1])
                continue
            k, phase = divmod(t - self.start_walking, period)
            if phase < self.single_support:
                centre[i] = self.foot(int(k))
            else:
                s = (phase - self.single_support) / self.double_support
                centre[i] = (1 - s) * self.foot(int(k)) + s * self.foot(int(k) + 1)
        return centre, half


def lip_walking(horizon: int, model: str = "zmp_velocity", dt: float = 0.01) -> CondensedMPC:
    """Condensed LIP walking QP over ``horizon`` steps of ``dt`` for both axes.

    ``model`` is ``"zmp_velocity"`` (IS-MPC: stability constraint, cost on ZMP velocity) or
    ``"jerk"`` (Kajita cart-table preview cost).
    """
    height = 0.69
    eta = np.sqrt(GRAVITY / height)
    plan = FootstepPlan()
    if model == "zmp_velocity":
        ax, bx = _lip_axis(eta, dt)
        c_zmp = np.array([[0.0, 0.0, 1.0]])
    elif model == "jerk":
        ax, bx = _cart_table_axis(height, dt)
        c_zmp = np.array([[1.0, 0.0, -height / GRAVITY]])
    else:
        raise ValueError(f"unknown LIP model {model!r}")
    a = sla.block_diag(ax, ax)
    b = sla.block_diag(bx, bx)
    c = sla.block_diag(c_zmp, c_zmp)

    def window(t: int) -> Window:
        times = (t + 1 + np.arange(horizon)) * dt
        centre, half = plan.zmp_box(times)
        return Window(y_ref=centre, c_min=centre - half, c_max=centre + half)

    if model == "zmp_velocity":
        # Truncated-tail stability constraint per axis:
        # Σ_i e^{−iηδ} u_i = η/(1 − e^{−ηδ}) (x_u − z),  x_u = c + ċ/η.
        decay = np.exp(-eta * dt * np.arange(horizon))
        gain = eta / (1.0 - np.exp(-eta * dt))
        e = np.zeros((2, 2 * horizon))
        e[0, 0::2] = decay
        e[1, 1::2] = decay
        e_x = gain * np.array(
            [[1.0, 1.0 / eta, -1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 1.0 / eta, -1.0]]
        )
        return CondensedMPC(
            name=f"lip_ismpc_N{horizon}_dt{dt:g}",
            a=a,
            b=b,
            horizon=horizon,
            c_y=c,
            q_y=1e-2 * np.eye(2),
            r=np.eye(2),
            window=window,
            c_c=c,
            eq=(e, e_x, np.zeros(2)),
        )
    return CondensedMPC(
        name=f"lip_jerk_N{horizon}_dt{dt:g}",
        a=a,
        b=b,
        horizon=horizon,
        c_y=c,
        q_y=np.eye(2),
        r=1e-6 * np.eye(2),
        window=window,
        c_c=c,
    )


def _regulation_window(n: int, ny: int, nc: int, c_min, c_max, y_ref=None) -> Callable:
    ref = np.zeros((n, ny)) if y_ref is None else np.tile(y_ref, (n, 1))
    lo = np.tile(c_min, (n, 1)) if nc else np.zeros((n, 0))
    hi = np.tile(c_max, (n, 1)) if nc else np.zeros((n, 0))
    return lambda t: Window(ref, lo, hi)


def double_integrator(horizon: int) -> CondensedMPC:
    """x⁺ = [1 1; 0 1]x + [0; 1]u, |u| ≤ 1, Q = I, R = 0.1, from x0 = (5, −1)."""
    a = np.array([[1.0, 1.0], [0.0, 1.0]])
    b = np.array([[0.0], [1.0]])
    return CondensedMPC(
        name=f"double_integrator_N{horizon}",
        a=a,
        b=b,
        horizon=horizon,
        c_y=np.eye(2),
        q_y=np.eye(2),
        r=0.1 * np.eye(1),
        window=_regulation_window(horizon, 2, 0, None, None),
        u_min=np.array([-1.0]),
        u_max=np.array([1.0]),
        x0=np.array([5.0, -1.0]),
    )


def afti16(horizon: int = 10) -> CondensedMPC:
    """AFTI-F16 with Δu inputs on the augmented state [x; u(t−1)] and |u| ≤ 25° (seed 001)."""
    ac = np.array(
        [
            [-0.0151, -60.5651, 0.0, -32.174],
            [-0.0001, -1.3411, 0.9929, 0.0],
            [0.00018, 43.2541, -0.86939, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
    bc = np.array([[-2.516, -13.136], [-0.1689, -0.2514], [-17.251, -1.5766], [0.0, 0.0]])
    cy = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    ad, bd = zoh(ac, bc, 0.05)
    # Augmented: [x; u_prev]⁺ = [A B; 0 I][x; u_prev] + [B; I] Δu.
    a = np.block([[ad, bd], [np.zeros((2, 4)), np.eye(2)]])
    b = np.vstack([bd, np.eye(2)])
    c_y = np.hstack([cy, np.zeros((2, 2))])
    # Input-constrained: u_k = u_prev + Σ Δu is the last block of the augmented state x̃_{k+1}.
    c_c = np.hstack([np.zeros((2, 4)), np.eye(2)])
    c_min = np.array([-25.0, -25.0])
    c_max = np.array([25.0, 25.0])
    return CondensedMPC(
        name=f"afti16_N{horizon}",
        a=a,
        b=b,
        horizon=horizon,
        c_y=c_y,
        q_y=np.eye(2),
        r=0.1 * np.eye(2),
        window=_regulation_window(horizon, 2, 2, c_min, c_max, y_ref=np.array([0.0, 10.0])),
        c_c=c_c,
    )


def random_mpc(nx: int, nu: int, horizon: int, seed: int = 0) -> CondensedMPC:
    """A random stable system (spectral radius 0.95) with |u| ≤ 1, Q = I, R = 0.1·I."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((nx, nx))
    a *= 0.95 / max(abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((nx, nu))
    return CondensedMPC(
        name=f"random_nx{nx}_nu{nu}_N{horizon}",
        a=a,
        b=b,
        horizon=horizon,
        c_y=np.eye(nx),
        q_y=np.eye(nx),
        r=0.1 * np.eye(nu),
        window=_regulation_window(horizon, nx, 0, None, None),
        u_min=-np.ones(nu),
        u_max=np.ones(nu),
        x0=3.0 * rng.standard_normal(nx),
    )


def balance(horizon: int = 50, dt: float = 0.02) -> CondensedMPC:
    """Wheeled inverted pendulum (cart–pole linearization), state [p, θ, ṗ, θ̇], force input.

    |θ| ≤ 0.2 rad over the horizon gives 2N = 100 inequality rows at N = 50; |u| ≤ 20 N as
    bounds.
    """
    m_cart, m_pole, length = 1.0, 0.3, 0.5
    ac = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, m_pole * GRAVITY / m_cart, 0.0, 0.0],
            [0.0, (m_cart + m_pole) * GRAVITY / (m_cart * length), 0.0, 0.0],
        ]
    )
    bc = np.array([[0.0], [0.0], [1.0 / m_cart], [1.0 / (m_cart * length)]])
    a, b = zoh(ac, bc, dt)
    c_c = np.array([[0.0, 1.0, 0.0, 0.0]])
    return CondensedMPC(
        name=f"balance_N{horizon}",
        a=a,
        b=b,
        horizon=horizon,
        c_y=np.eye(4),
        q_y=np.diag([10.0, 10.0, 1.0, 1.0]),
        r=0.01 * np.eye(1),
        window=_regulation_window(horizon, 4, 1, np.array([-0.2]), np.array([0.2])),
        c_c=c_c,
        u_min=np.array([-20.0]),
        u_max=np.array([20.0]),
        x0=np.array([0.3, 0.1, 0.0, 0.0]),
    )


def standard_families() -> dict[str, list[CondensedMPC]]:
    """The benchmark families at their standard sizes."""
    return {
        # δ = max(0.01, 1/N): a preview of at least 1 s keeps IS-MPC recursively feasible.
        "lip_ismpc": [lip_walking(n, "zmp_velocity", max(0.01, 1 / n)) for n in (16, 50, 100, 200)],
        "lip_jerk": [lip_walking(n, "jerk", max(0.01, 1 / n)) for n in (16, 50, 100, 200)],
        "double_integrator": [double_integrator(n) for n in (10, 30, 50)],
        "afti16": [afti16(10), afti16(20)],
        "random": [
            random_mpc(nx, nu, n, seed)
            for seed, (nx, nu, n) in enumerate([(4, 2, 20), (8, 3, 30), (12, 4, 50)])
        ],
        "balance": [balance(50)],
    }
