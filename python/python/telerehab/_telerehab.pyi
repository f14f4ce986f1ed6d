"""Type stubs of the extension module telerehab._telerehab (hand-written, checked by stubtest)."""

import os
from typing import Any, final

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "__version__",
    "robot_devices",
    "robot_fk",
    "robot_jacobian",
    "robot_mass_matrix",
    "robot_cartesian_mass",
    "robot_parameters",
    "robot_regressor",
    "reproduce",
    "run_scenario_text",
    "reproduction_names",
    "MTDPC",
    "TDPC",
    "WindowedEnergyObserver",
    "eop",
    "sop",
    "strong_passivity",
    "predicted_reflection_ratio",
    "VirtualTherapist",
    "GuidanceFixture",
    "circle_criterion_dict",
    "trilateral_stability_dict",
    "trilateral_stability_text_dict",
    "reflect_array",
    "filter_hs",
    "l1_norm_dict",
    "small_gain_dict",
    "positive_real_reason",
    "hinf_norm_grid",
    "read_mcap",
    "decode_payload",
    "lar_identify_impedance",
    "lar_displayed_impedance",
    "CircleTarget",
    "AanMaster",
    "AanSlave",
]

_Array = npt.NDArray[np.float64]
_Sample = float | list[float] | npt.NDArray[np.float64]

