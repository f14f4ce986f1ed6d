"""Timing of the Python front (medians over repeats; not a test).

    python python/benchmarks/bench_python.py [--json] [--repeats N]

`--json` prints one object: `{"reproduce_sim2_ms", "mtdpc_run_1e6_ms", "mtdpc_run_1e6_cpu_ms",
"repeats"}` (wall-clock medians, and the thread's CPU time of `run`; used by
`scripts/bench-peers`).
"""

import argparse
import json
import statistics
import time

import numpy as np

import telerehab


def median_ms(fn, repeats: int, clock=time.perf_counter) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append((clock() - t0) * 1e3)
    return statistics.median(times)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeats", type=int, default=15)
    a = p.parse_args()
    v = np.sin(np.arange(1_000_000) * 0.01)
    f = 16.0 * np.sin(np.arange(1_000_000) * 0.01 - 0.3)
    mtdpc = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7)
    run_ms = median_ms(lambda: mtdpc.run(v, f), a.repeats)
    sim2_ms = median_ms(lambda: telerehab.reproduce("mtdpc-sim2"), a.repeats)
    if a.json:
        # The thread's CPU time too (run releases the GIL but stays on this thread): on a
        # shared machine the wall clock also counts waiting for a core.
        run_cpu = median_ms(lambda: mtdpc.run(v, f), a.repeats, time.thread_time)
        print(
            json.dumps(
                {
                    "reproduce_sim2_ms": sim2_ms,
                    "mtdpc_run_1e6_ms": run_ms,
                    "mtdpc_run_1e6_cpu_ms": run_cpu,
                    "repeats": a.repeats,
                }
            )
        )
    else:
        print(f"reproduce('mtdpc-sim2'):      {sim2_ms:8.2f} ms")
        print(f"MTDPC.run, 10^6 samples, N=1: {run_ms:8.2f} ms")


if __name__ == "__main__":
    main()
