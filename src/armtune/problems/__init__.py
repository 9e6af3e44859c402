"""Test problems for the optimisers: the paper's four engineering designs and classic benchmarks.

:func:`get_problem` resolves any name: an engineering problem (``"pressure-vessel"``,
``"i-beam-paper"``, ...) or a benchmark function (``"rastrigin"``, ``"shifted-sphere"``, ...).
"""

from __future__ import annotations

from armtune.errors import OptimizationError
from armtune.optim.problem import Problem
from armtune.problems.engineering import (
    TABLE1_PROBLEMS,
    EngineeringProblem,
    IBeam,
    PressureVessel,
    SpeedReducer,
    ThreeBarTruss,
    engineering_names,
    engineering_problem,
)
from armtune.problems.functions import BenchmarkFunction, benchmark_function, function_names


def problem_names() -> tuple[str, ...]:
    """Every name :func:`get_problem` accepts (engineering, ``-paper`` forms, benchmarks, shifted)."""
    eng = engineering_names()
    fns = function_names()
    return (*eng, *(f"{n}-paper" for n in eng), *fns, *(f"shifted-{n}" for n in fns))


def get_problem(name: str, *, formulation: str = "standard", dim: int = 30) -> Problem:
    """A problem by name.

    Parameters
    ----------
    name : str
        See :func:`problem_names`.
    formulation : {"standard", "paper"}
        For the engineering problems.
    dim : int
        For the benchmark functions.
    """
    key = str(name).lower()
    base = key[: -len("-paper")] if key.endswith("-paper") else key
    if base in engineering_names():
        return engineering_problem(key, formulation)
    plain = key[len("shifted-") :] if key.startswith("shifted-") else key
    if plain in function_names():
        return benchmark_function(key, dim)
    raise OptimizationError(
        f"unknown problem {name!r}; engineering: {', '.join(engineering_names())}; "
        f"benchmarks: {', '.join(function_names())} (also shifted-<name>)"
    )


__all__ = [
    "TABLE1_PROBLEMS",
    "BenchmarkFunction",
    "EngineeringProblem",
    "IBeam",
    "PressureVessel",
    "SpeedReducer",
    "ThreeBarTruss",
    "benchmark_function",
    "engineering_names",
    "engineering_problem",
    "function_names",
    "get_problem",
    "problem_names",
]
