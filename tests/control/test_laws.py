"""The compiled helpers both engines call: the parameter-row layout and the eq. 29 factor filter."""

from __future__ import annotations

import numpy as np

from armtune.control import ComputedTorquePD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.control.laws import filter_factors, pack_row, row_length, unpack_row


def test_parameter_row_round_trips_through_the_compiled_reader():
    n = 4
    parts = (np.arange(1.0, 5.0), np.arange(5.0, 9.0), np.full(n, 0.01), np.full(n, 0.2), 0.3, 2.5)
    row = pack_row(*parts)
    assert row.shape == (row_length(n),) == (4 * n + 2,)
    for reader in (unpack_row, unpack_row.py_func):
        got = reader(row, n)
        for a, b in zip(got, parts, strict=True):
            np.testing.assert_array_equal(a, b)
    ctrl = FuzzyPD(ComputedTorquePD(kp=[1.0, 2, 3, 4], kd=7.0), e_max=0.02, de_max=0.3, alpha=0.4, rate=1.5)
    kp, kd, e_max, de_max, alpha, rate = unpack_row(ctrl.param_row(n), n)
    np.testing.assert_array_equal(kp, [1.0, 2, 3, 4])
    np.testing.assert_array_equal(kd, np.full(n, 7.0))
    np.testing.assert_array_equal(e_max, np.full(n, 0.02))
    np.testing.assert_array_equal(de_max, np.full(n, 0.3))
    assert (alpha, rate) == (0.4, 1.5)
    assert unpack_row(ComputedTorquePD(kp=3.0, kd=1.0).param_row(2), 2)[4:] == (1.0, 0.0)


def test_factor_filter_is_a_first_order_lag_with_a_rate_bound():
    alpha, dt, K = 0.1, 1e-3, 60
    for f in (filter_factors, filter_factors.py_func):
        filt = np.zeros((2, 3))
        history = []
        for k in range(K):
            raw = np.full((2, 3), 1.0 if k == 0 else 2.0)  # a step from 1 to 2 after the first sample
            f(k, alpha, 0.0, dt, raw, filt)
            history.append(filt[0, 0])
        k = np.arange(K)
        np.testing.assert_allclose(history, 2.0 - (1.0 - alpha) ** k, rtol=1e-14)
        filt = np.zeros((2, 3))
        out = []
        for k in range(K):
            raw = np.full((2, 3), 1.0 if k == 0 else 2.0)
            f(k, alpha, 5.0, dt, raw, filt)  # at most 5 per second: 0.005 per step
            out.append(filt[1, 2])
        np.testing.assert_allclose(out, 1.0 + 0.005 * np.arange(K), rtol=1e-12)
