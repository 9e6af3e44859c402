"""Input checks shared by every layer: where an array is not finite, which keys are missing or extra.

Each returns what a caller needs to word its own one-line message (the caller names its file, field
and exception); none raises.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np


def first_nonfinite(arr: np.ndarray) -> tuple[int, ...] | None:
    """The index of the first NaN or infinity of ``arr`` in C order, or None when all are finite.

    Parameters
    ----------
    arr : ndarray, any shape (at least 1-D)
        Numbers to check.

    Returns
    -------
    tuple of int, one per dimension of ``arr``, or None
        Plain ints, so that a message shows ``(2, 0)``, and ``arr[index]`` is the offending value.
    """
    bad = np.argwhere(~np.isfinite(arr))
    if not bad.size:
        return None
    return tuple(int(i) for i in bad[0])


def key_mismatch(expected: Sequence[Any], given: Iterable[Any]) -> tuple[list[Any], list[Any]]:
    """The keys ``expected`` lacks in ``given``, and those ``given`` holds beyond ``expected``.

    Parameters
    ----------
    expected : sequence
        The keys required, in the order the missing ones are listed.
    given : iterable
        The keys present (a mapping gives its keys), in the order the extra ones are listed.

    Returns
    -------
    missing, extra : list, list
        Both empty when ``given`` holds exactly ``expected``.
    """
    given = list(given)
    return [k for k in expected if k not in given], [k for k in given if k not in expected]
