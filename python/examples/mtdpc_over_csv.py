"""Run the M-TDPC over a recorded (f, v) CSV and report what it changed.

The CSV has a header and columns t [s], v_p [m/s], f_th_hat [N] (the received therapist
force), e.g. a session log or `telerehab reproduce mtdpc-sim2 --out DIR` (DIR/tdpc.csv
holds t[s], v_p[m/s], ..., f_th_hat[N], ...).

    python python/examples/mtdpc_over_csv.py recording.csv [xi_p] [xi_r] [gamma_w]
"""

import sys

import numpy as np

import telerehab

path = sys.argv[1]
xi_p, xi_r, gamma_w = (float(x) for x in (sys.argv[2:5] + ["8.05", "1.05", "0.7"][len(sys.argv[2:5]):]))
with open(path, encoding="utf-8") as fh:
    header = [h.split("[")[0] for h in fh.readline().strip().split(",")]
data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
col = {name: data[:, i] for i, name in enumerate(header)}
t, v, f = col["t"], col["v_p"], col["f_th_hat"]
dt = float(np.median(np.diff(t)))
controller = telerehab.MTDPC(dt=dt, xi_p=xi_p, xi_r=xi_r, gamma_w=gamma_w)
f_mod, tel = controller.run(np.ascontiguousarray(v), np.ascontiguousarray(f))
print(f"{len(t)} samples at dT = {dt} s")
print(f"force reflection ratio mean|f_mod|/mean|f_hat| = {np.abs(f_mod).mean() / np.abs(f).mean():.4f}")
print(f"samples with injected damping: {(tel['alpha'] > 0).mean():.1%}")
print(f"min credited passivity integral: {tel['credited_energy'].min():.3e} J")
