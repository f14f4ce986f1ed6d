"""Projection-based force reflection ([projection], eqs. (12)-(17)), step by step or over arrays.

Sign convention: ``f_r`` is the force reflected to the master's motors; the patient feels
``-f_r``, so ``f_r . v_p > 0`` resists the motion. ``f_v = H_s v_p`` with ``H_s`` positive
real. Resistive laws give ``f_r = c f_v`` with ``c`` in [0, 1], assistive laws ``c`` in
[-1, 0]; the augmented laws (``beta > 0``) substitute ``+-beta f_v`` for a cancelled force.

    >>> import numpy as np, telerehab
    >>> r = telerehab.reflect(f_th_hat=np.array([-40.0, 25.0]), f_v=np.array([10.0, 10.0]))
    >>> r.f_r          # assistance passes (saturated at -f_v), resistance is cancelled
    array([-10.,   0.])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import _telerehab

__all__ = ["Reflection", "Reflector", "filter_hs", "reflect"]


@dataclass(frozen=True, repr=False)
class Reflection:
    """Output of :func:`reflect`: ``f_r`` in the input's shape, per-sample telemetry.

    ``fault`` holds the core's fault bits per sample (1 non-finite input, 2 input out of
    range, 4 saturated). ``repr`` gives the shape and counts, not the data: saturated and
    augmented samples, and ``refused`` samples (non-finite or out-of-range input).
    """

    f_r: np.ndarray
    ratio: np.ndarray
    coefficient: np.ndarray
    saturated: np.ndarray
    augmented: np.ndarray
    fault: np.ndarray

    def __repr__(self) -> str:
        return (
            f"Reflection(f_r: shape {self.f_r.shape}, samples={len(self.ratio)}, "
            f"saturated={int(np.count_nonzero(self.saturated))}, "
            f"augmented={int(np.count_nonzero(self.augmented))}, "
            f"refused={int(np.count_nonzero(np.asarray(self.fault) & 3))})"
        )


def _as_2d(x: np.ndarray | Sequence[float] | float, name: str) -> tuple[np.ndarray, tuple[int, ...]]:
    a = np.asarray(x, dtype=np.float64)
    shape = a.shape
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(-1, 1)
    elif a.ndim != 2:
        raise ValueError(f"{name} must have shape (T,) or (T, N), got {shape}")
    return np.ascontiguousarray(a), shape


def reflect(
    f_th_hat: np.ndarray | Sequence[float] | float,
    f_v: np.ndarray | Sequence[float] | float,
    therapy: str = "assistive",
    epsilon: float = 1e-6,
    beta: float = 0.0,
) -> Reflection:
    """Applies eq. (13)/(14) (``beta = 0``) or (16)/(17) to every sample.

    ``f_th_hat`` and ``f_v`` (N) have the same shape: ``(T,)`` for one DOF, ``(T, N)`` for
    N DOF (N <= 6), or a scalar. ``therapy`` is ``"resistive"`` or ``"assistive"``;
    ``epsilon`` (N^2) is the denominator floor; ``beta`` in [0, 1] the virtual therapist.
    """
    a, shape = _as_2d(f_th_hat, "f_th_hat")
    b, _ = _as_2d(f_v, "f_v")
    raw = _telerehab.reflect_array(therapy, a, b, epsilon, beta)
    f_r = raw["f_r"].reshape(shape) if len(shape) <= 1 else raw["f_r"]
    return Reflection(
        f_r=f_r,
        ratio=raw["ratio"],
        coefficient=raw["coefficient"],
        saturated=raw["saturated"],
        augmented=raw["augmented"],
        fault=raw["fault"],
    )


class Reflector:
    """The same law, one sample at a time (e.g. inside a Python control loop).

    ``step`` returns ``f_r`` with the shape of ``f_v``; ``telemetry`` describes the last step.
    """

    def __init__(self, therapy: str = "assistive", epsilon: float = 1e-6, beta: float = 0.0):
        self.therapy = therapy
        self.epsilon = float(epsilon)
        self.beta = float(beta)
        self.telemetry: dict[str, float | bool | int] = {}
        # Validate now, not at the first step.
        reflect(0.0, 0.0, therapy, self.epsilon, self.beta)

    def __repr__(self) -> str:
        return f"Reflector({self.therapy!r}, epsilon={self.epsilon!r}, beta={self.beta!r})"

    def step(self, f_th_hat, f_v):
        a = np.asarray(f_th_hat, dtype=np.float64)
        b = np.asarray(f_v, dtype=np.float64)
        r = reflect(a.reshape(1, -1), b.reshape(1, -1), self.therapy, self.epsilon, self.beta)
        self.telemetry = {
            "ratio": float(r.ratio[0]),
            "coefficient": float(r.coefficient[0]),
            "saturated": bool(r.saturated[0]),
            "augmented": bool(r.augmented[0]),
            "fault": int(r.fault[0]),
        }
        out = r.f_r[0]
        return float(out[0]) if b.ndim == 0 else out.reshape(b.shape)


def filter_hs(
    v_p: np.ndarray | Sequence[float],
    num: Sequence[float],
    den: Sequence[float],
    dt: float,
) -> np.ndarray:
    """``f_v = H_s(s) v_p`` (eq. 12) from rest, ``H_s = num/den`` (descending powers of s,
    positive real, refused with :class:`telerehab.ConfigError` otherwise), sampled every
    ``dt`` s (bilinear discretisation). ``v_p`` of shape (T,) or (T, N)."""
    a, shape = _as_2d(v_p, "v_p")
    out = _telerehab.filter_hs([float(x) for x in num], [float(x) for x in den], float(dt), a)
    return out.reshape(shape) if len(shape) <= 1 else out
