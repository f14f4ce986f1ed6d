"""Issue 11 item 6: every error the package raises names its key, every class has a readable
repr, and hinf_norm returns a named result."""

from __future__ import annotations

import pathlib
from typing import Any, Callable

import numpy as np
import pytest

import telerehab
from telerehab import robot


def _raises(call: Callable[[], Any]) -> telerehab.TelerehabError:
    with pytest.raises(telerehab.TelerehabError) as e:
        call()
    return e.value


def test_unknown_reproduction_names_the_argument() -> None:
    e = _raises(lambda: telerehab.reproduce("no-such-reproduction"))
    assert isinstance(e, telerehab.UnknownReproductionError) and isinstance(e, KeyError)
    assert e.key == "name"
    assert str(e).startswith("unknown reproduction `no-such-reproduction`")


def test_missing_or_unreadable_scenario_file_names_the_argument(tmp_path: pathlib.Path) -> None:
    e = _raises(lambda: telerehab.run_scenario("/nonexistent/file.toml"))
    assert isinstance(e, telerehab.TelerehabIOError) and isinstance(e, OSError)
    assert e.key == "path_or_toml" and e.filename == "/nonexistent/file.toml"
    assert str(e) == "cannot read `/nonexistent/file.toml`: no such file"
    # A path that exists but is not a readable file (a directory).
    e = _raises(lambda: telerehab.run_scenario(tmp_path))
    assert isinstance(e, telerehab.TelerehabIOError)
    assert e.key == "path_or_toml" and e.filename == str(tmp_path)
    assert "\n" not in str(e)


def test_missing_mcap_log_names_the_argument(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "none.mcap"
    e = _raises(lambda: telerehab.read_mcap(path))
    assert isinstance(e, telerehab.TelerehabIOError)
    assert e.key == "path" and e.filename == str(path)
    assert str(path) in str(e)


def test_robot_errors_name_the_argument() -> None:
    e = _raises(lambda: robot.cartesian_mass_matrix("planar2", [0.1, np.pi / 2]))
    assert isinstance(e, telerehab.SingularConfigurationError) and e.key == "q"
    assert _raises(lambda: robot.fk("no_such_robot", [0.0])).key == "device"


@pytest.mark.parametrize(
    "call",
    [
        lambda: telerehab.reproduce("nope"),
        lambda: telerehab.run_scenario("/nonexistent/file.toml"),
        lambda: telerehab.run_scenario("seed = 0\nsede = 1\n"),
        lambda: telerehab.read_mcap("/nonexistent/log.mcap"),
        lambda: telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=1.5),
        lambda: telerehab.TDPC(dt=-1.0),
        lambda: telerehab.WindowedEnergyObserver(gamma_w=0.7, dt=0.0),
        lambda: telerehab.VirtualTherapist(dt=0.01, mode="juggling", gain=1.0),
        lambda: telerehab.reflect([1.0], [1.0], therapy="other"),
        lambda: telerehab.filter_hs([0.1], num=[-1.0], den=[1.0, 0.0], dt=0.01),
        lambda: telerehab.l1_norm([1.0], [0.0, 0.0]),
        lambda: telerehab.hinf_norm([1.0], [1.0, 0.0]),
        lambda: telerehab.eop([1.0, 2.0], np.zeros(2)),
        lambda: robot.cartesian_mass_matrix("planar2", [0.1, np.pi / 2]),
        lambda: robot.fk("no_such_robot", [0.0]),
    ],
)
def test_every_error_carries_a_key(call: Callable[[], Any]) -> None:
    e = _raises(call)
    assert isinstance(e.key, str) and e.key, f"{e!r} has no key"
    assert repr(e).startswith(f"{type(e).__name__}(") and f"key={e.key!r}" in repr(e)
    assert "\n" not in str(e)


