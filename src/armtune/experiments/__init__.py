"""Experiments that reproduce the paper's tables and figures, each a thin, versioned layer over the library.

Each module declares one experiment's config model (its TOML file, validated by
:mod:`~armtune.experiments.schema`) and its run: ``table1`` (the optimisers on the engineering
problems), ``table4`` and its realistic-loop versions ``table4_v2`` and ``table4_v3``, ``ilc``
(iterative learning, eq. 17), ``montecarlo`` and ``montecarlo_v2`` (the controllers over disturbance
and mass-mismatch draws), ``tuners`` (every optimiser on Table 4's tuning problem).
:mod:`~armtune.experiments.registry` holds their versioned ids and shipped configs (``armtune config
list``); :mod:`~armtune.results.runner` runs them into results folders (``armtune run``, ``armtune
reproduce``) with the headline tables of :mod:`~armtune.results.summary`.
"""
