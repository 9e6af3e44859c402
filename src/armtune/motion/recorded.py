"""Motions read from a CSV file: sampled joint trajectories or via points."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from armtune.errors import TrajectoryError
from armtune.motion.splines import via_point_spline
from armtune.motion.trajectory import Trajectory

if TYPE_CHECKING:
    pass


def from_csv(
    path: str | Path,
    *,
    kind: str = "samples",
    n: int | None = None,
    dt: float = 1e-3,
    order: int = 5,
) -> Trajectory:
    """A motion from a CSV file: samples on a uniform grid, or via points for the spline.

    The first row is a header. ``kind="samples"``: columns ``t, q1..qn`` and optionally
    ``qd1..qdn`` and ``qdd1..qddn`` (see :meth:`Trajectory.from_arrays`; the file's own step is
    kept). ``kind="via"``: columns ``t, q1..qn`` (optionally ``qd1..qdn`` on the first and last rows
    only, as boundary velocities, empty elsewhere); the via-point spline of ``order`` sampled every
    ``dt``. Lines starting with ``#`` are comments.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    kind : {"samples", "via"}
        What the rows are: samples of the motion, or via points of the spline (see above).
    n : int, optional
        Expected number of joints (the robot's); checked against the columns.
    dt : float
        Sampling step for ``kind="via"`` [s].
    order : {5, 7}
        Spline degree for ``kind="via"``.

    Raises
    ------
    TrajectoryError
        In one line naming the file, and the row and column where one is at fault.
    """
    import csv

    p = Path(path)
    name = p.name
    if kind not in ("samples", "via"):
        raise TrajectoryError(f"{name}: kind must be 'samples' or 'via', got {kind!r}")
    if not p.is_file():
        raise TrajectoryError(f"motion file {str(p)!r} does not exist; give the path of a CSV file")
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read motion file {str(p)!r}: {exc}") from None
    numbered = [
        (i + 1, line) for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")
    ]
    if len(numbered) < 3:
        raise TrajectoryError(
            f"{name}: needs a header row and at least 2 data rows, got {max(len(numbered) - 1, 0)}"
        )
    rows = list(csv.reader([line for _, line in numbered]))
    header = [h.strip() for h in rows[0]]
    if not header or header[0] not in ("t", "time"):
        raise TrajectoryError(
            f"{name}: row {numbered[0][0]}: the first column must be 't' (time in s), got {header[0]!r}"
        )
    cols: dict[str, int] = {}
    for c, h in enumerate(header):
        if h in cols:
            raise TrajectoryError(f"{name}: row {numbered[0][0]}: column {h!r} appears twice")
        cols[h] = c
    nq = 0
    while f"q{nq + 1}" in cols:
        nq += 1
    if nq == 0:
        raise TrajectoryError(
            f"{name}: row {numbered[0][0]}: no joint columns; name them q1, q2, ... after 't'"
        )
    allowed = {"t", "time"} | {f"{p_}{j}" for p_ in ("q", "qd", "qdd") for j in range(1, nq + 1)}
    unknown = [h for h in header if h not in allowed]
    if unknown:
        raise TrajectoryError(
            f"{name}: row {numbered[0][0]}: unknown column {unknown[0]!r}; allowed are t, q1..q{nq}, "
            f"qd1..qd{nq}" + (f", qdd1..qdd{nq}" if kind == "samples" else "")
        )
    if n is not None and nq != int(n):
        raise TrajectoryError(f"{name}: has {nq} joint columns (q1..q{nq}) but the robot has {n} joints")
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for r, row in enumerate(rows[1:]):
        lineno = numbered[r + 1][0]
        if len(row) != len(header):
            raise TrajectoryError(f"{name}: row {lineno} has {len(row)} values, the header {len(header)}")
        for c, cell in enumerate(row):
            cell = cell.strip()
            if cell == "":
                continue
            try:
                value = float(cell)
            except ValueError:
                raise TrajectoryError(
                    f"{name}: row {lineno}, column {header[c]}: {cell!r} is not a number"
                ) from None
            if not np.isfinite(value):
                raise TrajectoryError(f"{name}: row {lineno}, column {header[c]}: {cell!r} is not finite")
            data[r, c] = value

    def block(prefix: str, required: bool) -> np.ndarray | None:
        names = [f"{prefix}{j}" for j in range(1, nq + 1)]
        present = [h for h in names if h in cols]
        if not present:
            return None
        if len(present) != nq:
            missing = next(h for h in names if h not in cols)
            raise TrajectoryError(f"{name}: row {numbered[0][0]}: column {missing!r} is missing")
        arr = data[:, [cols[h] for h in names]]
        if required:
            for r in range(arr.shape[0]):
                empty = np.nonzero(np.isnan(arr[r]))[0]
                if empty.size:
                    raise TrajectoryError(
                        f"{name}: row {numbered[r + 1][0]}, column {names[empty[0]]}: empty; give a number"
                    )
        return arr

    t = data[:, cols[header[0]]]
    for r in range(t.size):
        if np.isnan(t[r]):
            raise TrajectoryError(
                f"{name}: row {numbered[r + 1][0]}, column {header[0]}: empty; give a time in s"
            )
    q = block("q", True)
    try:
        if kind == "samples":
            return Trajectory.from_arrays(t, q, block("qd", True), block("qdd", True))
        if any(f"qdd{j}" in cols for j in range(1, nq + 1)):
            raise TrajectoryError(
                f"{name}: via points take no qdd columns; give t, q1..q{nq} (and qd on the ends)"
            )
        qd = block("qd", False)
        v0 = v1 = None
        if qd is not None:
            inner = np.nonzero(~np.all(np.isnan(qd[1:-1]), axis=1))[0]
            if inner.size:
                raise TrajectoryError(
                    f"{name}: row {numbered[int(inner[0]) + 2][0]}: velocities are taken on the first and "
                    "last via points only; leave qd empty on the others"
                )
            v0, v1 = np.nan_to_num(qd[0]), np.nan_to_num(qd[-1])
        return via_point_spline(t, q, order=order, dt=dt, start_velocity=v0, end_velocity=v1)
    except TrajectoryError as exc:
        if str(exc).startswith(name):
            raise
        raise type(exc)(f"{name}: {exc}") from None
