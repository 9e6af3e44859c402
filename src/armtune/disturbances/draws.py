"""The (plant, disturbance) draws of a robustness study: mass-mismatched plants and disturbance
realisations from seeds, and per-draw realisations stacked into one batch.

A draw is a plant (every link mass of the nominal model times a factor uniform in ``1 +- spread``,
:func:`~armtune.robot.mismatch.mass_mismatch_models`, then the caller's unmodelled friction) and a
realisation of a disturbance preset (:func:`~armtune.disturbances.make_disturbance`). Each comes
from its own seed, so the plants do not depend on the disturbance and the other way round.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from armtune.disturbances.presets import DisturbancePreset, make_disturbance
from armtune.disturbances.realisation import Disturbance
from armtune.robot.mismatch import mass_mismatch_models
from armtune.robot.model import RobotModel

__all__ = ["indexed_draw", "mismatch_draws", "stack"]


def mismatch_draws(
    nominal: RobotModel,
    mass_seeds: Sequence[int | np.random.SeedSequence] | np.random.SeedSequence,
    disturbance_seed: np.random.SeedSequence,
    *,
    spread: float,
    preset: str | DisturbancePreset,
    T: int,
    dt: float,
    count: int | None = None,
    finish: Callable[[RobotModel], RobotModel] | None = None,
) -> tuple[tuple[RobotModel, ...], Disturbance]:
    """Mass-mismatched plants and one disturbance realisation per plant.

    Parameters
    ----------
    nominal : RobotModel
        The model the plants are drawn around (``n`` joints).
    mass_seeds : sequence of int or SeedSequence; or one SeedSequence
        One seed per plant, or one SeedSequence spawned into ``count`` (as
        :func:`~armtune.robot.mismatch.mass_mismatch_models` takes them).
    disturbance_seed : numpy.random.SeedSequence
        Seed of the generator the realisations are drawn from, one after another.
    spread : float
        Half-width of every mass factor's range (0.1: +-10 %).
    preset : str or DisturbancePreset
        The disturbance (:data:`~armtune.disturbances.PRESETS`).
    T : int
        Samples of each realisation.
    dt : float
        Control period [s].
    count : int, optional
        Number of plants when ``mass_seeds`` is one SeedSequence.
    finish : callable, optional
        Applied to every drawn plant (the unmodelled friction of the scenario's plant).

    Returns
    -------
    plants : tuple of RobotModel, length P
    disturbance : Disturbance
        Batch axis ``P``: realisation ``p`` belongs to plant ``p``.
    """
    plants = mass_mismatch_models(nominal, mass_seeds, spread=spread, count=count)
    if finish is not None:
        plants = [finish(p) for p in plants]
    dist = make_disturbance(
        preset, T=T, n=nominal.n, dt=dt, rng=np.random.default_rng(disturbance_seed), batch=len(plants)
    )
    return tuple(plants), dist


def indexed_draw(
    nominal: RobotModel,
    seed: int,
    k: int,
    *,
    spread: float,
    preset: str | DisturbancePreset,
    T: int,
    dt: float,
    finish: Callable[[RobotModel], RobotModel] | None = None,
) -> tuple[RobotModel, Disturbance]:
    """Draw ``k`` of a study seeded by ``seed``: its plant and its disturbance realisation.

    ``SeedSequence(seed).spawn(N)[k]`` (for any ``N > k``: the draw depends on its index only) spawns
    two children, the mass mismatch's and the disturbance's (:func:`mismatch_draws` with one plant).

    Parameters
    ----------
    nominal, spread, preset, T, dt, finish
        As in :func:`mismatch_draws`.
    seed : int
        The study's root seed.
    k : int
        The draw's index (>= 0).

    Returns
    -------
    plant : RobotModel
    disturbance : Disturbance
        Batch axis 1.
    """
    mass, dist = np.random.SeedSequence(seed, spawn_key=(int(k),)).spawn(2)
    (plant,), d = mismatch_draws(
        nominal, [mass], dist, spread=spread, preset=preset, T=T, dt=dt, finish=finish
    )
    return plant, d


def stack(parts: Sequence[Disturbance]) -> Disturbance:
    """One batch from per-candidate realisations (the layout of ``make_disturbance(batch=B)``).

    Parameters
    ----------
    parts : sequence of Disturbance
        Each with the same ``T``, ``n``, ``dt`` and quantisation steps; the first one's steps and
        label are kept.

    Returns
    -------
    Disturbance
        Batch axis the sum of the parts' batch axes, in order.
    """
    first = parts[0]
    return Disturbance(
        wrench=np.concatenate([p.wrench for p in parts]),
        q_noise=np.concatenate([p.q_noise for p in parts]),
        qd_noise=np.concatenate([p.qd_noise for p in parts]),
        q_quantum=first.q_quantum,
        qd_quantum=first.qd_quantum,
        dt=first.dt,
        label=first.label,
    )
