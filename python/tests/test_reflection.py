"""telerehab.reflect / Reflector / filter_hs: the projection laws of [projection] from Python."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab


def test_assistive_projection_passes_assistance_and_cancels_resistance() -> None:
    r = telerehab.reflect(np.array([-40.0, -4.0, 25.0]), np.array([10.0, 10.0, 10.0]))
    np.testing.assert_array_equal(r.f_r, [-10.0, -4.0, 0.0])
    np.testing.assert_array_equal(r.saturated, [True, False, True])
    assert r.f_r.shape == (3,)


def test_augmented_law_substitutes_minus_beta_f_v_and_is_silent_without_a_force() -> None:
    r = telerehab.reflect([3.0, 0.0], [10.0, 10.0], therapy="assistive", beta=0.6)
    np.testing.assert_allclose(r.f_r, [-6.0, 0.0])
    np.testing.assert_array_equal(r.augmented, [True, False])


def test_invariants_hold_over_random_n_dof_arrays() -> None:
    rng = np.random.default_rng(2)
    f_th = rng.normal(scale=50.0, size=(5000, 3))
    f_v = rng.normal(scale=10.0, size=(5000, 3))
    for therapy, sign in (("resistive", 1.0), ("assistive", -1.0)):
        for beta in (0.0, 0.7):
            r = telerehab.reflect(f_th, f_v, therapy=therapy, beta=beta)
            assert r.f_r.shape == (5000, 3)
            dots = np.einsum("ij,ij->i", r.f_r, f_v)
            assert np.all(sign * dots >= 0.0)
            assert np.all(
                np.linalg.norm(r.f_r, axis=1) <= np.linalg.norm(f_v, axis=1) * (1 + 1e-12)
            )


def test_non_finite_samples_give_zero_and_a_fault_flag() -> None:
    r = telerehab.reflect([np.nan, 1.0], [1.0, np.inf])
    np.testing.assert_array_equal(r.f_r, [0.0, 0.0])
    assert np.all(r.fault != 0)


def test_step_by_step_matches_the_array_version() -> None:
    f_th = np.sin(np.linspace(0, 20, 200)) * 30.0
    f_v = np.cos(np.linspace(0, 20, 200)) * 10.0
    law = telerehab.Reflector("assistive", beta=0.5)
    steps = np.array([law.step(a, b) for a, b in zip(f_th, f_v)])
    np.testing.assert_array_equal(steps, telerehab.reflect(f_th, f_v, beta=0.5).f_r)
    assert set(law.telemetry) == {"ratio", "coefficient", "saturated", "augmented", "fault"}
    out3 = telerehab.Reflector("resistive").step([1.0, 0.0, 0.0], [2.0, 0.0, 0.0])
    np.testing.assert_array_equal(out3, [1.0, 0.0, 0.0])


def test_bad_parameters_raise_config_error_naming_them() -> None:
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.Reflector("assistive", beta=1.5)
    assert e.value.key == "beta"
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.reflect([1.0], [1.0], epsilon=0.0)
    assert e.value.key == "epsilon"
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.reflect([1.0], [1.0], therapy="neutral")
    assert e.value.key == "therapy"


def test_filter_hs_is_35_v_plus_2_times_the_trapezoidal_position() -> None:
    dt = 0.01
    t = np.arange(500) * dt
    v = np.sin(0.7 * t)
    f_v = telerehab.filter_hs(v, [35.0, 2.0], [1.0, 0.0], dt)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)]) + 0.5 * v[0] * dt
    np.testing.assert_allclose(f_v, 35.0 * v + 2.0 * x, atol=1e-9)
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.filter_hs(v, [-400.0, -25.0], [1.0, 0.0], dt)
    assert "positive real" in str(e.value)


def test_projection_task_inversion_reproduction_is_accepted_with_its_keys() -> None:
    r = telerehab.reproduce("projection-task-inversion")
    assert r.accepted, r.acceptance
    m = r.metrics
    for d in ("rtt_2s", "oneway_2s"):
        assert m["ratio"]["baseline"][d] < 1.0
        assert m["opposing_share"]["baseline"][d] > 0.30
        assert m["opposing_share"]["projection"][d] < 0.05
        assert m["ratio"]["augmented"][d] >= m["ratio"]["projection"][d] + 0.05
        for alg in ("baseline", "projection", "augmented"):
            assert m["bounded"][alg][d] is True
            assert 0.0 <= m["force_ratio"][alg][d] <= 1.0
    assert m["beta"] == 0.5
    assert m["small_gain"]["verdict"] == "not_provable"
    # The traces carry the law: the projection run never reflects a resistive force.
    tr = r.traces["projection.rtt_2s"]
    assert np.all(tr["f_r"] * tr["f_v"] <= 0.0)


@pytest.mark.parametrize("name", ["projection-experiment", "projection-task-inversion"])
def test_projection_reproductions_have_a_figure(name: str, tmp_path) -> None:
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    from telerehab import plot

    out = tmp_path / f"{name}.png"
    plot.save(telerehab.reproduce(name), str(out))
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_fortran_ordered_arrays_are_read_row_major() -> None:
    from telerehab import _telerehab

    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((40, 3)), rng.standard_normal((40, 3))
    c = _telerehab.reflect_array("resistive", a, b)
    f = _telerehab.reflect_array("resistive", np.asfortranarray(a), np.asfortranarray(b))
    np.testing.assert_array_equal(c["f_r"], f["f_r"])
    h = _telerehab.filter_hs([35.0, 2.0], [1.0, 0.0], 0.001, a)
    h_f = _telerehab.filter_hs([35.0, 2.0], [1.0, 0.0], 0.001, np.asfortranarray(a))
    np.testing.assert_array_equal(h, h_f)
