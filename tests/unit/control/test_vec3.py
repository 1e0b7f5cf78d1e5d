"""The float 3-vector, 3x3 and quaternion helpers (``control.vec3``) against numpy and MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pushlab.control import vec3

RNG = np.random.default_rng(11)


def _unit_quat() -> np.ndarray:
    q = RNG.normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize("_", range(20))
def test_the_products_are_numpys_to_rounding(_):
    a, b = RNG.normal(size=(3, 3)), RNG.normal(size=(3, 3))
    u, v = RNG.normal(size=3), RNG.normal(size=3)
    a9, b9 = tuple(a.ravel().tolist()), tuple(b.ravel().tolist())
    assert np.allclose(vec3.mat_vec(a9, u), a @ u, rtol=0.0, atol=1e-14)
    assert np.allclose(vec3.mat_t_vec(a9, u), a.T @ u, rtol=0.0, atol=1e-14)
    assert np.allclose(vec3.mat_mul(a9, b9), (a @ b).ravel(), rtol=0.0, atol=1e-14)
    assert np.allclose(vec3.cross(u, v), np.cross(u, v), rtol=0.0, atol=1e-14)
    assert vec3.add(u, v) == tuple((u + v).tolist()) and vec3.sub(u, v) == tuple((u - v).tolist())


@pytest.mark.parametrize("_", range(20))
def test_the_quaternion_helpers_are_mujocos_to_rounding(_):
    q, v, omega = _unit_quat(), RNG.normal(size=3), RNG.normal(0.0, 3.0, 3)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, q)
    assert np.allclose(vec3.quat_to_mat(q), mat, rtol=0.0, atol=1e-14)
    rotated = np.empty(3)
    mujoco.mju_rotVecQuat(rotated, v, q)
    assert np.allclose(vec3.quat_rotate(q, v), rotated, rtol=0.0, atol=1e-14)
    turned = q.copy()
    mujoco.mju_quatIntegrate(turned, omega, 1e-3)
    mujoco.mju_normalize4(turned)
    assert np.allclose(vec3.quat_integrate(q, omega, 1e-3), turned, rtol=0.0, atol=1e-14)
    assert vec3.quat_integrate(q, (0.0, 0.0, 0.0), 1e-3) == pytest.approx(tuple(q), abs=1e-15)
