"""Two interchangeable linear Kalman filters over the same discrete model (SPEC §3).

Model, discrete at the control period (exact, :mod:`controllers.linear_model`)::

    x[k] = F x[k−1] + G u[k−1] + w,   w ~ N(0, Q)
    z[k] = H x[k]   + D u[k−1] + v,   v ~ N(0, R)

* :class:`TimeVaryingKalman` — the reference: ``filterpy.kalman.KalmanFilter`` (predict, then the
  Joseph-form update ``P = (I−KH)P(I−KH)ᵀ + KRKᵀ``, which keeps P symmetric positive definite for
  any gain), with P symmetrised after each step.
* :class:`SteadyStateKalman` — the fast default: the gain of the converged filter, from the
  discrete algebraic Riccati equation of the *same* (F, H, Q, R). One step is
  x[k] = x⁻ + K (z[k] − H x⁻ − D u[k−1]) with the prior x⁻ = F x[k−1] + G u[k−1]
  (equivalently x[k] = Ā x[k−1] + b̄ u[k−1] + K z[k], Ā = (I−KH)F, b̄ = (I−KH)G − KD).
  :class:`~controllers.observer.KalmanObserver` writes this recursion out on Python floats for
  its two models; the methods here are the generic numpy form on any (F, G, H, D).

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

    Attributes:
        gains: for each valid-channel mask (bit i set = z[i] finite), the gain of that subset
            as an (n, nz) array whose columns of the missing channels are zero, so that
            x[k] = x⁻ + gains[mask] · ν with the innovation ν of the valid channels and 0 in
            the others (all channels missing: a zero gain, predict only).
        gain: the gain with every channel valid, (n, nz).
        valid_mask: the mask of the last step.
    """

    def __init__(self, F, G, H, D, Q, R) -> None:
        n, nz = F.shape[0], H.shape[0]
        self.n, self.nz = n, nz
        self.F, self.G, self.H, self.D = F, G.reshape(n), H, D.reshape(nz)
        self.prior_covariance = steady_state_prior_covariance(F, H, Q, R)
        self.gains: dict[int, np.ndarray] = {}
        for k in range(nz + 1):
            for rows in itertools.combinations(range(nz), k):
                mask = sum(1 << i for i in rows)
                K = np.zeros((n, nz))
                if rows:
                    r = list(rows)
                    K[:, r] = gain_from_prior(self.prior_covariance, H[r], R[np.ix_(r, r)])
                self.gains[mask] = K
        self._full = (1 << nz) - 1
        self.gain = self.gains[self._full]
        IKH = np.eye(n) - self.gain @ H
        P = IKH @ self.prior_covariance @ IKH.T + self.gain @ R @ self.gain.T
        self._posterior = 0.5 * (P + P.T)
        self._x = np.zeros(n)
        self.valid_mask = self._full

    @property
    def x(self) -> np.ndarray:
        """State estimate (n,), a copy."""
        return self._x.copy()

    @property
    def P(self) -> np.ndarray:
        """Posterior covariance of the converged filter (constant)."""
        return self._posterior

    def initialise(self, x0: np.ndarray) -> None:
        """Set the state estimate."""
        self._x = np.array(x0, dtype=float).reshape(self.n)

    def step(self, u: float, z: np.ndarray) -> None:
        """Predict with u[k−1], update with z[k] (NaN entries dropped)."""
        z = np.asarray(z, dtype=float)
        mask = _mask(z)
        self.valid_mask = mask
        prior = self.F @ self._x + self.G * u
        # ν = z − H x⁻ − D u on the valid channels, 0 on the others (their gain column is 0)
        innovation = np.where(np.isfinite(z), z - self.H @ prior - self.D * u, 0.0)
        self._x = prior + self.gains[mask] @ innovation

    def step_values(self, u: float, z: tuple[float, ...]) -> list[float]:
        """:meth:`step` on a tuple of floats, returning the new estimate as a list."""
        self.step(u, np.array(z, dtype=float))
        return self._x.tolist()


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
