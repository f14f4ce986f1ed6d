"""Collects one `scripts/bench-peers` run into the ratio table and the `--json` object.

Inputs (all from the same run): criterion's `target/criterion/**/new/estimates.json` (medians,
only those written after the run started), the transport bench's p50 lines, the logger
bench's JSON line, the MuJoCo side's JSON, the Python bench's JSON and the simulated
session's JSON. Standard library only (runs on the system Python or any venv).

    python3 scripts/bench-peers-report.py --dir OUT --started EPOCH [--json]
"""

import argparse
import json
import math
import os
import re
import sys

# The `laws` rows (criterion ids `laws/<name>` of benches/peers.rs), in table order. Their flop
# counts come from benches/law_flops.json, written by `scripts/count-flops` (valgrind's
# callgrind on examples/count_flops: one flop = one f64 add, sub, mul, div or sqrt lane
# executed, an FMA two; compares, min/max, conversions and bitwise ops not counted).
LAWS = [
    "mtdpc_n1",
    "mtdpc_n2",
    "tdpc_n1",
    "observer",
    "projection_n1",
    "projection_n3",
    "augmented_n1",
    "augmented_n3",
    "aan_master_n2",
    "aan_slave_n3",
    "replay_ndob_n1",
    "replay_ndob_n2",
    "dfr_n1",
    "dfr_n2",
    "gvf_n2",
]
# Criterion id of each law's step.
LAW_BENCH = {k: f"laws/{k}" for k in LAWS}
LAW_FLOPS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benches", "law_flops.json")
# Targets other than the issue's "<= 2x floor".
LAW_TARGET_NS = {"mtdpc_n1": 8.0, "mtdpc_n2": 12.0}


def load_law_flops(path: str):
    """(flops per law, notes): the counts of `path`; a missing or unreadable file is a note."""
    try:
        with open(path) as f:
            doc = json.load(f)
        rows = doc["laws"]
    except OSError as e:
        return {}, [f"laws: no flop counts ({path}: {e.strerror}; run scripts/count-flops)"]
    except (ValueError, KeyError, TypeError) as e:
        return {}, [f"laws: no flop counts ({path} is not a count-flops file: {e})"]
    flops = {}
    for name, row in rows.items():
        f = row.get("flops") if isinstance(row, dict) else None
        if isinstance(f, (int, float)) and not isinstance(f, bool) and f > 0:
            flops[name] = f
    return flops, []


def law_rows(m, flops: dict, laws=LAWS):
    """The `laws` rows from the medians `m(bench_id)` and the flop counts; (rows, notes).

    A law with no flop count keeps its median and gets null flops, floor and ratio, and a
    note naming it."""
    rows, notes = {}, []
    for name in laws:
        med = m(LAW_BENCH.get(name, f"laws/{name}"))
        f = flops.get(name)
        floor = None
        if f is None:
            notes.append(f"laws.{name}: no flop count in benches/law_flops.json (run scripts/count-flops {name})")
        else:
            k = math.ceil(f / 2)
            floor = m(f"floor/fma_{k}")
            if floor is None and med is not None:
                notes.append(f"laws.{name}: no floor/fma_{k} median in this run (benches/peers.rs floor group)")
        rows[name] = {
            "median_ns": med,
            "flops": f,
            "floor_ns": floor,
            "ratio_to_floor": ratio(med, floor),
        }
    return rows, notes


ROBOTS = ["planar2", "phantom3", "handle1"]


def median_ns(crit: str, bench_id: str, started: float):
    p = os.path.join(crit, bench_id, "new", "estimates.json")
    try:
        if os.path.getmtime(p) < started:
            return None
        with open(p) as f:
            return json.load(f)["median"]["point_estimate"]
    except (OSError, KeyError, ValueError):
        return None


def load_json(path: str):
    try:
        with open(path) as f:
            text = f.read().strip()
        # The last line that parses (cargo bench may print other lines before it).
        for line in reversed(text.splitlines()):
            line = line.strip()
            if line.startswith("{"):
                try:
                    return json.loads(line)
                except ValueError:
                    continue
        return json.loads(text)
    except (OSError, ValueError):
        return None


def ratio(a, b):
    return a / b if a is not None and b not in (None, 0) else None


