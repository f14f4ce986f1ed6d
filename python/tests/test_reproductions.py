"""telerehab.reproduce / run_scenario: same metrics as the CLI, traces as numpy arrays."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

import telerehab

# The whole set runs in the project venv; the clean-venv check of the same wheel
# (scripts/test-wheel.sh) runs one, to show the installed package works, not the physics again.
NAMES = (
    ["mtdpc-sim2"] if os.environ.get("TELEREHAB_WHEEL_TEST") == "1" else telerehab.reproductions()
)

# Acceptance lines measured to fail, by reproduction (each explained in docs/reproductions.md;
# the Rust tests carry the same list). A known miss must still fail: when it passes, remove it.
KNOWN_MISSES: dict[str, tuple[str, ...]] = {
    "lar-2dof": ("replay y (provisional)",),
    "lar-2dof-tremor": ("session 1 x:", "session 2 x:", "replay x (provisional)",
                        "replay y (provisional)"),
}


def assert_accepted(name: str, r: telerehab.Result) -> None:
    known = KNOWN_MISSES.get(name, ())
    failed = [c for c in r.acceptance if not c["passed"] and not c["line"].startswith(known)]
    assert not failed, (name, failed)
    for k in known:
        assert any(c["line"].startswith(k) and not c["passed"] for c in r.acceptance), (
            f"{name}: `{k}` passes now; remove it from KNOWN_MISSES"
        )


@pytest.mark.parametrize("name", NAMES)
def test_reproduce_equals_the_cli_json(name: str, telerehab_cli: str) -> None:
    r = telerehab.reproduce(name)
    cli = json.loads(
        subprocess.run(
            [telerehab_cli, "reproduce", name, "--json"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    assert r.metrics == cli
    assert_accepted(name, r)


def test_traces_are_float64_arrays_with_units() -> None:
    r = telerehab.reproduce("mtdpc-sim2")
    assert set(r.traces) == {"mtdpc", "tdpc"}
    v = r.traces["mtdpc"]["v_p"]
    t = r.traces["mtdpc"]["t"]
    assert v.dtype == np.float64 and v.shape == (18000,) and t.shape == v.shape
    assert r.units["v_p"] == "m/s" and r.units["alpha"] == "N s/m"
    # The traces carry the physics: the M-TDPC's damping is zero in the no-therapy phase and
    # its credited energy never goes negative.
    alpha = r.traces["mtdpc"]["alpha"]
    assert np.all(alpha[t < 60.0] == 0.0)
    assert r.traces["mtdpc"]["credited_energy"].min() >= -1e-9
    # The modulated force never exceeds the received one in the assistive phase on average.
    late = t >= 130.0
    f_mod = np.abs(r.traces["mtdpc"]["f_th_mod"][late]).mean()
    f_th = np.abs(r.traces["mtdpc"]["f_th"][late]).mean()
    assert f_mod / f_th == pytest.approx(r.metrics["frr"]["mtdpc"]["assistive"], rel=0.05)


def test_every_paper_has_its_reproductions() -> None:
    names = telerehab.reproductions()
    assert {"mtdpc-eop", "mtdpc-sim1", "mtdpc-sim2", "mtdpc-sim3"} <= set(names)
    # Each one's acceptance is checked by test_reproduce_equals_the_cli_json; here the
    # registry: every paper has its reproductions, and names are unique.
    assert len(names) == len(set(names))
    for prefix in ("mtdpc-", "projection-", "aan-", "lar-", "mirror-"):
        assert any(n.startswith(prefix) for n in names), prefix


def test_run_scenario_from_path_and_text(scenarios_dir) -> None:
    path = scenarios_dir / "mtdpc-sim1.toml"
    a = telerehab.run_scenario(path)
    b = telerehab.run_scenario(path.read_text())
    assert a.metrics == b.metrics
    assert a.metrics["bounded"]["phase1"] is True
    assert a.metrics["bounded"]["phase2"] is False


def test_errors_are_mapped_and_name_the_key(scenarios_dir) -> None:
    with pytest.raises(telerehab.UnknownReproductionError):
        telerehab.reproduce("no-such-reproduction")
    text = (scenarios_dir / "mtdpc-sim2.toml").read_text()
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.run_scenario(text.replace("gamma_w = 0.7", "gamma_w = 2.0"))
    assert e.value.key == "runs[0].controller.gamma_w"
    with pytest.raises(telerehab.ScenarioError) as e:
        telerehab.run_scenario(text.replace("seed = 0", "seed = 0\nsede = 1"))
    assert "sede" in str(e.value)
    with pytest.raises(telerehab.TelerehabIOError):
        telerehab.run_scenario("/nonexistent/file.toml")
    assert issubclass(telerehab.ScenarioError, telerehab.TelerehabError)


def test_version_matches_the_crates() -> None:
    import pathlib
    import tomllib

    root = pathlib.Path(__file__).resolve().parents[2]
    cargo = tomllib.loads((root / "Cargo.toml").read_text())
    assert telerehab.__version__ == cargo["workspace"]["package"]["version"]
