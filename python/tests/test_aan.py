"""The assist-as-needed controllers of [aan] from Python: conventions, faults, errors."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab


def _start(target: telerehab.CircleTarget) -> np.ndarray:
    """planar2 joint angles at the target's start point (Newton on telerehab.robot)."""
    x = target.frame(0.0)[:2]
    q = np.array([0.3, 0.2])
    for _ in range(50):
        j = telerehab.robot.jacobian("planar2", q)
        q = q + np.linalg.solve(j, x - telerehab.robot.fk("planar2", q))
    return q


def test_a_push_on_the_slave_handle_moves_the_deviation_with_the_push() -> None:
    # f_th = -F_h: the therapist pushes the slave's handle toward +x with 1 N; in steady state
    # the model's deviation is alpha_f / k = 10 mm toward +x (Cartesian mapping).
    target = telerehab.CircleTarget(speed=0.0)
    master = telerehab.AanMaster(k=400.0, c=40.0, m=1.0, alpha_f=4.0)
    slave = telerehab.AanSlave()
    frame = target.frame(0.0)
    q = _start(target)
    z = np.zeros(3)
    for _ in range(4000):
        out = slave.step(z, z, np.array([1.0, 0.0, 0.0]), np.zeros(8), frame)
        f_th = out[3:5]
        master.step(q, np.zeros(2), np.zeros(2), f_th, frame)
    np.testing.assert_allclose(f_th, [-1.0, 0.0])
    np.testing.assert_allclose(master.telemetry()["e"], [0.01, 0.0], atol=1e-6)


def test_the_nt_frame_points_inward_and_along_the_travel_both_directions() -> None:
    for clockwise in (False, True):
        f = telerehab.CircleTarget(clockwise=clockwise).frame(8.0)
        x, xd, n, t = f[0:2], f[2:4], f[6:8], f[8:10]
        assert np.dot(n, np.array([0.2, 0.3]) - x) > 0.0
        assert np.dot(t, xd) > 0.0
        assert f[10] == pytest.approx(0.5)


def test_non_finite_input_gives_the_damped_fallback() -> None:
    target = telerehab.CircleTarget()
    master = telerehab.AanMaster()
    q = _start(target)
    qd = np.array([0.1, -0.2])
    out = master.step(q, qd, np.array([np.nan, 0.0]), np.zeros(2), target.frame(0.0))
    np.testing.assert_allclose(out[:2], -0.5 * qd)
    assert master.telemetry()["fault"] != 0


def test_bad_parameters_raise_config_error_by_key() -> None:
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.AanMaster(k=-1.0)
    assert e.value.key == "k_des"
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.AanSlave(mapping="polar")
    assert e.value.key == "mapping"
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.AanSlave(gamma_max=0.01)
    assert e.value.key == "gamma_max"


def test_aan_reproduction_traces_carry_the_physics() -> None:
    r = telerehab.reproduce("aan-nt-mapping")
    tr = r.traces["nt"]
    assert r.units["x_s_x"] == "m" and tr["t"].dtype == np.float64
    pre = (tr["t"] >= 30.0) & (tr["t"] < 49.0)
    # N-T: the inward deviation shows as +x on the slave, alpha_x = 3 times it
    assert 3.0 * r.metrics["nt"]["dev_n_mm"] == pytest.approx(
        1e3 * tr["x_s_x"][pre].mean(), rel=0.05
    )
