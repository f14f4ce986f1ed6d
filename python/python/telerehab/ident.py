"""Impedance identification from recordings ([lar] sec. III): ``identify_impedance`` of
:mod:`telerehab.lar`, under the name analysts look for."""

from __future__ import annotations

from .lar import AxisImpedance, identify_impedance

__all__ = ["AxisImpedance", "identify_impedance"]
