"""Two linear Kalman filters over the same discrete model (SPEC §3).

Model, discrete at the control period (exact, :mod:`controllers.linear_model`)::

    x[k] = F x[k−1] + G u[k−1] + w,   w ~ N(0, Q)
    z[k] = H x[k]   + D u[k−1] + v,   v ~ N(0, R)

* :class:`SteadyStateKalman` — the default, for a batch of N chairs at once (each its own
  model): the gain of the converged filter, from the discrete algebraic Riccati equation of the
  *same* (F, H, Q, R). One step is

      x⁻ = F x + G u          (prior)
      ν  = z − H x⁻ − D u     (innovation)
      x  = x⁻ + K ν           (update)

  with the matrix-vector products of :func:`controllers.batch_math.matvec`.
* :class:`TimeVaryingKalman` — the reference, one chair: ``filterpy.kalman.KalmanFilter``
  (predict, then the Joseph-form update ``P = (I−KH)P(I−KH)ᵀ + KRKᵀ``, which keeps P symmetric
  positive definite for any gain), with P symmetrised after each step.

Missing measurements (NaN/inf entries of z) are dropped from that step's update. The
steady-state filter uses, for each subset of valid channels (a mask, bit i set when z[i] is
finite), the optimal one-step gain from the steady-state prior covariance, precomputed for every
subset and selected per chair; the gain columns and the innovations of missing channels are 0.
With none valid the step is predict-only.
"""

from __future__ import annotations

import itertools

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import solve_discrete_are

from controllers.batch_math import columns, matvec


def steady_state_prior_covariance(F, H, Q, R) -> np.ndarray:
    """P∞ of the prior (after predict): P = F(P − PHᵀ(HPHᵀ+R)⁻¹HP)Fᵀ + Q."""
    P = solve_discrete_are(F.T, H.T, Q, R)
    return 0.5 * (P + P.T)


