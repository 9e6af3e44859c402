"""The Gaussian-process optimiser's model on arrays: scikit-learn's regressor without its objects.

The kernel is ``amplitude * Matern(length_scale, nu=5/2) + White(noise)``, as a scikit-learn kernel
object (its ``theta``, ``bounds`` and ``clone_with_theta`` carry the hyperparameters); what
``GaussianProcessRegressor`` computes from it (``normalize_y=False``, ``alpha = 1e-10`` on the
diagonal) is computed here directly: the log marginal likelihood and its gradient, their maximisation
by L-BFGS-B, the posterior, and the posterior on a fixed set of candidates as constant-liar points are
added. The tests compare each with scikit-learn's.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numba import njit
from numpy.linalg import LinAlgError
from numpy.typing import NDArray
from scipy.linalg.lapack import dpotrf, dpotri, dpotrs, dtrtrs

FloatArray = NDArray[np.float64]
ALPHA = 1e-10


def kernel_values(kernel: Any) -> tuple[float, FloatArray, float]:
    """``(amplitude, length scales, noise)`` of a fitted kernel of the model's form."""
    amplitude = float(kernel.k1.k1.constant_value)
    scale = np.atleast_1d(np.asarray(kernel.k1.k2.length_scale, dtype=float))
    return amplitude, scale, float(kernel.k2.noise_level)


@njit(cache=True)
def _matern52_flat(r2: FloatArray, amplitude: float) -> None:  # pragma: no cover - compiled
    for i in range(r2.size):
        r = 5.0 * max(r2[i], 0.0)
        r = min(np.sqrt(r), 700.0)
        r2[i] = (((r * (1.0 / 3.0) + 1.0) * r + 1.0) * np.exp(-r)) * amplitude


@njit(cache=True)
def _matern52_cross(
    G: FloatArray, cn: FloatArray, un: FloatArray, amplitude: float
) -> None:  # pragma: no cover
    m, n = G.shape
    for i in range(m):
        for j in range(n):
            r = 5.0 * max(-2.0 * G[i, j] + cn[i] + un[j], 0.0)
            r = min(np.sqrt(r), 700.0)
            G[i, j] = (((r * (1.0 / 3.0) + 1.0) * r + 1.0) * np.exp(-r)) * amplitude


def matern52(r2: FloatArray, amplitude: float) -> FloatArray:
    """``amplitude * (1 + r + r^2 / 3) exp(-r)`` with ``r = sqrt(5 r2)``, in place in ``r2``
    (C-contiguous), one compiled pass.

    ``r`` is capped at 700 (a covariance below ``1e-298`` of the amplitude), so that no product runs
    on subnormal numbers.
    """
    _matern52_flat(r2.reshape(-1), float(amplitude))
    return r2


class NegativeLogLikelihood:
    """Minus scikit-learn's log marginal likelihood of the model and its gradient in ``theta``.

    ``theta = log([amplitude, *length_scales, noise])`` (the kernel's ``theta``); the value is
    ``0.5 y' K^-1 y + sum log diag L + n/2 log 2 pi`` with ``K = amplitude M + (noise + alpha) I`` and
    ``L`` its Cholesky factor, the gradient ``-0.5 tr((a a' - K^-1) dK/dtheta)`` with ``a = K^-1 y``
    (Rasmussen and Williams, eq. 5.9). The coordinates' squared differences, shape ``(n^2, d)``, are
    computed once, so that an evaluation costs two products with them and one factorisation.

    Parameters
    ----------
    U : ndarray, shape (n, d)
        Designs.
    y : ndarray, shape (n,)
        Scores.
    """

    def __init__(self, U: FloatArray, y: FloatArray) -> None:
        n, d = U.shape
        diff = U[:, None, :] - U[None, :, :]
        self.sq = (diff * diff).reshape(n * n, d)
        self.y = y
        self.eye = np.eye(n)

    def __call__(self, theta: FloatArray) -> tuple[float, FloatArray]:
        n = self.y.shape[0]
        amplitude, noise = np.exp(theta[0]), np.exp(theta[-1])
        inv2 = np.exp(-2.0 * theta[1:-1])
        r2 = (self.sq @ inv2).reshape(n, n)
        K, Gm = _likelihood_kernel(r2, amplitude, noise + ALPHA)
        L, info = dpotrf(K, lower=1, clean=1, overwrite_a=0)
        if info != 0:
            return np.inf, np.zeros_like(theta)
        a = dpotrs(L, self.y, lower=1)[0]
        lml = -0.5 * float(self.y @ a) - float(np.log(np.diag(L)).sum()) - 0.5 * n * np.log(2.0 * np.pi)
        Kinv = dpotri(L, lower=1)[0]
        g_amp, tr = _likelihood_weights(Kinv, a, K, Gm, noise + ALPHA)
        grad = np.empty_like(theta)
        grad[0] = 0.5 * g_amp
        grad[1:-1] = 0.5 * (Gm.reshape(-1) @ self.sq) * inv2
        grad[-1] = 0.5 * noise * tr
        return -lml, -grad


