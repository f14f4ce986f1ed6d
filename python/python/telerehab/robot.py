"""Robot models of the shipped devices: kinematics, mass matrices and regressors.

Devices: ``"planar2"`` (2-DOF planar rehabilitation robot, patient side), ``"phantom3"``
(3-DOF Phantom-like device), ``"phantom3_locked"`` (the same with joint 3 locked at ``q3``;
task coordinates: horizontal x-y of the tip), ``"handle1"`` (1-DOF rotary handle). The models
are built from the URDF files under ``crates/sim/robots``. SI units, angles in rad.

The regressor satisfies ``regressor(d, q, qd, xi1, xi2) @ parameters(d) ==
M(q) xi1 + C(q, qd) xi2 + G(q) + F(qd)`` ([aan] Property 1, eq. 6); with
``cartesian=True`` the same identity holds for the Cartesian M_x, C_x, G_x, F_x of eq. (A4).
Near a singularity the Cartesian functions raise :class:`SingularConfigurationError`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from . import _telerehab
from .errors import SingularConfigurationError

__all__ = [
    "DEVICES",
    "SingularConfigurationError",
    "cartesian_mass_matrix",
    "fk",
    "jacobian",
    "mass_matrix",
    "parameters",
    "regressor",
]

#: The device names, from the extension (the simulator's devices plus ``phantom3_locked``).
DEVICES: tuple[str, ...] = tuple(_telerehab.robot_devices())


def _arr(x: npt.ArrayLike) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1))


def fk(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray:
    """End-effector position (m)."""
    return _telerehab.robot_fk(device, _arr(q), q3)


def jacobian(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray:
    """Jacobian dx/dq (m/rad)."""
    return _telerehab.robot_jacobian(device, _arr(q), q3)


def mass_matrix(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray:
    """Joint-space inertia matrix M(q) (kg m^2), armature included."""
    return _telerehab.robot_mass_matrix(device, _arr(q), q3)


def cartesian_mass_matrix(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray:
    """Cartesian inertia M_x = J^-T M J^-1 (kg); raises near a singularity."""
    return _telerehab.robot_cartesian_mass(device, _arr(q), q3)


def parameters(device: str, q3: float = 0.0) -> np.ndarray:
    """The parameter vector delta of the regressor (documented in the Rust models)."""
    return _telerehab.robot_parameters(device, q3)


def regressor(
    device: str,
    q: npt.ArrayLike,
    qd: npt.ArrayLike,
    xi1: npt.ArrayLike,
    xi2: npt.ArrayLike,
    cartesian: bool = False,
    q3: float = 0.0,
) -> np.ndarray:
    """Regressor R(xi1, xi2, q, qd), shape (N, P)."""
    return _telerehab.robot_regressor(
        device, _arr(q), _arr(qd), _arr(xi1), _arr(xi2), cartesian, q3
    )