def test_hinf_norm_is_a_named_result() -> None:
    r = telerehab.hinf_norm([-400.0, -25.0], [80.0, 5.0])
    assert isinstance(r, telerehab.HinfNorm) and isinstance(r, tuple)
    peak, omega = r  # still unpacks like the old (peak, omega) tuple
    assert (peak, omega) == (r.peak, r.omega) == (r[0], r[1])
    assert r.peak == pytest.approx(5.0, rel=1e-12)
    assert 1e-4 <= r.omega <= 1e5
    assert repr(r).startswith("HinfNorm(peak=5.0")
    # A resonance: |H| peaks at the natural frequency 10 rad/s.
    wn, zeta = 10.0, 0.05
    r = telerehab.hinf_norm([wn**2], [1.0, 2 * zeta * wn, wn**2])
    assert r.omega == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-3)
    assert r.peak == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-3)


def _no_default_repr(obj: object) -> str:
    text = repr(obj)
    assert " object at 0x" not in text and "\n" not in text, text
    assert len(text) < 400, text
    return text


def test_extension_classes_have_a_readable_repr() -> None:
    assert _no_default_repr(telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7)) == (
        "MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=1)"
    )
    assert _no_default_repr(telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=2,
                                            max_force=30.0)) == (
        "MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=2, max_force=30.0)"
    )
    assert _no_default_repr(telerehab.TDPC(dt=0.01, max_damping=50.0)) == (
        "TDPC(dt=0.01, gamma_w=1.0, dof=1, max_damping=50.0)"
    )
    obs = telerehab.WindowedEnergyObserver(gamma_w=0.7, dt=0.01)
    assert _no_default_repr(obs) == "WindowedEnergyObserver(gamma_w=0.7, dt=0.01, observed=0.0)"
    vt = telerehab.VirtualTherapist(dt=0.01, mode="power_assistive", gain=16.0, dof=2)
    assert _no_default_repr(vt) == (
        "VirtualTherapist(dt=0.01, mode='power_assistive', gain=16.0, dof=2)"
    )
    # The reprs are constructor calls that build an equal object.
    ns = {k: getattr(telerehab, k) for k in ("MTDPC", "TDPC", "VirtualTherapist")}
    for obj in (telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7),
                telerehab.TDPC(dt=0.001, gamma_w=0.5, dof=3), vt):
        assert repr(eval(repr(obj), ns)) == repr(obj)


def test_python_classes_have_a_readable_repr() -> None:
    r = telerehab.reproduce("mtdpc-sim2")
    text = _no_default_repr(r)
    assert text.startswith("Result('mtdpc-sim2', runs={")
    assert "'mtdpc': 18000 samples x 13 signals" in text
    assert text.endswith(", acceptance=6/6 passed)") and "array" not in text
    s = telerehab.run_scenario(pathlib.Path(__file__).parents[2] / "crates/sim/scenarios/mtdpc-sim1.toml")
    assert "acceptance" not in _no_default_repr(s)

    refl = telerehab.reflect(np.array([-40.0, 25.0]), np.array([10.0, 10.0]))
    assert _no_default_repr(refl) == (
        "Reflection(f_r: shape (2,), samples=2, saturated=2, augmented=0, refused=0)"
    )
    refl = telerehab.reflect(np.array([[1.0, np.nan], [1.0, 2.0]]), np.ones((2, 2)))
    assert _no_default_repr(refl).startswith("Reflection(f_r: shape (2, 2), samples=2, ")
    assert _no_default_repr(refl).endswith(", refused=1)")
    law = telerehab.Reflector("resistive", beta=0.5)
    assert _no_default_repr(law) == "Reflector('resistive', epsilon=1e-06, beta=0.5)"
    assert "L1Norm(l1=" in _no_default_repr(telerehab.l1_norm([1, 0], [80, 5]))
    assert "SmallGain(" in _no_default_repr(
        telerehab.small_gain(([35, 2], [1, 0]), ([80, 5], [1, 0])))
    e = telerehab.ConfigError("parameter `xi_p` = -1 is refused", "xi_p")
    assert repr(e) == "ConfigError('parameter `xi_p` = -1 is refused', key='xi_p')"
