"""Model mismatch: the payload merge against Pinocchio, the parts and their order, seeded families."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from armtune.disturbances import (
    ModelMismatch,
    mass_mismatch_models,
    merge_payload,
    random_mass_mismatch,
)
from armtune.robot import inverse_dynamics, mass_matrix, xarm6
from armtune.robot.pinocchio import build_pinocchio

from ..helpers import random_arm, random_states

T = 2001


def _pinocchio_with_payload(robot, mass, com, inertia):
    """The nominal chain with the payload as a separate body on the last joint (independent path)."""
    model = build_pinocchio(robot)
    jid = model.njoints - 1
    flange = pin.SE3(robot.flange[:3, :3].copy(), robot.flange[:3, 3].copy())
    model.appendBodyToJoint(
        jid, pin.Inertia(mass, np.asarray(com, float), np.asarray(inertia, float)), flange
    )
    return model, model.createData()


def test_payload_merge_matches_pinocchio(rng):
    robot = random_arm(rng, n=5)
    mass, com = 1.3, np.array([0.02, -0.03, 0.08])
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    inertia = Q @ np.diag(rng.uniform(0.5, 1.0, 3) * 1e-3) @ Q.T  # a physical tensor, rotated
    plant = merge_payload(robot, mass, com, inertia)
    model, data = _pinocchio_with_payload(robot, mass, com, inertia)
    flange = pin.SE3(robot.flange[:3, :3].copy(), robot.flange[:3, 3].copy())
    combined = model.inertias[model.njoints - 1]
    assert plant.masses[-1] == pytest.approx(combined.mass, rel=1e-14)
    np.testing.assert_allclose(plant.coms[-1], combined.lever, rtol=0, atol=1e-15)
    np.testing.assert_allclose(plant.inertias[-1], combined.inertia, rtol=0, atol=1e-15)
    summed = pin.Inertia(robot.masses[-1], robot.coms[-1].copy(), robot.inertias[-1].copy()) + flange.act(
        pin.Inertia(mass, com, inertia)
    )
    np.testing.assert_allclose(plant.inertias[-1], summed.inertia, rtol=0, atol=1e-15)
    for q, qd, qdd in random_states(robot, rng, 5):
        np.testing.assert_allclose(mass_matrix(plant, q), pin.crba(model, data, q), rtol=1e-12, atol=1e-13)
        tau = pin.rnea(model, data, q, qd, qdd)
        np.testing.assert_allclose(inverse_dynamics(plant, q, qd, qdd), tau, rtol=1e-12, atol=1e-12)
    assert "payload 1.3 kg" in plant.source
    np.testing.assert_array_equal(plant.masses[:-1], robot.masses[:-1])


def test_point_payload_by_hand():
    base = xarm6()
    robot = base.replace(
        masses=np.r_[base.masses[:-1], 1.0],
        coms=np.vstack([base.coms[:-1], np.zeros(3)]),
        inertias=np.concatenate([base.inertias[:-1], np.diag([1e-3, 2e-3, 3e-3])[None]]),
    )
    plant = merge_payload(robot, 1.0, [0.0, 0.0, 0.1])  # flange is the identity in link 6
    assert plant.masses[-1] == 2.0
    np.testing.assert_allclose(plant.coms[-1], [0.0, 0.0, 0.05], atol=1e-17)
    # two unit masses 0.05 m either side of the new centre: + 2 * 0.05^2 about x and y
    np.testing.assert_allclose(plant.inertias[-1], np.diag([1e-3 + 5e-3, 2e-3 + 5e-3, 3e-3]), atol=1e-17)
    assert merge_payload(robot, 0.0, [0.0, 0.0, 0.1]).masses[-1] == 1.0


def test_model_mismatch_parts_and_order():
    nominal = xarm6()
    scale = np.array([1.1, 0.9, 1.0, 1.05, 0.95, 1.2])
    shift = np.zeros((6, 3))
    shift[2] = [0.01, -0.02, 0.0]
    mm = ModelMismatch(
        mass_scale=scale,
        com_shift=shift,
        payload_mass=0.5,
        payload_com=[0.0, 0.0, 0.03],
        armature=0.05,
        viscous=[1.0, 1.0, 1.0, 0.5, 0.5, 0.2],
        coulomb=0.3,
    )
    plant = mm.apply(nominal)
    np.testing.assert_allclose(plant.masses[:5], nominal.masses[:5] * scale[:5], rtol=1e-15)
    assert plant.masses[5] == pytest.approx(nominal.masses[5] * 1.2 + 0.5, rel=1e-15)
    np.testing.assert_allclose(plant.inertias[:5], nominal.inertias[:5] * scale[:5, None, None], rtol=1e-15)
    np.testing.assert_allclose(plant.coms[:5], nominal.coms[:5] + shift[:5], rtol=0, atol=1e-17)
    expected = merge_payload(
        nominal.replace(masses=nominal.masses * scale, inertias=nominal.inertias * scale[:, None, None]),
        0.5,
        [0.0, 0.0, 0.03],
    )
    np.testing.assert_allclose(plant.inertias[5], expected.inertias[5], rtol=1e-14)
    np.testing.assert_array_equal(plant.armature, np.full(6, 0.05))
    np.testing.assert_array_equal(plant.viscous, [1.0, 1.0, 1.0, 0.5, 0.5, 0.2])
    np.testing.assert_array_equal(plant.coulomb, np.full(6, 0.3))
    assert "payload 0.5 kg" in mm.describe() and "true plant" in plant.source
    assert ModelMismatch().describe() == "no mismatch"
    same = ModelMismatch().apply(nominal)
    np.testing.assert_array_equal(same.inertias, nominal.inertias)


def test_random_mass_mismatch_is_bounded_and_reproducible():
    nominal = xarm6()
    plants = mass_mismatch_models(nominal, [1, 2, 3, 4])
    factors = np.array([p.masses / nominal.masses for p in plants])
    assert np.all(factors >= 0.9) and np.all(factors <= 1.1)
    for p, f in zip(plants, factors, strict=True):
        np.testing.assert_allclose(p.inertias, nominal.inertias * f[:, None, None], rtol=1e-15)
        np.testing.assert_array_equal(p.coms, nominal.coms)
    again = mass_mismatch_models(nominal, [3, 1])
    np.testing.assert_array_equal(again[0].masses, plants[2].masses)
    np.testing.assert_array_equal(again[1].masses, plants[0].masses)
    assert len({tuple(p.masses) for p in plants}) == 4
    expected = nominal.masses * np.random.default_rng(2).uniform(0.9, 1.1, 6)
    np.testing.assert_array_equal(plants[1].masses, expected)
    ss = mass_mismatch_models(nominal, np.random.SeedSequence(5), count=3)
    ss2 = mass_mismatch_models(nominal, np.random.SeedSequence(5).spawn(3))
    np.testing.assert_array_equal(ss[2].masses, ss2[2].masses)
    many = np.array([random_mass_mismatch(np.random.default_rng(s), 6).mass_scale for s in range(300)])
    assert many.min() >= 0.9 and many.max() <= 1.1 and abs(many.mean() - 1.0) < 0.005
    with_friction = mass_mismatch_models(nominal, [1], base=ModelMismatch(viscous=1.0, coulomb=1.0))[0]
    np.testing.assert_array_equal(with_friction.masses, plants[0].masses)
    np.testing.assert_array_equal(with_friction.viscous, np.ones(6))
