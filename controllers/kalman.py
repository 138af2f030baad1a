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

  computed, as the same filter, in the one-product form obtained by substituting x⁻ and ν:

      x = Ā x + b̄ u + K z,    Ā = (I − K H) F,   b̄ = (I − K H) G − K D

  (Ā, b̄ per chair and per mask, precomputed at construction), i.e. x[k] = M (x, u, z) with
  M = [Ā | b̄ | K], one :class:`controllers.batch_math.PairwiseProduct` per step.
* :class:`TimeVaryingKalman` — the reference, one chair: ``filterpy.kalman.KalmanFilter``
  (predict, then the Joseph-form update ``P = (I−KH)P(I−KH)ᵀ + KRKᵀ``, which keeps P symmetric
  positive definite for any gain), with P symmetrised after each step.

Missing measurements (NaN/inf entries of z) are dropped from that step's update. The
steady-state filter uses, for each subset of valid channels (a mask, bit i set when z[i] is
finite), the optimal one-step gain from the steady-state prior covariance, precomputed for every
subset and selected per chair; the gain columns and the innovations of missing channels are 0
(so a missing z[i] enters M's product as 0). With none valid the step is predict-only.

Several independent models (the observer's mean and differential axes) can run as one
steady-state filter (:meth:`SteadyStateKalman.stacked`): the block-diagonal model, each block's
gains from its own Riccati equation, so the stacked filter is the separate filters side by side
in one product.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.linalg import solve_discrete_are

from controllers.batch_math import PairwiseProduct, columns, pairwise_width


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


def _block_diagonal(blocks) -> np.ndarray:
    """The block-diagonal matrix of 2-D ``blocks``."""
    rows, cols = sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


class SteadyStateKalman:
    """Constant-gain Kalman filter for N chairs (the converged gain of :class:`TimeVaryingKalman`).

    Args:
        F, G, H, D, Q, R: the discrete model (module docstring) of one chair, F (n, n), G (n, 1),
            H (nz, n), D (nz, 1), Q (n, n), R (nz, nz) (unbatched: the attributes below then
            drop the batch axis), or of N chairs with a leading batch axis on each.

    Attributes:
        F, G, H, D: the model, (N, n, n), (N, n, nu), (N, nz, n), (N, nz, nu) (nu = 1 but for a
            :meth:`stacked` filter).
        gains: (N, 2^nz, n, nz), the gain of each valid-channel mask (bit i set = z[i] finite).
        gain: the gain with every channel valid, (n, nz) unbatched, (N, n, nz) batched.
        P: the converged posterior covariance, (n, n) unbatched, (N, n, n) batched.
        valid_mask: the mask of the last step, an int unbatched, (N,) ints batched.
        inputs: the step's input rows, batch-last (nu + nz, N): u, then z (written by the
            caller before :meth:`advance`; :meth:`step` does it for you).
    """

    def __init__(self, F, G, H, D, Q, R) -> None:
        F = np.asarray(F, dtype=float)
        self._build([(F, G, H, D, Q, R)], F.ndim == 3)

    @classmethod
    def stacked(cls, models) -> SteadyStateKalman:
        """One filter of several independent models (F, G, H, D, Q, R), each of N chairs
        (leading batch axis): states, inputs and channels in the order of ``models``, each
        block's gains from its own model (module docstring)."""
        self = cls.__new__(cls)
        self._build(list(models), True)
        return self

    def _build(self, models, batched: bool) -> None:
        self.batched = batched

        def stack(m):
            m = np.asarray(m, dtype=float)
            return m if batched else m[None]

        blocks = []
        for F, G, H, D, Q, R in models:
            F, G, H, D, Q, R = (stack(m) for m in (F, G, H, D, Q, R))
            N, n, nz = F.shape[0], F.shape[1], H.shape[1]
            G, D = G.reshape(N, n, -1), D.reshape(N, nz, -1)
            prior = np.array([steady_state_prior_covariance(*m)
                              for m in zip(F, H, Q, R, strict=True)])
            gains = np.array([masked_gains(P, h, r) for P, h, r in zip(prior, H, R, strict=True)])
            blocks.append((F, G, H, D, R, prior, gains))
        N = blocks[0][0].shape[0]
        self.N = N

        def diag(index):
            return np.array([_block_diagonal([b[index][i] for b in blocks]) for i in range(N)])

        self.F, self.G, self.H, self.D = diag(0), diag(1), diag(2), diag(3)
        R, self._prior = diag(4), diag(5)
        self.n, self.nz, nu = self.F.shape[1], self.H.shape[1], self.G.shape[2]
        # the gain of each mask of all channels: each block's gain of its own bits
        offsets = np.cumsum([0] + [b[2].shape[1] for b in blocks])
        self.gains = np.zeros((N, 1 << self.nz, self.n, self.nz))
        for mask in range(1 << self.nz):
            for i in range(N):
                self.gains[i, mask] = _block_diagonal(
                    [b[6][i, (mask >> offsets[k]) & ((1 << b[2].shape[1]) - 1)]
                     for k, b in enumerate(blocks)])
        full = (1 << self.nz) - 1
        posterior = []
        for P, h, r, K in zip(self._prior, self.H, R, self.gains[:, full], strict=True):
            IKH = np.eye(self.n) - K @ h
            Pp = IKH @ P @ IKH.T + K @ r @ K.T  # Joseph form
            posterior.append(0.5 * (Pp + Pp.T))
        self._posterior = np.array(posterior)
        # the step: x = M (x, u, z) with M = [Ā | b̄ | K] per chair and mask (module docstring),
        # batch-last (controllers.batch_math.columns), the columns padded to a power of two;
        # every mask's matrices side by side, chair i's of mask m at m·N + i
        width = pairwise_width(self.n + nu + self.nz)
        fused = np.zeros((N, 1 << self.nz, self.n, self.n + nu + self.nz))
        eye = np.eye(self.n)
        for i in range(N):
            F, G, H, D = self.F[i], self.G[i], self.H[i], self.D[i]
            for mask in range(1 << self.nz):
                K = self.gains[i, mask]
                IKH = eye - K @ H
                fused[i, mask] = np.hstack((IKH @ F, IKH @ G - K @ D, K))
        self._fused = np.concatenate([columns(fused[:, mask], width)
                                      for mask in range(1 << self.nz)], axis=2)
        self._full = np.ascontiguousarray(self._fused[:, :, full * N:(full + 1) * N])
        self._product = PairwiseProduct(self._full.shape)
        self._chairs = np.arange(N)
        self._bits = (1 << np.arange(self.nz))[:, None]
        # the product's operand (x, u, z, zero padding), batch-last; x is copied in at each
        # step from the state (row j of the state: component j of every chair)
        self._operand = np.zeros((width, N))
        self._state_rows = self._operand[:self.n]
        self.inputs = self._operand[self.n:self.n + nu + self.nz]
        self._u = self._operand[self.n:self.n + nu]
        self._z = self._operand[self.n + nu:self.n + nu + self.nz]
        self._x = np.zeros((self.n, N))  # batch-last: component j of every chair in row j
        self._all_valid = np.ones((self.nz, N), dtype=bool)
        self._valid = self._all_valid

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
        """Whether each channel was valid (finite) at the last step, batch-last (nz, N)
        (never written into: a step replaces it)."""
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
        self._valid = self._all_valid

    def step(self, u, z) -> None:
        """Predict with u[k−1] and update with z[k], NaN/inf entries of z dropped.

        Args:
            u: the input over the period that just ended, scalar or (N,) (a stacked filter:
                batch-last (nu, N)).
            z: the measurement, batch-last (nz, N) (one chair: (nz,) also).
        """
        self._u[...] = np.reshape(u, (1, -1)) if np.ndim(u) < 2 else u
        self._z[...] = np.reshape(z, (self.nz, -1))
        self.advance()

    def advance(self) -> None:
        """:meth:`step` with the input rows already written into :attr:`inputs`."""
        z = self._z
        self._state_rows[...] = self._x
        valid = self._valid = np.isfinite(z)
        if np.logical_and.reduce(valid, axis=None):  # every channel valid (the usual case)
            fused = self._full
        else:  # each chair's matrix of its own mask (the full one is among them: same numbers)
            np.copyto(z, 0.0, where=~valid)  # missing: z = 0 (its gain column is 0)
            mask = (valid * self._bits).sum(axis=0)
            fused = self._fused[:, :, mask * self.N + self._chairs]
        self._x = self._product(fused, self._operand)  # x = Ā x + b̄ u + K z


class TimeVaryingKalman:
    """filterpy's Kalman filter on the same model, for one chair (reference implementation).

    Args:
        F, G, H, D, Q, R: discrete model (see module docstring).
        P0: initial covariance.
    """

    def __init__(self, F, G, H, D, Q, R, P0) -> None:
        n, nz = F.shape[0], H.shape[0]
        self.n, self.nz = n, nz
        from filterpy.kalman import KalmanFilter  # only this mode needs it (0.7 s of imports)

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
