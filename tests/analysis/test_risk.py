"""Risk measures: the Monte-Carlo tail statistics by hand, their bootstrap and binomial intervals
against the normal interval and SciPy's exact test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binomtest

from armtune.analysis.risk import binomial_interval, bootstrap_statistics, tail_statistics
from armtune.errors import ConfigError


def test_tail_statistics_by_hand():
    s = tail_statistics(np.arange(1.0, 101.0))
    assert s == {"mean": 50.5, "p95": 95.0, "cvar95": pytest.approx(98.0, rel=1e-15)}  # mean of 96..100
    x = np.arange(1.0, 11.0)[::-1]
    assert tail_statistics(x, 0.9) == {"mean": 5.5, "p95": 9.0, "cvar95": 10.0}
    # a fractional tail of 1.5 draws: (10 + 0.5 * 9) / 1.5
    assert tail_statistics(x, 0.85)["cvar95"] == pytest.approx(14.5 / 1.5, rel=1e-14)
    assert tail_statistics(np.array([1.0, 2.0, np.inf]), 0.5) == {
        "mean": np.inf,
        "p95": 2.0,
        "cvar95": np.inf,
    }
    rng = np.random.default_rng(3)
    y = rng.lognormal(0.0, 1.0, 5000)
    s = tail_statistics(y)
    assert s["cvar95"] >= s["p95"] >= np.median(y)
    assert s["cvar95"] >= s["mean"]
    assert s["p95"] == np.quantile(y, 0.95, method="inverted_cdf")
    assert s["cvar95"] == pytest.approx(np.sort(y)[-250:].mean(), rel=1e-12)
    with pytest.raises(ConfigError, match="without NaN"):
        tail_statistics(np.array([1.0, np.nan]))


@pytest.mark.parametrize(("k", "n"), [(0, 10), (10, 10), (3, 10), (470, 1000)])
def test_binomial_interval_is_clopper_pearson(k, n):
    lo, hi = binomial_interval(k, n)
    ref = binomtest(k, n).proportion_ci(0.95, method="exact")
    assert (lo, hi) == (pytest.approx(ref.low, abs=1e-12), pytest.approx(ref.high, abs=1e-12))
    if k == 0:
        assert hi == pytest.approx(1.0 - 0.025 ** (1 / n), rel=1e-12)  # (1 - hi)^n = 0.025
    with pytest.raises(ConfigError, match="count"):
        binomial_interval(n + 1, n)


def test_bootstrap_interval_of_the_mean_matches_the_normal_one():
    rng = np.random.default_rng(11)
    x = rng.normal(2.0, 0.5, 2000)
    out = bootstrap_statistics({"a": x, "b": 2 * x}, np.random.default_rng(5), resamples=2000)
    half = 1.96 * x.std(ddof=1) / math.sqrt(len(x))
    m = out["a"]["mean"]
    assert m["value"] == pytest.approx(x.mean(), rel=1e-15)
    assert m["ci_low"] == pytest.approx(x.mean() - half, abs=0.1 * half)
    assert m["ci_high"] == pytest.approx(x.mean() + half, abs=0.1 * half)
    # paired resamples: the same draws for every sample
    for s in ("mean", "p95", "cvar95"):
        assert out["b"][s]["ci_low"] == pytest.approx(2 * out["a"][s]["ci_low"], rel=1e-12)
    again = bootstrap_statistics({"a": x, "b": 2 * x}, np.random.default_rng(5), resamples=2000)
    assert again == out
