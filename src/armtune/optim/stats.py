"""Repeated runs and their statistics: summaries, Friedman and Wilcoxon tests, equal-evaluation curves.

Independent runs get generators from ``SeedSequence(seed).spawn(runs)``; run ``i`` of every algorithm
uses child ``i`` (common random numbers), so per-run results are paired by seed index for the rank tests.
Algorithms are compared at equal *evaluations*, never at equal iterations (BKA spends ``2N`` per
iteration, GWO ``N``): every run gets the same ``max_evals``, and :func:`compare_at_evals` reads the
best-so-far at given evaluation counts.

Summaries of the true objective are over *feasible* runs only (with the feasible count beside them);
the rank tests order runs as the feasibility rules do (feasible by objective, then infeasible by
violation), so an infeasible run never wins.

References
----------
J. Derrac, S. Garcia, D. Molina, F. Herrera, "A practical tutorial on the use of nonparametric
statistical tests as a methodology for comparing evolutionary and swarm intelligence algorithms",
Swarm Evol. Comput. 1 (2011) 3-18.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armtune.errors import OptimizationError
from armtune.optim.base import Algorithm, minimize
from armtune.optim.problem import ConstraintHandling, Problem
from armtune.optim.result import Result
from armtune.optim.termination import Termination

FloatArray = NDArray[np.float64]


def spawn_generators(seed: int, runs: int) -> list[np.random.Generator]:
    """``runs`` independent generators from ``SeedSequence(seed).spawn(runs)``."""
    if isinstance(runs, bool) or int(runs) != runs or runs < 1:
        raise OptimizationError(f"runs must be a positive integer, got {runs!r}")
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(int(runs))]


def run_many(
    problem: Problem,
    algorithm: str | Algorithm,
    *,
    runs: int,
    seed: int,
    max_evals: int | None = None,
    termination: Termination | None = None,
    handling: str | ConstraintHandling = "deb",
    progress: Callable[[int, Result], None] | None = None,
    **params: Any,
) -> list[Result]:
    """Independent runs of one algorithm on one problem.

    Parameters
    ----------
    problem : Problem
        The problem every run optimises.
    algorithm : str or Algorithm
        Registered name or instance (see :func:`~armtune.optim.base.minimize`).
    runs : int
        Number of runs ``N``; run ``i`` uses ``SeedSequence(seed).spawn(N)[i]``.
    seed : int
        Root seed.
    max_evals : int, optional
        Evaluation budget per run (or pass ``termination``).
    handling : str or ConstraintHandling
        Constraint handling of every run (see :func:`~armtune.optim.base.minimize`).
    progress : callable, optional
        ``progress(i, result)`` after run ``i``.
    **params
        Algorithm parameters.

    Returns
    -------
    list of Result
    """
    out = []
    for i, rng in enumerate(spawn_generators(seed, runs)):
        res = minimize(
            problem,
            algorithm,
            rng=rng,
            max_evals=max_evals,
            termination=termination,
            handling=handling,
            **params,
        )
        out.append(res)
        if progress is not None:
            progress(i, res)
    return out


@dataclass(frozen=True)
class Summary:
    """Statistics of a set of runs.

    Attributes
    ----------
    best, worst, mean, median, std : float
        Of the chosen value over the counted runs (NaN if none); ``best`` is the minimum, or the maximum
        for a maximised problem; ``std`` with ``ddof=1`` (NaN for fewer than two runs).
    n_feasible, n_runs : int
        Feasible runs and all runs.
    best_run : int
        Index of the run that gave ``best`` (-1 if none).
    value : str
        ``"f"`` (true objective over feasible runs) or ``"fitness"`` (handled value over all runs).
    """

    best: float
    worst: float
    mean: float
    median: float
    std: float
    n_feasible: int
    n_runs: int
    best_run: int
    value: str

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary."""
        return asdict(self)


def summarize(results: Sequence[Result], *, maximize: bool = False, value: str = "f") -> Summary:
    """Worst / best / mean / median / std of a set of runs.

    Parameters
    ----------
    results : sequence of Result
        The runs (of one algorithm on one problem).
    maximize : bool
        The problem is maximised (best = largest).
    value : {"f", "fitness"}
        ``"f"``: the true objective over the feasible runs (the headline numbers); ``"fitness"``: the
        handled value (e.g. penalised) over all runs, to set beside a paper that reports penalised values.
    """
    if value not in ("f", "fitness"):
        raise OptimizationError(f"value must be 'f' or 'fitness', got {value!r}")
    n_feas = sum(1 for r in results if r.feasible)
    idx = [i for i, r in enumerate(results) if r.feasible or value == "fitness"]
    vals = np.array([getattr(results[i], value) for i in idx], dtype=float)
    if vals.size == 0:
        nan = float("nan")
        return Summary(nan, nan, nan, nan, nan, n_feas, len(results), -1, value)
    k = int(np.argmax(vals) if maximize else np.argmin(vals))
    return Summary(
        best=float(vals[k]),
        worst=float(vals.min() if maximize else vals.max()),
        mean=float(vals.mean()),
        median=float(np.median(vals)),
        std=float(vals.std(ddof=1)) if vals.size > 1 else float("nan"),
        n_feasible=n_feas,
        n_runs=len(results),
        best_run=idx[k],
        value=value,
    )


