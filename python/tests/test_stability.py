"""telerehab.l1_norm / small_gain / is_positive_real / hinf_norm ([projection], eq. (15))."""

from __future__ import annotations

import json
import math
import subprocess

import pytest

import telerehab


def test_l1_norms_match_closed_forms() -> None:
    assert telerehab.l1_norm([1.0, 0.0], [80.0, 5.0]).l1 == pytest.approx(1 / 40, rel=1e-9)
    z, w = 0.1, 1.0
    q = math.pi * z / math.sqrt(1 - z * z)
    r = telerehab.l1_norm([w * w], [1.0, 2 * z * w, w * w])
    assert r.bounded and r.l1 == pytest.approx(1 / math.tanh(q / 2), rel=1e-8)
    assert r.l1 <= 1 / math.tanh(q / 2) * (1 + 1e-12) <= r.l1 + r.error_bound + 1e-12


def test_integrators_and_unstable_systems_are_unbounded() -> None:
    r = telerehab.l1_norm([35.0, 2.0], [1.0, 0.0])
    assert (r.l1, r.bounded) == (None, False)
    assert "integrator" in r.reason
    assert telerehab.l1_norm([1.0], [1.0, -1.0]).bounded is False


def test_small_gain_of_the_seeds_parameters() -> None:
    r = telerehab.small_gain(([35.0, 2.0], [1.0, 0.0]), ([80.0, 5.0], [1.0, 0.0]))
    assert r.verdict == "not_provable" and not r.stable and r.product is None
    assert "H_s" in r.reason
    r = telerehab.small_gain(([35.0], [1.0]), ([80.0, 5.0], [1.0, 0.0]))
    assert r.stable and r.product == pytest.approx(0.875, rel=1e-9)


def test_python_and_cli_agree(telerehab_cli: str) -> None:
    cli = json.loads(
        subprocess.run(
            [telerehab_cli, "stability", "small-gain", "--hs-num", "10", "--hs-den", "1",
             "--zp-num", "0.5 20", "--zp-den", "1", "--json"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    py = telerehab.small_gain(([10.0], [1.0]), ([0.5, 20.0], [1.0]))
    assert cli["verdict"] == py.verdict == "stable"
    assert cli["product"] == pytest.approx(py.product, rel=1e-12)


def test_positive_realness_and_hinf() -> None:
    assert telerehab.is_positive_real([35.0, 2.0], [1.0, 0.0])
    assert not telerehab.is_positive_real([-400.0, -25.0], [1.0, 0.0])
    assert "residue" in telerehab.positive_real_reason([-400.0, -25.0], [1.0, 0.0])
    peak, _ = telerehab.hinf_norm([-400.0, -25.0], [80.0, 5.0])
    assert peak == pytest.approx(5.0, rel=1e-12)


def test_malformed_transfer_functions_raise_config_error() -> None:
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.l1_norm([1.0], [0.0, 0.0])
    assert e.value.key == "h.den"
    with pytest.raises(telerehab.ConfigError):
        telerehab.l1_norm([], [1.0])
    with pytest.raises(telerehab.ConfigError):
        telerehab.hinf_norm([1.0], [1.0, 0.0])
