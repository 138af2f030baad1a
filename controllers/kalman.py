"""Two interchangeable linear Kalman filters over the same discrete model (SPEC §3).

Model, discrete at the control period (exact, :mod:`controllers.linear_model`)::

    x[k] = F x[k−1] + G u[k−1] + w,   w ~ N(0, Q)
    z[k] = H x[k]   + D u[k−1] + v,   v ~ N(0, R)

* :class:`TimeVaryingKalman` — the reference: ``filterpy.kalman.KalmanFilter`` (predict, then the
  Joseph-form update ``P = (I−KH)P(I−KH)ᵀ + KRKᵀ``, which keeps P symmetric positive definite for
  any gain), with P symmetrised after each step.
* :class:`SteadyStateKalman` — the fast default: the gain of the converged filter, from the
  discrete algebraic Riccati equation of the *same* (F, H, Q, R). The one-step recursion is folded
  into x[k] = Ā x[k−1] + b̄ u[k−1] + K z[k] with Ā = (I−KH)F, b̄ = (I−KH)G − KD, evaluated
  (:meth:`SteadyStateKalman.step_values`) as ONE product [Ā b̄ K]·(x, u, z) on a preallocated
  buffer: no array is built per step.

Missing measurements (NaN/inf entries of z) are dropped from that step's update: the rows of H,
D, R for the valid channels only; with none valid the step is predict-only. The steady-state
filter uses, for each subset of valid channels, the optimal one-step gain from the steady-state
prior covariance (precomputed for every subset).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import solve_discrete_are


def _mask(z: np.ndarray) -> int:
    """Bit i set when z[i] is finite."""
    m = 0
    for i, v in enumerate(z.tolist()):
        if math.isfinite(v):
            m |= 1 << i
    return m


def _rows(mask: int, n: int) -> list[int]:
    return [i for i in range(n) if mask >> i & 1]


def steady_state_prior_covariance(F, H, Q, R) -> np.ndarray:
    """P∞ of the prior (after predict): P = F(P − PHᵀ(HPHᵀ+R)⁻¹HP)Fᵀ + Q."""
    P = solve_discrete_are(F.T, H.T, Q, R)
    return 0.5 * (P + P.T)


def gain_from_prior(P: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K = P Hᵀ (H P Hᵀ + R)⁻¹."""
    S = H @ P @ H.T + R
    return np.linalg.solve(S.T, (P @ H.T).T).T


class SteadyStateKalman:
    """Constant-gain Kalman filter (the converged gain of :class:`TimeVaryingKalman`).

    Args:
        F, G, H, D, Q, R: discrete model (see module docstring); G, D have one column.
    """

    def __init__(self, F, G, H, D, Q, R) -> None:
        n, nz = F.shape[0], H.shape[0]
        self.n, self.nz = n, nz
        self.F, self.G, self.H, self.D = F, G.reshape(n), H, D.reshape(nz)
        self.prior_covariance = steady_state_prior_covariance(F, H, Q, R)
        eye = np.eye(n)
        self._tables = {}
        for k in range(nz + 1):
            for rows in itertools.combinations(range(nz), k):
                mask = sum(1 << i for i in rows)
                if rows:
                    r = list(rows)
                    K = gain_from_prior(self.prior_covariance, H[r], R[np.ix_(r, r)])
                    IKH = eye - K @ H[r]
                    self._tables[mask] = (IKH @ F, IKH @ self.G - K @ self.D[r], K, r)
                else:
                    self._tables[mask] = (F, self.G, np.zeros((n, 0)), [])
        full = (1 << nz) - 1
        self.gain = self._tables[full][2]
        IKH = eye - self.gain @ H
        P = IKH @ self.prior_covariance @ IKH.T + self.gain @ R @ self.gain.T
        self._posterior = 0.5 * (P + P.T)
        self._full = full
        A, b, K, _ = self._tables[full]
        # fused recursion on v = (x, u, z): x[k] = [Ā b̄ K] · (x[k−1], u[k−1], z[k])
        self._fused = np.ascontiguousarray(np.column_stack([A, b, K]))
        self._v = np.zeros(n + 1 + nz)  # x lives in v[:n]; u, z are written per step
        self._xnext = np.zeros(n)
        self._x_view = self._v[:n]
        # 3 states and 1 channel (the differential observer): Python floats beat numpy's
        # per-call cost; the estimate then lives in self._xs only
        self._rows = (tuple(tuple(r) for r in self._fused.tolist()) if (n, nz) == (3, 1)
                      else None)
        self._xs = [0.0] * n  # the estimate as Python floats
        self.valid_mask = full

    @property
    def x(self) -> np.ndarray:
        """State estimate (n,), a new array."""
        return np.array(self._xs)

    @property
    def P(self) -> np.ndarray:
        """Posterior covariance of the converged filter (constant)."""
        return self._posterior

    def initialise(self, x0: np.ndarray) -> None:
        """Set the state estimate."""
        self._v[:self.n] = np.asarray(x0, dtype=float)
        self._xs = self._x_view.tolist()

    def step(self, u: float, z: np.ndarray) -> None:
        """Predict with u[k−1], update with z[k] (NaN entries dropped)."""
        z = np.asarray(z, dtype=float)
        mask = _mask(z)
        self.valid_mask = mask
        A, b, K, r = self._tables[mask]
        # x = (I−KH)F x + ((I−KH)G − KD) u + K z   (rows of the valid channels only)
        x = A @ np.array(self._xs) + b * u
        if r:
            x = x + K @ z[r]
        self._v[:self.n] = x
        self._xs = x.tolist()

    def step_values(self, u: float, z: tuple[float, ...]) -> list[float]:
        """:meth:`step` on plain floats, returning the new estimate as a list (hot path).

        With every channel finite this is x[k] = [Ā b̄ K]·(x[k−1], u, z[k]), the same arithmetic
        as :meth:`step`: one matrix-vector product on preallocated arrays, or, for the
        3-state 1-channel filter, the same sums on Python floats (cheaper than numpy's
        per-call cost there). With a NaN/inf channel it falls back to :meth:`step`.
        """
        s = sum(z)
        if s - s != 0.0:  # a NaN/inf channel (inf − inf and NaN compare unequal)
            self.step(u, np.array(z, dtype=float))
            return self._xs
        self.valid_mask = self._full
        if self._rows is not None:  # 3 states, 1 channel: the sums written out
            x0, x1, x2 = self._xs
            (z0,) = z
            x = [a0 * x0 + a1 * x1 + a2 * x2 + b * u + k * z0
                 for a0, a1, a2, b, k in self._rows]
            self._xs = x
            return x
        v, n = self._v, self.n
        v[n] = u
        if self.nz == 3:  # the mean observer: item writes are the cheapest numpy access
            v[n + 1], v[n + 2], v[n + 3] = z
        else:
            v[n + 1:] = z
        out = self._xnext
        np.dot(self._fused, v, out=out)
        v[:n] = out
        x = out.tolist()
        self._xs = x
        return x


