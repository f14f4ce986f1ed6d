"""Figures of every reproduction render headless to non-empty images."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

import telerehab

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

from telerehab import plot  # noqa: E402


@pytest.mark.parametrize("name", telerehab.reproductions())
def test_every_reproduction_has_a_figure(name: str, tmp_path: pathlib.Path) -> None:
    out = tmp_path / f"{name}.png"
    plot.save(telerehab.reproduce(name), str(out))
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_python_m_telerehab_reproduce_with_plot(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "sim2.png"
    proc = subprocess.run(
        [sys.executable, "-m", "telerehab", "reproduce", "mtdpc-sim2", "--plot", str(out)],
        capture_output=True, text=True, env={"MPLBACKEND": "Agg", "PATH": ""},
    )
    assert proc.returncode == 0, proc.stderr
    assert "[ok]" in proc.stdout and out.stat().st_size > 10_000
    bad = subprocess.run([sys.executable, "-m", "telerehab", "reproduce", "nope"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown reproduction" in bad.stderr