def gain_from_prior(P: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K = P Hᵀ (H P Hᵀ + R)⁻¹."""
    S = H @ P @ H.T + R
    return np.linalg.solve(S.T, (P @ H.T).T).T


def masked_gains(P: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Gains of every valid-channel subset from the prior covariance P of one chair.

    Returns:
        (2^nz, n, nz): entry ``mask`` is the gain of the channels whose bit is set in ``mask``,
        with zero columns for the others (mask 0: a zero gain, predict only).
    """
    n, nz = P.shape[0], H.shape[0]
    gains = np.zeros((1 << nz, n, nz))
    for k in range(1, nz + 1):
        for rows in itertools.combinations(range(nz), k):
            r = list(rows)
            gains[sum(1 << i for i in rows)][:, r] = gain_from_prior(P, H[r], R[np.ix_(r, r)])
    return gains


class SteadyStateKalman:
    """Constant-gain Kalman filter for N chairs (the converged gain of :class:`TimeVaryingKalman`).

    Args:
        F, G, H, D, Q, R: the discrete model (module docstring) of one chair, F (n, n), G (n, 1),
            H (nz, n), D (nz, 1), Q (n, n), R (nz, nz) (unbatched: the attributes below then
            drop the batch axis), or of N chairs with a leading batch axis on each.

    Attributes:
        F, G, H, D: the model, (N, n, n), (N, n), (N, nz, n), (N, nz) (G, D as vectors).
        gains: (N, 2^nz, n, nz), the gain of each valid-channel mask (bit i set = z[i] finite).
        gain: the gain with every channel valid, (n, nz) unbatched, (N, n, nz) batched.
        P: the converged posterior covariance, (n, n) unbatched, (N, n, n) batched.
        valid_mask: the mask of the last step, an int unbatched, (N,) ints batched.
    """

    def __init__(self, F, G, H, D, Q, R) -> None:
        F = np.asarray(F, dtype=float)
        self.batched = F.ndim == 3

        def stack(m):
            m = np.asarray(m, dtype=float)
            return m if self.batched else m[None]

        F, G, H, D, Q, R = (stack(m) for m in (F, G, H, D, Q, R))
        self.N, self.n, self.nz = F.shape[0], F.shape[1], H.shape[1]
        self.F, self.G, self.H, self.D = F, G.reshape(self.N, self.n), H, D.reshape(self.N,
                                                                                   self.nz)
        self._prior = np.array([steady_state_prior_covariance(*m)
                                for m in zip(F, H, Q, R, strict=True)])
        self.gains = np.array([masked_gains(P, h, r)
                               for P, h, r in zip(self._prior, H, R, strict=True)])
        full = (1 << self.nz) - 1
        posterior = []
        for P, h, r, K in zip(self._prior, H, R, self.gains[:, full], strict=True):
            IKH = np.eye(self.n) - K @ h
            Pp = IKH @ P @ IKH.T + K @ r @ K.T  # Joseph form
            posterior.append(0.5 * (Pp + Pp.T))
        self._posterior = np.array(posterior)
        # the step's batch-last copies (controllers.batch_math.columns): (n, n, N), (n, N), …;
        # the gains of every mask side by side, chair i's gain of mask m at m·N + i
        self._F, self._H = columns(self.F), columns(self.H)
        self._G, self._D = self.G.T.copy(), self.D.T.copy()
        self._gains = np.concatenate([columns(self.gains[:, mask])
                                      for mask in range(1 << self.nz)], axis=2)
        self._full_gain = columns(self.gains[:, full])
        self._chairs = np.arange(self.N)
        self._bits = (1 << np.arange(self.nz))[:, None]
        self._x = np.zeros((self.n, self.N))  # batch-last: component j of every chair in row j
        self._valid = np.ones((self.nz, self.N), dtype=bool)

    def _out(self, a: np.ndarray):
        return a if self.batched else a[0]

    @property
    def prior_covariance(self) -> np.ndarray:
        """P∞ of the prior, (n, n) unbatched, (N, n, n) batched."""
        return self._out(self._prior)

    @property
    def gain(self) -> np.ndarray:
        """The gain with every channel valid."""
        return self._out(self.gains[:, -1])

    @property
    def P(self) -> np.ndarray:
        """Posterior covariance of the converged filter (constant)."""
        return self._out(self._posterior)

    @property
    def x(self) -> np.ndarray:
        """State estimate, (n,) unbatched, (N, n) batched (a copy)."""
        return self._out(self._x.T).copy()

    @property
    def state(self) -> np.ndarray:
        """State estimate, batch-last (n, N): the filter's own array (a step replaces it and
        never writes into it)."""
        return self._x

    @property
    def valid(self) -> np.ndarray:
        """Whether each channel was valid (finite) at the last step, batch-last (nz, N)."""
        return self._valid

    @property
    def valid_mask(self):
        """The valid-channel mask of the last step (bit i set = z[i] finite): an int
        unbatched, (N,) batched."""
        mask = (self._valid * self._bits).sum(axis=0)  # integer sum: exact in any order
        return int(mask[0]) if not self.batched else mask

    def initialise(self, x0) -> None:
        """Set the state estimate, (n,) or (N, n)."""
        x0 = np.broadcast_to(np.asarray(x0, dtype=float), (self.N, self.n))
        self._x = np.ascontiguousarray(x0.T)
        self._valid = np.ones((self.nz, self.N), dtype=bool)

    def step(self, u, z) -> None:
        """Predict with u[k−1] and update with z[k], NaN/inf entries of z dropped.

        Args:
            u: the input over the period that just ended, scalar or (N,).
            z: the measurement, batch-last (nz, N) (one chair: (nz,) also).
        """
        u, z = np.asarray(u, dtype=float), np.asarray(z, dtype=float)
        if z.shape != (self.nz, self.N):
            z = np.broadcast_to(z.reshape(self.nz, -1), (self.nz, self.N))
        valid = self._valid = np.isfinite(z)
        prior = matvec(self._F, self._x) + self._G * u  # x⁻ = F x + G u
        innovation = z - matvec(self._H, prior) - self._D * u  # ν = z − H x⁻ − D u
        if valid.all():
            gain = self._full_gain
        else:  # each chair's gain of its own mask (the full one is among them: same numbers)
            innovation = np.where(valid, innovation, 0.0)  # missing: ν = 0, gain column 0
            mask = (valid * self._bits).sum(axis=0)
            gain = self._gains[:, :, mask * self.N + self._chairs]
        self._x = prior + matvec(gain, innovation)  # x = x⁻ + K ν


class TimeVaryingKalman:
    """filterpy's Kalman filter on the same model, for one chair (reference implementation).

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
        self.valid = np.ones(nz, dtype=bool)

    @property
    def x(self) -> np.ndarray:
        """State estimate (n,)."""
        return self.kf.x[:, 0]

    @property
    def P(self) -> np.ndarray:
        """Current posterior covariance (n, n)."""
        return self.kf.P

    @property
    def prior_covariance(self) -> np.ndarray:
        """P∞ of the prior, (n, n) unbatched, (N, n, n) batched."""
        return self._out(self._prior)

    @property
    def gain(self) -> np.ndarray:
        """Gain of the last full update (n, nz)."""
        return self.kf.K

    @property
    def valid_mask(self) -> int:
        """The valid-channel mask of the last step (bit i set = z[i] finite)."""
        return sum(1 << i for i, ok in enumerate(self.valid) if ok)

    def initialise(self, x0: np.ndarray) -> None:
        """Set the state estimate (covariance unchanged)."""
        self.kf.x = np.array(x0, dtype=float).reshape(self.n, 1)

    def step(self, u: float, z: np.ndarray) -> None:
        """Predict with u[k−1], update with z[k] (NaN entries dropped)."""
        z = np.asarray(z, dtype=float)
        kf = self.kf
        # x = F x + G u ;  P = F P Fᵀ + Q
        kf.predict(u=np.array([[u]]))
        self.valid = np.isfinite(z)
        r = np.flatnonzero(self.valid)
        if not r.size:
            kf.update(None)
        else:
            # y = (z − D u) − H x, Joseph-form covariance update inside filterpy
            zc = (z[r] - self.D[r] * u).reshape(len(r), 1)
            kf.update(zc, R=kf.R[np.ix_(r, r)], H=kf.H[r])
        kf.P = 0.5 * (kf.P + kf.P.T)
