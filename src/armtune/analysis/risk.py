"""Risk measures of a sample of costs, in one place: the mean and the CVaR a robust tuner minimises
(:func:`risk_measure`, the tail-weighted mean of :func:`tail_weights`), and the tail statistics of a
Monte-Carlo sample with paired bootstrap intervals (:func:`tail_statistics`,
:func:`bootstrap_statistics`) and the exact and Wilson intervals of a probability (:func:`binomial_interval`,
:func:`wilson_interval`), and an event's frequency over the draws with its interval
(:func:`event_probability`), and how often orderings of several samples hold (:func:`ordering_probabilities`).

Both CVaRs are Rockafellar and Uryasev's ``CVaR_a = min_v v + E[(c - v)^+] / (1 - a)`` of equally
likely draws: :func:`risk_measure` as weights on the sorted costs (smooth in the costs, for a tuner),
:func:`tail_statistics` as the order statistic ``VaR_a`` plus the mean excess over it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from armtune.errors import ConfigError, OptimizationError

__all__ = [
    "RISKS",
    "STATISTICS",
    "binomial_interval",
    "bootstrap_statistics",
    "event_probability",
    "ordering_probabilities",
    "risk_measure",
    "tail_statistics",
    "tail_weights",
    "wilson_interval",
]

#: The reductions of :func:`risk_measure`.
RISKS = ("mean", "cvar")
#: The statistics of :func:`tail_statistics`: the mean, ``VaR_level`` and ``CVaR_level``.
STATISTICS = ("mean", "p95", "cvar95")


def tail_weights(K: int, alpha: float) -> np.ndarray:
    """Weights of the K sorted costs (ascending) in CVaR_alpha, shape (K,), summing to 1.

    The worst ``(1 - alpha) K`` samples (in units of samples) carry the tail: the worst ones weight 1
    each until the tail is spent, the boundary sample the remaining fraction; normalised by the total.
    ``alpha = 0`` weights every sample equally (the mean).
    """
    tail = (1.0 - alpha) * K
    full = math.floor(tail + 1e-9)
    frac = tail - full
    frac = 0.0 if frac < 1e-9 else frac
    mass = np.zeros(K)
    mass[K - full :] = 1.0
    if frac and full < K:
        mass[K - full - 1] = frac
    return mass / mass.sum()


def risk_measure(values: np.ndarray, risk: str = "mean", alpha: float = 0.9) -> np.ndarray:
    """The mean or the CVaR_alpha of costs over their last axis.

    Parameters
    ----------
    values : ndarray, shape (..., K)
        Costs of each draw; +inf for a failed draw.
    risk : {"mean", "cvar"}
    alpha : float
        CVaR level in [0, 1): the mean of the worst ``1 - alpha`` fraction of the draws.

    Returns
    -------
    ndarray, shape (...)
        +inf where any draw failed (a failed draw is always in the tail).

    Notes
    -----
    For K equally likely draws ``CVaR_alpha = min_v v + E[(c - v)^+] / (1 - alpha)`` (Rockafellar and
    Uryasev), which is the tail-weighted mean of :func:`tail_weights`; CVaR_alpha >= mean.
    """
    values = np.asarray(values, dtype=float)
    K = values.shape[-1]
    failed = ~np.all(np.isfinite(values), axis=-1)
    safe = np.where(np.isfinite(values), values, 0.0)
    if risk == "mean":
        out = safe.sum(axis=-1) / K
    elif risk == "cvar":
        out = np.sort(safe, axis=-1) @ tail_weights(K, alpha)
    else:
        raise OptimizationError(f"unknown risk {risk!r}; use one of {', '.join(RISKS)}")
    return np.where(failed, np.inf, out)


def tail_statistics(x: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """Mean, ``VaR_level`` and ``CVaR_level`` of a sample (larger is worse).

    Parameters
    ----------
    x : ndarray, shape (N,)
        Losses (IAE [rad s]); inf allowed (a stopped run).
    level : float
        Tail level in (0, 1).

    Returns
    -------
    dict
        ``mean``; ``p95``: the order statistic ``x_(ceil(level N))`` (NumPy's ``inverted_cdf``);
        ``cvar95``: ``VaR + sum((x - VaR)+) / ((1 - level) N)``, the mean of the worst
        ``(1 - level) N`` draws (the fractional one weighted), >= ``p95``.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or len(x) == 0 or np.isnan(x).any():
        raise ConfigError(f"tail statistics need a non-empty 1-D sample without NaN, got shape {x.shape}")
    return {k: float(v[0]) for k, v in _tail_rows(np.sort(x)[None, :], level).items()}


def _tail_rows(s: np.ndarray, level: float) -> dict[str, np.ndarray]:
    """:func:`tail_statistics` of each row of ``s`` (each sorted ascending), shape (R,) each."""
    n = s.shape[1]
    var = s[:, max(math.ceil(level * n - 1e-9), 1) - 1]
    with np.errstate(invalid="ignore"):
        excess = np.where(s > var[:, None], s - var[:, None], 0.0).sum(axis=1)
    cvar = np.where(np.isinf(var), np.inf, var + excess / ((1.0 - level) * n))
    return {"mean": s.mean(axis=1), "p95": var, "cvar95": cvar}


def bootstrap_statistics(
    samples: Mapping[str, np.ndarray],
    rng: np.random.Generator,
    *,
    resamples: int = 2000,
    confidence: float = 0.95,
    level: float = 0.95,
    block: int = 100,
) -> dict[str, dict[str, dict[str, float]]]:
    """Tail statistics of each sample with paired bootstrap percentile intervals.

    Every resample draws the same ``N`` draw indices for every sample (the controllers met the same
    draws), ``resamples`` times from ``rng``, in blocks of ``block``.

    Returns
    -------
    dict
        ``out[name][stat] = {"value", "ci_low", "ci_high"}`` for ``mean``, ``p95``, ``cvar95``.
    """
    names = list(samples)
    n = len(samples[names[0]])
    boot: dict[str, dict[str, list[np.ndarray]]] = {k: {s: [] for s in STATISTICS} for k in names}
    left = int(resamples)
    while left > 0:
        idx = rng.integers(0, n, size=(min(block, left), n))
        left -= len(idx)
        for k in names:
            rows = _tail_rows(np.sort(np.asarray(samples[k], dtype=float)[idx], axis=1), level)
            for s in STATISTICS:
                boot[k][s].append(rows[s])
    a = (1.0 - confidence) / 2.0
    out: dict[str, dict[str, dict[str, float]]] = {}
    for k in names:
        point = tail_statistics(samples[k], level)
        out[k] = {}
        for s in STATISTICS:
            b = np.concatenate(boot[k][s])
            lo, hi = np.quantile(b, [a, 1.0 - a], method="inverted_cdf")
            out[k][s] = {"value": point[s], "ci_low": float(lo), "ci_high": float(hi)}
    return out


def binomial_interval(count: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a probability from ``count`` successes in ``n`` trials."""
    from scipy.stats import beta

    if not 0 <= count <= n or n < 1:
        raise ConfigError(f"binomial interval needs 0 <= count <= n, n >= 1; got count={count}, n={n}")
    a = (1.0 - confidence) / 2.0
    lo = 0.0 if count == 0 else float(beta.ppf(a, count, n - count + 1))
    hi = 1.0 if count == n else float(beta.ppf(1.0 - a, count + 1, n - count))
    return lo, hi


def wilson_interval(count: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson's score interval of a probability from ``count`` successes in ``n`` trials.

    ``(p + z^2 / 2n +- z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)`` with ``p = count / n`` and
    ``z`` the normal quantile of ``(1 + confidence) / 2``: shorter than the exact interval, with
    coverage close to ``confidence`` even near 0 and 1 (E. B. Wilson, JASA 22, 1927).
    """
    from scipy.stats import norm

    if not 0 <= count <= n or n < 1:
        raise ConfigError(f"Wilson interval needs 0 <= count <= n, n >= 1; got count={count}, n={n}")
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"Wilson interval confidence = {confidence!r}: give a value in (0, 1)")
    z = float(norm.ppf(0.5 + confidence / 2.0))
    p = count / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    denom = 1.0 + z * z / n
    return max(0.0, (centre - half) / denom), min(1.0, (centre + half) / denom)


def event_probability(
    hits: np.ndarray,
    confidence: float = 0.95,
    interval: Callable[[int, int, float], tuple[float, float]] = binomial_interval,
) -> dict[str, float]:
    """How often an event held over the draws, with its interval.

    Parameters
    ----------
    hits : ndarray of bool, shape (N,)
        Whether the event held on each draw (N >= 1).
    confidence : float
        Level of the interval.
    interval : callable
        ``interval(count, n, confidence) -> (low, high)``: :func:`binomial_interval` (exact) or
        :func:`wilson_interval`.

    Returns
    -------
    dict
        ``count``, ``n``, ``probability`` (``count / n``), ``ci_low``, ``ci_high``.
    """
    k, n = int(np.sum(hits)), len(hits)
    lo, hi = interval(k, n, confidence)
    return {"count": k, "n": n, "probability": k / n, "ci_low": lo, "ci_high": hi}


def ordering_probabilities(
    samples: Mapping[str, np.ndarray], orderings: Sequence[Sequence[str]], confidence: float = 0.95
) -> dict[str, dict[str, float]]:
    """How often each ordering of paired samples held over the draws, with its exact binomial interval.

    Parameters
    ----------
    samples : mapping of str to ndarray, shape (N,)
        Paired samples (draw ``k`` of each met the same draw).
    orderings : sequence of sequences of str
        Each an ordering ``(a, b, ...)`` of sample names: the event ``x_a < x_b < ...`` (strict) on a draw.
    confidence : float
        Level of the intervals.

    Returns
    -------
    dict
        ``out["a < b < ..."]`` = :func:`event_probability` of the event.
    """
    out = {}
    for names in orderings:
        x = [np.asarray(samples[name], dtype=float) for name in names]
        hits = np.logical_and.reduce([u < v for u, v in itertools.pairwise(x)])
        out[" < ".join(names)] = event_probability(hits, confidence)
    return out
