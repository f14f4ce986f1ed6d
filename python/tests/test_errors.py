"""Every exception mapping, and dtype/shape handling that raises instead of crashing."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"xi_p": -1.0}, "xi_p"),
        ({"xi_r": float("nan")}, "xi_r"),
        ({"gamma_w": 1.5}, "gamma_w"),
        ({"dt": 0.0}, "dt"),
        ({"max_force": -3.0}, "max_force"),
        ({"dof": 7}, "dof"),
    ],
)
def test_bad_controller_parameters_raise_config_error_naming_them(kwargs, key) -> None:
    params = {"dt": 0.01, "xi_p": 8.05, "xi_r": 1.05, "gamma_w": 0.7} | kwargs
    with pytest.raises(telerehab.ConfigError) as e:
        telerehab.MTDPC(**params)
    assert e.value.key == key
    assert isinstance(e.value, telerehab.TelerehabError) and isinstance(e.value, ValueError)


def test_wrong_dtype_and_shape_raise_array_error() -> None:
    c = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=2)
    with pytest.raises(telerehab.ArrayError) as e:
        c.run(np.zeros((10, 2), dtype=np.int64), np.zeros((10, 2)))
    assert e.value.key == "v_p" and "float64" in str(e.value)
    with pytest.raises(telerehab.ArrayError):
        c.run(np.zeros((10, 3)), np.zeros((10, 3)))
    with pytest.raises(telerehab.ArrayError) as e:
        c.run(np.zeros((10, 2)), np.zeros((9, 2)))
    assert e.value.key == "f_th_hat"
    with pytest.raises(telerehab.ArrayError):
        c.step(1.0, [1.0, 2.0])
    with pytest.raises(telerehab.ArrayError):
        telerehab.eop(np.zeros((4, 2, 2)), np.zeros((4, 2, 2)))
    with pytest.raises(telerehab.ArrayError):
        telerehab.eop([1.0, 2.0], np.zeros(2))


def test_error_tree() -> None:
    for cls in (telerehab.ConfigError, telerehab.ScenarioError, telerehab.ArrayError,
                telerehab.ModelError, telerehab.TelerehabIOError,
                telerehab.UnknownReproductionError):
        assert issubclass(cls, telerehab.TelerehabError)
