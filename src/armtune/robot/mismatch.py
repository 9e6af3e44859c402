"""Model mismatch: the "true plant" :class:`~armtune.robot.RobotModel` made from a nominal one.

:class:`ModelMismatch` scales masses and inertias, shifts centres of mass, merges a payload into the
last link (:func:`merge_payload`) and adds armature, viscous and Coulomb friction; the result is a
validated model. :func:`random_mass_mismatch` and :func:`mass_mismatch_models` draw seeded
Monte-Carlo families of them. A map from model to model, next to the model it maps (it is not a
signal of the closed loop, unlike :mod:`armtune.disturbances`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from armtune.disturbances._checks import _check_float, _check_int, _check_rng, _check_vector, _vector
from armtune.errors import DisturbanceError
from armtune.robot.model import RobotModel, check_inertia

__all__ = ["ModelMismatch", "mass_mismatch_models", "merge_payload", "random_mass_mismatch"]


def _shift_matrix(d: np.ndarray) -> np.ndarray:
    """``|d|^2 I - d d^T``: the parallel-axis term per unit mass."""
    return float(d @ d) * np.eye(3) - np.outer(d, d)


def merge_payload(
    robot: RobotModel,
    mass: float,
    com: np.ndarray,
    inertia: np.ndarray | None = None,
) -> RobotModel:
    """The robot carrying a rigid payload fixed to its flange, merged into the last link.

    The combined body has mass ``m = m_l + m_p``, centre of mass
    ``c = (m_l c_l + m_p c_p) / m`` and inertia about ``c``
    ``I = I_l + m_l S(c_l - c) + R I_p R^T + m_p S(c_p - c)`` with ``S(d) = |d|^2 I - d d^T``
    (parallel-axis theorem), where ``c_p = R p + t`` is the payload's centre of mass in the last
    link's frame, ``(R, t)`` the flange pose in that frame.

    Parameters
    ----------
    robot : RobotModel
        The arm; the payload is added to the last link of a copy of it.
    mass : float
        Payload mass [kg] (0 returns an equal copy).
    com : ndarray, shape (3,)
        Payload centre of mass in the flange frame [m].
    inertia : ndarray, shape (3, 3), optional
        Payload inertia about its centre of mass, flange axes [kg m^2]; ``None`` for a point mass.

    Returns
    -------
    RobotModel
        A validated copy; its ``source`` records the payload.
    """
    m_p = _check_float(mass, "payload mass", unit="kg")
    c_f = np.asarray(com, dtype=float)
    if c_f.shape != (3,) or not np.all(np.isfinite(c_f)):
        raise DisturbanceError(f"payload com must be a finite 3-vector in the flange frame [m], got {com!r}")
    I_p = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=float)
    if I_p.shape != (3, 3) or not np.all(np.isfinite(I_p)):
        raise DisturbanceError(f"payload inertia must be a finite 3x3 matrix [kg m^2], got shape {I_p.shape}")
    if np.any(I_p):
        try:
            check_inertia(I_p + 1e-12 * np.trace(I_p) * np.eye(3), "payload inertia")
        except ValueError as exc:
            raise DisturbanceError(str(exc)) from None
    if m_p == 0.0:
        return robot.replace()
    i = robot.n - 1
    R, t = robot.flange[:3, :3], robot.flange[:3, 3]
    m_l, c_l, I_l = robot.masses[i], robot.coms[i], robot.inertias[i]
    c_p = R @ c_f + t
    m = m_l + m_p
    c = (m_l * c_l + m_p * c_p) / m
    I = I_l + m_l * _shift_matrix(c_l - c) + R @ I_p @ R.T + m_p * _shift_matrix(c_p - c)
    I = 0.5 * (I + I.T)
    masses, coms, inertias = robot.masses.copy(), robot.coms.copy(), robot.inertias.copy()
    masses[i], coms[i], inertias[i] = m, c, I
    note = (
        f"payload {m_p:g} kg at {np.array2string(c_f, precision=4)} m (flange frame) merged into link {i + 1}"
    )
    return robot.replace(masses=masses, coms=coms, inertias=inertias, source=_append(robot.source, note))


def _append(source: str, note: str) -> str:
    return f"{source}; {note}" if source else note


@dataclass(frozen=True, kw_only=True)
class ModelMismatch:
    """How the true plant differs from a nominal model; :meth:`apply` builds the plant.

    Applied in this order: mass scaling (each link's inertia tensor scaled with its mass, a uniform
    density change of the same shape; centres of mass unchanged), centre-of-mass shifts (the mass
    distribution moved rigidly, inertia about the centre of mass unchanged), the payload
    (:func:`merge_payload`, not scaled), then armature and friction, which *replace* the nominal
    values where given.

    Attributes
    ----------
    mass_scale : float or ndarray, shape (n,)
        Factor on each link's mass and inertia (positive).
    com_shift : ndarray, shape (n, 3), optional
        Added to each link's centre of mass, link frame [m].
    payload_mass : float
        Payload at the flange [kg].
    payload_com : ndarray, shape (3,)
        Payload centre of mass in the flange frame [m].
    payload_inertia : ndarray, shape (3, 3), optional
        Payload inertia about its centre of mass, flange axes [kg m^2]; ``None``: a point mass.
    armature : float or ndarray, shape (n,), optional
        True rotor inertia reflected through the gears [kg m^2].
    viscous : float or ndarray, shape (n,), optional
        True viscous friction [N m s/rad].
    coulomb : float or ndarray, shape (n,), optional
        True Coulomb friction [N m].
    """

    mass_scale: float | np.ndarray = 1.0
    com_shift: np.ndarray | None = None
    payload_mass: float = 0.0
    payload_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    payload_inertia: np.ndarray | None = None
    armature: float | np.ndarray | None = None
    viscous: float | np.ndarray | None = None
    coulomb: float | np.ndarray | None = None

    def apply(self, nominal: RobotModel) -> RobotModel:
        """The true plant: ``nominal`` with this mismatch, a validated :class:`RobotModel`."""
        if not isinstance(nominal, RobotModel):
            raise DisturbanceError(f"nominal must be a RobotModel, got {type(nominal).__name__}")
        n = nominal.n
        scale = _check_vector(self.mass_scale, "mass_scale", n, "-", positive=True)
        masses = nominal.masses * scale
        inertias = nominal.inertias * scale[:, None, None]
        coms = nominal.coms.copy()
        if self.com_shift is not None:
            shift = np.asarray(self.com_shift, dtype=float)
            if shift.shape != (n, 3) or not np.all(np.isfinite(shift)):
                raise DisturbanceError(f"com_shift must be finite with shape ({n}, 3) [m], got {shift.shape}")
            coms = coms + shift
        changes: dict[str, object] = {"masses": masses, "coms": coms, "inertias": inertias}
        for key, unit in (("armature", "kg m^2"), ("viscous", "N m s/rad"), ("coulomb", "N m")):
            value = getattr(self, key)
            if value is not None:
                changes[key] = _check_vector(value, key, n, unit)
        changes["source"] = _append(nominal.source, f"true plant: {self.describe()}")
        plant = nominal.replace(**changes)
        if self.payload_mass:
            plant = merge_payload(plant, self.payload_mass, self.payload_com, self.payload_inertia)
        return plant

    def describe(self) -> str:
        """One line naming the parts that differ from the nominal model."""
        parts = []
        s = np.atleast_1d(np.asarray(self.mass_scale, dtype=float))
        if np.any(s != 1.0):
            parts.append("mass x " + _vector(s))
        if self.com_shift is not None and np.any(np.asarray(self.com_shift)):
            parts.append(f"CoM shifted (max {float(np.max(np.abs(self.com_shift))):.3g} m)")
        if self.payload_mass:
            parts.append(f"payload {float(self.payload_mass):g} kg")
        for key in ("armature", "viscous", "coulomb"):
            value = getattr(self, key)
            if value is not None:
                parts.append(f"{key} = " + _vector(np.atleast_1d(np.asarray(value, dtype=float))))
        return ", ".join(parts) if parts else "no mismatch"


def random_mass_mismatch(
    rng: np.random.Generator, n: int, *, spread: float = 0.1, base: ModelMismatch | None = None
) -> ModelMismatch:
    """A mass mismatch with each link's factor uniform in ``[1 - spread, 1 + spread]``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws ``n`` uniforms.
    n : int
        Number of links.
    spread : float
        Half-width of the factor's range, in ``[0, 1)`` (0.1: the "+-10 % mass mismatch").
    base : ModelMismatch, optional
        Other mismatch parts (payload, friction) to keep; its mass scale is multiplied in.
    """
    rng = _check_rng(rng)
    n = _check_int(n, "n", 1)
    spread = _check_float(spread, "spread")
    if spread >= 1.0:
        raise DisturbanceError(f"spread must be below 1 so that masses stay positive, got {spread}")
    factors = rng.uniform(1.0 - spread, 1.0 + spread, n)
    base = ModelMismatch() if base is None else base
    scale = _check_vector(base.mass_scale, "base.mass_scale", n, "-", positive=True) * factors
    return replace(base, mass_scale=scale)


_SEED_TYPES = (int, np.integer, np.random.SeedSequence, np.random.Generator)


def mass_mismatch_models(
    nominal: RobotModel,
    seeds: Sequence[int | np.random.SeedSequence | np.random.Generator] | np.random.SeedSequence,
    *,
    spread: float = 0.1,
    base: ModelMismatch | None = None,
    count: int | None = None,
) -> list[RobotModel]:
    """Monte-Carlo family of true plants with random +-``spread`` mass mismatch, one per seed.

    Seed ``s`` gives the plant of ``random_mass_mismatch(numpy.random.default_rng(s), n)``, so a
    plant depends on its own seed only, not on its position in the list.

    Parameters
    ----------
    nominal : RobotModel
        The model the controllers are designed on; each plant is a copy with its masses changed.
    seeds : sequence of int, SeedSequence or Generator; or one SeedSequence
        One entry per plant. A single :class:`numpy.random.SeedSequence` with ``count`` gives
        ``seeds.spawn(count)``.
    spread : float
        Half-width of the mass factor's range (0.1: +-10 %).
    base : ModelMismatch, optional
        Further mismatch shared by all plants (payload, friction, armature).
    count : int, optional
        Number of plants when ``seeds`` is one SeedSequence.

    Returns
    -------
    list of RobotModel
    """
    if isinstance(seeds, np.random.SeedSequence):
        if count is None:
            raise DisturbanceError("give count= with a single SeedSequence (how many plants to spawn)")
        seeds = seeds.spawn(_check_int(count, "count", 1))
    elif count is not None:
        raise DisturbanceError("count= only applies to a single SeedSequence; the list sets the count")
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(
            s, (int, np.integer, np.random.SeedSequence, np.random.Generator)
        ):
            raise DisturbanceError(f"each seed must be an int, SeedSequence or Generator, got {s!r}")
        gen = s if isinstance(s, np.random.Generator) else np.random.default_rng(s)
        out.append(random_mass_mismatch(gen, nominal.n, spread=spread, base=base).apply(nominal))
    return out
