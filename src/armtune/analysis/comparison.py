"""Algorithm comparisons on paired runs: Friedman ranks, Wilcoxon-Holm of chosen references against
every other algorithm (one block with :func:`compare`, many with :func:`block_tests`), quartiles of the
final costs, the table ranked by them, and the verdicts they support (a sentence, a table cell).

The runs of every algorithm are paired by seed (run ``s`` of each uses the same child seed), so each
seed is a block of the Friedman test and a pair of the Wilcoxon signed-rank test. Scores are smaller
is better; for constrained runs pass :func:`armtune.optim.stats.scores`, which orders them by the
feasibility rules (feasible by objective, then infeasible by violation).

A reference's advantage *holds* when the Friedman test rejects equal ranks, the reference has the best
mean rank, and the Holm-corrected Wilcoxon test finds it better than every other algorithm, all at
the level :data:`ALPHA`; the sentence then quotes the largest Holm p-value (the weakest of the
pairwise wins). Otherwise it *does not hold*, and the sentence says which test fails it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from armtune.errors import OptimizationError
from armtune.optim.stats import FriedmanResult, PairwiseResult, friedman, wilcoxon_pairwise

__all__ = [
    "ALPHA",
    "Comparison",
    "block_tests",
    "compare",
    "pairwise_records",
    "quartiles",
    "rank_table",
    "verdict_groups",
    "verdict_sentence",
    "verdict_word",
    "vs_text",
]

ALPHA = 0.05
"""Significance level of every test of a comparison (after Holm's correction for the pairwise ones)."""


#: How a table names a reference's pairwise verdict against another algorithm.
VERDICT_WORDS = {"better": "wins", "worse": "loses", "no significant difference": "ties"}


def verdict_word(verdict: str) -> str:
    """``"wins"``, ``"loses"`` or ``"ties"`` for a :attr:`PairwiseResult.verdict` (``"-"`` otherwise)."""
    return VERDICT_WORDS.get(verdict, "-")


def vs_text(records: Iterable[Mapping[str, Any]], other: str) -> str:
    """``"wins (0.004)"``: the verdict word and Holm p-value of the test against ``other`` among a
    reference's ``records`` (:func:`pairwise_records`), ``"-"`` where there is none (the reference)."""
    for r in records:
        if r["other"] == other:
            return f"{verdict_word(r['verdict'])} ({r['pvalue_holm']:.2g})"
    return "-"


def verdict_groups(records: Iterable[Mapping[str, Any]]) -> dict[str, list[str]]:
    """The other algorithms of a reference's ``records`` by verdict word (``wins``, ``loses``, ``ties``),
    in the records' order."""
    out: dict[str, list[str]] = {"wins": [], "loses": [], "ties": []}
    for r in records:
        out[verdict_word(r["verdict"])].append(r["other"])
    return out


def rank_table(
    medians: Mapping[str, float], friedman: Mapping[str, Any] | None, records: Iterable[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """A row per algorithm, best Friedman mean rank first (ties, and no Friedman test: smaller median).

    Parameters
    ----------
    medians : mapping algorithm -> float
        Median final value of each algorithm, in table order.
    friedman : mapping or None
        The block's :class:`FriedmanResult` fields (``mean_ranks``), None where it was not run.
    records : iterable of mapping
        The reference's tests (:func:`pairwise_records`).

    Returns
    -------
    list of dict
        ``algorithm``, ``median``, ``mean_rank`` (None without a Friedman test), ``pvalue_holm`` and
        ``verdict`` of the reference against it (None and ``"reference"`` for the reference itself).
    """
    tests = {r["other"]: r for r in records}
    rows = []
    for a, med in medians.items():
        w = tests.get(a)
        rows.append(
            {
                "algorithm": a,
                "median": med,
                "mean_rank": friedman["mean_ranks"][a] if friedman else None,
                "pvalue_holm": w["pvalue_holm"] if w else None,
                "verdict": "reference" if w is None else w["verdict"],
            }
        )
    return sorted(rows, key=lambda r: (r["mean_rank"], r["median"]) if friedman else (r["median"], 0.0))


def pairwise_records(table: Mapping[str, ArrayLike], reference: str) -> list[dict[str, Any]]:
    """JSON-ready Wilcoxon-Holm tests of ``reference`` against every other algorithm of ``table``
    (:func:`armtune.optim.stats.wilcoxon_pairwise`'s fields and the verdict)."""
    return [{**asdict(r), "verdict": r.verdict} for r in wilcoxon_pairwise(table, reference)]


@dataclass(frozen=True)
class Comparison:
    """The rank tests of one block of paired runs.

    Attributes
    ----------
    algorithms : tuple of str
        In the table's order.
    friedman : FriedmanResult or None
        None for fewer than three algorithms or two seeds.
    pairwise : dict
        Reference -> its Wilcoxon-Holm tests against every other algorithm.
    """

    algorithms: tuple[str, ...]
    friedman: FriedmanResult | None
    pairwise: dict[str, list[PairwiseResult]]

    def rank_order(self) -> list[str]:
        """The algorithms, best mean rank first (table order without a Friedman test)."""
        if self.friedman is None:
            return list(self.algorithms)
        ranks = self.friedman.mean_ranks
        return sorted(self.algorithms, key=lambda a: (ranks[a], self.algorithms.index(a)))

    def against(self, reference: str, other: str) -> PairwiseResult | None:
        """The test of ``reference`` against ``other`` (None when ``other`` is ``reference``)."""
        for r in self.pairwise[reference]:
            if r.other == other:
                return r
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``friedman`` and, per reference, its tests with their verdicts."""
        return {
            "friedman": None if self.friedman is None else asdict(self.friedman),
            "pairwise": {
                ref: [{**asdict(r), "verdict": r.verdict} for r in rows]
                for ref, rows in self.pairwise.items()
            },
        }


def compare(table: Mapping[str, ArrayLike], references: Sequence[str]) -> Comparison:
    """Friedman over every algorithm and Wilcoxon-Holm of each reference against the others.

    Parameters
    ----------
    table : mapping name -> array_like, shape (seeds,)
        Paired scores of each algorithm, smaller is better.
    references : sequence of str
        The algorithms whose pairwise tests are wanted (each Holm-corrected over its own family).

    Raises
    ------
    OptimizationError
        A reference that is not in ``table``.
    """
    names = tuple(table)
    missing = [r for r in references if r not in table]
    if missing:
        raise OptimizationError(f"references {missing} are not among the algorithms {list(names)}")
    blocks = min((np.size(v) for v in table.values()), default=0)
    fr = friedman(table) if len(names) >= 3 and blocks >= 2 else None
    return Comparison(names, fr, {r: wilcoxon_pairwise(table, r) for r in references})


def block_tests(
    blocks: Mapping[str, Mapping[str, ArrayLike]],
    references: Sequence[str],
    *,
    labels: Mapping[str, str] | None = None,
    verdicts: bool = False,
) -> dict[str, dict[str, Any]]:
    """The tests of several comparisons (a problem, a space and budget...), JSON-ready, by block key.

    Parameters
    ----------
    blocks : mapping key -> mapping algorithm -> array_like, shape (seeds,)
        The paired scores of each comparison, smaller is better.
    references : sequence of str
        The algorithms tested against the others (may be empty: Friedman only).
    labels : mapping, optional
        How the verdict sentences name an algorithm (default its name).
    verdicts : bool
        Also every reference's tests (``pairwise``) and verdict sentence (``verdict``).

    Returns
    -------
    dict
        ``friedman`` (key -> :class:`FriedmanResult` fields, where it runs: three algorithms, two
        seeds), ``wilcoxon`` (key -> the first reference's tests, where it has another algorithm to
        meet) and, with ``verdicts``, ``pairwise`` (key -> reference -> tests) and ``verdict`` (key ->
        reference -> sentence).
    """
    out: dict[str, dict[str, Any]] = {"friedman": {}, "wilcoxon": {}}
    if verdicts:
        out |= {"pairwise": {}, "verdict": {}}
    for key, table in blocks.items():
        refs = list(references) if len(table) >= 2 else []
        comparison = compare(table, refs)
        data = comparison.to_dict()
        if data["friedman"] is not None:
            out["friedman"][key] = data["friedman"]
        if refs:
            out["wilcoxon"][key] = data["pairwise"][refs[0]]
        if verdicts:
            out["pairwise"][key] = data["pairwise"]
            out["verdict"][key] = {r: verdict_sentence(comparison, r, (labels or {}).get(r, r)) for r in refs}
    return out


def quartiles(values: ArrayLike) -> tuple[float, float, float]:
    """Lower quartile, median and upper quartile of the finite ``values`` (NaN for none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return (float("nan"),) * 3  # type: ignore[return-value]
    q = np.quantile(v, [0.25, 0.5, 0.75])
    return float(q[0]), float(q[1]), float(q[2])


def _p(p: float) -> str:
    return f"{p:.2g}"


def verdict_sentence(comparison: Comparison, reference: str, label: str = "") -> str:
    """One sentence: whether ``reference``'s advantage holds on this comparison, and at what p.

    Parameters
    ----------
    comparison : Comparison
        With ``reference`` among its references.
    reference : str
    label : str
        How the sentence names the reference (default the name itself).

    Returns
    -------
    str
        ``"I-DBO's advantage holds (Friedman p = 1e-08; better than each of the 10 others, largest Holm
        p = 0.004)."`` or ``"I-DBO's advantage does not hold (p = ...): ..."`` with the reason.
    """
    name = label or reference
    tests = comparison.pairwise[reference]
    others = len(tests)
    worse = [r for r in tests if r.verdict == "worse"]
    ties = [r for r in tests if r.verdict == "no significant difference"]
    fr = comparison.friedman
    order = comparison.rank_order()
    place = order.index(reference) + 1
    holm_max = max((r.pvalue_holm for r in tests), default=1.0)
    if fr is not None and fr.pvalue >= ALPHA:
        return (
            f"{name}'s advantage does not hold (Friedman p = {_p(fr.pvalue)} >= {ALPHA:g}: the "
            f"{len(order)} algorithms' ranks do not differ significantly)."
        )
    fr_text = "" if fr is None else f"Friedman p = {_p(fr.pvalue)}; "
    if not worse and not ties and place == 1:
        return (
            f"{name}'s advantage holds ({fr_text}best mean rank and better than each of the {others} "
            f"others, largest Holm p = {_p(holm_max)})."
        )
    rank = "" if fr is None else f" (mean rank {fr.mean_ranks[reference]:.3g})"
    parts = [f"ranked {place} of {len(order)}{rank}"]
    if worse:
        worse.sort(key=lambda r: r.pvalue_holm)
        parts.append("worse than " + ", ".join(f"{r.other} (Holm p = {_p(r.pvalue_holm)})" for r in worse))
    if ties:
        smallest = min(r.pvalue_holm for r in ties)
        parts.append(
            f"no significant difference from {', '.join(r.other for r in ties)} (Holm p >= {_p(smallest)})"
        )
    better = [r.other for r in tests if r.verdict == "better"]
    parts.append("better than " + (", ".join(better) if better else "none"))
    return f"{name}'s advantage does not hold ({fr_text}" + "; ".join(parts) + ")."
