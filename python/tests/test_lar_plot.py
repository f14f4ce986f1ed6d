"""The [lar] figures (Figs. 3, 4 and 6 of the paper) build from the reproductions' own traces,
and those traces hold what the figures need."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

from telerehab import plot  # noqa: E402


@pytest.fixture(scope="module")
def one_dof() -> telerehab.Result:
    return telerehab.reproduce("lar-1dof")


@pytest.fixture(scope="module")
def replay() -> telerehab.Result:
    return telerehab.reproduce("lar-replay")


def test_the_1dof_traces_have_the_energy_and_the_window_table(one_dof: telerehab.Result) -> None:
    for i in range(3):
        tr = one_dof.traces[f"session{i}"]
        for col in ("t", "p_m", "f_th", "P_abs", "E_abs"):
            assert col in tr, col
        # E_abs is the running integral of P_abs (eq. 26).
        dt = tr["t"][1] - tr["t"][0]
        assert np.allclose(np.cumsum(tr["P_abs"]) * dt, tr["E_abs"], rtol=1e-9, atol=1e-12)
        w = one_dof.traces[f"session{i}_windows"]
        assert len(w["t_w"]) == 91
        for col in ("nb_pos", "mean_vaf", "m", "b", "k"):
            assert col in w, col


def test_the_energy_figure_marks_the_reproductions_own_onsets(one_dof: telerehab.Result) -> None:
    import matplotlib.pyplot as plt

    # The onsets the figure draws are the identifier's on the trace: as many as the report's.
    for i in range(3):
        onsets, t_w = plot._lar_onsets(one_dof.traces[f"session{i}"])
        assert len(onsets) == one_dof.metrics["sessions"][str(i)]["onsets"]
        assert 1e3 * t_w == pytest.approx(one_dof.metrics["sessions"][str(i)]["t_w_ms"])
    fig = plot.lar_one_dof(one_dof)
    try:
        energy, m_axis = fig.axes[0], fig.axes[1]
        assert "onsets" in energy.get_title()
        # One dotted line per onset in the first 12 s of each session.
        dotted = [ln for ln in energy.get_lines() if ln.get_linestyle() == ":"]
        first = sum(
            int(np.sum(plot._lar_onsets(one_dof.traces[f"session{i}"])[0] <= 12.0))
            for i in range(3)
        )
        assert len(dotted) == first > 0
        assert m_axis.get_xlabel().startswith("window")
        assert len(fig.axes) == 5  # energy, M, B, K and the VAF twin of M
    finally:
        plt.close(fig)


def test_the_replay_figure_draws_ideal_dob_and_no_observer(replay: telerehab.Result) -> None:
    import matplotlib.pyplot as plt

    dob = replay.traces["replay_dob"]
    for col in ("t", "p_s", "p_ideal", "tau_s", "tau_d_hat", "stuck"):
        assert col in dob, col
    none = replay.traces["replay_none"]
    # Without the observer the joint never breaks its stiction: the plate does not move.
    assert np.max(np.abs(none["p_s"])) < 1e-6 < np.max(np.abs(none["p_ideal"]))
    fig = plot.lar_replay(replay)
    try:
        assert [ln.get_label() for ln in fig.axes[0].get_lines()] == [
            "ideal (target impedance)", "replay with NDOB", "replay without observer"]
    finally:
        plt.close(fig)
    assert plot.FIGURES["lar-1dof"] is plot.lar_one_dof
    assert plot.FIGURES["lar-replay"] is plot.lar_replay
