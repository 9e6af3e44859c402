"""Experiments that reproduce the paper's tables and figures, each a thin, versioned layer over the library.

``table1`` (``table1-v3``): the optimisers on the four engineering problems (the paper's Table 1); v3 runs
CMA-ES on the ``cmaes`` package's rules with pycma's step-size rate (``table1-v2``, still accepted in a
file, the package's own; v1's pycma engine is the algorithm ``cmaes-pycma``).
``table4`` (``table4-v1``): PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle (Table 4, Figs. 8-13).
``table4-v2``: Table 4 on a realistic loop, with the best fixed PD, the equivalent PDs, the cost
landscape, the stability margins and the paper's plant.
``ilc`` (``ilc-v1``): iterative learning (eq. 17) over repeated trials of the circle.
``montecarlo`` (``montecarlo-v1``): Table 4's controllers over disturbance and mass-mismatch draws.
``montecarlo-v2``: the realistic loop's PD, fuzzy-PD, tuned and deployable controllers over the same
draws, with each draw's worst margins and the probability of meeting the requirements.
``tuners`` (``tuners-v1``): every optimiser on Table 4's tuning problem at equal simulation budgets.

:mod:`~armtune.experiments.registry` holds the versioned ids and the shipped TOML configs (validated by
:mod:`~armtune.experiments.schema`); :mod:`~armtune.results.runner` runs them into results folders
(``armtune run``, ``armtune reproduce``) with the headline tables of :mod:`~armtune.results.summary`.
"""
