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
