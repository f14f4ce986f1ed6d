"""Virtual therapists from Python."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab


def test_resistive_and_power_assistive_gains() -> None:
    t = telerehab.VirtualTherapist(dt=0.01, mode="resistive", gain=-16.0)
    assert t.step(0.5) == pytest.approx(-8.0)
    t.set_mode("power_assistive", 16.0)
    assert t.mode == "power_assistive" and t.gain == 16.0
    np.testing.assert_allclose(t.run(np.array([0.1, -0.2])), [1.6, -3.2])


def test_coordination_assistance_integrates_velocity_in_two_dof() -> None:
    t = telerehab.VirtualTherapist(dt=0.1, mode="coordination_assistive", gain=10.0, dof=2)
    f = t.run(np.array([[0.5, 0.0], [0.5, 0.0]]), np.array([[1.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(f, [[9.5, 0.0], [9.0, 0.0]])


def test_wrong_gain_sign_and_unknown_mode_raise_config_error() -> None:
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.VirtualTherapist(dt=0.01, mode="resistive", gain=4.0)
    assert e.value.key == "gain"
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.VirtualTherapist(dt=0.01, mode="magic", gain=4.0)
    assert e.value.key == "mode"
