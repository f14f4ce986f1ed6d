#!/usr/bin/env python3
"""A remote observer of a running telerehab session (a clinic dashboard) over zenoh.

It connects to a site's bridge with mutual TLS (a certificate signed by the clinic's CA whose
common name the bridge admits with ``--observer-cn``), subscribes to that site's telemetry and
events, prints a line per ``--every`` telemetry samples while the session runs, and at the end
a summary (``--json``: one object) and optionally a plot (``--plot out.png``). The bridge's
access control lets an observer subscribe to nothing else and publish nothing.

    # the linked session on one machine, with an observer certificate `dashboard`:
    telerehab link session --sim --duration 30 --observer dashboard --out /tmp/s &
    # the observer joins the therapist's network namespace (from /tmp/s/observer.json):
    ip netns exec "$(jq -r .netns /tmp/s/observer.json)" \\
        python python/examples/zenoh_observer.py --observer-file /tmp/s/observer.json --seconds 10

    # between two hosts: the clinic's bridge runs with --observer-cn dashboard --telemetry
    python python/examples/zenoh_observer.py --connect quic/clinic.example.org:7447 \\
        --ca pki/ca.pem --cert pki/dashboard.pem --key pki/dashboard.key \\
        --session s1 --site therapist

Needs the ``eclipse-zenoh`` package (PyPI, the same 1.x protocol as the bridges) and
``telerehab`` (for the payload layout). Exit status: 0 when telemetry arrived, 2 when none
did within ``--seconds`` (the bridge refused the certificate, or no session is running), 64
for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

EXIT_NOTHING_RECEIVED = 2
EXIT_USAGE = 64


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description="Observe a telerehab session's telemetry over zenoh with mutual TLS.",
        epilog="Exit status: 0 telemetry received, 2 nothing received, 64 bad arguments.",
    )
    p.add_argument(
        "--observer-file",
        type=Path,
        help="observer.json written by `telerehab link session --observer NAME` "
        "(endpoint, certificate files, session, site); the flags below override it",
    )
    p.add_argument("--connect", help="the bridge's endpoint, e.g. quic/clinic.example.org:7447")
    p.add_argument("--ca", help="the clinic CA's certificate (PEM)")
    p.add_argument("--cert", help="this observer's certificate (PEM), signed by the CA")
    p.add_argument("--key", help="this observer's private key (PEM)")
    p.add_argument("--session", help="the session name")
    p.add_argument("--site", help="the observed site (default therapist)")
    p.add_argument(
        "--seconds", type=float, default=5.0, help="how long to observe (s; default 5)"
    )
    p.add_argument(
        "--every", type=int, default=500, help="print one line per N telemetry samples (0: none)"
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--plot", type=Path, help="save a plot of the telemetry to this file (PNG)")
    a = p.parse_args(argv)
    if a.observer_file is not None:
        try:
            f = json.loads(a.observer_file.read_text())
        except (OSError, ValueError) as e:
            p.error(f"--observer-file {a.observer_file}: {e}")
        for k, key in [("connect", "endpoint"), ("ca", "ca"), ("cert", "cert"), ("key", "key"),
                       ("session", "session"), ("site", "site")]:
            if getattr(a, k) is None:
                setattr(a, k, f.get(key))
    a.site = a.site or "therapist"
    missing = [f"--{k}" for k in ("connect", "ca", "cert", "key", "session") if not getattr(a, k)]
    if missing:
        p.error("missing " + ", ".join(missing) + " (or --observer-file)")
    for k in ("ca", "cert", "key"):
        if not Path(getattr(a, k)).is_file():
            p.error(f"--{k} {getattr(a, k)}: no such file")
    if not (math.isfinite(a.seconds) and a.seconds > 0):
        p.error(f"--seconds {a.seconds}: must be a positive number of seconds")
    if a.every < 0:
        p.error(f"--every {a.every}: must be >= 0")
    return a


def zenoh_config(a: argparse.Namespace) -> str:
    """The observer's zenoh configuration (JSON5): a client of the bridge, mutual TLS, no
    listener and no discovery."""
    return json.dumps({
        "mode": "client",
        "connect": {"endpoints": [a.connect], "timeout_ms": 10000, "exit_on_failure": False},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"tls": {
            "root_ca_certificate": str(a.ca),
            "connect_certificate": str(a.cert),
            "connect_private_key": str(a.key),
            "enable_mtls": True,
            "verify_name_on_connect": True,
        }}},
    })


class Observed:
    """What arrived, per kind; filled from zenoh's callback threads."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.telemetry: list[dict[str, float]] = []
        self.events: list[dict[str, float]] = []
        self.undecodable = 0
        self.first_arrival: float | None = None


