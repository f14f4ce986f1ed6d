"""telerehab.lar / telerehab.ident ([lar]): identification from arrays, Z_d in both readings,
and the reproductions."""

from __future__ import annotations

import numpy as np
import pytest

import telerehab
import telerehab.ident
import telerehab.lar as lar


def arm_record(m: float, b: float, k: float, seconds: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """A continuous-time arm pushed by smooth pulses every 2.5 s; RK4 at 0.1 ms, sampled at
    1 kHz. Returns the handle position and the hand's force on the handle."""
    dt, sub = 1e-3, 10
    h = dt / sub

    def push(t: float) -> float:
        tp = t % 2.5
        return 20.0 * np.sin(np.pi * (tp - 0.5) / 0.6) ** 2 if 0.5 <= tp < 1.1 else 0.0

    def acc(t: float, x: float, v: float) -> float:
        return (push(t) - b * v - k * x) / m

    n = int(seconds / dt)
    p, f = np.zeros(n), np.zeros(n)
    x = v = t = 0.0
    for i in range(n):
        a = acc(t, x, v)
        p[i], f[i] = x, -(m * a + b * v + k * x)
        for _ in range(sub):
            k1 = (v, acc(t, x, v))
            k2 = (v + 0.5 * h * k1[1], acc(t + 0.5 * h, x + 0.5 * h * k1[0], v + 0.5 * h * k1[1]))
            k3 = (v + 0.5 * h * k2[1], acc(t + 0.5 * h, x + 0.5 * h * k2[0], v + 0.5 * h * k2[1]))
            k4 = (v + h * k3[1], acc(t + h, x + h * k3[0], v + h * k3[1]))
            x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            t += h
    return p, f


def test_identification_from_arrays_recovers_the_arm() -> None:
    p, f = arm_record(1.92, 55.54, 1454.52)
    (axis,) = telerehab.ident.identify_impedance(p, f, 1e-3)
    assert axis.error is None
    assert axis.m == pytest.approx(1.92, rel=1e-3)
    assert axis.b == pytest.approx(55.54, rel=1e-3)
    assert axis.k == pytest.approx(1454.52, rel=1e-3)
    assert axis.nb_pos == axis.nb_tot == len(axis.onsets) == 5
    assert len(axis.table["t_w"]) == 91 and axis.mean_vaf > 99.9


def test_two_axes_and_a_reversed_force_sign() -> None:
    p1, f1 = arm_record(1.92, 55.54, 1454.52)
    p2, f2 = arm_record(0.5, 13.0, 300.0)
    axes = lar.identify_impedance(np.column_stack([p1, p2]), np.column_stack([f1, f2]), 1e-3)
    assert [a.k for a in axes] == pytest.approx([1454.52, 300.0], rel=2e-3)
    # Wrong sign convention (force on the hand instead of on the handle): no feasible window.
    (bad,) = lar.identify_impedance(p1, -f1, 1e-3)
    assert bad.error is not None and np.isnan(bad.m)


def test_displayed_impedance_both_readings() -> None:
    printed = lar.displayed_impedance(1.92, 55.54, 1454.52, "printed")
    assert printed.k == pytest.approx(3467.36, rel=2e-4)
    assert printed.b == pytest.approx(160.14, rel=5e-3)
    consistent = lar.displayed_impedance(1.92, 55.54, 1454.52)
    assert consistent.k == pytest.approx(1 / (0.5 / 1454.52 + 0.2667**2 / 1285.03), rel=1e-9)
    two = lar.displayed_impedance([3.379, 0.518], [25.15, 12.96], [980.552, 112.617])
    assert two.k[0][0] == pytest.approx(3126.9, abs=0.5)
    with pytest.raises(telerehab.ConfigError):
        lar.displayed_impedance(1.0, 1.0, 1.0, "other")
