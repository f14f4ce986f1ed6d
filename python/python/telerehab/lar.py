"""Learn and replay ([lar]): identify a therapist's arm impedance from a recorded DFR session
and compute the impedance the patient felt.

``identify_impedance(p, f, dt)`` runs the core's identifier on numpy arrays: the handle
position ``p`` (m, measured from home) and the force the therapist's hand applies to the handle
``f`` (N), shape ``(n,)`` or ``(n, N)`` (one column per Cartesian axis), sampled every ``dt``
s. Per axis: zero-phase 20 Hz Butterworth pre-filter, central differences, the absorbed power
``P = -f p'`` and its debounced onsets, the least squares of eq. (27) over windows of
100-1000 ms, and the window search by VAF and positivity (Fig. 4).

``displayed_impedance(m, b, k, convention)`` gives the fit (49) ``M_d s + B_d + K_d / s`` of
eq. (45) for the Table-I (1 axis) or sec. V.B (2 axes) teleoperator; ``"consistent"`` (default)
matches a simulation of the teleoperator, ``"printed"`` reproduces the paper's numbers.

    >>> import telerehab.lar as lar
    >>> round(lar.displayed_impedance(1.92, 55.54, 1454.52, "printed").k, 1)
    3467.4
    >>> round(lar.displayed_impedance(1.92, 55.54, 1454.52).k, 1)
    2505.6
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

from . import _telerehab

__all__ = ["AxisImpedance", "DisplayedImpedance", "displayed_impedance", "identify_impedance"]


@dataclass(frozen=True)
class AxisImpedance:
    """One axis: ``m`` (kg), ``b`` (N s/m), ``k`` (N/m) (NaN when ``error`` is set), their SD
    over the all-positive fits, the chosen window ``t_w`` (s), ``nb_pos`` of ``nb_tot`` fits
    all-positive, their ``mean_vaf`` (%), the onset sample indices, the absorbed power (W,
    filtered signals) and the window table (``t_w, nb_pos, mean_vaf, m, b, k`` lists)."""

    m: float
    b: float
    k: float
    sd: list[float] = field(default_factory=list)
    t_w: float | None = None
    nb_pos: int | None = None
    nb_tot: int | None = None
    mean_vaf: float | None = None
    onsets: list[int] = field(default_factory=list)
    power: npt.NDArray[np.float64] | None = None
    table: dict[str, list[float]] = field(default_factory=dict)
    error: str | None = None


def identify_impedance(
    p: npt.ArrayLike,
    f: npt.ArrayLike,
    dt: float,
    *,
    fc: float | None = 20.0,
    p_on: float = 1e-3,
    e_min: float = 5e-3,
    t_ref: float = 1.0,
    vaf_min: float = 95.0,
) -> list[AxisImpedance]:
    """Identifies M, B, K per axis (see the module). ``fc=None`` skips the pre-filter."""
    raw: dict[str, Any] = _telerehab.lar_identify_impedance(
        np.asarray(p, dtype=float),
        np.asarray(f, dtype=float),
        float(dt),
        fc,
        p_on,
        e_min,
        t_ref,
        vaf_min,
    )
    out = []
    for a in raw["axes"]:
        out.append(
            AxisImpedance(
                m=a["m"],
                b=a["b"],
                k=a["k"],
                sd=a.get("sd", []),
                t_w=a.get("t_w"),
                nb_pos=a.get("nb_pos"),
                nb_tot=a.get("nb_tot"),
                mean_vaf=a.get("mean_vaf"),
                onsets=a["onsets"],
                power=a["power"],
                table=a.get("table", {}),
                error=a["error"],
            )
        )
    return out


@dataclass(frozen=True)
class DisplayedImpedance:
    """``M_d`` (kg), ``B_d`` (N s/m), ``K_d`` (N/m): floats for one axis, N x N lists else."""

    m: Any
    b: Any
    k: Any


def displayed_impedance(
    m: float | Sequence[float],
    b: float | Sequence[float],
    k: float | Sequence[float],
    convention: str = "consistent",
) -> DisplayedImpedance:
    """The fit (49) of ``Z_d`` (45) for the therapist ``diag(m s + b + k/s)``."""

    def as_list(x: float | Sequence[float]) -> list[float]:
        return [float(x)] if np.isscalar(x) else [float(v) for v in x]  # type: ignore[union-attr]

    ml, bl, kl = as_list(m), as_list(b), as_list(k)
    raw = _telerehab.lar_displayed_impedance(ml, bl, kl, convention)
    if len(ml) == 1:
        return DisplayedImpedance(raw["m"][0][0], raw["b"][0][0], raw["k"][0][0])
    return DisplayedImpedance(raw["m"], raw["b"], raw["k"])
