"""Trilateral mirror therapy ([mirror]): the guidance virtual fixture, the circle criterion
(21) and the trilateral stability checker. Impedances are ``(M, B, K)`` triples (kg, N s/m,
N/m); the dicts have the keys of ``telerehab stability circle --json`` and of one set of
``telerehab stability trilateral --json``.

    >>> import telerehab
    >>> telerehab.circle_criterion(1.5, 8.0, 25.0, 350.0, 400.0)["paper"]["holds"]
    True
"""

from __future__ import annotations

import os
from typing import Any, Sequence

from . import _telerehab
from ._telerehab import GuidanceFixture

__all__ = [
    "GuidanceFixture",
    "circle_criterion",
    "trilateral_stability",
    "trilateral_stability_file",
]

Impedance = Sequence[float]


def _z(name: str, z: Impedance) -> list[float]:
    v = [float(x) for x in z]
    if len(v) != 3:
        from .errors import ConfigError

        raise ConfigError(f"{name}: expected (M, B, K), got {len(v)} values", name)
    return v


def circle_criterion(
    m_y: float, b_y: float, k_y: float, kappa_min: float, kappa_max: float, dead_zone: bool = False
) -> dict[str, Any]:
    """Eq. (21), corrected: ``B_Y > sqrt(M_Y)(sqrt(K_Y + kappa_max) - sqrt(K_Y + kappa_min))``
    in the paper's sector and in the dead-zone sector ``[0, kappa_max]``; ``holds`` is the
    verdict of the chosen reading."""
    return _telerehab.circle_criterion_dict(
        float(m_y), float(b_y), float(k_y), float(kappa_min), float(kappa_max), bool(dead_zone)
    )


def trilateral_stability(
    *,
    therapist_arm: Impedance,
    therapist_local: Impedance,
    feedback: Impedance,
    pfl_arm: Impedance,
    pfl_local: Impedance,
    pfl_coupling: Impedance,
    pil_arm: Impedance,
    pil_local: Impedance,
    kappa_min: float,
    kappa_max: float,
    rtt: float,
) -> dict[str, Any]:
    """Every reading of the checker for one DOF: ``circle`` (21), ``small_gain`` (24) with the
    certified L1 norm, (25')-(27') and the printed readings, ``lti`` (RHP roots of
    ``1 - L e^{-sT}`` at ``rtt`` s and the delay margin, None when infinite)."""
    return _telerehab.trilateral_stability_dict(
        therapist_arm=_z("therapist_arm", therapist_arm),
        therapist_local=_z("therapist_local", therapist_local),
        feedback=_z("feedback", feedback),
        pfl_arm=_z("pfl_arm", pfl_arm),
        pfl_local=_z("pfl_local", pfl_local),
        pfl_coupling=_z("pfl_coupling", pfl_coupling),
        pil_arm=_z("pil_arm", pil_arm),
        pil_local=_z("pil_local", pil_local),
        kappa_min=float(kappa_min),
        kappa_max=float(kappa_max),
        rtt=float(rtt),
    )


def trilateral_stability_file(
    path_or_toml: str | os.PathLike[str], rtt: float | None = None
) -> dict[str, Any]:
    """``telerehab stability trilateral FILE.toml [--rtt S] --json`` from Python: the checker on
    every per-DOF set of a ``mirror`` scenario (a TOML file path or TOML text), at ``rtt`` s
    (default the scenario's ``tau1 + tau2``). Returns ``{"rtt": s, "sets": {name: set}}``,
    each set the dict of :func:`trilateral_stability`.

    A path that cannot be read raises :class:`TelerehabIOError` keyed ``path_or_toml``; a
    scenario that is not a mirror one raises :class:`ScenarioError` keyed ``experiment``.
    """
    from ._toml_text import toml_text

    text = toml_text(path_or_toml)
    return _telerehab.trilateral_stability_text_dict(text, None if rtt is None else float(rtt))
