"""Reference dynamics against independent evidence: MuJoCo, physical laws, closed loops of ID/FD."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from armtune.robot import (
    bias,
    coriolis_matrix,
    fk,
    forward_dynamics,
    gravity,
    inverse_dynamics,
    jacobian,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    to_mjcf,
)

from ..helpers import random_arm, random_states


def _mujoco(robot):
    model = mujoco.MjModel.from_xml_string(to_mjcf(robot, zero_friction=True))
    return model, mujoco.MjData(model)


def _mujoco_terms(model, data, q, qd):
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy()


@pytest.mark.parametrize("which", ["xarm6", "random"])
def test_agrees_with_mujoco_at_50_states(arm, rng, which):
    robot = arm if which == "xarm6" else random_arm(rng).rigid_body_only()
    model, data = _mujoco(robot)
    worst = {"M": 0.0, "bias": 0.0, "G": 0.0, "fk": 0.0}
    for q, qd, _ in random_states(robot, rng, 50):
        M, b = _mujoco_terms(model, data, q, qd)
        _, G = _mujoco_terms(model, data, q, np.zeros(robot.n))
        worst["M"] = max(worst["M"], np.max(np.abs(M - mass_matrix(robot, q))))
        worst["bias"] = max(worst["bias"], np.max(np.abs(b - bias(robot, q, qd))))
        worst["G"] = max(worst["G"], np.max(np.abs(G - gravity(robot, q))))
        site = data.site("flange")
        T = fk(robot, q)
        worst["fk"] = max(
            worst["fk"],
            np.max(np.abs(site.xpos - T[:3, 3])),
            np.max(np.abs(site.xmat.reshape(3, 3) - T[:3, :3])),
        )
    assert max(worst.values()) < 1e-9, worst


def test_flange_wrench_enters_as_jacobian_transpose(arm, rng):
    model, data = _mujoco(arm)
    body = model.body("link6").id
    for q, qd, qdd in random_states(arm, rng, 10):
        F = rng.normal(0.0, 10.0, 6)
        J = jacobian(arm, q)
        tau = rng.normal(0.0, 5.0, 6)
        np.testing.assert_allclose(
            forward_dynamics(arm, q, qd, tau, F), forward_dynamics(arm, q, qd, tau + J.T @ F), atol=1e-9
        )
        np.testing.assert_allclose(
            inverse_dynamics(arm, q, qd, qdd, F), inverse_dynamics(arm, q, qd, qdd) - J.T @ F, atol=1e-9
        )
        # MuJoCo's own Jacobian maps the same wrench, applied at the flange point, to joint torques
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        qfrc = np.zeros(model.nv)
        mujoco.mj_applyFT(model, data, F[:3].copy(), F[3:].copy(), fk(arm, q)[:3, 3].copy(), body, qfrc)
        np.testing.assert_allclose(qfrc, J.T @ F, atol=1e-9)


def test_mass_matrix_symmetric_positive_definite(arm, rng):
    for q, _, _ in random_states(arm, rng, 50):
        M = mass_matrix(arm, q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 1e-6


def test_mdot_minus_2c_is_skew(arm, rng):
    h = 1e-6
    for q, qd, _ in random_states(arm, rng, 20):
        Mdot = (mass_matrix(arm, q + h * qd) - mass_matrix(arm, q - h * qd)) / (2 * h)
        N = Mdot - 2.0 * coriolis_matrix(arm, q, qd)
        scale = np.max(np.abs(Mdot)) + 1.0
        for _ in range(5):
            x = rng.normal(size=6)
            assert abs(x @ N @ x) < 1e-7 * scale
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7 * scale)
        np.testing.assert_allclose(
            coriolis_matrix(arm, q, qd) @ qd + gravity(arm, q), bias(arm, q, qd), atol=1e-11
        )


def test_inverse_of_forward_dynamics(arm, rng):
    for q, qd, _ in random_states(arm, rng, 50):
        tau = rng.normal(0.0, 10.0, 6)
        F = rng.normal(0.0, 5.0, 6)
        qdd = forward_dynamics(arm, q, qd, tau)
        np.testing.assert_allclose(inverse_dynamics(arm, q, qd, qdd), tau, atol=1e-9)
        qdd = forward_dynamics(arm, q, qd, tau, F)
        np.testing.assert_allclose(inverse_dynamics(arm, q, qd, qdd, F), tau, atol=1e-9)


def test_energy_conserved_in_free_motion(arm):
    """Zero torque, no friction, gravity on: RK4 at 0.1 ms keeps total energy within 1e-6 J over 1 s."""
    dt, steps = 1e-4, 10_000
    q = np.array([0.2, -0.4, -0.9, 0.5, 1.0, -0.3])
    v = np.array([0.5, -0.3, 0.4, 1.0, -0.8, 1.5])
    zero = np.zeros(6)

    def f(q, v):
        return v, forward_dynamics(arm, q, v, zero)

    def energy(q, v):
        return kinetic_energy(arm, q, v) + potential_energy(arm, q)

    e0 = energy(q, v)
    drift = 0.0
    for k in range(steps):
        k1q, k1v = f(q, v)
        k2q, k2v = f(q + 0.5 * dt * k1q, v + 0.5 * dt * k1v)
        k3q, k3v = f(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v)
        k4q, k4v = f(q + dt * k3q, v + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if k % 1000 == 999:
            drift = max(drift, abs(energy(q, v) - e0))
    assert drift < 1e-6
    assert np.max(np.abs(q - [0.2, -0.4, -0.9, 0.5, 1.0, -0.3])) > 0.1  # it really moved


def test_potential_energy_gradient_is_gravity(arm, rng):
    h = 1e-6
    for q, _, _ in random_states(arm, rng, 10):
        grad = [
            (potential_energy(arm, q + h * e) - potential_energy(arm, q - h * e)) / (2 * h) for e in np.eye(6)
        ]
        np.testing.assert_allclose(grad, gravity(arm, q), atol=1e-7)
