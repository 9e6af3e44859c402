"""tuners-v2: the comparison on the deployable problem (margins as constraints, the box derived from them)
and its verdict, on a tiny budget."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.stats import friedmanchisquare, wilcoxon

from armtune.analysis.comparison import ALPHA
from armtune.experiments.registry import shipped_config
from armtune.experiments.tuners import DEPLOYABLE_PARAMS, run_tuners
from armtune.optim.stats import holm_adjust
from armtune.results.summary import VERDICT_TITLE, tuners_summary

ALGS = ["idbo", "idbo-tuning", "random"]
TINY = {
    "motion": {"duration": 1.0, "size": 0.04},
    "comparison": {"algorithms": ALGS, "spaces": ["shared"], "budgets": [20], "seeds": 4, "population": 10},
    "execution": {"workers": 1},
}


@pytest.fixture(scope="module")
def tiny_v2(tmp_path_factory):
    out = tmp_path_factory.mktemp("tuners-v2") / "tiny"
    return run_tuners(out, shipped_config("tuners-v2", "quick").override(TINY), figures=False), out


def _scores(out):
    """Deb's order of every run from runs.csv and the checkpointed feasibility, recomputed here."""
    rows = list(csv.DictReader(open(out / "runs.csv", encoding="utf-8")))
    recs = {}
    for r in rows:
        task = json.loads(
            (
                out / "checkpoint" / "tasks" / f"shared__b20__{r['algorithm']}__seed{int(r['seed']):03d}.json"
            ).read_text()
        )
        res = task["result"]["result"]
        recs[(r["algorithm"], int(r["seed"]))] = (
            float(r["cost"]),
            bool(res["feasible"]),
            float(res["violation"]),
        )
    feas = [v[0] for v in recs.values() if v[1]]
    top, span = max(feas), (max(feas) - min(feas) if len(feas) > 1 else 1.0)
    return {
        a: np.array([c if ok else top + span + 1.0 + v for (c, ok, v) in (recs[(a, s)] for s in range(4))])
        for a in ALGS
    }


def test_the_box_comes_from_the_requirements_and_the_tests_from_debs_order(tiny_v2):
    res, out = tiny_v2
    rows = list(csv.DictReader(open(out / "runs.csv", encoding="utf-8")))
    kp = [float(r["x"].split()[0]) for r in rows]
    assert max(kp) < 2000.0  # inside the derived box, far below tuners-v1's [0, 8000]
    table = _scores(out)
    fr = res.tests["friedman"]["shared/20"]
    assert fr["pvalue"] == pytest.approx(friedmanchisquare(*table.values()).pvalue, rel=1e-12)
    for ref in ("idbo", "idbo-tuning"):
        others = [a for a in ALGS if a != ref]
        raw = [wilcoxon(table[ref], table[o], zero_method="zsplit").pvalue for o in others]
        got = {r["other"]: r["pvalue_holm"] for r in res.tests["pairwise"]["shared/20"][ref]}
        assert [got[o] for o in others] == pytest.approx(list(holm_adjust(raw)), rel=1e-12)


def test_the_verdict_sentence_follows_from_the_p_values(tiny_v2):
    res, _ = tiny_v2
    fr = res.tests["friedman"]["shared/20"]
    for ref, label in (("idbo", "I-DBO"), ("idbo-tuning", "idbo-tuning")):
        text = res.tests["verdict"]["shared/20"][ref]
        tests = res.tests["pairwise"]["shared/20"][ref]
        ranks = fr["mean_ranks"]
        holds = (
            fr["pvalue"] < ALPHA
            and all(t["verdict"] == "better" for t in tests)
            and ranks[ref] == min(ranks.values())
        )
        assert text.startswith(f"{label}'s advantage {'holds' if holds else 'does not hold'} (")
        if fr["pvalue"] >= ALPHA:
            assert f"Friedman p = {fr['pvalue']:.2g} >= 0.05" in text
        else:
            for t in tests:
                if t["verdict"] == "worse":
                    assert f"{t['other']} (Holm p = {t['pvalue_holm']:.2g})" in text
    # four seeds: no Wilcoxon p can reach 5 % after Holm, so neither advantage can hold
    assert all("does not hold" in v for v in res.tests["verdict"]["shared/20"].values())


def test_summary_and_report_carry_the_verdict(tiny_v2):
    res, out = tiny_v2
    summary = tuners_summary(res, "quick")
    head = summary.tables[0]
    assert head.title.startswith(VERDICT_TITLE)
    assert head.rows[0][-1] == res.tests["verdict"]["shared/20"]["idbo"]
    assert head.columns[-1] == "verdict" and len(summary.tables) == 2
    text = (out / "tuners.md").read_text()
    assert "**Verdict.** " + res.tests["verdict"]["shared/20"]["idbo"] in text
    for a in ALGS:
        row = res.row("shared", 20, a)
        costs = []
        for seed in range(4):
            path = out / "checkpoint" / "tasks" / f"shared__b20__{a}__seed{seed:03d}.json"
            r = json.loads(path.read_text())["result"]["result"]
            costs += [r["f"]] if r["feasible"] else []
        assert row["feasible_runs"] == len(costs)
        if costs:
            got = (row["q25"], row["median"], row["q75"])
            assert got == pytest.approx(tuple(np.quantile(costs, [0.25, 0.5, 0.75])), rel=1e-12)
        else:
            assert np.isnan(row["median"]) and np.isnan(row["q25"])
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["algorithms"]["idbo"]["pop_size"] == 10


def test_standard_budget_is_every_tuner_at_330_simulations_and_ten_seeds():
    std = shipped_config("tuners-v2", "standard")
    c = std.comparison
    assert c.algorithms == list(shipped_config("tuners", "full").comparison.algorithms)
    assert (c.budgets, c.seeds, c.spaces) == ([330], 10, ["shared", "per-joint", "rules"])
    assert (c.kp_bounds, c.kd_bounds) == (None, None) and std.references() == ["idbo", "idbo-tuning"]
    assert std.params_for("gp") == DEPLOYABLE_PARAMS["gp"]
    assert shipped_config("tuners", "full").params_for("gp") == {}


def test_the_ablation_is_tuners_v2_with_i_dbos_parts():
    for budget in ("quick", "standard", "full"):
        abl, v2 = shipped_config("ablation", budget), shipped_config("tuners-v2", budget)
        assert abl.comparison.algorithms == ["dbo", "idbo-gps-only", "idbo-sine-only", "idbo", "idbo-tuning"]
        same = {"algorithms": abl.comparison.algorithms}
        assert abl.problem() == v2.problem()
        assert abl.comparison.model_dump() == v2.comparison.model_copy(update=same).model_dump() | {
            "spaces": abl.comparison.spaces
        }
        assert abl.comparison.spaces == (["shared"] if budget == "quick" else v2.comparison.spaces)