class TimeVaryingKalman:
    """filterpy's Kalman filter on the same model (reference implementation).

    Args:
        F, G, H, D, Q, R: discrete model (see module docstring).
        P0: initial covariance.
    """

    def __init__(self, F, G, H, D, Q, R, P0) -> None:
        n, nz = F.shape[0], H.shape[0]
        self.n, self.nz = n, nz
        kf = KalmanFilter(dim_x=n, dim_z=nz, dim_u=1)
        kf.F = np.array(F, dtype=float)  # state transition
        kf.B = np.array(G, dtype=float).reshape(n, 1)  # input matrix
        kf.H = np.array(H, dtype=float)  # measurement matrix
        kf.Q = np.array(Q, dtype=float)  # process noise per step
        kf.R = np.array(R, dtype=float)  # measurement noise
        kf.P = np.array(P0, dtype=float)
        self.kf = kf
        self.D = np.array(D, dtype=float).reshape(nz)
        self.valid_mask = (1 << nz) - 1

    @property
    def x(self) -> np.ndarray:
        """State estimate (n,)."""
        return self.kf.x[:, 0]

    @property
    def P(self) -> np.ndarray:
        """Current posterior covariance (n, n)."""
        return self.kf.P

    @property
    def gain(self) -> np.ndarray:
        """Gain of the last full update (n, nz)."""
        return self.kf.K

    def initialise(self, x0: np.ndarray) -> None:
        """Set the state estimate (covariance unchanged)."""
        self.kf.x = np.array(x0, dtype=float).reshape(self.n, 1)

    def step_values(self, u: float, z: tuple[float, ...]) -> list[float]:
        """:meth:`step` on plain floats, returning the new estimate as a list."""
        self.step(u, np.array(z, dtype=float))
        return self.x.tolist()

    def step(self, u: float, z: np.ndarray) -> None:
        """Predict with u[k−1], update with z[k] (NaN entries dropped)."""
        z = np.asarray(z, dtype=float)
        kf = self.kf
        # x = F x + G u ;  P = F P Fᵀ + Q
        kf.predict(u=np.array([[u]]))
        mask = _mask(z)
        self.valid_mask = mask
        r = _rows(mask, self.nz)
        if not r:
            kf.update(None)
        else:
            # y = (z − D u) − H x, Joseph-form covariance update inside filterpy
            zc = (z[r] - self.D[r] * u).reshape(len(r), 1)
            kf.update(zc, R=kf.R[np.ix_(r, r)], H=kf.H[r])
        kf.P = 0.5 * (kf.P + kf.P.T)
