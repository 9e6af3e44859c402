"""Population-based optimisers and the machinery to compare them fairly.

``optim`` imports nothing from the robot, the controllers or the simulator: the optimisers are validated
on :mod:`armtune.problems` before any robot moves.

Main entry points: :func:`minimize` (``minimize(problem, "idbo", rng=rng, max_evals=15000)``),
:class:`Problem` / :class:`FunctionProblem`, the constraint handling strategies, :func:`get_algorithm`
and :func:`algorithm_names`, and :mod:`armtune.optim.stats` for repeated runs and tests.

Registered algorithms: the paper's ``idbo`` (and its ablations ``idbo-gps-only``, ``idbo-sine-only``,
``idbo-classical-gps``), ``idbo-tuning`` (the tuning default: classical prime, shifted good point set,
translation-invariant regions; :mod:`armtune.optim.dbo`), ``dbo``, ``dbo-reference``, ``gwo``, ``bka``,
``pso``, ``de`` and ``cmaes`` (with ``step_size="cmaes"`` table1-v2's engine; ``cmaes-pycma``,
table1-v1's) in :mod:`armtune.optim.baselines`, and for expensive low-budget tuning ``random``
(:mod:`armtune.optim.random_search`), ``tpe`` and ``gp`` (:mod:`armtune.optim.bayes`). A good-point-set
start with constant or equal columns warns with :class:`GoodPointSetWarning`.
"""

from armtune.optim.base import (
    Algorithm,
    Evaluator,
    IterationInfo,
    RunContext,
    algorithm_names,
    get_algorithm,
    minimize,
    register,
)
from armtune.optim.init import GoodPointSetWarning
from armtune.optim.problem import (
    ConstraintHandling,
    DeathPenalty,
    FeasibilityRules,
    FunctionProblem,
    Problem,
    StaticPenalty,
    get_handling,
    paper_penalty,
)
from armtune.optim.result import History, Result
from armtune.optim.termination import Horizon, Termination

__all__ = [
    "Algorithm",
    "ConstraintHandling",
    "DeathPenalty",
    "Evaluator",
    "FeasibilityRules",
    "FunctionProblem",
    "GoodPointSetWarning",
    "History",
    "Horizon",
    "IterationInfo",
    "Problem",
    "Result",
    "RunContext",
    "StaticPenalty",
    "Termination",
    "algorithm_names",
    "get_algorithm",
    "get_handling",
    "minimize",
    "paper_penalty",
    "register",
]
