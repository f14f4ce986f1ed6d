"""[projection]'s task-inversion study: small-gain baseline, projection and augmented projection
under a 2 s delay, then the projection law applied offline to a recorded pair of signals.

    python python/examples/task_inversion.py [out.png]
"""

import sys

import numpy as np

import telerehab
from telerehab import plot

result = telerehab.reproduce("projection-task-inversion")
for check in result.acceptance:
    print(("ok  " if check["passed"] else "FAIL"), check["line"])
m = result.metrics
for alg in ("baseline", "projection", "augmented"):
    print(
        f"{alg:>10}: mean|v| ratio {m['ratio'][alg]['rtt_2s']:.3f} (rtt 2 s), "
        f"{m['ratio'][alg]['oneway_2s']:.3f} (2 s each way)"
    )
out = sys.argv[1] if len(sys.argv) > 1 else "projection-task-inversion.png"
print("figure written to", plot.save(result, out))

# The same law over recorded arrays: the baseline run's received therapist force and the
# patient's f_v = H_s v_p, re-reflected with eq. (17) and a stronger virtual therapist.
tr = result.traces["baseline.rtt_2s"]
f_v = telerehab.filter_hs(tr["v_p"], num=[35.0, 2.0], den=[1.0, 0.0], dt=0.01)
r = telerehab.reflect(tr["f_th_hat"], f_v, therapy="assistive", beta=1.0)
late = tr["t"] >= 60.0
print(
    "offline eq. (17), beta = 1: virtual therapist active "
    f"{100 * r.augmented[late].mean():.0f} % of the time after 60 s; "
    f"max |f_r| / |f_v| = {np.max(np.abs(r.coefficient)):.2f}"
)
print("H_s = 35 + 2/s:", telerehab.small_gain(([35, 2], [1, 0]), ([80, 5], [1, 0])).reason)