@njit(cache=True)
def _likelihood_kernel(r2: FloatArray, amplitude: float, jitter: float) -> tuple[FloatArray, FloatArray]:
    """``K = amplitude M(r2) + jitter I`` and ``dK/d log l`` without its squared differences,
    ``(5/3) amplitude (1 + r) exp(-r)``, each (n, n)."""
    n = r2.shape[0]
    K = np.empty((n, n))
    G = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            r = np.sqrt(5.0 * max(r2[i, j], 0.0))
            e = np.exp(-r)
            K[i, j] = amplitude * (1.0 + r + r * r / 3.0) * e
            G[i, j] = (5.0 / 3.0) * amplitude * (1.0 + r) * e
        K[i, i] += jitter
    return K, G


@njit(cache=True)
def _likelihood_weights(
    Kinv: FloatArray, a: FloatArray, K: FloatArray, G: FloatArray, jitter: float
) -> tuple[float, float]:
    """With ``W = a a' - K^-1`` (``Kinv``'s lower triangle holding ``K^-1``): ``sum(W * (K - jitter I))``
    and ``tr W``, and ``G`` replaced by ``W * G`` in place."""
    n = a.shape[0]
    g = 0.0
    tr = 0.0
    for i in range(n):
        for j in range(n):
            w = a[i] * a[j] - (Kinv[i, j] if j <= i else Kinv[j, i])
            km = K[i, j] - jitter if i == j else K[i, j]
            g += w * km
            G[i, j] *= w
            if i == j:
                tr += w
    return g, tr


def estimate(kernel: Any, U: FloatArray, y: FloatArray) -> Any:
    """The kernel at the maximum of the marginal likelihood, found as scikit-learn's
    ``GaussianProcessRegressor.fit`` finds it (``optimizer="fmin_l_bfgs_b"``, no restarts): SciPy's
    L-BFGS-B from the kernel's ``theta`` within its ``bounds``.

    Parameters
    ----------
    kernel : sklearn kernel
        The model's kernel; its hyperparameters are the start.
    U : ndarray, shape (n, d)
    y : ndarray, shape (n,)

    Returns
    -------
    sklearn kernel
    """
    from scipy.optimize import minimize

    res = minimize(
        NegativeLogLikelihood(U, y), kernel.theta, method="L-BFGS-B", jac=True, bounds=kernel.bounds
    )
    return kernel.clone_with_theta(res.x)


