"""Reproduce the M-TDPC paper's Simulation II and plot it.

    python python/examples/reproduce_sim2.py [out.png]
"""

import sys

import telerehab
from telerehab import plot

result = telerehab.reproduce("mtdpc-sim2")
for check in result.acceptance:
    print(("ok  " if check["passed"] else "FAIL"), check["line"])
frr = result.metrics["frr"]
print(f"assistive FRR: M-TDPC {frr['mtdpc']['assistive']:.3f}, TDPC {frr['tdpc']['assistive']:.3f}")
out = sys.argv[1] if len(sys.argv) > 1 else "mtdpc-sim2.png"
print("figure written to", plot.save(result, out))
