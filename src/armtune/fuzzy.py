"""Fuzzy inference: Gaussian memberships, product inference, centre-average defuzzification.

This module holds the compiled core that the simulation kernel calls every control step (a
two-input scheduler evaluated per joint). The general system (any number of inputs, sets and
outputs, rule tables as editable data) builds on it.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit
def schedule_factors(e, ed, e_max, de_max, centers, sigma, rules, raw):
    """Gain factors of a two-input (e, de) fuzzy scheduler, per joint.

    Parameters
    ----------
    e, ed : ndarray, shape (n,)
        Error and error rate per joint [rad, rad/s].
    e_max, de_max : ndarray, shape (n,)
        Normalisation: the inputs are ``clip(e / e_max, -1, 1)`` and ``clip(ed / de_max, -1, 1)``.
    centers, sigma : ndarray, shape (m,)
        Gaussian membership centres and widths on the normalised inputs (same sets for both inputs).
    rules : ndarray, shape (n_out, m, m)
        Output level of each rule: ``rules[o, i, j]`` for e in set i and de in set j.
    raw : ndarray, shape (n_out, n)
        Output: the centre-average ``sum_ij mu_i(x) mu_j(y) r_oij / sum_ij mu_i(x) mu_j(y)``.

    Notes
    -----
    The paper's eq. (10), with product inference.
    """
    n = e.shape[0]
    m = centers.shape[0]
    n_out = rules.shape[0]
    mx = np.empty(m)
    my = np.empty(m)
    for j in range(n):
        x = min(max(e[j] / e_max[j], -1.0), 1.0)
        y = min(max(ed[j] / de_max[j], -1.0), 1.0)
        sx = 0.0
        sy = 0.0
        for i in range(m):
            u = (x - centers[i]) / sigma[i]
            v = (y - centers[i]) / sigma[i]
            mx[i] = np.exp(-0.5 * u * u)
            my[i] = np.exp(-0.5 * v * v)
            sx += mx[i]
            sy += my[i]
        den = sx * sy
        for o in range(n_out):
            num = 0.0
            for i in range(m):
                row = 0.0
                for k in range(m):
                    row += my[k] * rules[o, i, k]
                num += mx[i] * row
            raw[o, j] = num / den
