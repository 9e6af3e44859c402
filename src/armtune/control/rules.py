"""The gain scheduler's rule tables: :class:`SchedulerRules`, the two-input (e, de), two-output
(Kp factor, Kd factor) case of :class:`~armtune.control.fuzzy.FuzzySystem` that
:class:`armtune.control.FuzzyPD` packs into the kernel, and the tables shipped in
``armtune/data/rules``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from armtune.control.fuzzy import (
    FuzzySystem,
    GaussianSets,
    default_sets,
)
from armtune.control.fuzzy_files import read_fuzzy_system
from armtune.errors import FuzzyError

_RULES_PACKAGE_DIR = "data/rules"


@dataclass(frozen=True, eq=False)
class SchedulerRules:
    """The rule tables of the two-input (e, de), two-output (Kp factor, Kd factor) gain scheduler.

    Parameters
    ----------
    kp, kd : array_like, shape (m, m)
        Factor levels: ``kp[i, j]`` multiplies the base Kp when e is in set i and de in set j
        (rows: e from NL to PL; columns: de from NL to PL). Non-negative and finite.
    sets : GaussianSets, optional
        The sets of both normalised inputs (default: the paper's five).
    name, description : str
        Kept in the rule file; the description carries the table's rationale.

    Notes
    -----
    :meth:`factors` is the compiled scheduler's arithmetic (:func:`schedule_factors`, eq. 10) in
    NumPy. Files: :meth:`to_toml` / :meth:`from_toml`, :meth:`to_csv` / :meth:`from_csv`;
    :meth:`load` reads the tables shipped in ``armtune/data/rules`` by name (:func:`available_rules`).
    """

    kp: np.ndarray
    kd: np.ndarray
    sets: GaussianSets = field(default_factory=default_sets)
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.sets, GaussianSets):
            raise FuzzyError(f"sets must be GaussianSets, got {type(self.sets).__name__}")
        m = self.sets.m
        for key in ("kp", "kd"):
            try:
                arr = np.array(getattr(self, key), dtype=float)
            except (TypeError, ValueError) as exc:
                raise FuzzyError(f"the {key} table must be numbers: {exc}") from exc
            if arr.shape != (m, m):
                raise FuzzyError(f"the {key} table must be ({m}, {m}) (e sets x de sets), got {arr.shape}")
            bad = np.argwhere(~(np.isfinite(arr) & (arr >= 0.0)))
            if bad.size:
                i, j = (int(v) for v in bad[0])
                raise FuzzyError(
                    f"{key} factor at e = {self.sets.labels[i]}, de = {self.sets.labels[j]} is {arr[i, j]}; "
                    "factors multiply a gain and must be finite and >= 0"
                )
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "description", str(self.description))

    @classmethod
    def ones(cls, sets: GaussianSets | None = None) -> SchedulerRules:
        """All factors 1: the scheduled controller is the base controller."""
        s = sets if sets is not None else default_sets()
        return cls(np.ones((s.m, s.m)), np.ones((s.m, s.m)), s, "ones", "every factor 1: no scheduling")

    @classmethod
    def quadratic(
        cls,
        kp: tuple[float, float, float],
        kd: tuple[float, float, float],
        *,
        sets: GaussianSets | None = None,
        decimals: int | None = 2,
        name: str = "",
        description: str = "",
    ) -> SchedulerRules:
        """Tables from a quadratic form in the set centres: ``log2 factor = a x^2 + b x y + c y^2``.

        ``x, y`` are the centres of the e and de sets; ``kp = (a, b, c)``, likewise ``kd``. The
        tables are symmetric under (e, de) -> (-e, -de) and exactly 1 at (ZO, ZO) by construction,
        and within ``[2^-s, 2^s]`` with ``s = |a| + |b| + |c|`` on the default sets. ``decimals``
        rounds the factors (None: no rounding). The shipped tables were made this way.
        """
        s = sets if sets is not None else default_sets()
        x = s.centers[:, None]
        y = s.centers[None, :]
        tables = []
        for a, b, c in (kp, kd):
            t = 2.0 ** (a * x * x + b * x * y + c * y * y)
            tables.append(np.round(t, decimals) if decimals is not None else t)
        return cls(tables[0], tables[1], s, name, description)

    @staticmethod
    def symmetric_cells(m: int) -> list[tuple[int, int]]:
        """The free cells of an ``m x m`` table symmetric under ``(e, de) -> (-e, -de)``.

        Cell ``(i, j)`` is tied to ``(m - 1 - i, m - 1 - j)``; the centre ``(ZO, ZO)`` is excluded (its
        factor stays 1, so the scheduler leaves the base PD alone on track). ``(m*m - 1) / 2`` cells,
        row by row.
        """
        cells = []
        for i in range(m):
            for j in range(m):
                if i * m + j < (m - 1 - i) * m + (m - 1 - j):
                    cells.append((i, j))
        return cells

    @classmethod
    def symmetric(
        cls,
        kp_levels: np.ndarray,
        kd_levels: np.ndarray,
        sets: GaussianSets | None = None,
        *,
        name: str = "",
        description: str = "",
    ) -> SchedulerRules:
        """Tables symmetric under ``(e, de) -> (-e, -de)`` with factor 1 at ``(ZO, ZO)``.

        Parameters
        ----------
        kp_levels, kd_levels : array_like, shape ((m*m - 1) / 2,)
            The factor of each of :meth:`symmetric_cells`, in their order (each sets its cell and
            the mirrored one).
        sets : GaussianSets, optional
            Default: the five default sets.
        """
        s = sets if sets is not None else default_sets()
        cells = cls.symmetric_cells(s.m)
        tables = []
        for levels in (kp_levels, kd_levels):
            levels = np.asarray(levels, dtype=float)
            if levels.shape != (len(cells),):
                raise FuzzyError(
                    f"symmetric tables of {s.m} sets take {len(cells)} levels each, got shape {levels.shape}"
                )
            t = np.ones((s.m, s.m))
            for c, (i, j) in enumerate(cells):
                t[i, j] = t[s.m - 1 - i, s.m - 1 - j] = levels[c]
            tables.append(t)
        return cls(tables[0], tables[1], s, name=name, description=description)

    @property
    def levels(self) -> np.ndarray:
        """The kernel's rule array, shape (2, m, m): Kp factors, then Kd factors."""
        return np.stack([self.kp, self.kd])

    @property
    def system(self) -> FuzzySystem:
        """The same rules as a general :class:`FuzzySystem` (inputs ``e``, ``de``; outputs ``kp``, ``kd``)."""
        return FuzzySystem(
            (self.sets, self.sets), self.levels, ("e", "de"), ("kp", "kd"), self.name, self.description
        )

    @classmethod
    def from_system(cls, system: FuzzySystem, source: str = "rule data") -> SchedulerRules:
        """Check that ``system`` is a scheduler (inputs e, de with the same sets; outputs kp, kd)."""
        if system.input_names != ("e", "de"):
            raise FuzzyError(
                f"{source}: a scheduler's inputs are named ('e', 'de'), got {system.input_names}"
            )
        if sorted(system.output_names) != ["kd", "kp"]:
            raise FuzzyError(f"{source}: a scheduler's outputs are 'kp' and 'kd', got {system.output_names}")
        if not system.inputs[0].same_as(system.inputs[1]):
            raise FuzzyError(
                f"{source}: e and de must use the same sets (the compiled scheduler shares them); "
                "give both inputs identical labels, centers, sigma and universe"
            )
        try:
            return cls(
                system.table("kp"), system.table("kd"), system.inputs[0], system.name, system.description
            )
        except FuzzyError as exc:
            raise FuzzyError(f"{source}: {exc}") from None

    def factors(self, e: Any, ed: Any, e_max: Any, de_max: Any) -> tuple[np.ndarray, np.ndarray]:
        """Kp and Kd factors for errors ``e`` and rates ``ed``, per joint.

        Parameters
        ----------
        e, ed : array_like, shape (..., n)
            Errors [rad] and error rates [rad/s]; any leading dimensions.
        e_max, de_max : float or array_like, shape (n,)
            Per-joint normalisation [rad, rad/s].

        Returns
        -------
        kp, kd : ndarray, shape (..., n)
            The scheduler's gain factors (dimensionless), the shape of the broadcast errors.
        """
        e_arr, ed_arr = np.broadcast_arrays(np.asarray(e, dtype=float), np.asarray(ed, dtype=float))
        x = np.stack([e_arr, ed_arr], axis=-1)
        scale = np.stack(np.broadcast_arrays(np.asarray(e_max, float), np.asarray(de_max, float)), axis=-1)
        out = self.system.evaluate(x, scale)
        return out[..., 0], out[..., 1]

    # -- design checks -----------------------------------------------------------------------
    def design_issues(self, factor_range: tuple[float, float] = (0.5, 2.0), tol: float = 1e-12) -> list[str]:
        """What keeps these tables from the design the reference recommends for tracking.

        Checks, for each table: the factor at (ZO, ZO) is 1 (the scheduler leaves the tuned PD alone on
        track); symmetry under (e, de) -> (-e, -de) (``t[i, j] = t[m-1-i, m-1-j]``, so the sign of the
        error does not matter); every factor within ``factor_range``; monotone between neighbours
        (along every row and every column, the levels from the middle outward to either end never
        change direction). Returns one line per violation naming the cells; empty when sound.
        """
        issues: list[str] = []
        lab = self.sets.labels
        m = self.sets.m
        c = m // 2
        lo, hi = factor_range
        for key in ("kp", "kd"):
            t = getattr(self, key)
            if m % 2 == 1 and abs(t[c, c] - 1.0) > tol:
                issues.append(f"{key}: factor at ({lab[c]}, {lab[c]}) is {t[c, c]:g}, not 1")
            asym = np.argwhere(np.abs(t - t[::-1, ::-1]) > tol)
            for i, j in asym:
                if (i, j) < (m - 1 - i, m - 1 - j):
                    issues.append(
                        f"{key}: ({lab[i]}, {lab[j]}) = {t[i, j]:g} but "
                        f"({lab[m - 1 - i]}, {lab[m - 1 - j]}) = {t[m - 1 - i, m - 1 - j]:g}; "
                        "not symmetric under (e, de) -> (-e, -de)"
                    )
            out = np.argwhere((t < lo - tol) | (t > hi + tol))
            for i, j in out:
                issues.append(f"{key}: ({lab[i]}, {lab[j]}) = {t[i, j]:g} outside [{lo:g}, {hi:g}]")
            for axis, what in ((1, "row e"), (0, "column de")):
                for r in range(m):
                    line = t[r, :] if axis == 1 else t[:, r]
                    for half, side in ((line[c::-1], "negative"), (line[c:], "positive")):
                        d = np.diff(half)
                        if np.any(d > tol) and np.any(d < -tol):
                            issues.append(
                                f"{key}: {what} = {lab[r]} changes direction on the {side} side: "
                                f"{np.round(half, 4)}"
                            )
        return issues

    # -- files -------------------------------------------------------------------------------
    def to_toml(self, path: str | Path) -> Path:
        """Write both tables (and the sets) to a TOML file a user can edit."""
        return self.system.to_toml(path)

    @classmethod
    def from_toml(cls, path: str | Path) -> SchedulerRules:
        """Read scheduler tables from a TOML rule file (layout in :meth:`FuzzySystem.from_dict`)."""
        return cls.from_system(FuzzySystem.from_toml(path), str(path))

    def to_csv(self, path: str | Path) -> Path:
        """Write the 2 m^2 rules as CSV rows ``e, de, kp, kd`` (the sets are not included)."""
        return self.system.to_csv(path)

    @classmethod
    def from_csv(
        cls, path: str | Path, *, sets: GaussianSets | None = None, name: str = "", description: str = ""
    ) -> SchedulerRules:
        """Read CSV rows ``e, de, kp, kd`` (columns in that header order or ``e, de, kd, kp``)."""
        system = FuzzySystem.from_csv(path, n_inputs=2, sets=sets, name=name, description=description)
        return cls.from_system(system, str(path))

    @classmethod
    def load(cls, name_or_path: str | Path) -> SchedulerRules:
        """A shipped table by name (see :func:`available_rules`), or a rule file by path: armtune's
        TOML or CSV, MATLAB's ``.fis`` or fuzzylite's ``.fll`` (:mod:`armtune.control.fuzzy_files`)."""
        path = Path(name_or_path)
        suffix = path.suffix.lower()
        if suffix in (".toml", ".csv", ".fis", ".fll") or path.exists():
            if not path.is_file():
                raise FuzzyError(f"no rule file at {path}; shipped tables are {', '.join(available_rules())}")
            if suffix in (".fis", ".fll"):
                return cls.from_system(read_fuzzy_system(path), str(path))
            return cls.from_csv(path) if suffix == ".csv" else cls.from_toml(path)
        name = str(name_or_path)
        shipped = resources.files("armtune") / _RULES_PACKAGE_DIR / f"{name}.toml"
        if not shipped.is_file():
            raise FuzzyError(
                f"unknown rule table {name!r}; shipped tables are {', '.join(available_rules())}, "
                "or give the path of a .toml, .csv, .fis or .fll file"
            )
        with resources.as_file(shipped) as p:
            return cls.from_toml(p)


def available_rules() -> tuple[str, ...]:
    """Names of the rule tables shipped in ``armtune/data/rules``."""
    folder = resources.files("armtune") / _RULES_PACKAGE_DIR
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml")))