def scores(results: Sequence[Result], *, maximize: bool = False) -> FloatArray:
    """One number per run that orders the runs like the feasibility rules (smaller is better).

    Feasible runs score their objective (negated when maximising); infeasible ones score above every
    feasible run of the set, ordered by violation. Meant for rank tests over a block of paired runs.
    """
    f = np.array([(-r.f if maximize else r.f) for r in results], dtype=float)
    feas = np.array([r.feasible and np.isfinite(r.f) for r in results])
    viol = np.array([r.violation for r in results], dtype=float)
    if feas.all():
        return f
    top = float(f[feas].max()) if feas.any() else 0.0
    span = float(np.ptp(f[feas])) if feas.sum() > 1 else 1.0
    out = f.copy()
    bad = ~feas
    out[bad] = top + span + 1.0 + np.where(np.isfinite(viol[bad]), viol[bad], np.finfo(float).max / 4)
    return out


@dataclass(frozen=True)
class FriedmanResult:
    """Friedman test across ``k`` algorithms over ``n`` blocks.

    Attributes
    ----------
    statistic, pvalue : float
        Friedman's chi-square statistic and its p-value.
    mean_ranks : dict
        Mean rank of each algorithm (1 = best).
    n_blocks : int
        Number of blocks ``n`` (paired runs) ranked.
    """

    statistic: float
    pvalue: float
    mean_ranks: dict[str, float]
    n_blocks: int


def friedman(table: Mapping[str, ArrayLike]) -> FriedmanResult:
    """Friedman test (``scipy.stats.friedmanchisquare``) on paired scores, smaller is better.

    Parameters
    ----------
    table : mapping name -> array_like, shape (n_blocks,)
        Scores of each algorithm on the same blocks (runs paired by seed, or problems).
    """
    from scipy.stats import friedmanchisquare, rankdata

    names = list(table)
    if len(names) < 3:
        raise OptimizationError("the Friedman test needs at least three algorithms")
    M = np.column_stack([np.asarray(table[n], dtype=float) for n in names])
    if M.shape[0] < 2:
        raise OptimizationError("the Friedman test needs at least two blocks")
    ranks = rankdata(M, axis=1)
    mean_ranks = {n: float(r) for n, r in zip(names, ranks.mean(axis=0), strict=True)}
    if np.all(M == M[:, :1]):
        return FriedmanResult(0.0, 1.0, mean_ranks, M.shape[0])
    stat, p = friedmanchisquare(*M.T)
    return FriedmanResult(float(stat), float(p), mean_ranks, M.shape[0])


@dataclass(frozen=True)
class PairwiseResult:
    """Wilcoxon signed-rank test of ``reference`` against ``other`` (two-sided, Holm-adjusted).

    Attributes
    ----------
    reference, other : str
        Names of the two algorithms compared.
    pvalue, pvalue_holm : float
        The test's p-value and its Holm-adjusted value over the comparisons with ``reference``.
    wins, losses, ties : int
        Paired runs where ``reference`` scored lower / higher / equal.
    median_difference : float
        Median of ``reference - other`` (negative: reference better).
    """

    reference: str
    other: str
    pvalue: float
    pvalue_holm: float
    wins: int
    losses: int
    ties: int
    median_difference: float

    @property
    def verdict(self) -> str:
        """``"better"``, ``"worse"`` or ``"no significant difference"`` at the 5 % level (Holm)."""
        if self.pvalue_holm < 0.05:
            return "better" if self.median_difference < 0 or self.wins > self.losses else "worse"
        return "no significant difference"


def wilcoxon_pairwise(table: Mapping[str, ArrayLike], reference: str) -> list[PairwiseResult]:
    """Wilcoxon signed-rank tests of ``reference`` against every other algorithm, Holm-corrected.

    Parameters
    ----------
    table : mapping name -> array_like, shape (n,)
        Paired scores (smaller is better).
    reference : str
        The algorithm compared against the others.
    """
    from scipy.stats import wilcoxon

    if reference not in table:
        raise OptimizationError(f"reference {reference!r} not among {list(table)}")
    ref = np.asarray(table[reference], dtype=float)
    raw = []
    for name, vals in table.items():
        if name == reference:
            continue
        other = np.asarray(vals, dtype=float)
        diff = ref - other
        wins, losses = int(np.sum(diff < 0)), int(np.sum(diff > 0))
        ties = int(diff.size - wins - losses)
        if wins + losses == 0:
            p = 1.0
        else:
            p = float(wilcoxon(ref, other, zero_method="zsplit", alternative="two-sided").pvalue)
        raw.append((name, p, wins, losses, ties, float(np.median(diff))))
    ps = np.array([r[1] for r in raw])
    holm = holm_adjust(ps)
    return [
        PairwiseResult(reference, name, p, float(h), w, lo, t, md)
        for (name, p, w, lo, t, md), h in zip(raw, holm, strict=True)
    ]


def holm_adjust(pvalues: ArrayLike) -> FloatArray:
    """Holm-Bonferroni adjusted p-values (monotone, capped at 1)."""
    p = np.asarray(pvalues, dtype=float)
    m = p.size
    if m == 0:
        return p
    order = np.argsort(p)
    adj = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, (m - rank) * p[i])
        adj[i] = min(running, 1.0)
    return adj


def compare_at_evals(
    results: Mapping[str, Sequence[Result]], evals: ArrayLike, *, what: str = "fitness"
) -> dict[str, FloatArray]:
    """Best-so-far of every run at the given evaluation counts.

    Parameters
    ----------
    results : mapping name -> sequence of Result
        Runs of each algorithm, by name.
    evals : array_like of int, shape (k,)
        Evaluation counts to read the best-so-far at.
    what : {"fitness", "f", "violation"}
        Which trace (see :meth:`~armtune.optim.result.History.best_at`).

    Returns
    -------
    dict name -> ndarray, shape (runs, k)
    """
    e = np.asarray(evals)
    return {name: np.array([r.best_at(e, what) for r in runs]) for name, runs in results.items()}