class Posterior:
    """The GP's posterior at fixed hyperparameters, as scikit-learn's ``GaussianProcessRegressor``
    computes it (``normalize_y=False``, ``alpha = 1e-10`` on the diagonal).

    Parameters
    ----------
    kernel : sklearn kernel
        The fitted kernel, of the model's form.
    U : ndarray, shape (n, d)
        Designs in the unit cube.
    y : ndarray, shape (n,)
        Scores.
    """

    alpha: ClassVar[float] = ALPHA

    def __init__(self, kernel: Any, U: FloatArray, y: FloatArray) -> None:
        self.kernel, self.U, self.y = kernel, U, y
        self.amplitude, scale, self.noise = kernel_values(kernel)
        self.scale = np.broadcast_to(scale, (U.shape[1],))
        self._Us = U / self.scale
        self._sq = np.einsum("ij,ij->i", self._Us, self._Us)
        K = self.cross(U)
        K[np.diag_indices_from(K)] = self.amplitude + self.noise + self.alpha
        self.L, info = dpotrf(K, lower=1, clean=1, overwrite_a=1)
        if info != 0:
            raise LinAlgError(f"the GP's covariance is not positive definite (LAPACK dpotrf info {info})")
        self.weights = dpotrs(self.L, y, lower=1)[0]

    def solve(self, B: FloatArray) -> FloatArray:
        """``L^-1 B`` for ``B`` of shape (n, m)."""
        return dtrtrs(self.L, B, lower=1)[0]

    def cross(self, C: FloatArray) -> FloatArray:
        """``kernel(C, U)``, shape (m, n): the Matern 5/2 term (the white noise is zero off the data)."""
        Cs = C / self.scale
        K = Cs @ self._Us.T
        _matern52_cross(K, np.einsum("ij,ij->i", Cs, Cs), self._sq, self.amplitude)
        return K

    def at(self, C: FloatArray, x: FloatArray) -> FloatArray:
        """``kernel(C, x)`` for one point ``x`` (shape (d,)), shape (m,)."""
        z = (C - x) / self.scale
        return matern52(np.einsum("ij,ij->i", z, z), self.amplitude)

    def predict(self, C: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Posterior mean and standard deviation at ``C`` (shape (m, d)), each of shape (m,)."""
        Kc = self.cross(C)
        V = self.solve(Kc.T)
        var = (self.amplitude + self.noise) - np.einsum("ij,ij->j", V, V)
        return Kc @ self.weights, np.sqrt(np.maximum(var, 0.0))


class LiarPool:
    """The posterior on a fixed set of candidates as constant-liar points are added to the data.

    Adding candidate ``i`` with the lie ``y*`` grows the Cholesky factor by one row, which is the
    candidates' triangular solve at ``i`` (already known), so the candidates' mean and variance follow
    in ``O(m n)`` (``m`` candidates, ``n`` designs) instead of a new solve, ``O(m n^2)``:
    ``p^2 = var_i + alpha``, ``v = (k(C, x_i) - V' V_i) / p``, ``mu += v (y* - mu_i) / p``,
    ``var -= v^2``. The same posterior as a refit on the extended data (a test compares it with
    scikit-learn's); where ``p^2`` is not positive in floating point the candidates' posterior is
    recomputed from a fresh factorisation.

    Parameters
    ----------
    post : Posterior
    C : ndarray, shape (m, d)
        The candidates.
    extra : int
        Most points that will be added.
    """

    def __init__(self, post: Posterior, C: FloatArray, extra: int) -> None:
        self.post, self.C = post, C
        self._added: list[int] = []
        self._lies: list[float] = []
        self._extra = extra
        self._start(post)

    def _start(self, post: Posterior) -> None:
        n = post.U.shape[0]
        Kc = post.cross(self.C)
        self.V = np.empty((n + self._extra, self.C.shape[0]))
        self.V[:n] = post.solve(Kc.T)
        self.rows = n
        self.mu = Kc @ post.weights
        self.var = (post.amplitude + post.noise) - np.einsum("ij,ij->j", self.V[:n], self.V[:n])

    def sd(self) -> FloatArray:
        """Posterior standard deviation at the candidates, shape (m,)."""
        return np.sqrt(np.maximum(self.var, 0.0))

    def add(self, i: int, lie: float) -> None:
        """Add candidate ``i`` to the data with the value ``lie``."""
        self._added.append(i)
        self._lies.append(lie)
        p2 = float(self.var[i]) + ALPHA
        if not (p2 > 0.0 and np.isfinite(p2)):
            post = self.post
            U = np.vstack((post.U, self.C[self._added]))
            self._start(Posterior(post.kernel, U, np.append(post.y, self._lies)))
            return
        p = np.sqrt(p2)
        V = self.V[: self.rows]
        v = (self.post.at(self.C, self.C[i]) - V[:, i] @ V) / p
        self.mu += v * ((lie - float(self.mu[i])) / p)
        self.var -= v * v
        self.V[self.rows] = v
        self.rows += 1
