"""telerehab.GuidanceFixture / circle_criterion / trilateral_stability ([mirror]) and the
mirror reproductions: the same numbers as the CLI, the fixture's dead zone and bounds."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import telerehab

NOMINAL = dict(
    therapist_arm=(1.0, 10.0, 300.0),
    therapist_local=(0.5, 20.0, 20.0),
    feedback=(0.1, 10.0, 150.0),
    pfl_arm=(1.0, 6.0, 20.0),
    pfl_local=(0.5, 20.0, 10.0),
    pfl_coupling=(0.1, 20.0, 250.0),
    pil_arm=(1.0, 6.0, 20.0),
    pil_local=(0.5, 45.0, 5.0),
    kappa_min=350.0,
    kappa_max=400.0,
    rtt=0.2,
)


def test_the_fixture_is_zero_inside_and_k_e_outside_and_projects_the_stiffness() -> None:
    g = telerehab.GuidanceFixture(radius=0.005, kappa_min=350.0, kappa_max=400.0)
    assert np.all(g.step([0.0, 0.0], [0.003, 0.0], 375.0) == 0.0)
    f = g.step([0.0, 0.0], [0.02, 0.0], 375.0)
    assert f == pytest.approx([-375.0 * 0.02, 0.0])
    g.step([0.0, 0.0], [0.02, 0.0], 1e6)
    t = g.telemetry
    assert t["kappa"] == 400.0 and t["clamped"] and t["active"]
    g.step([0.0, 0.0], [0.02, 0.0], float("nan"))
    assert g.telemetry["kappa"] == 400.0 and g.telemetry["fault"] != 0
    # Whole arrays: the bound holds for any request sequence.
    rng = np.random.default_rng(1)
    x = rng.normal(scale=0.02, size=(500, 2))
    k = rng.uniform(-1e3, 1e4, size=500)
    out = g.run(np.zeros_like(x), x, k)
    e = np.linalg.norm(x, axis=1)
    assert out.shape == (500, 2)
    assert np.all(np.linalg.norm(out, axis=1) <= 400.0 * e * (1 + 1e-12))
    assert np.all(out[e <= 0.005] == 0.0)
    with pytest.raises(telerehab.ConfigError) as err:
        telerehab.GuidanceFixture(radius=0.005, kappa_min=400.0, kappa_max=350.0)
    assert err.value.key == "kappa_max"
    assert "GuidanceFixture(radius=0.005" in repr(g)


def test_the_adaptive_law_stays_in_its_bounds() -> None:
    g = telerehab.GuidanceFixture(radius=0.005, kappa_min=1.0, kappa_max=400.0, gamma=5000.0, dt=0.001)
    x = np.tile([0.02, 0.0], (50_000, 1))
    g.run(np.zeros_like(x), x)
    assert g.kappa == 400.0 and g.telemetry["clamped"]


def test_circle_criterion_matches_the_cli(telerehab_cli: str) -> None:
    r = telerehab.circle_criterion(1.5, 8.0, 25.0, 350.0, 400.0)
    assert r["paper"]["holds"] and not r["dead_zone"]["holds"] and not r["printed_21"]
    assert r["paper"]["b_required"] == pytest.approx(1.5317, rel=1e-3)
    cli = json.loads(
        subprocess.run(
            [telerehab_cli, "stability", "circle", "--m", "1.5", "--b", "8", "--k", "25",
             "--kappa-min", "350", "--kappa-max", "400", "--json"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    assert cli == r


def test_trilateral_checker_nominal_and_low_damping() -> None:
    r = telerehab.trilateral_stability(**NOMINAL)
    assert r["small_gain"]["product"] == pytest.approx(0.3148, rel=5e-3)
    assert r["small_gain"]["holds"] and r["lti"]["delay_margin_rtt"] is None
    low = {k: v for k, v in NOMINAL.items()}
    for key in ("therapist_local", "feedback", "pfl_local", "pfl_coupling", "pil_local"):
        m, _, k = low[key]
        low[key] = (m, 2.0, k)
    r = telerehab.trilateral_stability(**low)
    assert not r["small_gain"]["holds"]
    assert r["lti"]["rhp_roots_kappa_max"] == 2
    assert r["lti"]["delay_margin_rtt"] == pytest.approx(0.03582, rel=0.02)
    with pytest.raises(telerehab.ConfigError):
        telerehab.trilateral_stability(**{**NOMINAL, "pil_local": (0.5, -1.0, 5.0)})


def test_trilateral_matches_the_cli_file(telerehab_cli: str, scenarios_dir) -> None:
    cli = json.loads(
        subprocess.run(
            [telerehab_cli, "stability", "trilateral", str(scenarios_dir / "mirror-til.toml"), "--json"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    r = telerehab.trilateral_stability(**NOMINAL)
    assert cli["sets"]["relaxed"] == r


def test_mirror_til_traces_show_the_mirror() -> None:
    r = telerehab.reproduce("mirror-til")
    assert r.accepted
    tr = r.traces["til"]
    late = tr["t"] >= 16.0
    # The PIL follows beta x_PFL: x flipped, y kept.
    assert np.corrcoef(tr["x_pil"][late], tr["x_pfl"][late])[0, 1] < -0.98
    assert np.corrcoef(tr["y_pil"][late], tr["y_pfl"][late])[0, 1] > 0.98
    assert r.units["fx_gvf"] == "N" and r.units["kappa"] == "N/m"


@pytest.mark.parametrize(
    "scenario, rtt",
    [("mirror-til.toml", None), ("mirror-gvf.toml", None), ("mirror-stability.toml", None),
     ("mirror-til.toml", 0.05)],
)
def test_trilateral_file_equals_the_cli_json(
    telerehab_cli: str, scenarios_dir, scenario: str, rtt: float | None
) -> None:
    path = scenarios_dir / scenario
    args = [telerehab_cli, "stability", "trilateral", str(path), "--json"]
    if rtt is not None:
        args += ["--rtt", str(rtt)]
    cli = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
    r = telerehab.trilateral_stability_file(path, rtt=rtt)
    assert r == cli
    # The same from the TOML text, and each set is the keyword checker's dict.
    assert telerehab.trilateral_stability_file(path.read_text(), rtt=rtt) == cli
    if scenario == "mirror-til.toml":
        assert r["rtt"] == (0.2 if rtt is None else rtt)
        assert set(r["sets"]) == {"relaxed", "resisting"}
        assert r["sets"]["relaxed"] == telerehab.trilateral_stability(**{**NOMINAL, "rtt": r["rtt"]})


def test_trilateral_file_refuses_by_key(scenarios_dir, tmp_path) -> None:
    with pytest.raises(telerehab.TelerehabIOError) as e:
        telerehab.trilateral_stability_file(tmp_path / "missing.toml")
    assert e.value.key == "path_or_toml"
    with pytest.raises(telerehab.ScenarioError) as e:
        telerehab.trilateral_stability_file(scenarios_dir / "mtdpc-sim1.toml")
    assert e.value.key == "experiment"
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.trilateral_stability_file(scenarios_dir / "mirror-til.toml", rtt=-1.0)
    assert e.value.key == "rtt"


# ---- figures: what the issue asks each mirror plot to show -------------------------------

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")


@pytest.fixture(scope="module")
def til() -> telerehab.Result:
    return telerehab.reproduce("mirror-til")


def test_the_trajectory_figure_has_both_limbs_the_therapist_and_the_dead_zone(til) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from telerehab import plot

    fig = plot.mirror_til(til)
    try:
        tr = til.traces["til"]
        radius = til.metrics["parameters"]["radius"]
        paths = [ax for ax in fig.axes if ax.get_aspect() == 1.0]
        assert len(paths) == 2, "one path figure per phase"
        for ax, (a, b) in zip(paths, [(16.0, 80.0), (96.0, 160.0)]):
            labels = [line.get_label() for line in ax.get_lines()]
            assert labels == ["therapist (TCT)", "functional limb", "impaired limb"]
            m = (tr["t"] >= a) & (tr["t"] < b)
            # The impaired limb's line is the PIL's path of the phase, not the PFL's.
            pil = ax.get_lines()[2]
            assert np.array_equal(pil.get_xdata(), tr["x_pil"][m])
            circles = [p for p in ax.patches if isinstance(p, Circle)]
            assert len(circles) >= 10
            assert all(c.get_radius() == radius for c in circles)
            # Drawn about x_des = beta x_PFL (the mirror image of the functional limb).
            cx, cy = circles[3].center
            i = np.flatnonzero(m)[3 * 200]
            assert (cx, cy) == (tr["x_des"][i], tr["y_des"][i])
            assert cx == pytest.approx(-tr["x_pfl"][i]) and cy == pytest.approx(tr["y_pfl"][i])
    finally:
        plt.close(fig)


def test_the_error_vs_kappa_figure_plots_the_loops_metrics() -> None:
    import matplotlib.pyplot as plt

    from telerehab import plot

    r = telerehab.reproduce("mirror-gvf")
    fig = plot.mirror_gvf(r)
    try:
        ax = next(a for a in fig.axes if a.get_title() == "error vs stiffness")
        loops = r.metrics["loops"]
        k = [0.5 * (lp["kappa_start"] + lp["kappa_end"]) for lp in loops]
        des = ax.get_lines()[0]
        assert list(des.get_xdata()) == pytest.approx(k)
        assert list(des.get_ydata()) == pytest.approx([1e3 * lp["err_des"] for lp in loops])
        # The physics the figure shows: the error falls as the stiffness rises.
        y = np.asarray(des.get_ydata())
        assert y[-1] < 0.3 * y[1]
        assert "kappa" in ax.get_xlabel()
    finally:
        plt.close(fig)


def test_the_margin_sweep_crosses_the_small_gain_bound_and_matches_the_checker() -> None:
    import matplotlib.pyplot as plt

    from telerehab import plot

    r = telerehab.reproduce("mirror-stability")
    fig = plot.mirror_stability(r)
    try:
        ax = next(a for a in fig.axes if a.get_xlabel() == "b [N s/m]")
        prod = ax.get_lines()[0]
        b, p = np.asarray(prod.get_xdata()), np.asarray(prod.get_ydata())
        # The sweep spans the bound (24): fails at low damping, holds at high.
        assert p[0] > 1.0 > p[-1]
        j = len(b) // 2
        one = telerehab.trilateral_stability(
            therapist_arm=(1.0, 10.0, 300.0), therapist_local=(0.5, b[j], 20.0),
            feedback=(0.1, b[j], 150.0), pfl_arm=(1.0, 6.0, 20.0), pfl_local=(0.5, b[j], 10.0),
            pfl_coupling=(0.1, b[j], 250.0), pil_arm=(1.0, 6.0, 20.0),
            pil_local=(0.5, b[j], 5.0), kappa_min=350.0, kappa_max=400.0, rtt=0.2,
        )
        assert p[j] == one["small_gain"]["product"]
        # The delay margin is finite only where sup|L| >= 1.
        twin = next(a for a in fig.axes if a.get_ylabel() == "delay margin (RTT) [s]")
        margin = np.asarray(twin.get_lines()[0].get_ydata(), dtype=float)
        hinf = np.asarray(ax.get_lines()[1].get_ydata())
        assert np.all(np.isnan(margin[hinf < 1.0])) and np.all(np.isfinite(margin[hinf > 1.0]))
    finally:
        plt.close(fig)
