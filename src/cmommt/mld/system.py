"""Mixed logical dynamical (MLD) systems, eqs. (1a)-(1c) of the seed paper.

An MLD system (Bemporad and Morari, 1999) is::

    x(k+1) = A x(k) + B1 u(k) + B2 delta(k) + B3 z(k)                  (1a)
    y(k)   = C x(k) + D1 u(k) + D2 delta(k) + D3 z(k)                  (1b)
    E2 delta(k) + E3 z(k) <= E1 u(k) + E4 x(k) + E5                    (1c)

with ``x = [x_c; x_b]`` (``n_c`` continuous then ``n_b`` binary states),
``u = [u_c; u_b]`` (``m_c`` continuous then ``m_b`` binary inputs), binary auxiliaries
``delta`` (``r_b``), continuous auxiliaries ``z`` (``r_c``) and ``p`` outputs.
The binary parts always come *last* in ``x`` and ``u``, as in the paper's notation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from typing import Any

import numpy as np
import scipy.sparse as sp

__all__ = ["MLDSystem"]

_MATRICES = ("A", "B1", "B2", "B3", "C", "D1", "D2", "D3", "E1", "E2", "E3", "E4")


def _check_size(name: str, value: object) -> int:
    # bool is an int subclass; a size of True is almost certainly a bug.
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"MLDSystem.{name} must be an integer >= 0, got {value!r}")
    return int(value)


def _as_csr(name: str, value: object, shape: tuple[int, int]) -> sp.csr_matrix:
    if value is None:
        return sp.csr_matrix(shape, dtype=float)
    if sp.issparse(value):
        mat = sp.csr_matrix(value, dtype=float)
    else:
        arr = np.asarray(value, dtype=float)
        # A vector is accepted for a one-column or one-row matrix, the only unambiguous cases.
        if arr.ndim == 1 and shape[1] == 1 and arr.shape[0] == shape[0]:
            arr = arr.reshape(shape)
        elif arr.ndim == 1 and shape[0] == 1 and arr.shape[0] == shape[1]:
            arr = arr.reshape(shape)
        elif arr.ndim == 0 and shape == (1, 1):
            arr = arr.reshape(shape)
        if arr.ndim != 2:
            raise ValueError(
                f"MLDSystem.{name} must be a 2-D matrix of shape {shape}, got an array of "
                f"shape {arr.shape}"
            )
        mat = sp.csr_matrix(arr)
    if mat.shape != shape:
        raise ValueError(f"MLDSystem.{name} has shape {mat.shape}, expected {shape}")
    if not np.all(np.isfinite(mat.data)):
        raise ValueError(f"MLDSystem.{name} contains non-finite entries")
    return mat


def _as_bounds(
    name: str, lower: object, upper: object, size: int, binary: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    lo = np.full(size, -np.inf) if lower is None else np.asarray(lower, dtype=float).reshape(-1)
    hi = np.full(size, np.inf) if upper is None else np.asarray(upper, dtype=float).reshape(-1)
    for side, arr in (("lower", lo), ("upper", hi)):
        if arr.shape != (size,):
            raise ValueError(f"MLDSystem.{name}_{side} has length {arr.shape[0]}, expected {size}")
        if np.any(np.isnan(arr)):
            raise ValueError(f"MLDSystem.{name}_{side} contains NaN")
    # Binary components live in {0, 1} whatever the user wrote.
    lo = np.where(binary, np.maximum(lo, 0.0), lo)
    hi = np.where(binary, np.minimum(hi, 1.0), hi)
    if np.any(lo > hi):
        bad = int(np.flatnonzero(lo > hi)[0])
        raise ValueError(
            f"MLDSystem.{name}_lower[{bad}] = {lo[bad]} exceeds {name}_upper[{bad}] = {hi[bad]}"
        )
    return lo, hi


@dataclass(frozen=True, eq=False)
class MLDSystem:
    """A discrete-time, time-invariant MLD system, eqs. (1a)-(1c).

    Matrices may be given dense or ``scipy.sparse``; any matrix left as ``None`` is the zero
    matrix of the right shape.  They are stored as CSR matrices because the CFTOC
    transcription (:func:`cmommt.mld.cftoc.build_cftoc`) stacks them into one sparse MILP.
    The number ``q`` of mixed-integer inequalities (1c) is taken from the E matrices
    that are given (all must agree); it is 0 when none is.

    Parameters
    ----------
    n_c, n_b : int
        Continuous and binary state dimensions, ``x = [x_c; x_b]``.
    m_c, m_b : int
        Continuous and binary input dimensions, ``u = [u_c; u_b]``.
    r_b : int
        Number of binary auxiliary variables ``delta``.
    r_c : int
        Number of continuous auxiliary variables ``z``.
    p : int
        Number of outputs ``y`` (only used by :meth:`output`).
    A : (n, n), B1 : (n, m), B2 : (n, r_b), B3 : (n, r_c)
        State update (1a), ``n = n_c + n_b``, ``m = m_c + m_b``.
    C : (p, n), D1 : (p, m), D2 : (p, r_b), D3 : (p, r_c)
        Output map (1b).
    E1 : (q, m), E2 : (q, r_b), E3 : (q, r_c), E4 : (q, n), E5 : (q,)
        Mixed-integer inequalities (1c).
    x_lower, x_upper : (n,) arrays, optional
        Simple state bounds (``+-inf`` allowed); binary states are clipped to [0, 1].
    u_lower, u_upper : (m,) arrays, optional
        Simple input bounds; binary inputs are clipped to [0, 1].
    z_lower, z_upper : (r_c,) arrays, optional
        Simple bounds on the continuous auxiliaries.

    Raises
    ------
    ValueError
        If a size is negative or a matrix/bound vector has the wrong shape; the message
        names the offending field and the expected shape.
    """

    n_c: int
    n_b: int = 0
    m_c: int = 0
    m_b: int = 0
    r_b: int = 0
    r_c: int = 0
    p: int = 0
    # Array-likes or None on input; __post_init__ stores CSR matrices and float vectors.
    A: Any = None
    B1: Any = None
    B2: Any = None
    B3: Any = None
    C: Any = None
    D1: Any = None
    D2: Any = None
    D3: Any = None
    E1: Any = None
    E2: Any = None
    E3: Any = None
    E4: Any = None
    E5: Any = None
    x_lower: Any = None
    x_upper: Any = None
    u_lower: Any = None
    u_upper: Any = None
    z_lower: Any = None
    z_upper: Any = None
    q: int = field(init=False)

    def __post_init__(self) -> None:
        for name in ("n_c", "n_b", "m_c", "m_b", "r_b", "r_c", "p"):
            object.__setattr__(self, name, _check_size(name, getattr(self, name)))
        n, m, rb, rc, p = self.n_x, self.n_u, self.r_b, self.r_c, self.p

        q = self._infer_q()
        object.__setattr__(self, "q", q)
        shapes = {
            "A": (n, n), "B1": (n, m), "B2": (n, rb), "B3": (n, rc),
            "C": (p, n), "D1": (p, m), "D2": (p, rb), "D3": (p, rc),
            "E1": (q, m), "E2": (q, rb), "E3": (q, rc), "E4": (q, n),
        }  # fmt: skip
        for name in _MATRICES:
            object.__setattr__(self, name, _as_csr(name, getattr(self, name), shapes[name]))
        if self.E5 is None:
            e5 = np.zeros(q)
        else:
            e5 = np.asarray(self.E5, dtype=float).reshape(-1)
            if e5.shape != (q,):
                raise ValueError(f"MLDSystem.E5 has length {e5.shape[0]}, expected ({q},)")
            if np.any(np.isnan(e5)):
                raise ValueError("MLDSystem.E5 contains NaN")
        object.__setattr__(self, "E5", e5)

        xb = np.arange(n) >= self.n_c
        ub = np.arange(m) >= self.m_c
        for name, size, binary in (("x", n, xb), ("u", m, ub), ("z", rc, np.zeros(rc, bool))):
            lo, hi = _as_bounds(
                name, getattr(self, f"{name}_lower"), getattr(self, f"{name}_upper"), size, binary
            )
            object.__setattr__(self, f"{name}_lower", lo)
            object.__setattr__(self, f"{name}_upper", hi)

    def _infer_q(self) -> int:
        rows: dict[str, int] = {}
        for name in ("E1", "E2", "E3", "E4"):
            value = getattr(self, name)
            if value is None:
                continue
            shape = value.shape if sp.issparse(value) else np.shape(value)
            if len(shape) == 2:
                rows[name] = int(shape[0])
            elif len(shape) == 1:
                # A vector is one row of (1c) unless the matrix has one column per row.
                width = {"E1": self.n_u, "E2": self.r_b, "E3": self.r_c, "E4": self.n_x}[name]
                rows[name] = 1 if shape[0] == width and width != 1 else int(shape[0])
        if self.E5 is not None:
            rows["E5"] = int(np.asarray(self.E5).reshape(-1).shape[0])
        if len(set(rows.values())) > 1:
            listing = ", ".join(f"{k}: {v}" for k, v in rows.items())
            raise ValueError(f"MLDSystem E1..E5 disagree on the number of rows of (1c) ({listing})")
        return next(iter(rows.values()), 0)

    # ------------------------------------------------------------------ sizes
    @property
    def n_x(self) -> int:
        """State dimension ``n_c + n_b``."""
        return self.n_c + self.n_b

    @property
    def n_u(self) -> int:
        """Input dimension ``m_c + m_b``."""
        return self.m_c + self.m_b

    @property
    def x_binary(self) -> np.ndarray:
        """Boolean mask of the binary state components."""
        return np.arange(self.n_x) >= self.n_c

    @property
    def u_binary(self) -> np.ndarray:
        """Boolean mask of the binary input components."""
        return np.arange(self.n_u) >= self.m_c

    # ------------------------------------------------------------- evaluation
    def _vectors(
        self, x: np.ndarray, u: np.ndarray | None, delta: np.ndarray | None, z: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        out = []
        for name, value, size in (
            ("x", x, self.n_x), ("u", u, self.n_u), ("delta", delta, self.r_b), ("z", z, self.r_c)
        ):  # fmt: skip
            arr = np.zeros(size) if value is None else np.asarray(value, dtype=float).reshape(-1)
            if arr.shape != (size,):
                raise ValueError(f"{name} has length {arr.shape[0]}, expected {size}")
            out.append(arr)
        return out[0], out[1], out[2], out[3]

    def step(
        self,
        x: np.ndarray,
        u: np.ndarray | None = None,
        delta: np.ndarray | None = None,
        z: np.ndarray | None = None,
    ) -> np.ndarray:
        """Next state by (1a).  Does not check (1c); see :meth:`constraint_violation`."""
        x, u, delta, z = self._vectors(x, u, delta, z)
        return self.A @ x + self.B1 @ u + self.B2 @ delta + self.B3 @ z

    def output(
        self,
        x: np.ndarray,
        u: np.ndarray | None = None,
        delta: np.ndarray | None = None,
        z: np.ndarray | None = None,
    ) -> np.ndarray:
        """Output by (1b)."""
        x, u, delta, z = self._vectors(x, u, delta, z)
        return self.C @ x + self.D1 @ u + self.D2 @ delta + self.D3 @ z

    def constraint_residual(
        self,
        x: np.ndarray,
        u: np.ndarray | None = None,
        delta: np.ndarray | None = None,
        z: np.ndarray | None = None,
    ) -> np.ndarray:
        """``E2 delta + E3 z - E1 u - E4 x - E5`` per row of (1c); (1c) holds where ``<= 0``."""
        x, u, delta, z = self._vectors(x, u, delta, z)
        return self.E2 @ delta + self.E3 @ z - self.E1 @ u - self.E4 @ x - self.E5

    def constraint_violation(
        self,
        x: np.ndarray,
        u: np.ndarray | None = None,
        delta: np.ndarray | None = None,
        z: np.ndarray | None = None,
    ) -> float:
        """Largest violation of (1c), the simple bounds and binarity by ``(x, u, delta, z)``."""
        x, u, delta, z = self._vectors(x, u, delta, z)
        viol = [float(np.max(self.constraint_residual(x, u, delta, z), initial=0.0))]
        for value, lo, hi in ((x, self.x_lower, self.x_upper), (u, self.u_lower, self.u_upper),
                              (z, self.z_lower, self.z_upper)):  # fmt: skip
            viol.append(float(np.max(lo - value, initial=0.0)))
            viol.append(float(np.max(value - hi, initial=0.0)))
        binaries = np.concatenate([x[self.x_binary], u[self.u_binary], delta])
        viol.append(float(np.max(np.abs(binaries - np.round(binaries)), initial=0.0)))
        viol.append(float(np.max(-delta, initial=0.0)))
        viol.append(float(np.max(delta - 1.0, initial=0.0)))
        return max(viol)

    def satisfies(
        self,
        x: np.ndarray,
        u: np.ndarray | None = None,
        delta: np.ndarray | None = None,
        z: np.ndarray | None = None,
        tol: float = 1e-7,
    ) -> bool:
        """Whether ``(x, u, delta, z)`` satisfies (1c), the bounds and binarity within ``tol``."""
        return self.constraint_violation(x, u, delta, z) <= tol
