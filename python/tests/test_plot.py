"""Figures of every reproduction render headless to non-empty images."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
from typing import Any

import pytest

import telerehab

# The whole set runs in the project venv; the clean-venv check of the same wheel
# (scripts/test-wheel.sh) runs one, to show the installed package works, not the physics again.
NAMES = (
    ["mtdpc-sim2"] if os.environ.get("TELEREHAB_WHEEL_TEST") == "1" else telerehab.reproductions()
)

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

from telerehab import plot  # noqa: E402


@pytest.mark.parametrize("name", NAMES)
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


@pytest.fixture(scope="module")
def sim2() -> telerehab.Result:
    return telerehab.reproduce("mtdpc-sim2")


def test_save_returns_the_path_it_wrote(sim2: telerehab.Result, tmp_path: pathlib.Path) -> None:
    out = tmp_path / "sim2.svg"
    written = plot.save(sim2, out)
    assert written == out and isinstance(written, pathlib.Path)
    assert out.read_text().lstrip().startswith("<?xml")
    assert plot.save(sim2, str(tmp_path / "b.png")) == tmp_path / "b.png"


def test_save_to_a_bad_path_raises_a_one_line_io_error(
    sim2: telerehab.Result, tmp_path: pathlib.Path
) -> None:
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    for bad in (tmp_path / "no/such/folder/x.png", tmp_path / "x.unknownformat"):
        with pytest.raises(telerehab.TelerehabIOError) as e:
            plot.save(sim2, bad)
        assert e.value.key == "path" and e.value.filename == str(bad)
        assert str(e.value).startswith(f"cannot write the figure `{bad}`: ")
        assert "\n" not in str(e.value)
    assert plt.get_fignums() == before, "no figure left open"


def test_sim2_figure_has_time_axis_phase_labels_and_title(sim2: telerehab.Result) -> None:
    import matplotlib.pyplot as plt

    fig = plot.mtdpc_sim2(sim2)
    try:
        assert fig._suptitle is not None and "Simulation II" in fig._suptitle.get_text()
        axes = fig.axes
        series = [ax for ax in axes if ax.get_lines() and ax.get_xlim()[1] > 100]
        assert len(series) == 4, "velocity and force of TDPC and M-TDPC against time"
        for ax in series:
            # The time axis is labelled on the lower plot of each column (shared axis).
            shared = [a for a in series if a is ax or ax.get_shared_x_axes().joined(a, ax)]
            assert any(a.get_xlabel() == "t [s]" for a in shared)
            switches = sorted(line.get_xdata()[0] for line in ax.get_lines()
                              if line.get_linestyle() == "--")
            assert switches == pytest.approx([60.0, 120.0])
            assert [t.get_text().strip() for t in ax.texts] == list(plot.SIM2_PHASES)
            assert [t.get_position()[0] for t in ax.texts] == pytest.approx([0.0, 60.0, 120.0])
    finally:
        plt.close(fig)


def _python_m(*args: str, **kw: Any) -> subprocess.CompletedProcess:
    env = {"MPLBACKEND": "Agg", "PATH": ""}
    return subprocess.run([sys.executable, "-m", "telerehab", *args], capture_output=True,
                          text=True, env=env, **kw)


def test_python_m_telerehab_plot_to_a_bad_path(tmp_path: pathlib.Path) -> None:
    bad = tmp_path / "missing-folder" / "sim2.png"
    proc = _python_m("reproduce", "mtdpc-sim2", "--plot", str(bad))
    assert proc.returncode == 2
    assert proc.stderr == f"telerehab: error: cannot write the figure `{bad}`: " \
        "No such file or directory\n"
    assert "[ok]" in proc.stdout  # the acceptance lines came first
    good = tmp_path / "sim2.png"
    proc = _python_m("reproduce", "mtdpc-sim2", "--plot", str(good))
    assert proc.returncode == 0 and good.exists()
    assert proc.stderr == f"telerehab: wrote the figure {good}\n"


@pytest.mark.parametrize("args", [("list",), ("reproduce", "mtdpc-sim2", "--json"),
                                  ("reproduce", "mtdpc-sim2")])
def test_python_m_telerehab_into_a_closed_pipe_is_quiet(args: tuple[str, ...]) -> None:
    # `python -m telerehab ... | head -c 0`: the reader is gone before anything is written.
    env = {"MPLBACKEND": "Agg", "PATH": ""}
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run([sys.executable, "-m", "telerehab", *args], stdout=w,
                              stderr=subprocess.PIPE, text=True, env=env)
    finally:
        os.close(w)
    assert proc.stderr == "" and proc.returncode == 0


def test_python_m_telerehab_piped_to_head() -> None:
    import shutil

    head = shutil.which("head")
    if head is None:
        pytest.skip("no `head` on PATH")
    env = {"MPLBACKEND": "Agg", "PATH": os.environ["PATH"]}
    proc = subprocess.run(f"'{sys.executable}' -m telerehab list | {head} -n 1; "
                          "exit ${PIPESTATUS[0]}", shell=True, executable="/bin/bash",
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.count("\n") == 1
