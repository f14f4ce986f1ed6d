"""MTDPC, TDPC, the observer, EOP/SOP estimation and condition (27) from Python."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab


def signals(n: int, dof: int = 1, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    v = np.sin(t[:, None] + np.arange(dof)) + 0.1 * rng.standard_normal((n, dof))
    f = 16.0 * np.sin(t[:, None] + np.arange(dof) - 0.3)
    if dof == 1:
        return v[:, 0].copy(), f[:, 0].copy()
    return v, f


@pytest.mark.parametrize("dof", [1, 2, 3])
def test_run_over_arrays_equals_repeated_steps(dof: int) -> None:
    v, f = signals(500, dof)
    a = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=dof)
    b = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=dof)
    out, tel = a.run(v, f)
    assert out.shape == v.shape and out.dtype == np.float64
    stepped = np.array([b.step(vi if dof > 1 else float(vi), fi if dof > 1 else float(fi))
                        for vi, fi in zip(v, f)])
    np.testing.assert_array_equal(out, stepped.reshape(out.shape))
    assert tel["alpha"].shape == (500,)
    assert b.telemetry["alpha"] == tel["alpha"][-1]


def test_state_is_kept_between_calls_and_reset_clears_it() -> None:
    v, f = signals(400)
    whole, _ = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=1.0).run(v, f)
    c = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=1.0)
    first, _ = c.run(v[:150], f[:150])
    second, _ = c.run(v[150:], f[150:])
    np.testing.assert_array_equal(np.concatenate([first, second]), whole)
    c.reset()
    again, _ = c.run(v, f)
    np.testing.assert_array_equal(again, whole)


def test_credited_energy_never_negative_and_damping_dissipates() -> None:
    v, f = signals(2000)
    c = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7)
    out, tel = c.run(v, 3.0 * f)
    assert tel["credited_energy"].min() >= -1e-9
    damped = tel["alpha"] > 0
    assert damped.any()
    # Where damping acts, the reflected force delivers less power to the hand.
    assert np.all(out[damped] * v[damped] <= 3.0 * f[damped] * v[damped] + 1e-12)


def test_tdpc_cancels_assistance_that_mtdpc_partly_lets_through() -> None:
    t = np.arange(6000) * 0.01
    v = np.sin(t)
    f = 16.0 * np.sin(t - 0.05)  # assistive, slightly delayed
    m, _ = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7).run(v, f)
    d, _ = telerehab.TDPC(dt=0.01).run(v, f)
    frr_m = np.abs(m).mean() / np.abs(f).mean()
    frr_t = np.abs(d).mean() / np.abs(f).mean()
    assert frr_m == pytest.approx(7.0 / 16.0, abs=0.05)
    assert frr_t < 0.1


def test_non_finite_input_gives_zero_and_a_fault_flag() -> None:
    c = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7)
    assert c.step(float("nan"), 1.0) == 0.0
    assert c.telemetry["fault"] & 1
    out, tel = c.run(np.array([np.inf, 0.1]), np.array([1.0, 0.1]))
    assert out[0] == 0.0 and tel["fault"][0] & 1 and tel["fault"][1] == 0


def test_observer_limits_of_gamma_w() -> None:
    o = telerehab.WindowedEnergyObserver(gamma_w=1.0, dt=0.1)
    o.observe(1.0)
    assert o.observe(2.0) == pytest.approx(0.3)
    p = telerehab.WindowedEnergyObserver(gamma_w=0.0, dt=0.1)
    p.observe(1.0)
    assert p.observe(2.0) == pytest.approx(0.2)


def test_eop_and_sop_from_arrays() -> None:
    rng = np.random.default_rng(1)
    v = rng.standard_normal(5000)
    assert telerehab.eop(8.0 * v, v) == pytest.approx(8.0)
    assert telerehab.sop(-4.0 * v, v, dt=0.01) == pytest.approx(-4.0)
    v2 = rng.standard_normal((5000, 2))
    assert telerehab.eop(5.56 * v2, v2) == pytest.approx(5.56)
    assert telerehab.eop(np.zeros(10), np.zeros(10)) is None


@pytest.mark.parametrize("dof", [1, 2, 5, 6])
def test_eop_and_sop_skip_a_nan_sample_at_every_width(dof: int) -> None:
    rng = np.random.default_rng(dof)
    v = rng.standard_normal((200, dof)) if dof > 1 else rng.standard_normal(200)
    f = 3.0 * v + 0.1 * rng.standard_normal(v.shape)
    expected = telerehab.eop(np.delete(f, 17, axis=0), np.delete(v, 17, axis=0))
    f[17] = np.nan
    got = telerehab.eop(f, v)
    assert got is not None and np.isfinite(got)
    assert got == pytest.approx(expected, rel=1e-12)
    assert telerehab.sop(f, v) == pytest.approx(expected, rel=1e-12)


def test_eop_refuses_more_than_six_components() -> None:
    with pytest.raises(telerehab.ArrayError) as e:
        telerehab.eop(np.ones((10, 7)), np.ones((10, 7)))
    assert e.value.key == "f_react"


def test_strong_passivity_condition_of_table_one() -> None:
    ok = telerehab.strong_passivity(8.05, -3.92, 1.05)
    bad = telerehab.strong_passivity(8.05, -15.67, 1.05)
    assert ok["holds"] and not bad["holds"]
    assert ok["margin"] == pytest.approx(3.08)
    assert telerehab.predicted_reflection_ratio(8.05, 1.05, -16.0) == pytest.approx(0.4375)


def test_fortran_ordered_and_strided_inputs_are_read_row_major() -> None:
    rng = np.random.default_rng(7)
    v = rng.standard_normal((100, 4))
    f = 3.0 * v + 0.1 * rng.standard_normal(v.shape)
    expected = telerehab.eop(f, v)
    assert telerehab.eop(np.asfortranarray(f), np.asfortranarray(v)) == pytest.approx(expected)
    strided = telerehab.eop(f[::2], v[::2])
    assert strided == pytest.approx(telerehab.eop(f[::2].copy(), v[::2].copy()))
    vs, fs = signals(50, dof=2)
    a = telerehab.MTDPC(dt=0.01, xi_p=8.0, xi_r=1.0, gamma_w=0.5, dof=2)
    b = telerehab.MTDPC(dt=0.01, xi_p=8.0, xi_r=1.0, gamma_w=0.5, dof=2)
    out_c, _ = a.run(vs, fs)
    out_f, _ = b.run(np.asfortranarray(vs), np.asfortranarray(fs))
    np.testing.assert_array_equal(out_c, out_f)


@pytest.mark.parametrize("dof", [1, 2])
def test_large_runs_recycle_freed_columns_without_touching_live_ones(dof: int) -> None:
    """Runs above the column cache's 256 KiB threshold write into the buffers of freed
    results (issue 17): a live result must never change, a recycled buffer must give the same
    values as a fresh one, and the arrays stay ordinary writeable C-contiguous arrays."""
    n = 50_000  # 400 kB per float64 column
    v, f = signals(n, dof, seed=3)
    law = lambda: telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=dof)  # noqa: E731
    keep_out, keep_tel = law().run(v, f)
    snapshot = (keep_out.copy(), {k: a.copy() for k, a in keep_tel.items()})
    for seed in (4, 5, 6):  # other inputs, their results freed at once (into the cache)
        law().run(*signals(n, dof, seed=seed))
    again_out, again_tel = law().run(v, f)
    np.testing.assert_array_equal(keep_out, snapshot[0])
    for k, a in keep_tel.items():
        np.testing.assert_array_equal(a, snapshot[1][k], err_msg=k)
        np.testing.assert_array_equal(again_tel[k], a, err_msg=k)
        assert a.dtype == (np.uint8 if k == "fault" else np.float64)
        assert a.shape == (n,) and a.flags.c_contiguous and a.flags.writeable
    np.testing.assert_array_equal(again_out, keep_out)
    assert again_out.shape == v.shape and again_out.flags.c_contiguous
    assert not np.shares_memory(again_out, keep_out)
    again_out[0] = 123.0  # writeable, and only its own memory
    np.testing.assert_array_equal(keep_out, snapshot[0])
