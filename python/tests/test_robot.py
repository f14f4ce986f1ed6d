"""telerehab.robot: the models' identities from Python, mirroring core/src/robot."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab
from telerehab import robot

DOF = {"planar2": 2, "phantom3": 3, "phantom3_locked": 2, "handle1": 1}


@pytest.mark.parametrize("device", robot.DEVICES)
def test_regressor_times_parameters_is_inverse_dynamics(device: str) -> None:
    rng = np.random.default_rng(4)
    n = DOF[device]
    delta = robot.parameters(device, q3=0.2)
    for _ in range(20):
        q = rng.uniform(-0.8, 0.8, n)
        qd, xi1, xi2 = (rng.uniform(-2, 2, n) for _ in range(3))
        r = robot.regressor(device, q, qd, xi1, xi2, q3=0.2)
        assert r.shape == (n, delta.size)
        # Joint-space identity evaluated two ways must agree for the acceleration part.
        r0 = robot.regressor(device, q, np.zeros(n), xi1, np.zeros(n), q3=0.2)
        rg = robot.regressor(device, q, np.zeros(n), np.zeros(n), np.zeros(n), q3=0.2)
        m = robot.mass_matrix(device, q, q3=0.2)
        np.testing.assert_allclose((r0 - rg) @ delta, m @ xi1, rtol=1e-9, atol=1e-12)
        assert np.all(np.isfinite(r @ delta))


def test_planar2_matches_seed_004_kinematics() -> None:
    q = np.array([0.2, -0.5])
    l1, l2 = 0.254, 0.2667
    x = robot.fk("planar2", q)
    expected = [-l1 * np.sin(q[0]) + l2 * np.cos(q.sum()), l1 * np.cos(q[0]) + l2 * np.sin(q.sum())]
    np.testing.assert_allclose(x, expected, atol=1e-15)
    j = robot.jacobian("planar2", q)
    h = 1e-6
    fd = np.column_stack(
        [(robot.fk("planar2", q + h * e) - robot.fk("planar2", q - h * e)) / (2 * h) for e in np.eye(2)]
    )
    np.testing.assert_allclose(j, fd, atol=1e-8)
    m = robot.mass_matrix("planar2", q)
    assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)


def test_cartesian_mass_and_singularity() -> None:
    q = np.array([0.1, 0.3])
    j = robot.jacobian("planar2", q)
    m = robot.mass_matrix("planar2", q)
    jinv = np.linalg.inv(j)
    np.testing.assert_allclose(robot.cartesian_mass_matrix("planar2", q), jinv.T @ m @ jinv, rtol=1e-9)
    with pytest.raises(robot.SingularConfigurationError):
        robot.cartesian_mass_matrix("planar2", [0.1, np.pi / 2])
    assert issubclass(robot.SingularConfigurationError, telerehab.TelerehabError)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError):
        robot.fk("planar2", [0.1, 0.2, 0.3])
    with pytest.raises(telerehab.ConfigError):
        robot.fk("no_such_robot", [0.0])


def test_locked_joint_out_of_range_is_a_config_error_naming_it() -> None:
    with pytest.raises(telerehab.ConfigError) as e:
        robot.fk("phantom3_locked", [0.0, 0.0], q3=10.0)
    assert e.value.key == "q3_locked"
    assert not isinstance(e.value, telerehab.ModelError)


def test_devices_come_from_the_extension() -> None:
    assert robot.DEVICES == ("planar2", "phantom3", "phantom3_locked", "handle1")
    with pytest.raises(telerehab.ConfigError) as e:
        robot.fk("no_such_robot", [0.0])
    assert e.value.key == "device"
    assert all(d in str(e.value) for d in robot.DEVICES)
    # The cached models give the same answers on every call.
    q = np.array([0.1, 0.2])
    np.testing.assert_array_equal(robot.mass_matrix("planar2", q), robot.mass_matrix("planar2", q))


def test_reproduce_mtdpc_htr() -> None:
    r = telerehab.reproduce("mtdpc-htr")
    assert r.accepted
    assert r.metrics["mean_abs_v"]["assistive"] > 3 * r.metrics["mean_abs_v"]["resistive"]
    assert r.metrics["bounded"]["controller_on"] is True
    assert r.metrics["diverged_or_saturated"]["controller_off"] is True
    assert r.metrics["max_force"] <= 30.0 + 1e-9
    assert r.traces["session"]["vx_p"].dtype == np.float64