def reproduce(name: str) -> dict[str, Any]: ...
def run_scenario_text(text: str) -> dict[str, Any]: ...
def reproduction_names() -> list[str]: ...
def robot_devices() -> list[str]: ...
def robot_fk(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray: ...
def robot_jacobian(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray: ...
def robot_mass_matrix(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray: ...
def robot_cartesian_mass(device: str, q: npt.ArrayLike, q3: float = 0.0) -> np.ndarray: ...
def robot_parameters(device: str, q3: float = 0.0) -> np.ndarray: ...
def robot_regressor(
    device: str,
    q: npt.ArrayLike,
    qd: npt.ArrayLike,
    xi1: npt.ArrayLike,
    xi2: npt.ArrayLike,
    cartesian: bool = False,
    q3: float = 0.0,
) -> np.ndarray: ...

@final
class MTDPC:
    """Modulated time-domain passivity control ([mtdpc], eqs. 28-40)."""

    def __new__(
        cls,
        *,
        dt: float,
        xi_p: float,
        xi_r: float,
        gamma_w: float,
        dof: int = 1,
        max_force: float | None = None,
        max_damping: float | None = None,
    ) -> MTDPC: ...
    def step(self, v_p: _Sample, f_th_hat: _Sample) -> Any: ...
    def run(self, v_p: _Array, f_th_hat: _Array) -> tuple[_Array, dict[str, Any]]: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7, dof=1)``, plus the limits."""

    @property
    def telemetry(self) -> dict[str, float]: ...
    @property
    def dof(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def xi_p(self) -> float: ...
    @property
    def xi_r(self) -> float: ...
    @property
    def gamma_w(self) -> float: ...

@final
class TDPC:
    """One-port time-domain passivity control (no limb credit)."""

    def __new__(
        cls,
        *,
        dt: float,
        gamma_w: float = 1.0,
        dof: int = 1,
        max_force: float | None = None,
        max_damping: float | None = None,
    ) -> TDPC: ...
    def step(self, v_p: _Sample, f_th_hat: _Sample) -> Any: ...
    def run(self, v_p: _Array, f_th_hat: _Array) -> tuple[_Array, dict[str, Any]]: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``TDPC(dt=0.01, gamma_w=1.0, dof=1)``, plus max_force/max_damping when set."""

    @property
    def telemetry(self) -> dict[str, float]: ...
    @property
    def dof(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def gamma_w(self) -> float: ...

@final
class WindowedEnergyObserver:
    """The windowed energy observer of eq. (40)."""

    def __new__(cls, *, gamma_w: float, dt: float) -> WindowedEnergyObserver: ...
    def observe(self, power: float) -> float: ...
    def record_dissipation(self, power: float) -> None: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``WindowedEnergyObserver(gamma_w=0.7, dt=0.01, observed=0.0)``."""

    @property
    def observed(self) -> float: ...

@final
class VirtualTherapist:
    """A programmed virtual therapist ([mtdpc], eqs. 6-8)."""

    def __new__(cls, *, dt: float, mode: str, gain: float, dof: int = 1) -> VirtualTherapist: ...
    def set_mode(self, mode: str, gain: float) -> None: ...
    def step(self, v_th: _Sample, x_goal: _Sample | None = None) -> Any: ...
    def run(self, v_th: _Array, x_goal: _Array | None = None) -> _Array: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``VirtualTherapist(dt=0.01, mode='power_assistive', gain=16.0, dof=1)``."""

    @property
    def mode(self) -> str: ...
    @property
    def gain(self) -> float: ...
    @property
    def dof(self) -> int: ...

@final
class CircleTarget:
    """The circle target of [aan] sec. 6.1 with its speed ramp."""

    def __new__(
        cls, *, centre: tuple[float, float] = ..., radius: float = 0.1,
        speed: float = 0.05, start_angle: float = 0.0, clockwise: bool = False,
        ramp: float = 5.0,
    ) -> CircleTarget: ...
    def frame(self, t: float) -> _Array: ...
    def frames(self, t: _Array) -> _Array: ...
    def __repr__(self) -> str:
        """``CircleTarget(radius=0.1, omega=0.5)``."""

@final
class AanMaster:
    """The master (patient) controller of [aan] on planar2: eqs. (2), (9), (20), (22)."""

    def __new__(
        cls, *, dt: float = 0.001, k: float = 400.0, c: float = 37.33, m: float = 1.78,
        alpha_f: float = 4.0, mapping: str = "cartesian", model_error: float = 0.3,
        safeguards: bool = True,
    ) -> AanMaster: ...
    def step(
        self, q: _Sample, qd: _Sample, f_pa: _Sample, f_th: _Sample, target: _Sample
    ) -> _Array: ...
    def run(
        self, q: _Array, qd: _Array, f_pa: _Array, f_th: _Array, target: _Array
    ) -> tuple[_Array, dict[str, _Array]]: ...
    def telemetry(self) -> dict[str, Any]: ...
    def delta_hat(self) -> _Array: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``AanMaster(k=400.0, c=37.33, m=1.78)``."""

@final
class AanSlave:
    """The slave (therapist) controller of [aan] on phantom3: eqs. (10), (20), (22)."""

    def __new__(
        cls, *, dt: float = 0.001, alpha_x: float = 3.0, mapping: str = "cartesian",
        model_error: float = 0.3, safeguards: bool = True, gamma_max: float = 0.2,
    ) -> AanSlave: ...
    def step(
        self, q: _Sample, qd: _Sample, f_h: _Sample, master: _Sample, target: _Sample
    ) -> _Array: ...
    def run(
        self, q: _Array, qd: _Array, f_h: _Array, master: _Array, target: _Array
    ) -> tuple[_Array, dict[str, _Array]]: ...
    def telemetry(self) -> dict[str, Any]: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``AanSlave(origin=[...])``."""

@final
class GuidanceFixture:
    """The guidance virtual fixture of [mirror] eq. (2), stiffness projected on its bounds."""

    def __new__(
        cls,
        *,
        radius: float,
        kappa_min: float,
        kappa_max: float,
        dead_zone: str = "hard",
        gamma: float | None = None,
        dt: float | None = None,
        dof: int = 2,
    ) -> GuidanceFixture: ...
    def step(self, x_des: _Sample, x: _Sample, kappa: float = ...) -> Any: ...
    def run(self, x_des: _Array, x: _Array, kappa: Any = None) -> _Array: ...
    def reset(self) -> None: ...
    def __repr__(self) -> str:
        """``GuidanceFixture(radius=0.005, kappa_min=350.0, kappa_max=400.0, dead_zone='hard', dof=2)``."""

    @property
    def telemetry(self) -> dict[str, Any]: ...
    @property
    def kappa(self) -> float: ...
    @property
    def dof(self) -> int: ...

def circle_criterion_dict(
    m_y: float, b_y: float, k_y: float, kappa_min: float, kappa_max: float, dead_zone: bool = False
) -> dict[str, Any]: ...
def trilateral_stability_dict(
    *,
    therapist_arm: tuple[float, float, float] | list[float],
    therapist_local: tuple[float, float, float] | list[float],
    feedback: tuple[float, float, float] | list[float],
    pfl_arm: tuple[float, float, float] | list[float],
    pfl_local: tuple[float, float, float] | list[float],
    pfl_coupling: tuple[float, float, float] | list[float],
    pil_arm: tuple[float, float, float] | list[float],
    pil_local: tuple[float, float, float] | list[float],
    kappa_min: float,
    kappa_max: float,
    rtt: float,
) -> dict[str, Any]: ...
def trilateral_stability_text_dict(text: str, rtt: float | None = None) -> dict[str, Any]: ...
def eop(f_react: _Array, v: _Array, dt: float = 0.001) -> float | None: ...
def sop(f_p: _Array, v: _Array, dt: float = 0.001) -> float | None: ...
def strong_passivity(xi_p: float, delta_th: float, xi_r: float) -> dict[str, Any]: ...
def predicted_reflection_ratio(xi_p: float, xi_r: float, delta_th: float) -> float: ...
def reflect_array(
    therapy_name: str, f_th_hat: np.ndarray, f_v: np.ndarray, epsilon: float = 1e-6,
    beta: float = 0.0,
) -> dict[str, np.ndarray]: ...
def filter_hs(num: list[float], den: list[float], dt: float, v_p: np.ndarray) -> np.ndarray: ...
def l1_norm_dict(num: list[float], den: list[float]) -> dict[str, Any]: ...
def small_gain_dict(
    hs_num: list[float], hs_den: list[float], zp_num: list[float], zp_den: list[float]
) -> dict[str, Any]: ...
def positive_real_reason(num: list[float], den: list[float]) -> str | None: ...
def hinf_norm_grid(
    num: list[float], den: list[float], w_min: float = 1e-4, w_max: float = 1e5,
    points: int = 2000,
) -> tuple[float, float]:
    """``(peak, omega)``; :func:`telerehab.hinf_norm` returns it as ``HinfNorm``."""

def read_mcap(path: str | os.PathLike[str]) -> dict[str, dict[str, npt.NDArray[np.float64]]]: ...
def decode_payload(kind: str, payload: bytes) -> dict[str, float]: ...

def lar_identify_impedance(
    p: npt.ArrayLike,
    f: npt.ArrayLike,
    dt: float,
    fc: float | None = ...,
    p_on: float = 1e-3,
    e_min: float = 5e-3,
    t_ref: float = 1.0,
    vaf_min: float = 95.0,
) -> dict[str, Any]: ...
def lar_displayed_impedance(
    m: list[float], b: list[float], k: list[float], convention: str = "consistent"
) -> dict[str, Any]: ...
