"""The sensor model: noise levels per joint and quantisation (nearest step, halves to even)."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.disturbances import (
    encoder_quantum,
    measure,
    measurement_noise,
    quantize,
)

T = 2001


def test_measurement_noise_levels_per_joint():
    q_std = np.array([1e-4, 2e-4, 0.0, 1e-3, 1e-4, 5e-5])
    qn, qdn = measurement_noise(np.random.default_rng(16), T=50000, n=6, q_std=q_std, qd_std=1e-3)
    np.testing.assert_allclose(qn.std(axis=0), q_std, rtol=0.03)
    np.testing.assert_allclose(qdn.std(axis=0), 1e-3, rtol=0.03)
    assert np.all(qn[:, 2] == 0.0)
    assert abs(np.corrcoef(qn[:, 0], qdn[:, 0])[0, 1]) < 0.03


def test_quantisation_is_idempotent_on_grid_and_within_half_a_step(rng):
    quantum = np.array([encoder_quantum(17), 1e-3, 0.0, 0.25, 1e-6, 2.0])
    x = rng.normal(0.0, 3.0, (5000, 6))
    y = quantize(x, quantum)
    np.testing.assert_array_equal(quantize(y, quantum), y)
    err = np.abs(y - x)
    assert np.all(err[:, quantum > 0] <= quantum[quantum > 0] / 2 * (1 + 1e-12))
    np.testing.assert_array_equal(y[:, 2], x[:, 2])
    steps = y[:, quantum > 0] / quantum[quantum > 0]
    np.testing.assert_allclose(steps, np.round(steps), rtol=0.0, atol=1e-9)
    assert encoder_quantum(17) == pytest.approx(2 * np.pi / 131072, rel=1e-15)
    np.testing.assert_array_equal(measure(x, 0.1, quantum), quantize(x + 0.1, quantum))


def test_quantisation_rounds_to_the_nearest_step_just_below_and_above_half():
    from armtune.control import laws
    from armtune.disturbances import quantize_value

    assert laws.quantize is quantize_value  # the loop's rounding is this one copy
    q = 0.01
    k = np.arange(-5.0, 6.0)
    below, above = (k + 0.5 - 1e-6) * q, (k + 0.5 + 1e-6) * q
    np.testing.assert_allclose(quantize(below, q), k * q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(quantize(above, q), (k + 1) * q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(quantize(k * q + 0.3 * q, q), k * q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(quantize(k * q - 0.3 * q, q), k * q, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(quantize([0.125, 0.375, -0.125], 0.25), [0.0, 0.5, -0.0])  # halves to even
    for f in (quantize_value, quantize_value.py_func):
        for b, a, kk in zip(below, above, k, strict=True):
            assert abs(f(b, q) - kk * q) < 1e-15 and abs(f(a, q) - (kk + 1) * q) < 1e-15
        assert f(0.0123, 0.0) == 0.0123
