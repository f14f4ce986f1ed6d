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


def _master_inputs(n: int) -> tuple[np.ndarray, ...]:
    """n samples of a patient near the circle: joint states along the target, a spring-like
    patient force and a therapist force that starts half-way."""
    target = telerehab.CircleTarget()
    t = np.arange(n) * 1e-3
    frames = target.frames(t)
    q = np.tile(_start(target), (n, 1)) + np.outer(t, [0.02, -0.03])
    qd = np.tile([0.02, -0.03], (n, 1)) + 0.01 * np.sin(np.outer(t, [3.0, 5.0]))
    f_pa = -49.44 * (frames[:, :2] - np.array([0.2, 0.3])) * 0.1
    f_th = np.where(t[:, None] > t[n // 2], np.array([0.3, -0.2]), 0.0)
    return q, qd, f_pa, f_th, frames


def test_run_on_arrays_equals_step_by_step_and_continues_its_state() -> None:
    n = 1200
    q, qd, f_pa, f_th, frames = _master_inputs(n)
    stepped, tel_m = telerehab.AanMaster(), []
    rows = []
    for k in range(n):
        rows.append(stepped.step(q[k], qd[k], f_pa[k], f_th[k], frames[k]))
        tel_m.append(stepped.telemetry())
    whole = telerehab.AanMaster()
    out, tel = whole.run(q, qd, f_pa, f_th, frames)
    assert out.shape == (n, 8) and out.dtype == np.float64
    np.testing.assert_array_equal(out, np.array(rows))
    for key in ("x_tilde", "eps", "e", "e_dd", "f_th_map", "gamma_hat", "clamped", "fault"):
        np.testing.assert_array_equal(tel[key], np.array([d[key] for d in tel_m]), err_msg=key)
    np.testing.assert_array_equal(whole.delta_hat(), stepped.delta_hat())
    # two runs back to back are one run: the controller keeps its state between calls
    split = telerehab.AanMaster()
    h = n // 3
    a, _ = split.run(q[:h], qd[:h], f_pa[:h], f_th[:h], frames[:h])
    b, _ = split.run(q[h:], qd[h:], f_pa[h:], f_th[h:], frames[h:])
    np.testing.assert_array_equal(np.vstack([a, b]), out)
    # the slave on the master's rows, a handle force and a still slave at home
    qs = np.zeros((n, 3)) + np.outer(np.sin(np.arange(n) * 1e-3), [0.01, -0.02, 0.005])
    qds = np.zeros((n, 3))
    f_h = np.tile([0.2, -0.1, 0.0], (n, 1))
    slave = telerehab.AanSlave()
    rows_s = [slave.step(qs[k], qds[k], f_h[k], out[k], frames[k]) for k in range(n)]
    whole_s = telerehab.AanSlave()
    out_s, tel_s = whole_s.run(qs, qds, f_h, out, frames)
    assert out_s.shape == (n, 5)
    np.testing.assert_array_equal(out_s, np.array(rows_s))
    np.testing.assert_array_equal(tel_s["x_tilde"][-1], slave.telemetry()["x_tilde"])
    # f_th = -F_h, x-y components
    np.testing.assert_array_equal(out_s[:, 3:5], -f_h[:, :2])


def test_run_telemetry_follows_eq_2_and_the_gain_invariants() -> None:
    n = 3000
    q, qd, f_pa, f_th, frames = _master_inputs(n)
    k, c, m, alpha_f = 400.0, 37.33, 1.78, 4.0
    master = telerehab.AanMaster(k=k, c=c, m=m, alpha_f=alpha_f)
    out, tel = master.run(q, qd, f_pa, f_th, frames)
    # x_des_m = x_tar + e, and e_dd solves eq. (2) at the sample's state
    np.testing.assert_allclose(tel["x_des"], frames[:, :2] + tel["e"], rtol=0, atol=1e-15)
    rhs = f_pa - alpha_f * tel["f_th_map"] - c * tel["e_d"] - k * tel["e"]
    np.testing.assert_allclose(tel["e_dd"], rhs / m, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(out[:, 6:8], tel["e_dd"])
    # the robust gain never decreases and stays at or below its cap (2 N master)
    g = tel["gamma_hat"]
    assert g.shape == (n,) and g[0] >= 0.25
    assert np.all(np.diff(g) >= 0.0) and np.all(g <= 2.0)
    # the estimates stay in their box [0.5, 2] x delta_hat(0): clamped counts are bounded
    assert np.all((tel["clamped"] >= 0) & (tel["clamped"] <= 10))
    assert np.all(tel["fault"] == 0)
    # a non-finite row takes the damped fallback in a run too, and the next row recovers
    qd_bad = qd.copy()
    qd_bad[5] = [0.1, np.nan]
    out2, tel2 = telerehab.AanMaster().run(q[:10], qd_bad[:10], f_pa[:10], f_th[:10], frames[:10])
    assert tel2["fault"][5] != 0 and tel2["fault"][6] == 0
    np.testing.assert_array_equal(out2[5, :2], [0.0, 0.0])


def test_run_refuses_mismatched_or_mistyped_arrays_by_name() -> None:
    q, qd, f_pa, f_th, frames = _master_inputs(10)
    master = telerehab.AanMaster()
    with pytest.raises(telerehab.ArrayError) as e:
        master.run(q, qd[:9], f_pa, f_th, frames)
    assert e.value.key == "qd"
    with pytest.raises(telerehab.ArrayError) as e:
        master.run(q, qd, f_pa, f_th, frames[:, :11])
    assert e.value.key == "target"
    with pytest.raises(telerehab.ArrayError) as e:
        telerehab.AanSlave().run(q, q, q, np.zeros((10, 8)), frames)
    assert e.value.key == "q"
