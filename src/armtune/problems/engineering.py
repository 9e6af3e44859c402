"""The four constrained engineering design problems of the paper's Table 1, with known optima.

Each problem exists in two formulations:

* ``"standard"``: the formulation of the literature, with the best known design ``x_opt`` and value
  ``f_opt`` (re-evaluated independently; see ``shared/reference/optimizers.md`` section 2).
* ``"paper"``: the formulation as the I-DBO paper prints it. Its Table 1 "best" values are minima of
  the weak penalty ``f + 1000 * sum max(0, g)**2`` (``handling="paper-penalty"``), three of them at
  infeasible designs. For the three-bar truss, the speed reducer and the pressure vessel the printed
  formulation is the standard one; the I-beam is *maximised* with a printed ``g2`` whose flange terms
  carry ``t_w`` instead of ``t_f`` and whose bound is 56 instead of 6 (with ``10^4`` and ``t_w^3``; the
  printed ``10^14`` and ``t_w^2`` do not give the paper's number). ``paper_value`` is the printed best,
  ``penalty_x`` / ``penalty_value`` the global minimiser of the paper's penalty and its value.

Constraints are ``g(x) <= 0``; ``constraint_scale`` makes the violation relative (see
:class:`armtune.optim.problem.Problem`).

References
----------
T. Ray, P. Saini, "Engineering design optimization using a swarm with an intelligent information sharing
among individuals", Eng. Optim. 33 (2001) 735-748 (three-bar truss).
A. H. Gandomi, X.-S. Yang, A. H. Alavi, "Cuckoo search algorithm: a metaheuristic approach to solve
structural optimization problems", Eng. Comput. 29 (2013) 17-35 (I-beam).
J. Golinski, "Optimal synthesis problems solved by means of nonlinear programming and random methods",
J. Mech. 5 (1970) 287-309; E. Mezura-Montes, C. A. C. Coello, MICAI 2005 (speed reducer).
E. Sandgren, "Nonlinear integer and discrete programming in mechanical design optimization", J. Mech.
Des. 112 (1990) 223-229; B. K. Kannan, S. N. Kramer, J. Mech. Des. 116 (1994) 405-411 (pressure vessel).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from armtune.errors import OptimizationError
from armtune.optim.problem import Problem

FloatArray = NDArray[np.float64]
SQRT2 = np.sqrt(2.0)

FORMULATIONS = ("standard", "paper")


def _check_formulation(formulation: str) -> str:
    if formulation not in FORMULATIONS:
        raise OptimizationError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
    return formulation


class EngineeringProblem(Problem):
    """A constrained engineering problem with reference values.

    Attributes
    ----------
    formulation : str
        ``"standard"`` or ``"paper"``.
    paper_value : float
        The paper's Table 1 "best" for this problem.
    penalty_x : ndarray or None
        Global minimiser of the paper's penalty ``f + 1000 sum max(0, g)^2`` on the paper formulation.
    penalty_value : float or None
        The penalised value there (problem's sense: ``f - P`` when maximised).
    """

    formulation: str = "standard"
    paper_value: float = float("nan")
    penalty_x: FloatArray | None = None
    penalty_value: float | None = None


class ThreeBarTruss(EngineeringProblem):
    """Three-bar truss: minimise the volume ``(2 sqrt(2) x1 + x2) l`` under three stress constraints.

    Variables ``x = (A1 = A3, A2)`` in ``[0, 1]^2`` [cm^2]; ``l = 100`` cm, ``P = sigma = 2`` kN/cm^2.
    Best known: ``x = (1/2 + sqrt(3)/6, 1/sqrt(6))``, ``f = 263.8958434`` (``g1`` active).
    """

    paper_value = 259.8050467
    l, P, sigma = 100.0, 2.0, 2.0

    def __init__(self, formulation: str = "standard") -> None:
        self.formulation = _check_formulation(formulation)
        super().__init__(
            [0.0, 0.0],
            [1.0, 1.0],
            n_constraints=3,
            name="three-bar-truss" + ("-paper" if formulation == "paper" else ""),
            constraint_scale=[self.sigma] * 3,
            x_opt=[0.5 + np.sqrt(3.0) / 6.0, 1.0 / np.sqrt(6.0)],
            f_opt=263.8958434,
            variable_names=("A1", "A2"),
        )
        self.penalty_x = np.array([0.764938, 0.395961])
        self.penalty_value = 259.80504667

    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        x1, x2 = X[:, 0], X[:, 1]
        P, s = self.P, self.sigma
        f = (2.0 * SQRT2 * x1 + x2) * self.l
        with np.errstate(divide="ignore", invalid="ignore"):
            den = SQRT2 * x1**2 + 2.0 * x1 * x2
            g1 = P * (SQRT2 * x1 + x2) / den - s
            g2 = P * x2 / den - s
            g3 = P / (x1 + SQRT2 * x2) - s
        return f, np.column_stack((g1, g2, g3))


class IBeam(EngineeringProblem):
    """I-beam vertical deflection: minimise ``5000 / I`` (``P L^3 / (48 E I)``).

    Variables ``x = (h, b, t_w, t_f)`` [cm], ``10 <= h <= 80``, ``10 <= b <= 50``,
    ``0.9 <= t_w, t_f <= 5``; constraints: cross-section area <= 300 cm^2, bending stress <= 6 kN/cm^2.
    Best known: ``x = (80, 50, 0.9, 2.321792)``, ``f = 0.0130741`` (``g1`` active).

    The ``"paper"`` formulation *maximises* the same objective with the printed ``g2`` (``t_w`` in the
    flange terms, bound 56); its penalised optimum is ``(10, 13.80711, 5, 0.9)`` with value 6.703047608.
    """

    paper_value = 6.703047608

    def __init__(self, formulation: str = "standard") -> None:
        self.formulation = _check_formulation(formulation)
        paper = formulation == "paper"
        super().__init__(
            [10.0, 10.0, 0.9, 0.9],
            [80.0, 50.0, 5.0, 5.0],
            n_constraints=2,
            name="i-beam" + ("-paper" if paper else ""),
            maximize=paper,
            constraint_scale=[300.0, 56.0 if paper else 6.0],
            x_opt=[80.0, 50.0, 0.9, 2.321792],
            f_opt=0.0130741,
            variable_names=("h", "b", "tw", "tf"),
        )
        self.penalty_x = np.array([10.0, 13.80711, 5.0, 0.9])
        self.penalty_value = 6.7030476078

    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        h, b, tw, tf = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
        web = h - 2.0 * tf
        with np.errstate(divide="ignore", invalid="ignore"):
            f = 5000.0 / (tw * web**3 / 12.0 + b * tf**3 / 6.0 + 2.0 * b * tf * ((h - tf) / 2.0) ** 2)
            g1 = 2.0 * b * tf + tw * web - 300.0
            if self.formulation == "paper":
                g2 = (
                    18.0 * h * 1e4 / (tw * web**3 + 2.0 * b * tw * (4.0 * tf**2 + 3.0 * h * web))
                    + 15.0 * b * 1e3 / (web * tw**3 + 2.0 * tw * b**3)
                    - 56.0
                )
            else:
                g2 = (
                    18.0 * h * 1e4 / (tw * web**3 + 2.0 * b * tf * (4.0 * tf**2 + 3.0 * h * web))
                    + 15.0 * b * 1e3 / (web * tw**3 + 2.0 * tf * b**3)
                    - 6.0
                )
        return f, np.column_stack((g1, g2))


class SpeedReducer(EngineeringProblem):
    """Speed reducer (Golinski): minimise the weight of a gear box under 11 constraints.

    Variables ``x = (b, m, z, l1, l2, d1, d2)``: face width, module, teeth (integer), shaft lengths and
    diameters, bounds ``[2.6, 0.7, 17, 7.3, 7.3, 2.9, 5.0]`` to ``[3.6, 0.8, 28, 8.3, 8.3, 3.9, 5.5]``.
    Best known: ``x = (3.5, 0.7, 17, 7.3, 7.715320, 3.350215, 5.286654)``, ``f = 2994.4710661``.

    Parameters
    ----------
    formulation : {"standard", "paper"}
    integer_teeth : bool
        Round ``z`` to an integer (the original problem); the optimum has ``z = 17`` either way.
    """

    paper_value = 2638.819832

    def __init__(self, formulation: str = "standard", integer_teeth: bool = True) -> None:
        self.formulation = _check_formulation(formulation)
        super().__init__(
            [2.6, 0.7, 17.0, 7.3, 7.3, 2.9, 5.0],
            [3.6, 0.8, 28.0, 8.3, 8.3, 3.9, 5.5],
            n_constraints=11,
            name="speed-reducer" + ("-paper" if formulation == "paper" else ""),
            integer=[2] if integer_teeth else None,
            x_opt=[3.5, 0.7, 17.0, 7.3, 7.715320, 3.350215, 5.286654],
            f_opt=2994.4710661,
            variable_names=("b", "m", "z", "l1", "l2", "d1", "d2"),
        )
        self.penalty_x = np.array([2.767, 0.7, 17.0, 7.3, 7.3, 3.228, 5.0])
        self.penalty_value = 2638.743136

    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        x1, x2, x3, x4, x5, x6, x7 = X.T
        f = (
            0.7854 * x1 * x2**2 * (3.3333 * x3**2 + 14.9334 * x3 - 43.0934)
            - 1.508 * x1 * (x6**2 + x7**2)
            + 7.4777 * (x6**3 + x7**3)
            + 0.7854 * (x4 * x6**2 + x5 * x7**2)
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            G = np.column_stack(
                (
                    27.0 / (x1 * x2**2 * x3) - 1.0,
                    397.5 / (x1 * x2**2 * x3**2) - 1.0,
                    1.93 * x4**3 / (x2 * x3 * x6**4) - 1.0,
                    1.93 * x5**3 / (x2 * x3 * x7**4) - 1.0,
                    np.sqrt((745.0 * x4 / (x2 * x3)) ** 2 + 16.9e6) / (110.0 * x6**3) - 1.0,
                    np.sqrt((745.0 * x5 / (x2 * x3)) ** 2 + 157.5e6) / (85.0 * x7**3) - 1.0,
                    x2 * x3 / 40.0 - 1.0,
                    5.0 * x2 / x1 - 1.0,
                    x1 / (12.0 * x2) - 1.0,
                    (1.5 * x6 + 1.9) / x4 - 1.0,
                    (1.1 * x7 + 1.9) / x5 - 1.0,
                )
            )
        return f, G


class PressureVessel(EngineeringProblem):
    """Pressure vessel: minimise material, forming and welding cost of a cylindrical vessel.

    Variables ``x = (Ts, Th, R, L)`` [in], ``0 <= Ts, Th <= 99``, ``10 <= R, L <= 200``.
    Best known: continuous ``x = (0.7781686, 0.3846492, 40.3196187, 200)``, ``f = 5885.3327736``;
    with thicknesses in multiples of 0.0625 in (``discrete=True``)
    ``x = (0.8125, 0.4375, 42.0984456, 176.6365958)``, ``f = 6059.714335``.

    Parameters
    ----------
    formulation : {"standard", "paper"}
    discrete : bool
        Restrict ``Ts`` and ``Th`` to multiples of 0.0625 in.
    """

    paper_value = 753.5014127
    THICKNESS_STEP = 0.0625

    def __init__(self, formulation: str = "standard", discrete: bool = False) -> None:
        self.formulation = _check_formulation(formulation)
        grid = np.arange(0, 1585) * self.THICKNESS_STEP
        name = (
            "pressure-vessel"
            + ("-discrete" if discrete else "")
            + ("-paper" if formulation == "paper" else "")
        )
        super().__init__(
            [0.0, 0.0, 10.0, 10.0],
            [99.0, 99.0, 200.0, 200.0],
            n_constraints=4,
            name=name,
            discrete={0: grid, 1: grid} if discrete else None,
            constraint_scale=[1.0, 1.0, 1_296_000.0, 240.0],
            x_opt=[0.8125, 0.4375, 42.0984456, 176.6365958]
            if discrete
            else [0.7781686, 0.3846492, 40.3196187, 200.0],
            f_opt=6059.714335 if discrete else 5885.3327736,
            variable_names=("Ts", "Th", "R", "L"),
        )
        self.penalty_x = np.array([0.0, 0.0, 40.3196187, 200.0])
        self.penalty_value = 753.5014127

    def _evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:
        ts, th, r, L = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
        f = 0.6224 * ts * r * L + 1.7781 * th * r**2 + 3.1661 * ts**2 * L + 19.84 * ts**2 * r
        G = np.column_stack(
            (
                -ts + 0.0193 * r,
                -th + 0.00954 * r,
                -np.pi * r**2 * L - (4.0 / 3.0) * np.pi * r**3 + 1_296_000.0,
                L - 240.0,
            )
        )
        return f, G


_ENGINEERING = {
    "three-bar-truss": lambda formulation: ThreeBarTruss(formulation),
    "i-beam": lambda formulation: IBeam(formulation),
    "speed-reducer": lambda formulation: SpeedReducer(formulation),
    "pressure-vessel": lambda formulation: PressureVessel(formulation),
    "pressure-vessel-discrete": lambda formulation: PressureVessel(formulation, discrete=True),
}

#: The four problems of the paper's Table 1, in its order.
TABLE1_PROBLEMS = ("three-bar-truss", "i-beam", "speed-reducer", "pressure-vessel")


def engineering_names() -> tuple[str, ...]:
    """Names accepted by :func:`engineering_problem`."""
    return tuple(_ENGINEERING)


def engineering_problem(name: str, formulation: str = "standard") -> EngineeringProblem:
    """An engineering problem by name (``"three-bar-truss"``, ``"i-beam"``, ...) and formulation.

    A name ending in ``-paper`` selects the paper's formulation.
    """
    key = str(name).lower()
    if key.endswith("-paper"):
        key, formulation = key[: -len("-paper")], "paper"
    if key not in _ENGINEERING:
        raise OptimizationError(
            f"unknown engineering problem {name!r}; choose one of {', '.join(_ENGINEERING)}"
        )
    return _ENGINEERING[key](_check_formulation(formulation))
