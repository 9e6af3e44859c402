"""analysis.comparison: the rank tests of paired runs against SciPy's, and the verdict they support."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import friedmanchisquare, wilcoxon

from armtune.analysis.comparison import ALPHA, compare, quartiles, verdict_sentence
from armtune.errors import OptimizationError


def _holm(p):
    order = np.argsort(p)
    out, running = np.empty(len(p)), 0.0
    for k, i in enumerate(order):
        running = max(running, (len(p) - k) * p[i])
        out[i] = min(running, 1.0)
    return out


def _table(shifts, seeds=10, seed=3):
    rng = np.random.default_rng(seed)
    base = rng.normal(10.0, 0.3, seeds)
    return {name: base + s + rng.normal(0.0, 0.05, seeds) for name, s in shifts.items()}


def test_tests_equal_scipys_and_holms():
    table = _table({"a": 0.0, "b": 0.5, "c": 1.0, "d": 0.02})
    cmp = compare(table, ["a", "c"])
    M = np.column_stack(list(table.values()))
    assert cmp.friedman.pvalue == pytest.approx(friedmanchisquare(*M.T).pvalue, rel=1e-12)
    for ref in ("a", "c"):
        others = [n for n in table if n != ref]
        raw = np.array([wilcoxon(table[ref], table[o], zero_method="zsplit").pvalue for o in others])
        got = {r.other: r.pvalue_holm for r in cmp.pairwise[ref]}
        assert [got[o] for o in others] == pytest.approx(list(_holm(raw)), rel=1e-12)
    assert cmp.rank_order()[0] == "a" and cmp.rank_order()[-1] == "c"


def test_a_clear_winner_holds_at_the_largest_holm_p():
    table = _table({"a": 0.0, "b": 0.5, "c": 1.0, "d": 0.8})
    cmp = compare(table, ["a"])
    holm = max(r.pvalue_holm for r in cmp.pairwise["a"])
    assert holm < ALPHA and cmp.friedman.pvalue < ALPHA
    text = verdict_sentence(cmp, "a", "I-DBO")
    assert text == (
        f"I-DBO's advantage holds (Friedman p = {cmp.friedman.pvalue:.2g}; best mean rank and better than "
        f"each of the 3 others, largest Holm p = {holm:.2g})."
    )


def test_a_loser_does_not_hold_and_names_who_beats_it():
    table = _table({"a": 0.6, "b": 0.0, "c": 1.2})
    table["d"] = table["a"] + np.resize([0.01, -0.01], 10)  # five wins, five losses: a tie
    cmp = compare(table, ["a"])
    text = verdict_sentence(cmp, "a", "I-DBO")
    b = cmp.against("a", "b")
    assert b.verdict == "worse"
    assert text.startswith(
        f"I-DBO's advantage does not hold (Friedman p = {cmp.friedman.pvalue:.2g}; ranked 2 of 4 "
        f"(mean rank {cmp.friedman.mean_ranks['a']:.3g})"
    )
    assert f"worse than b (Holm p = {b.pvalue_holm:.2g})" in text
    assert "no significant difference from d" in text and text.endswith("better than c).")


def test_equal_algorithms_do_not_hold_on_friedman():
    rng = np.random.default_rng(0)
    table = {n: rng.normal(1.0, 0.1, 10) for n in "abcd"}
    cmp = compare(table, ["a"])
    assert cmp.friedman.pvalue >= ALPHA
    assert verdict_sentence(cmp, "a") == (
        f"a's advantage does not hold (Friedman p = {cmp.friedman.pvalue:.2g} >= 0.05: the 4 algorithms' "
        "ranks do not differ significantly)."
    )


def test_quartiles_skip_non_finite_and_bad_references_are_refused():
    assert quartiles([1.0, 2.0, 3.0, 4.0, 5.0, np.nan, np.inf]) == (2.0, 3.0, 4.0)
    assert all(np.isnan(quartiles([np.nan])))
    with pytest.raises(OptimizationError, match=r"references \['z'\] are not among"):
        compare({"a": [1, 2], "b": [2, 3]}, ["z"])


def test_block_tests_per_block_with_scipys_friedman():
    from armtune.analysis.comparison import block_tests

    wide = _table({"a": 0.0, "b": 0.5, "c": 1.0})
    pair = {k: wide[k] for k in ("a", "b")}
    short = {k: v[:1] for k, v in wide.items()}
    got = block_tests({"wide": wide, "pair": pair, "short": short}, ["a"], labels={"a": "A"}, verdicts=True)
    M = np.column_stack(list(wide.values()))
    assert list(got["friedman"]) == ["wide"]
    assert got["friedman"]["wide"]["pvalue"] == pytest.approx(friedmanchisquare(*M.T).pvalue, rel=1e-12)
    assert list(got["wilcoxon"]) == ["wide", "pair", "short"]
    raw = np.array([wilcoxon(wide["a"], wide[o], zero_method="zsplit").pvalue for o in ("b", "c")])
    holm = [r["pvalue_holm"] for r in got["wilcoxon"]["wide"]]
    assert holm == pytest.approx(list(_holm(raw)), rel=1e-12)
    assert got["pairwise"]["wide"]["a"] == got["wilcoxon"]["wide"]
    assert got["verdict"]["wide"]["a"] == verdict_sentence(compare(wide, ["a"]), "a", "A")
    alone = block_tests({"one": {"a": wide["a"]}}, ["a"])
    assert alone == {"friedman": {}, "wilcoxon": {}}


def test_rank_table_orders_by_mean_rank_and_names_the_verdicts():
    from armtune.analysis.comparison import pairwise_records, rank_table, verdict_groups, vs_text

    table = _table({"a": 0.0, "b": 0.5, "c": 1.0, "d": -0.02})
    cmp = compare(table, ["a"])
    records = pairwise_records(table, "a")
    medians = {k: float(np.median(v)) for k, v in table.items()}
    rows = rank_table(medians, cmp.to_dict()["friedman"], records)
    assert [r["algorithm"] for r in rows] == cmp.rank_order()
    by = {r["algorithm"]: r for r in rows}
    assert by["a"]["verdict"] == "reference" and by["a"]["pvalue_holm"] is None
    assert by["c"]["verdict"] == "better" and by["c"]["pvalue_holm"] == cmp.against("a", "c").pvalue_holm
    no_friedman = rank_table(medians, None, records)
    assert [r["algorithm"] for r in no_friedman] == sorted(medians, key=medians.get)
    assert (
        vs_text(records, "c") == f"wins ({cmp.against('a', 'c').pvalue_holm:.2g})"
        and vs_text(records, "a") == "-"
    )
    groups = verdict_groups(records)
    assert groups["wins"] == ["b", "c"] and sorted(x for g in groups.values() for x in g) == ["b", "c", "d"]