def growth(xs, ys):
    """Exponent of the least-squares power law y ~ x^p over the rows, and its word."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if y is not None and y > 0]
    if len(pts) < 2:
        return None, "-"
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    p = sum((a - mx) * (b - my) for a, b in pts) / sxx
    if p < 0.3:
        word = "about constant"
    elif p < 1.3:
        word = "about linear" if p > 0.7 else "sub-linear"
    elif p < 2.4:
        word = "about quadratic"
    else:
        word = f"steeper than quadratic"
    return p, word


def fmt(x, digits=3):
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", required=True, help="the run's output folder")
    ap.add_argument("--criterion", default="target/criterion")
    ap.add_argument("--started", type=float, required=True)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--markdown", action="store_true", help="the README's Performance tables")
    ap.add_argument("--law-flops", default=LAW_FLOPS, help="the flop counts (scripts/count-flops)")
    ap.add_argument("--only-laws", action="store_true",
                    help="print only the laws table (a partial run: cargo bench --bench peers -- 'laws|floor')")
    a = ap.parse_args()
    d, crit, t0 = a.dir, a.criterion, a.started
    m = lambda bid: median_ns(crit, bid, t0)  # noqa: E731
    out: dict = {}
    notes: list[str] = []

    machine = load_json(os.path.join(d, "machine.json")) or {}
    out["machine"] = machine

    # --- rapier vs MuJoCo ---
    mj = load_json(os.path.join(d, "mujoco.json"))
    if mj is None:
        reason = open(os.path.join(d, "mujoco.err")).read().strip() if os.path.exists(os.path.join(d, "mujoco.err")) else "no output"
        notes.append(f"MuJoCo: not measured ({reason})")
    rvm = {}
    for r in ROBOTS:
        ours = m(f"plant/{r}")
        ours_us = ours / 1e3 if ours is not None else None
        rvm[r] = {}
        for integ in ("euler", "rk4"):
            peer = None
            peer_nf = None
            if mj is not None:
                row = mj["robots"].get(r, {}).get(integ, {})
                peer, peer_nf = row.get("us"), row.get("us_no_frictionloss")
            opt = m(f"plant_option/{r}_{integ}")
            opt_us = opt / 1e3 if opt is not None else None
            rvm[r][integ] = {
                "ours_us": ours_us,
                "peer_us": peer,
                "ratio": ratio(ours_us, peer),
                "peer_no_frictionloss_us": peer_nf,
                "option_reduced_us": opt_us,
                "option_reduced_ratio": ratio(opt_us, peer),
            }
    out["rapier_vs_mujoco"] = rvm
    out["rapier_vs_mujoco_info"] = {
        "ours": "telerehab MultibodyArm::step (default options: the own reduced-coordinate RK4 since issue 17; benches/peers.rs group plant_rapier has rapier's pipeline), constant torques, reset every 20000 steps",
        "peer": f"MuJoCo {mj['version']} mj_step via mujoco.rollout (C), URDF read by MjSpec, armature added, contacts off" if mj else None,
        "dt_s": mj["dt"] if mj else 1e-3,
        "option_reduced": "not the plant: a fixed-step integrator (semi-implicit Euler / RK4) on the analytic reduced-coordinate model from the same URDF, qdd = M^-1 (tau - C qd - G - friction)",
    }

    # --- simulated seconds ---
    htr = m("htr/one_simulated_second")
    out["htr"] = {
        "ms_per_simulated_second": htr / 1e6 if htr else None,
        "real_time_factor": 1e9 / htr if htr else None,
    }
    cl2 = m("closed_loop/dof2")
    out["closed_loop_2dof"] = {
        "ms_per_simulated_second": cl2 / 1e6 if cl2 else None,
        "real_time_factor": 1e9 / cl2 if cl2 else None,
    }

    # --- laws vs their flop floor ---
    flops, fnotes = load_law_flops(a.law_flops)
    laws, lnotes = law_rows(m, flops)
    notes += fnotes + lnotes
    out["laws"] = laws
    out["laws_info"] = {
        "floor": "ceil(flops/2) dependent FMAs (vfmadd231sd) on an input read like the laws' inputs, one call; same run",
        "flops": "scripts/count-flops (benches/law_flops.json): f64 add/sub/mul/div/sqrt lanes executed per step under callgrind, an FMA 2; compares, min/max, conversions, bitwise not counted",
        "call_overhead_ns": m("floor/fma_1"),
    }

    # --- transport ---
    tr = {}
    for key, bid in [
        ("ours_rtt_us", "transport_round_trip/iceoryx2_device_payload"),
        ("iceoryx2_rtt_us", "transport_round_trip/iceoryx2_native_pattern_device_payload"),
        ("udp_rtt_us", "transport_round_trip/udp_loopback_poll_device_payload"),
        ("udp_blocking_rtt_us", "transport_round_trip/udp_loopback_blocking_device_payload"),
        ("iceoryx2_one_hop_in_process_us", "transport_hop/iceoryx2_in_process_publish_receive"),
        ("iceoryx2_native_one_hop_in_process_us", "transport_hop/iceoryx2_native_pattern_in_process_publish_receive"),
    ]:
        v = m(bid)
        tr[key] = v / 1e3 if v is not None else None
    tr["ratio_ours_to_iceoryx2"] = ratio(tr["ours_rtt_us"], tr["iceoryx2_rtt_us"])
    p50 = {}
    try:
        for line in open(os.path.join(d, "transport.out")):
            mi = re.match(r"interleaved ours/iceoryx2-native, (\d+) rounds of (\d+): median p50 ours ([\d.]+) us, iceoryx2-native ([\d.]+) us, median ratio ([\d.]+) \(per round ([\d. ]+)\)", line)
            if mi:
                tr["interleaved"] = {
                    "rounds": int(mi.group(1)),
                    "round_trips_per_round": int(mi.group(2)),
                    "ours_p50_us": float(mi.group(3)),
                    "iceoryx2_p50_us": float(mi.group(4)),
                    "median_ratio": float(mi.group(5)),
                    "per_round_ratios": [float(x) for x in mi.group(6).split()],
                }
            mm = re.match(r"\s+(\S+)\s+p50\s+([\d.]+) us\s+p99\s+([\d.]+) us", line)
            if mm:
                p50[mm.group(1)] = {"p50_us": float(mm.group(2)), "p99_us": float(mm.group(3))}
    except OSError:
        pass
    # The target's ratio: the median of the interleaved rounds' ratios (ours and iceoryx2's
    # pattern alternating, same load) when the bench printed them; criterion's two medians
    # are measured one after the other and kept as ratio_criterion_medians.
    tr["ratio_criterion_medians"] = tr["ratio_ours_to_iceoryx2"]
    if tr.get("interleaved"):
        tr["ratio_ours_to_iceoryx2"] = tr["interleaved"]["median_ratio"]
    tr["paced_1khz"] = {k: p50.pop(k) for k in list(p50) if k.startswith("paced-")}
    tr["single_shot_20000"] = p50
    tr["wake_up_mode"] = "busy polling on both sides (non-blocking receive in a spin loop), as iceoryx2's benchmark"
    out["transport"] = tr

    # --- loop ---
    sess = load_json(os.path.join(d, "session.json"))
    rtt = None

    def find(o, key):
        if isinstance(o, dict):
            for k, v in o.items():
                if k == key:
                    return v
                r = find(v, key)
                if r is not None:
                    return r
        elif isinstance(o, list):
            for v in o:
                r = find(v, key)
                if r is not None:
                    return r
        return None

    if sess is not None:
        rtt = find(sess, "round_trip_p50_us")
    wake = tr["paced_1khz"].get("paced-iceoryx2-wake", {})
    out["loop"] = {
        "device_rtt_p50_us": rtt,
        "device_rtt_p99_us": find(sess, "round_trip_p99_us") if sess else None,
        # The same two event wake-ups with nothing else in them, paced at 1 kHz: the floor
        # of the device-measured round trip on this machine (transport bench, same run).
        "wake_floor_p50_us": wake.get("p50_us"),
        "wake_floor_p99_us": wake.get("p99_us"),
        "wake_up_mode": "event-driven: the daemon sleeps in ppoll on an iceoryx2 event listener, woken by the device's notification",
    }

    # --- python ---
    py = load_json(os.path.join(d, "python.json"))
    out["python"] = {
        "mtdpc_run_1e6_ms": py.get("mtdpc_run_1e6_ms") if py else None,
        "mtdpc_run_1e6_cpu_ms": py.get("mtdpc_run_1e6_cpu_ms") if py else None,
    }
    if py is None:
        reason = open(os.path.join(d, "python.err")).read().strip() if os.path.exists(os.path.join(d, "python.err")) else "no output"
        notes.append(f"Python MTDPC.run: not measured ({reason})")

    # --- scaling ---
    sc = {}
    rows = [{"dof": n, "ms_per_simulated_second": (m(f"closed_loop/dof{n}") or 0) / 1e6 or None} for n in (1, 2, 3)]
    p, w = growth([r["dof"] for r in rows], [r["ms_per_simulated_second"] for r in rows])
    sc["closed_loop_dof"] = {"rows": rows, "exponent": p, "growth": w}
    rows = [{"sites": s, "ms_per_simulated_second": (m(f"closed_loop/sites{s}") or 0) / 1e6 or None} for s in (1, 2, 4, 8)]
    p, w = growth([r["sites"] for r in rows], [r["ms_per_simulated_second"] for r in rows])
    sc["closed_loop_sites"] = {"rows": rows, "exponent": p, "growth": w}
    rows = [{"order": n, "ms": (m(f"l1/order{n}") or 0) / 1e6 or None} for n in range(2, 9)]
    p, w = growth([r["order"] for r in rows], [r["ms"] for r in rows])
    sc["l1_order"] = {"rows": rows, "exponent": p, "growth": w}
    lg = load_json(os.path.join(d, "logger.json"))
    if lg is not None:
        lrows = lg["rows"]
        drop = next((r["rate_hz"] for r in lrows if r["gaps"] > 0 or r["logged"] < r["published"]), None)
        sc["logger_rate"] = {"rows": lrows, "first_rate_with_drops_hz": drop}
    else:
        sc["logger_rate"] = {"rows": [], "first_rate_with_drops_hz": None}
        notes.append("logger: not measured")
    out["scaling"] = sc

    # --- targets ---
    def le(x, lim):
        return None if x is None else x <= lim

    tg = {
        "htr_real_time_factor_ge_100": None if out["htr"]["real_time_factor"] is None else out["htr"]["real_time_factor"] >= 100,
        "plant_step_le_1_5x_mujoco_euler": {r: le(rvm[r]["euler"]["ratio"], 1.5) for r in ROBOTS},
        "mtdpc_n1_le_8ns": le(laws["mtdpc_n1"]["median_ns"], 8.0),
        "mtdpc_n2_le_12ns": le(laws["mtdpc_n2"]["median_ns"], 12.0),
        "other_laws_within_2x_floor": {
            k: le(v["ratio_to_floor"], 2.0) for k, v in laws.items() if k not in LAW_TARGET_NS
        },
        "python_run_le_15ms": le(out["python"]["mtdpc_run_1e6_cpu_ms"], 15.0),
        "transport_within_1_3x_iceoryx2": le(tr["ratio_ours_to_iceoryx2"], 1.3),
        "loop_rtt_p50_le_50us_p99_le_250us": (
            None
            if out["loop"]["device_rtt_p50_us"] is None or out["loop"]["device_rtt_p99_us"] is None
            else out["loop"]["device_rtt_p50_us"] <= 50 and out["loop"]["device_rtt_p99_us"] <= 250
        ),
    }
    out["targets"] = tg
    out["notes"] = notes

    if a.only_laws:
        P = print
        P(f"laws vs their flop floor, a partial run (laws and floor groups only): {machine.get('date', '') or 'criterion medians newer than --started'}")
        laws_table(out)
        for n in notes:
            if n.startswith("laws"):
                P("note: " + n)
        return
    if a.json:
        print(json.dumps(out, indent=1))
        return
    if a.markdown:
        markdown(out, mj)
        return

    P = print
    P(f"telerehab vs peers, one run: {machine.get('date', '')}")
    P(f"machine: {machine.get('model', '?')}, {machine.get('cores', '?')} cores, load average before the run {machine.get('load_before', '?')}, after {machine.get('load_after', '?')}; {machine.get('rustc', '')}")
    if machine.get("stages_s"):
        parts = ", ".join(f"{k} {v}" for k, v in machine["stages_s"].items())
        P(f"measurements took {machine.get('measurements_s', '?')} s ({parts})")
    P("medians of the thread's CPU time (Rust and MuJoCo alike), wall time for the transport and the logger;")
    P("a shared noisy VM: compare the ratios (measured side by side), not the absolute numbers")
    P("")
    P(f"plant step vs MuJoCo {mj['version'] if mj else '(not installed)'} mj_step (C rollout), dt 1 ms")
    P("  ours = the plant with its default integrator (own RK4, 1 step per dt); option = same-integrator fixed step on the analytic reduced model")
    P(f"  {'robot':9} {'integrator':10} {'ours us':>8} {'peer us':>8} {'ratio':>6}  {'peer w/o frictionloss':>21}  {'option us':>9} {'ratio':>6}")
    for r in ROBOTS:
        for integ in ("euler", "rk4"):
            x = rvm[r][integ]
            P(f"  {r:9} {integ:10} {fmt(x['ours_us']):>8} {fmt(x['peer_us']):>8} {fmt(x['ratio']):>6}  {fmt(x['peer_no_frictionloss_us']):>21}  {fmt(x['option_reduced_us']):>9} {fmt(x['option_reduced_ratio']):>6}")
    P("")
    P("simulated seconds (1 kHz)")
    P(f"  mtdpc-htr (two plants, humans, channels, M-TDPC): {fmt(out['htr']['ms_per_simulated_second'])} ms, {fmt(out['htr']['real_time_factor'])}x real time (target >= 100x)")
    P(f"  2-DOF closed loop (planar2, M-TDPC, 50 ms channels):    {fmt(out['closed_loop_2dof']['ms_per_simulated_second'])} ms, {fmt(out['closed_loop_2dof']['real_time_factor'])}x real time")
    P("")
    laws_table(out)
    P("")
    P("transport round trip, device payloads (368 B state, 176 B command), two processes, busy polling")
    P(f"  ours (telerehab iceoryx2 transport)     {fmt(tr['ours_rtt_us'])} us")
    P(f"  iceoryx2's own pub-sub pattern          {fmt(tr['iceoryx2_rtt_us'])} us   ratio ours/iceoryx2 {fmt(tr['ratio_ours_to_iceoryx2'])} (target <= 1.3; {'median of the interleaved rounds' if tr.get('interleaved') else 'criterion medians'}; criterion medians {fmt(tr['ratio_criterion_medians'])})")
    P(f"  UDP loopback, polled / blocking         {fmt(tr['udp_rtt_us'])} us / {fmt(tr['udp_blocking_rtt_us'])} us")
    P(f"  iceoryx2 one hop in one process         {fmt(tr['iceoryx2_one_hop_in_process_us'])} us (iceoryx2's own pattern: {fmt(tr.get('iceoryx2_native_one_hop_in_process_us'))} us)")
    P("")
    P(f"loop: device-measured state->command round trip p50 {fmt(out['loop']['device_rtt_p50_us'])} us, p99 {fmt(out['loop']['device_rtt_p99_us'])} us (5 s simulated session; target p50 <= 50, p99 <= 250)")
    P(f"  floor: two event wake-ups paced at 1 kHz, no law: p50 {fmt(out['loop']['wake_floor_p50_us'])} us, p99 {fmt(out['loop']['wake_floor_p99_us'])} us; blocking UDP paced: p50 {fmt(tr['paced_1khz'].get('paced-udp-blocking', {}).get('p50_us'))} us")
    P(f"python: MTDPC.run over 10^6 samples with telemetry {fmt(out['python']['mtdpc_run_1e6_cpu_ms'])} ms CPU, {fmt(out['python']['mtdpc_run_1e6_ms'])} ms wall (target <= 15 ms)")
    P("")
    P("scaling")
    s = sc["closed_loop_dof"]
    P("  closed loop, ms per simulated second vs DOF: " + ", ".join(f"{r['dof']}: {fmt(r['ms_per_simulated_second'])}" for r in s["rows"]) + f"  ({s['growth']}, exponent {fmt(s['exponent'])})")
    s = sc["closed_loop_sites"]
    P("  closed loop, ms per simulated second vs sites: " + ", ".join(f"{r['sites']}: {fmt(r['ms_per_simulated_second'])}" for r in s["rows"]) + f"  ({s['growth']}, exponent {fmt(s['exponent'])})")
    s = sc["l1_order"]
    P("  L1 norm, ms vs order: " + ", ".join(f"{r['order']}: {fmt(r['ms'])}" for r in s["rows"]) + f"  ({s['growth']}, exponent {fmt(s['exponent'])})")
    s = sc["logger_rate"]
    P("  MCAP logger, logged/published (gaps) vs rate: " + ", ".join(f"{r['rate_hz'] // 1000} kHz: {r['logged']}/{r['published']} ({r['gaps']})" for r in s["rows"]) + f"; first rate with drops: {s['first_rate_with_drops_hz'] or 'none up to the highest rate'}")
    P("")
    P("targets: " + json.dumps(tg))
    for n in notes:
        P("note: " + n)


def laws_table(out) -> None:
    P = print
    P(f"laws vs their flop floor (floor = ceil(flops/2) dependent FMAs, call overhead alone {fmt(out['laws_info']['call_overhead_ns'])} ns; flops from scripts/count-flops)")
    P(f"  {'law':16} {'ns':>6} {'flops':>6} {'floor ns':>9} {'ratio':>6}  target")
    for k, v in out["laws"].items():
        t = f"<= {LAW_TARGET_NS[k]:g} ns" if k in LAW_TARGET_NS else "<= 2x floor"
        P(f"  {k:16} {fmt(v['median_ns']):>6} {fmt(v['flops']):>6} {fmt(v['floor_ns']):>9} {fmt(v['ratio_to_floor']):>6}  {t}")


def markdown(out, mj) -> None:
    P = print
    mc = out["machine"]
    P(f"Machine: {mc.get('model', '?')}, {mc.get('cores', '?')} cores (a shared VM; load average {fmt(mc.get('load_before'))} before and {fmt(mc.get('load_after'))} after the run), {mc.get('rustc', '')}, {mc.get('date', '')}.")
    if mc.get("stages_s"):
        parts = ", ".join(f"{k} {v}" for k, v in mc["stages_s"].items())
        P("")
        P(f"Measurements: {mc.get('measurements_s', '?')} s wall ({parts}).")
    P("")
    P(f"| robot | integrator | ours (plant, default RK4) us | MuJoCo {mj['version'] if mj else '-'} us | ratio | MuJoCo w/o frictionloss us | option: fixed step on the reduced model us | option / MuJoCo |")
    P("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in ROBOTS:
        for integ in ("euler", "rk4"):
            x = out["rapier_vs_mujoco"][r][integ]
            P(f"| `{r}` | {integ} | {fmt(x['ours_us'])} | {fmt(x['peer_us'])} | {fmt(x['ratio'])} | {fmt(x['peer_no_frictionloss_us'])} | {fmt(x['option_reduced_us'])} | {fmt(x['option_reduced_ratio'])} |")
    P("")
    P("| simulated second (1 kHz) | ms | real-time factor | target |")
    P("| --- | --- | --- | --- |")
    h, c = out["htr"], out["closed_loop_2dof"]
    P(f"| `mtdpc-htr` (two plants, humans, channels, M-TDPC) | {fmt(h['ms_per_simulated_second'])} | {fmt(h['real_time_factor'])} | >= 100 |")
    P(f"| 2-DOF closed loop (`planar2`, M-TDPC, 50 ms channels, virtual therapist) | {fmt(c['ms_per_simulated_second'])} | {fmt(c['real_time_factor'])} | |")
    P("")
    P(f"| law step | ns | flops (`scripts/count-flops`) | floor ns (ceil(flops/2) dependent FMAs) | ratio to floor | target |")
    P("| --- | --- | --- | --- | --- | --- |")
    for k, v in out["laws"].items():
        t = f"<= {LAW_TARGET_NS[k]:g} ns" if k in LAW_TARGET_NS else "<= 2x floor"
        P(f"| `{k}` | {fmt(v['median_ns'])} | {fmt(v['flops'])} | {fmt(v['floor_ns'])} | {fmt(v['ratio_to_floor'])} | {t} |")
    P(f"(one call of the FMA loop alone, `fma_1`: {fmt(out['laws_info']['call_overhead_ns'])} ns)")
    P("")
    t = out["transport"]

    def tr_paced(key):
        return t.get("paced_1khz", {}).get(key, {}).get("p50_us")

    P("| round trip, 368 B state / 176 B command, two processes, busy polling | criterion median us | p50 of 20 000 | p99 of 20 000 |")
    P("| --- | --- | --- | --- |")
    ss = t.get("single_shot_20000", {})
    for label, key, sk in [
        ("ours (telerehab transport over iceoryx2)", "ours_rtt_us", "iceoryx2"),
        ("iceoryx2's own publish-subscribe pattern", "iceoryx2_rtt_us", "iceoryx2-native"),
        ("UDP loopback, polled", "udp_rtt_us", "udp"),
        ("UDP loopback, blocking receive", "udp_blocking_rtt_us", "udp-blocking"),
    ]:
        P(f"| {label} | {fmt(t[key])} | {fmt(ss.get(sk, {}).get('p50_us'))} | {fmt(ss.get(sk, {}).get('p99_us'))} |")
    il = t.get("interleaved")
    if il:
        P(f"Ours / iceoryx2's pattern: {fmt(t['ratio_ours_to_iceoryx2'])} (target <= 1.3), the median of {il['rounds']} interleaved rounds of {il['round_trips_per_round']} round trips each (per round {' '.join(fmt(x) for x in il['per_round_ratios'])}; p50 ours {fmt(il['ours_p50_us'])} us, iceoryx2 {fmt(il['iceoryx2_p50_us'])} us); the two criterion medians above, measured one after the other: {fmt(t['ratio_criterion_medians'])}.")
    else:
        P(f"Ours / iceoryx2's pattern: {fmt(t['ratio_ours_to_iceoryx2'])} (target <= 1.3).")
    P("")
    sc = out["scaling"]
    P("| scaling | rows | growth |")
    P("| --- | --- | --- |")
    s = sc["closed_loop_dof"]
    P("| closed loop, ms per simulated second vs DOF | " + ", ".join(f"{r['dof']}: {fmt(r['ms_per_simulated_second'])}" for r in s["rows"]) + f" | {s['growth']} (exponent {fmt(s['exponent'])}) |")
    s = sc["closed_loop_sites"]
    P("| closed loop (planar2), ms per simulated second vs sites | " + ", ".join(f"{r['sites']}: {fmt(r['ms_per_simulated_second'])}" for r in s["rows"]) + f" | {s['growth']} (exponent {fmt(s['exponent'])}) |")
    s = sc["l1_order"]
    P("| L1 norm, ms vs system order | " + ", ".join(f"{r['order']}: {fmt(r['ms'])}" for r in s["rows"]) + f" | {s['growth']} (exponent {fmt(s['exponent'])}) |")
    s = sc["logger_rate"]
    P("| MCAP logger, logged / published (gaps) vs rate | " + ", ".join(f"{r['rate_hz'] // 1000} kHz: {r['logged']}/{r['published']} ({r['gaps']})" for r in s["rows"]) + f" | first rate with drops: {s['first_rate_with_drops_hz'] or 'none up to the highest rate'} |")
    P("")
    P(f"Python `MTDPC.run` over 10^6 samples with telemetry: {fmt(out['python']['mtdpc_run_1e6_cpu_ms'])} ms thread CPU time, {fmt(out['python']['mtdpc_run_1e6_ms'])} ms wall (target <= 15 ms). Device-measured loop round trip (5 s simulated session): p50 {fmt(out['loop']['device_rtt_p50_us'])} us, p99 {fmt(out['loop']['device_rtt_p99_us'])} us (target 50 / 250 us); its floor on this machine, the same two event wake-ups paced at 1 kHz with nothing in between: p50 {fmt(out['loop']['wake_floor_p50_us'])} us, p99 {fmt(out['loop']['wake_floor_p99_us'])} us (blocking UDP paced alike: p50 {fmt(tr_paced('paced-udp-blocking'))} us).")
    for n in out["notes"]:
        P(f"Note: {n}.")


if __name__ == "__main__":
    sys.exit(main())
