"""Stability tools ([projection]): L1 norms, the small-gain test of eq. (15), positive realness
and the H-infinity norm. Transfer functions are ``(num, den)`` coefficient lists in
descending powers of s, as for ``telerehab stability``.

    >>> import telerehab
    >>> telerehab.l1_norm([1, 0], [80, 5]).l1            # Z_p^-1 for Z_p = 80 + 5/s
    0.025...
    >>> telerehab.small_gain(([35, 2], [1, 0]), ([80, 5], [1, 0])).verdict
    'not_provable'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

from . import _telerehab

__all__ = ["HinfNorm", "L1Norm", "SmallGain", "hinf_norm", "is_positive_real", "l1_norm", "small_gain"]

Coefficients = Sequence[float]


def _c(x: Coefficients) -> list[float]:
    return [float(v) for v in x]


@dataclass(frozen=True)
class L1Norm:
    """``l1`` is None (and ``bounded`` False) for integrators, unstable or improper systems;
    otherwise the true norm lies in ``[l1, l1 + error_bound]``."""

    l1: float | None
    bounded: bool
    error_bound: float | None
    reason: str | None


@dataclass(frozen=True)
class SmallGain:
    """Eq. (15): ``verdict`` is ``"stable"`` when ``||H_s||_1 ||Z_p^-1||_1 < 1`` is certified,
    else ``"not_provable"`` with ``reason`` (the condition is sufficient only)."""

    product: float | None
    product_upper: float | None
    verdict: str
    reason: str | None
    hs_l1: float | None
    zp_inv_l1: float | None

    @property
    def stable(self) -> bool:
        return self.verdict == "stable"


class HinfNorm(NamedTuple):
    """Result of :func:`hinf_norm`; still unpacks as ``peak, omega = hinf_norm(...)``."""

    #: ``max |H(j omega)|`` over the grid, in the unit of H (e.g. N s/m for an impedance).
    peak: float
    #: The angular frequency of the peak (rad/s), inside ``[w_min, w_max]``.
    omega: float


def l1_norm(num: Coefficients, den: Coefficients) -> L1Norm:
    """The L1 norm ``int |h(t)| dt`` (plus the feed-through) of ``num(s)/den(s)``."""
    return L1Norm(**_telerehab.l1_norm_dict(_c(num), _c(den)))


def small_gain(
    hs: tuple[Coefficients, Coefficients], zp: tuple[Coefficients, Coefficients]
) -> SmallGain:
    """Eq. (15) for ``H_s = hs[0]/hs[1]`` and the patient impedance ``Z_p = zp[0]/zp[1]``
    (eq. 3; the test takes the L1 norm of its inverse)."""
    return SmallGain(**_telerehab.small_gain_dict(_c(hs[0]), _c(hs[1]), _c(zp[0]), _c(zp[1])))


def is_positive_real(num: Coefficients, den: Coefficients) -> bool:
    """True when ``num(s)/den(s)`` is positive real (passive); see also
    :func:`positive_real_reason`."""
    return _telerehab.positive_real_reason(_c(num), _c(den)) is None


def positive_real_reason(num: Coefficients, den: Coefficients) -> str | None:
    """None when positive real, else why not."""
    return _telerehab.positive_real_reason(_c(num), _c(den))


def hinf_norm(
    num: Coefficients, den: Coefficients, w_min: float = 1e-4, w_max: float = 1e5,
    points: int = 2000,
) -> HinfNorm:
    """The H-infinity norm of ``num(s)/den(s)`` as :class:`HinfNorm` ``(peak, omega)``:
    ``peak = max |H(j omega)|`` (unit of H) over ``points`` log-spaced angular frequencies in
    ``[w_min, w_max]`` rad/s, refined around the largest, and ``omega`` where it occurs (rad/s).
    A system with no finite norm (a pole on the imaginary axis, unstable, improper) raises
    :class:`telerehab.ConfigError` with ``key == "h"``.

        >>> telerehab.hinf_norm([-400, -25], [80, 5])
        HinfNorm(peak=5.0..., omega=...)
    """
    peak, omega = _telerehab.hinf_norm_grid(_c(num), _c(den), w_min, w_max, points)
    return HinfNorm(peak, omega)
