"""Identify a limb's excess of passivity (EOP, eq. 31) from a relaxed perturbation record.

Uses the simulated identification of the `mtdpc-eop` reproduction; with a real record pass
your own arrays: f_react (the measured handle force with the sign of the limb's reaction)
and v (m/s).
"""

import telerehab

result = telerehab.reproduce("mtdpc-eop")
for limb, trace in result.traces.items():
    f_react = -trace["f_p"]  # the patient applies f_p = -f_react when relaxed
    xi = telerehab.eop(f_react, trace["v_p"], dt=0.01)
    print(f"{limb}: EOP {xi:.3f} N s/m (true damping {result.metrics['true_damping'][limb]})")
xi_p = result.metrics["eop"]["relaxed"]
print("condition (27) with a delivered SOP of -4 and xi_r = 1.05:",
      telerehab.strong_passivity(xi_p, -4.0, 1.05))
