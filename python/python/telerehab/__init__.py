"""telerehab: haptics-enabled tele-rehabilitation from Python.

Rerun the source papers' experiments and look at their traces::

    import telerehab
    r = telerehab.reproduce("mtdpc-sim2")
    r.metrics["frr"]["mtdpc"]["assistive"]   # fraction, same keys as `telerehab ... --json`
    r.traces["mtdpc"]["v_p"]                 # numpy float64 array, unit r.units["v_p"] (m/s)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _telerehab
from ._toml_text import toml_text
from .reflection import Reflection, Reflector, filter_hs, reflect
from .mirror import (
    GuidanceFixture,
    circle_criterion,
    trilateral_stability,
    trilateral_stability_file,
)
from .stability import (
    HinfNorm,
    L1Norm,
    SmallGain,
    hinf_norm,
    is_positive_real,
    l1_norm,
    positive_real_reason,
    small_gain,
)
from ._telerehab import (
    AanMaster,
    AanSlave,
    CircleTarget,
    MTDPC,
    TDPC,
    VirtualTherapist,
    WindowedEnergyObserver,
    eop,
    predicted_reflection_ratio,
    sop,
    strong_passivity,
)
from .errors import (
    ArrayError,
    ConfigError,
    ModelError,
    ScenarioError,
    SingularConfigurationError,
    TelerehabError,
    TelerehabIOError,
    UnknownReproductionError,
)

from . import robot  # noqa: E402  (needs _telerehab loaded)

__version__: str = _telerehab.__version__

__all__ = [
    "AanMaster",
    "AanSlave",
    "CircleTarget",
    "MTDPC",
    "TDPC",
    "ArrayError",
    "ConfigError",
    "HinfNorm",
    "L1Norm",
    "Reflection",
    "Reflector",
    "SmallGain",
    "filter_hs",
    "GuidanceFixture",
    "circle_criterion",
    "trilateral_stability",
    "trilateral_stability_file",
    "hinf_norm",
    "is_positive_real",
    "l1_norm",
    "positive_real_reason",
    "reflect",
    "small_gain",
    "ModelError",
    "Result",
    "VirtualTherapist",
    "WindowedEnergyObserver",
    "eop",
    "predicted_reflection_ratio",
    "read_mcap",
    "decode_payload",
    "sop",
    "strong_passivity",
    "ScenarioError",
    "SingularConfigurationError",
    "TelerehabError",
    "TelerehabIOError",
    "UnknownReproductionError",
    "reproduce",
    "reproductions",
    "robot",
    "run_scenario",
]


@dataclass(repr=False)
class Result:
    """Metrics and traces of a reproduction or scenario run.

    ``metrics`` is the nested dict printed by the CLI's ``--json`` (fractions, SI units);
    ``traces[run][signal]`` is a float64 array sampled at the controller rate, with
    ``units[signal]`` its unit; ``acceptance`` lists the reproduction's acceptance lines.
    ``repr(result)`` summarises it (runs, samples, metric names, acceptance) without the data.
    """

    name: str
    metrics: dict[str, Any]
    traces: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)

    @property
    def acceptance(self) -> list[dict[str, Any]]:
        return list(self.metrics.get("acceptance", []))

    @property
    def accepted(self) -> bool:
        """True when every acceptance line holds (reproductions only)."""
        return bool(self.acceptance) and all(c["passed"] for c in self.acceptance)

    def to_dataframe(self, run: str) -> Any:
        """One run's traces as a pandas DataFrame (needs the optional pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("Result.to_dataframe needs pandas: pip install pandas") from e
        return pd.DataFrame(self.traces[run])

    def __repr__(self) -> str:
        runs = []
        for run, cols in self.traces.items():
            n = len(next(iter(cols.values()))) if cols else 0
            runs.append(f"{run!r}: {n} samples x {len(cols)} signals")
        metrics = [k for k in self.metrics if k != "acceptance"]
        parts = [repr(self.name), "runs={" + ", ".join(runs) + "}", f"metrics={metrics}"]
        if self.acceptance:
            ok = sum(1 for c in self.acceptance if c["passed"])
            parts.append(f"acceptance={ok}/{len(self.acceptance)} passed")
        return f"Result({', '.join(parts)})"


def _result(raw: dict[str, Any]) -> Result:
    metrics = json.loads(raw["metrics_json"])
    return Result(name=raw["name"], metrics=metrics, traces=raw["traces"], units=raw["units"])


def reproductions() -> list[str]:
    """Names of the reproductions (`telerehab list`)."""
    return list(_telerehab.reproduction_names())


def reproduce(name: str) -> Result:
    """Runs a named reproduction, e.g. ``"mtdpc-sim2"``.

    Raises :class:`UnknownReproductionError` (``key == "name"``) for a name not in
    :func:`reproductions`.
    """
    try:
        raw = _telerehab.reproduce(name)
    except TelerehabError as e:
        if e.key is None:
            e.key = "name"
        raise
    return _result(raw)


def run_scenario(path_or_toml: str | os.PathLike[str]) -> Result:
    """Runs a scenario from a TOML file path or from TOML text.

    A path that cannot be read raises :class:`TelerehabIOError` with ``key ==
    "path_or_toml"`` and ``filename`` the path; a refused scenario raises
    :class:`ScenarioError` or :class:`ConfigError` keyed by the scenario key.
    """
    text = toml_text(path_or_toml)
    try:
        raw = _telerehab.run_scenario_text(text)
    except TelerehabError as e:
        if e.key is None:
            e.key = "path_or_toml"
        raise
    return _result(raw)


def decode_payload(kind: str, payload: bytes) -> dict[str, float]:
    """Decodes one payload as it travels on a session's services (raw bytes, e.g. a zenoh
    sample's payload on ``telerehab/<session>/<site>/telemetry``) into ``{field: float}``
    with the field names of :func:`read_mcap` (``header.seq``, ``velocity[0]``, ...).

    ``kind`` is ``"telemetry"``, ``"events"``, ``"link"``, ``"device_state"`` or
    ``"device_command"``; another kind raises :class:`ConfigError` (``key == "kind"``), a
    payload of the wrong size :class:`TelerehabIOError` (``key == "payload"``).
    """
    return _telerehab.decode_payload(kind, bytes(payload))


def read_mcap(path: str | os.PathLike[str]) -> dict[str, dict[str, np.ndarray]]:
    """Reads a session log written by ``telerehab log`` (complete, or cut short by a crash):
    ``{topic: {field: float64 array}}``, decoded with the schemas stored in the file.

    A file that cannot be read or decoded raises :class:`TelerehabIOError` with ``key ==
    "path"`` and ``filename`` the path.
    """
    try:
        return _telerehab.read_mcap(path)
    except TelerehabIOError as e:
        e.key = "path"
        e.filename = os.fspath(path)
        raise
