"""Tuning a controller's gains on a scenario: the search space and cost, the one candidate evaluator,
single-objective tuning, robust tuning over plant and disturbance draws, the velocity filter as a design
variable, Pareto fronts and cost landscapes.
"""

from armtune.tuning.cost_landscape import (
    Landscape,
    landscape,
)
from armtune.tuning.evaluator import UNSIMULATED, CandidateEvaluator, Evaluation
from armtune.tuning.pareto import (
    UNITS,
    ParetoProgress,
    ParetoResult,
    VectorLog,
    knee_index,
    non_dominated,
    objective_label,
    pareto_search,
    tune_pareto,
)
from armtune.tuning.problem import (
    COST_METRICS,
    DEFAULT_ALGORITHM,
    DEFAULT_REQUIREMENTS,
    META_PARTS,
    Cost,
    EvaluationLog,
    GainSpace,
    TuningProblem,
    TuningResult,
    checkpoint_meta,
    meta_difference,
    tune,
)
from armtune.tuning.robust import (
    RISKS,
    Robustness,
    RobustScenario,
    risk_measure,
    tail_weights,
)
from armtune.tuning.velocity_filter import FilterDesign

__all__ = [
    "COST_METRICS",
    "DEFAULT_ALGORITHM",
    "DEFAULT_REQUIREMENTS",
    "META_PARTS",
    "RISKS",
    "UNITS",
    "UNSIMULATED",
    "CandidateEvaluator",
    "Cost",
    "Evaluation",
    "EvaluationLog",
    "FilterDesign",
    "GainSpace",
    "Landscape",
    "ParetoProgress",
    "ParetoResult",
    "RobustScenario",
    "Robustness",
    "TuningProblem",
    "TuningResult",
    "VectorLog",
    "checkpoint_meta",
    "knee_index",
    "landscape",
    "meta_difference",
    "non_dominated",
    "objective_label",
    "pareto_search",
    "risk_measure",
    "tail_weights",
    "tune",
    "tune_pareto",
]
