"""Timing of the Python front (medians over repeats; not a test).

    python python/benchmarks/bench_python.py
"""

import statistics
import time

import numpy as np

import telerehab


def median_ms(fn, repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


v = np.sin(np.arange(1_000_000) * 0.01)
f = 16.0 * np.sin(np.arange(1_000_000) * 0.01 - 0.3)
mtdpc = telerehab.MTDPC(dt=0.01, xi_p=8.05, xi_r=1.05, gamma_w=0.7)
print(f"reproduce('mtdpc-sim2'):      {median_ms(lambda: telerehab.reproduce('mtdpc-sim2'), 15):8.2f} ms")
print(f"MTDPC.run, 10^6 samples, N=1: {median_ms(lambda: mtdpc.run(v, f), 15):8.2f} ms")