def observe(a: argparse.Namespace) -> dict[str, Any]:
    import zenoh

    from telerehab import decode_payload

    telemetry_key = f"telerehab/{a.session}/{a.site}/telemetry"
    events_key = f"telerehab/{a.session}/{a.site}/events"
    got = Observed()

    def on(kind: str, into: list[dict[str, float]]):
        def cb(sample: Any) -> None:
            try:
                d = decode_payload(kind, sample.payload.to_bytes())
            except Exception:  # a payload of another layout: counted, never fatal
                with got.lock:
                    got.undecodable += 1
                return
            with got.lock:
                if got.first_arrival is None:
                    got.first_arrival = time.monotonic()
                into.append(d)
                n = len(got.telemetry)
            if kind == "telemetry" and a.every and n % a.every == 0:
                print(
                    f"t {d['site_time']:8.3f} s  state {int(d['state'])}  "
                    f"v {d['velocity[0]']:+.4f} m/s  f_out {d['force_out[0]']:+.3f} N  "
                    f"alpha {d['alpha']:.2f} N s/m  E {d['credited_energy']:+.4f} J",
                    file=sys.stderr,
                    flush=True,
                )
        return cb

    conf = zenoh.Config.from_json5(zenoh_config(a))
    started = time.monotonic()
    error = None
    try:
        with zenoh.open(conf) as session:
            session.declare_subscriber(telemetry_key, on("telemetry", got.telemetry))
            session.declare_subscriber(events_key, on("events", got.events))
            deadline = started + a.seconds
            while time.monotonic() < deadline:
                time.sleep(0.05)
    except zenoh.ZError as e:
        # No session at all: the TLS handshake was refused (e.g. a certificate of another
        # CA) or the bridge is unreachable.
        error = f"cannot connect to {a.connect}: {e}"
    with got.lock:
        tele = list(got.telemetry)
        events = list(got.events)
    seqs = [int(t["header.seq"]) for t in tele]
    gaps = sum(1 for x, y in zip(seqs, seqs[1:]) if y != x + 1)
    span = (tele[-1]["site_time"] - tele[0]["site_time"]) if len(tele) > 1 else 0.0
    finite = all(math.isfinite(v) for t in tele for v in t.values())
    summary: dict[str, Any] = {
        "endpoint": a.connect,
        "session": a.session,
        "site": a.site,
        "seconds": a.seconds,
        "telemetry": {
            "samples": len(tele),
            "first_seq": seqs[0] if seqs else None,
            "last_seq": seqs[-1] if seqs else None,
            "sequence_gaps": gaps,
            "rate_hz": (len(tele) - 1) / span if span > 0 else None,
            "all_finite": finite,
            "max_abs_force_out_n": max((abs(t["force_out[0]"]) for t in tele), default=None),
            "min_credited_energy_j": min((t["credited_energy"] for t in tele), default=None),
        },
        "events": len(events),
        "undecodable": got.undecodable,
        "error": error,
        "connect_to_first_sample_s": (got.first_arrival - started)
        if got.first_arrival is not None else None,
    }
    if a.plot is not None and tele:
        plot(tele, a.plot, f"{a.session} / {a.site}")
        summary["plot"] = str(a.plot)
    return summary


def plot(tele: list[dict[str, float]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [x["site_time"] for x in tele]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
    ax[0].plot(t, [x["velocity[0]"] for x in tele])
    ax[0].set_ylabel("velocity (m/s)")
    ax[1].plot(t, [x["force_out[0]"] for x in tele], label="force out")
    ax[1].plot(t, [x["force_in[0]"] for x in tele], label="force in", alpha=0.7)
    ax[1].set_ylabel("force (N)")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, [x["credited_energy"] for x in tele])
    ax[2].set_ylabel("credited energy (J)")
    ax[2].set_xlabel("site time (s)")
    fig.suptitle(f"telerehab observer: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    try:
        a = parse_args(argv)
    except SystemExit as e:
        return EXIT_USAGE if e.code not in (0, None) else 0
    try:
        import zenoh  # noqa: F401
    except ImportError:
        print("zenoh_observer: the `eclipse-zenoh` package is not installed "
              "(pip install eclipse-zenoh)", file=sys.stderr)
        return EXIT_USAGE
    s = observe(a)
    if a.json:
        print(json.dumps(s))
    else:
        tl = s["telemetry"]
        print(f"{tl['samples']} telemetry samples ({tl['sequence_gaps']} sequence gaps), "
              f"{s['events']} events from {a.site} of {a.session} via {a.connect}")
    if s["error"] is not None:
        print(f"zenoh_observer: {s['error']}", file=sys.stderr)
    if s["telemetry"]["samples"] == 0:
        print(f"zenoh_observer: no telemetry from {a.connect} in {a.seconds} s: the bridge "
              "refused this certificate, does not forward telemetry (--telemetry), or no "
              "session is running", file=sys.stderr)
        return EXIT_NOTHING_RECEIVED
    return 0


if __name__ == "__main__":
    sys.exit(main())
