"""Figures of the reproductions, drawn from a :class:`telerehab.Result` with matplotlib.

matplotlib is optional (``pip install 'telerehab[plot]'``); without it every function
raises ImportError saying so. Each function returns the matplotlib Figure; ``save(result,
path)`` picks the right one by the reproduction's name, writes the image and returns the path
it wrote.
"""

from __future__ import annotations

import os
import pathlib
from typing import Any, Sequence

import numpy as np

from .errors import TelerehabIOError


def _pyplot() -> Any:
    try:
        import matplotlib

        if matplotlib.get_backend().lower() not in {"agg", "pdf", "svg", "png"}:
            import os

            if not os.environ.get("DISPLAY"):
                matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise ImportError(
            "telerehab.plot needs matplotlib: pip install 'telerehab[plot]' (or matplotlib)"
        ) from e
    return plt


def _phase_lines(
    ax: Any, t: np.ndarray, phase: np.ndarray, names: Sequence[str] | None = None
) -> None:
    """Dashed lines at the phase switches; with ``names`` (indexed by the trace's ``phase``
    column), each phase is also labelled at its start, inside the top of the axes."""
    changed = np.flatnonzero(np.diff(phase) != 0) + 1
    for i in changed:
        ax.axvline(t[i], color="0.6", lw=0.8, ls="--")
    if names is None or len(t) == 0:
        return
    for i in np.concatenate(([0], changed)):
        k = int(phase[i])
        label = names[k] if 0 <= k < len(names) else f"phase {k}"
        ax.text(t[i], 0.97, " " + label, transform=ax.get_xaxis_transform(), ha="left",
                va="top", fontsize=8, color="0.3")


def mtdpc_eop(result: Any) -> Any:
    """Identification records: imposed and measured motion, force against velocity."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name, tr in result.traces.items():
        eop = result.metrics["eop"][name]
        axes[0].plot(tr["t"][:1000], 100 * tr["x_p"][:1000], label=f"{name}")
        axes[1].plot(tr["v_p"], -tr["f_p"], ".", ms=1, label=f"{name}: EOP {eop:.2f} N s/m")
    axes[0].set(xlabel="t [s]", ylabel="x [cm]", title="multisine perturbation (first 10 s)")
    axes[1].set(xlabel="v [m/s]", ylabel="f_react [N]", title="reaction force vs velocity")
    for ax in axes:
        ax.legend()
    fig.tight_layout()
    return fig


def mtdpc_sim1(result: Any) -> Any:
    """Velocity of both phases (Fig. 8): bounded with D_th = 4, diverging with 16."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax, run in zip(axes, ["phase1", "phase2"]):
        tr = result.traces[run]
        ax.plot(tr["t"], tr["v_p"], lw=0.8)
        _phase_lines(ax, tr["t"], tr["phase"])
        holds = result.metrics["condition_holds"][run]
        ax.set(ylabel="v_p [m/s]", title=f"{run}: SOP {result.metrics['sop'][run]:.2f}, "
               f"condition (27) {'holds' if holds else 'violated'}")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


#: The phases of mtdpc-sim2 in the order of its scenario (the traces' ``phase`` index).
SIM2_PHASES = ("no therapy", "resistive, D_th = -16", "power-assistive, D_th = +16")


def mtdpc_sim2(result: Any) -> Any:
    """Velocity, force modulation and FRR bars for TDPC and M-TDPC (Figs. 9-11, Table II).

    The time series share the time axis (s) and mark the phase switches at 60 s and 120 s,
    each phase labelled (:data:`SIM2_PHASES`)."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(12, 9))
    for col, run in enumerate(["tdpc", "mtdpc"]):
        tr = result.traces[run]
        t = tr["t"]
        axes[0, col].plot(t, tr["v_p"], lw=0.6)
        axes[0, col].set(title=f"{run.upper()}: velocity", ylabel="v_p [m/s]")
        axes[0, col].sharex(axes[1, col])
        axes[0, col].tick_params(labelbottom=False)
        axes[1, col].plot(t, tr["f_th"], lw=0.6, label="f_th (generated)")
        axes[1, col].plot(t, tr["f_th_mod"], lw=0.6, label="f_th_mod (reflected)")
        axes[1, col].set(title=f"{run.upper()}: therapist force", xlabel="t [s]",
                         ylabel="force [N]")
        axes[1, col].legend(loc="lower left", fontsize=8)
        for ax in axes[:2, col]:
            _phase_lines(ax, t, tr["phase"], SIM2_PHASES)
    frr = result.metrics["frr"]
    labels = ["resistive", "assistive"]
    x = np.arange(len(labels))
    for k, run in enumerate(["mtdpc", "tdpc"]):
        axes[2, 0].bar(x + 0.4 * k, [100 * frr[run][p] for p in labels], 0.4, label=run.upper())
    axes[2, 0].set_xticks(x + 0.2, labels)
    axes[2, 0].set(ylabel="FRR [%]", title="force reflection ratio")
    axes[2, 0].legend()
    mv = result.metrics["mean_abs_v"]
    phases = ["none", "resistive", "assistive"]
    x = np.arange(len(phases))
    for k, run in enumerate(["mtdpc", "tdpc"]):
        axes[2, 1].bar(x + 0.4 * k, [mv[run][p] for p in phases], 0.4, label=run.upper())
    axes[2, 1].set_xticks(x + 0.2, phases)
    axes[2, 1].set(ylabel="mean |v| [m/s]", title="velocity per phase")
    axes[2, 1].legend()
    fig.suptitle("M-TDPC Simulation II: one-port TDPC against M-TDPC "
                 "(no therapy, resistive, power-assistive)")
    fig.tight_layout()
    return fig


def mtdpc_sim3(result: Any) -> Any:
    """Velocity with Gamma_w = 1 and 0.7 around the switch at 120 s (Fig. 12)."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for ax, run in zip(axes, ["gamma_w_1", "gamma_w_0_7"]):
        tr = result.traces[run]
        ax.plot(tr["t"], tr["v_p"], lw=0.6)
        _phase_lines(ax, tr["t"], tr["phase"])
        ax.set(ylabel="v_p [m/s]",
               title=f"{run}: overshoot {100 * result.metrics['overshoot'][run]:.0f} %")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def projection_experiment(result: Any) -> Any:
    """[projection], Fig. 1-2: received therapist force vs reflected force (projection on), and
    the velocity diverging once the projection is switched off."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6))
    on = result.traces["projection_on.default"]
    t = on["t"]
    w = (t >= 2.0) & (t < 6.0)
    ax = axes[0]
    ax.plot(t[w], on["f_th_hat"][w], "r--", lw=1.0, label="therapist force (received)")
    ax.plot(t[w], on["f_r"][w], "b", lw=1.0, label="reflected force")
    scale = np.abs(on["f_th_hat"][w]).max() / max(np.abs(on["v_p"][w]).max(), 1e-12)
    ax.plot(t[w], scale * on["v_p"][w], "g", lw=0.8, label="velocity (scaled)")
    ax.set(xlabel="t [s]", ylabel="force [N]", title="projection (14) on")
    ax.legend(fontsize=8)
    off = result.traces["switch_off.default"]
    ax = axes[1]
    ax.plot(off["t"], off["v_p"], lw=0.8)
    ax.axvline(result.metrics["switch_off_at"], color="0.6", ls="--")
    ax.set(xlabel="t [s]", ylabel="v_p [m/s]", title="projection switched off at 5 s")
    fig.tight_layout()
    return fig


def projection_task_inversion(result: Any) -> Any:
    """[projection], Fig. 3-5: velocity and reflected force of the small-gain baseline, the
    projection and the augmented projection, for both delay readings."""
    plt = _pyplot()
    algs = ["baseline", "projection", "augmented"]
    delays = ["rtt_2s", "oneway_2s"]
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    m = result.metrics
    for i, alg in enumerate(algs):
        for j, d in enumerate(delays):
            tr = result.traces[f"{alg}.{d}"]
            ax = axes[i, j]
            ax.plot(tr["t"], tr["v_p"], "b", lw=0.6)
            ax.set_ylabel("v_p [m/s]")
            ax2 = ax.twinx()
            ax2.plot(tr["t"], tr["f_r"], "r", lw=0.5, alpha=0.7)
            ax2.set_ylabel("f_r [N]", color="r")
            ax.set_title(
                f"{alg}, {d}: ratio {m['ratio'][alg][d]:.2f}, "
                f"opposing {100 * m['opposing_share'][alg][d]:.0f} %",
                fontsize=9,
            )
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def mtdpc_htr(result: Any) -> Any:
    """The 2-DOF HTR session (Figs. 13-15): hand path, speed and reflected forces per phase
    (assistive 0-20 s, resistive 20-40 s, controller off from 40 s)."""
    plt = _pyplot()
    tr = result.traces["session"]
    t = tr["t"]
    speed = np.hypot(tr["vx_p"], tr["vy_p"])
    fig, axes = plt.subplots(3, 1, figsize=(10, 9))
    phases = [("assistive", 0.0, 20.0), ("resistive", 20.0, 40.0), ("controller_off", 40.0, t[-1] + 1)]
    for name, a, b in phases:
        m = (t >= a) & (t < b)
        axes[0].plot(tr["x_p"][m], tr["y_p"][m], lw=0.6, label=name)
    axes[0].set(xlabel="x [m]", ylabel="y [m]", title="hand path")
    axes[0].legend()
    axes[1].plot(t, speed, lw=0.6)
    axes[1].set(ylabel="|v| [m/s]", title="hand speed (mean: " + ", ".join(
        f"{k} {v:.3f}" for k, v in result.metrics["mean_abs_v"].items()) + " m/s)")
    axes[2].plot(t, np.hypot(tr["fx_th_hat"], tr["fy_th_hat"]), lw=0.6, label="|f_th_hat| received")
    axes[2].plot(t, np.hypot(tr["fx_mod"], tr["fy_mod"]), lw=0.6, label="|f_mod| reflected")
    axes[2].set(xlabel="t [s]", ylabel="force [N]")
    axes[2].legend()
    for ax in axes[1:]:
        for _, a, _b in phases[1:]:
            ax.axvline(a, color="0.6", lw=0.8, ls="--")
    fig.tight_layout()
    return fig


def _aan_dev(tr: dict[str, np.ndarray]) -> np.ndarray:
    return np.hypot(tr["x_m_x"] - tr["x_tar_x"], tr["x_m_y"] - tr["x_tar_y"])


def aan_levels(result: Any) -> Any:
    """[aan] Figs. 7-12: the patient's deviation per level, the slave against alpha_x times
    the deviation, and the force balance f_pa - alpha_f f_th (therapist from 50 s)."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for name, tr in result.traces.items():
        t = tr["t"]
        axes[0].plot(t, 1e3 * _aan_dev(tr), lw=0.7, label=name)
        axes[1].plot(t, 1e3 * tr["x_s_x"], lw=0.7, label=f"{name} x_s")
        axes[2].plot(t, np.hypot(tr["f_pa_x"], tr["f_pa_y"]), lw=0.7, label=f"{name} |f_pa|")
    axes[0].set(ylabel="|x_m - x_tar| [mm]", title="deviation from the target")
    axes[1].set(ylabel="x_s,x [mm]", title="slave (alpha_x times the deviation)")
    axes[2].set(xlabel="t [s]", ylabel="force [N]", title="patient force")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def aan_nt_mapping(result: Any) -> Any:
    """[aan] Figs. 13-14: the slave's path with the N-T and the Cartesian mapping."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for name, tr in result.traces.items():
        axes[0].plot(1e3 * tr["x_s_x"], 1e3 * tr["x_s_y"], lw=0.6, label=name)
        axes[1].plot(tr["t"], 1e3 * _aan_dev(tr), lw=0.7, label=name)
    axes[0].set(xlabel="x_s [mm]", ylabel="y_s [mm]", title="slave path")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[1].set(xlabel="t [s]", ylabel="|x_m - x_tar| [mm]", title="deviation")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def aan_tremor(result: Any) -> Any:
    """[aan] Figs. 16-20: amplitude spectra of the deviation before the therapist acts,
    filtering (Table 3) against reflection (omega_n = 40 rad/s)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, tr in result.traces.items():
        t = tr["t"]
        m = (t >= 35.0) & (t < 49.0)
        if m.sum() < 16:
            continue
        x = tr["x_m_x"][m] - tr["x_tar_x"][m]
        x = (x - x.mean()) * np.hanning(len(x))
        dt = float(t[1] - t[0])
        f = np.fft.rfftfreq(len(x), dt)
        a = 2.0 * np.abs(np.fft.rfft(x)) / np.hanning(len(x)).sum()
        ax.semilogy(f, 1e3 * np.maximum(a, 1e-12), lw=0.8, label=name)
    ax.axvspan(3.0, 6.0, color="0.9", label="tremor band")
    ax.set(xlabel="f [Hz]", ylabel="deviation x amplitude [mm]", xlim=(0.0, 15.0),
           title="tremor filtered or reflected")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def aan_adaptive_robustness(result: Any) -> Any:
    """[aan] Fig. 10: tracking error of the master and robust gains per run."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for name, tr in result.traces.items():
        e = np.hypot(tr["x_m_x"] - tr["x_des_m_x"], tr["x_m_y"] - tr["x_des_m_y"])
        axes[0].semilogy(tr["t"], 1e3 * np.maximum(e, 1e-9), lw=0.6, label=name)
        axes[1].plot(tr["t"], tr["gamma_m"], lw=0.7, label=f"{name} master")
    axes[0].set(ylabel="|x_tilde_m| [mm]", title="master tracking error")
    axes[1].set(xlabel="t [s]", ylabel="gamma_hat [N]", title="robust gain")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _dead_zone(ax: Any, x: np.ndarray, y: np.ndarray, radius: float, every: int) -> None:
    """Circles of the GVF dead zone (radius ``radius``) about every ``every``-th target."""
    plt = _pyplot()
    for i in range(0, len(x), every):
        ax.add_patch(plt.Circle((x[i], y[i]), radius, fill=False, color="0.7", lw=0.5))


def mirror_til(result: Any) -> Any:
    """[mirror] scenario 1, Figs. 8-10: the therapist's, functional and impaired limbs' paths
    per phase (the dead zone drawn about x_des), the mirroring axis against time, and the
    haptic feedback to the therapist."""
    plt = _pyplot()
    tr = result.traces["til"]
    t = tr["t"]
    r = result.metrics.get("parameters", {}).get("radius", 0.005)
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    for ax, (name, a, b) in zip(axes[0], [("phase I (relaxed PFL)", 16.0, 80.0),
                                          ("phase II (resisting PFL)", 96.0, 160.0)]):
        m = (t >= a) & (t < b)
        _dead_zone(ax, tr["x_des"][m], tr["y_des"][m], r, 200)
        ax.plot(tr["x_t"][m], tr["y_t"][m], "k", lw=0.8, label="therapist (TCT)")
        ax.plot(tr["x_pfl"][m], tr["y_pfl"][m], "b", lw=0.8, label="functional limb")
        ax.plot(tr["x_pil"][m], tr["y_pil"][m], "r", lw=0.8, label="impaired limb")
        ax.set(xlabel="x (lateral) [m]", ylabel="y (anterior) [m]", title=name, aspect="equal")
        ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, tr["x_t"], "k", lw=0.6, label="therapist")
    ax.plot(t, tr["x_pfl"], "b", lw=0.6, label="functional")
    ax.plot(t, tr["x_pil"], "r", lw=0.6, label="impaired")
    ax.axvline(80.0, color="0.6", ls="--", lw=0.8)
    ax.set(xlabel="t [s]", ylabel="x (mirroring axis) [m]", title="along the mirroring axis (Fig. 9)")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(t, np.hypot(tr["fx_phi"], tr["fy_phi"]), lw=0.6)
    ax.axvline(80.0, color="0.6", ls="--", lw=0.8)
    ratio = result.metrics["therapist_force"]["ratio"]["hold"]
    ax.set(xlabel="t [s]", ylabel="|F_phi,T| [N]",
           title=f"haptic feedback to the therapist (Fig. 10), II/I at holds {ratio:.2f}")
    fig.tight_layout()
    return fig


def mirror_gvf(result: Any) -> Any:
    """[mirror] scenario 2, Figs. 12-13: the impaired limb against its target while the GVF
    stiffness rises, its path per loop, and the tracking error against the stiffness."""
    plt = _pyplot()
    tr = result.traces["gvf"]
    t = tr["t"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    ax = axes[0, 0]
    ax.plot(t, tr["x_des"], "0.5", lw=0.6, label="x_des")
    ax.plot(t, tr["x_pil"], "r", lw=0.6, label="x_PIL")
    ax.plot(t, tr["y_des"] + 0.15, "0.5", lw=0.6, label="y_des (+0.15)")
    ax.plot(t, tr["y_pil"] + 0.15, "b", lw=0.6, label="y_PIL (+0.15)")
    ax.set(xlabel="t [s]", ylabel="position [m]", title="impaired limb vs target (Fig. 12)")
    ax.legend(fontsize=7)
    ax2 = ax.twinx()
    ax2.plot(t, tr["kappa"], "g", lw=0.8)
    ax2.set_ylabel("kappa [N/m]", color="g")
    ax = axes[0, 1]
    loops = result.metrics["loops"]
    cmap = plt.get_cmap("viridis")
    for j in range(len(loops)):
        m = (t >= 16.0 * j) & (t < 16.0 * (j + 1))
        ax.plot(tr["x_pil"][m], tr["y_pil"][m], color=cmap(j / max(len(loops) - 1, 1)), lw=0.7,
                label=f"loop {j}" if j in (0, len(loops) - 1) else None)
    m = t >= 144.0
    ax.plot(tr["x_des"][m], tr["y_des"][m], "k--", lw=0.6, label="x_des")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="paths per loop (Fig. 13)", aspect="equal")
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    k = [0.5 * (lp["kappa_start"] + lp["kappa_end"]) for lp in loops]
    ax.plot(k, [1e3 * lp["err_des"] for lp in loops], "o-", label="err vs x_des")
    ax.plot(k, [1e3 * lp["err_tct"] for lp in loops], "s-", label="err vs TCT")
    ax.set(xlabel="mean kappa of the loop [N/m]", ylabel="RMS error [mm]", title="error vs stiffness")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(k, [lp["side_angle"] for lp in loops], "o-")
    ax.set(xlabel="mean kappa of the loop [N/m]", ylabel="side angle [deg]", title="rotation corrected")
    fig.tight_layout()
    return fig


def mirror_stability(result: Any) -> Any:
    """[mirror] sec. III: the small-gain product (24), sup|L| of the delayed loop and the
    circle-criterion margin per parameter set, and both against a swept damping b (the
    section-5 parameters with every local, feedback and coupling damping set to b)."""
    from .mirror import trilateral_stability

    plt = _pyplot()
    m = result.metrics
    sets = [k for k in m if isinstance(m[k], dict) and "small_gain" in m[k]]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    x = np.arange(len(sets))
    ax.bar(x - 0.2, [m[s]["small_gain"]["product"] for s in sets], 0.4, label="(24) product")
    ax.bar(x + 0.2, [m[s]["lti"]["hinf_loop_kappa_max"] for s in sets], 0.4, label="sup|L|")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x, sets, rotation=30, ha="right", fontsize=8)
    ax.set(ylabel="gain [1]", title="sufficient (24) vs exact sup|L|")
    ax.legend(fontsize=8)
    bs = np.linspace(1.5, 30.0, 30)
    prod, hinf, margin = [], [], []
    for b in bs:
        r = trilateral_stability(
            therapist_arm=(1.0, 10.0, 300.0), therapist_local=(0.5, b, 20.0),
            feedback=(0.1, b, 150.0), pfl_arm=(1.0, 6.0, 20.0), pfl_local=(0.5, b, 10.0),
            pfl_coupling=(0.1, b, 250.0), pil_arm=(1.0, 6.0, 20.0), pil_local=(0.5, b, 5.0),
            kappa_min=350.0, kappa_max=400.0, rtt=m.get("rtt", 0.2),
        )
        prod.append(r["small_gain"]["product"])
        hinf.append(r["lti"]["hinf_loop_kappa_max"])
        margin.append(r["lti"]["delay_margin_rtt"] or np.nan)
    ax = axes[1]
    ax.semilogy(bs, prod, label="(24) product")
    ax.semilogy(bs, hinf, label="sup|L|")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="b [N s/m]", ylabel="gain [1]", title="against the damping b")
    ax2 = ax.twinx()
    ax2.plot(bs, margin, "r.", label="delay margin")
    ax2.set_ylabel("delay margin (RTT) [s]", color="r")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig


def _lar_onsets(tr: dict[str, np.ndarray]) -> tuple[np.ndarray, float | None]:
    """The onset times (s) the core's identifier finds in a session trace's ``p_m``, ``f_th``
    (the reproduction's own data, so its own onsets) and the chosen window (s)."""
    from . import lar

    t = tr["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    (axis,) = lar.identify_impedance(tr["p_m"], tr["f_th"], dt)
    return t[np.asarray(axis.onsets, dtype=int)] if axis.onsets else np.array([]), axis.t_w


def lar_one_dof(result: Any, seconds: float = 12.0) -> Any:
    """[lar] Figs. 3-4: the energy the therapist's arm absorbs with the detected perturbation
    onsets (first ``seconds`` s of each session), and the identified M, B, K of each window
    length with its mean VAF (the window table; the chosen T_w* marked)."""
    plt = _pyplot()
    sessions = sorted(k for k in result.traces if k.startswith("session") and
                      not k.endswith("_windows"))
    if not sessions:
        raise KeyError(f"`{result.name}` has no session traces (session<i>) to draw")
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    ax = axes[0, 0]
    for i, name in enumerate(sessions):
        tr = result.traces[name]
        m = tr["t"] <= seconds
        line, = ax.plot(tr["t"][m], 1e3 * tr["E_abs"][m], lw=0.8, label=name)
        onsets, _ = _lar_onsets(tr)
        for j, t0 in enumerate(onsets[onsets <= seconds]):
            ax.axvline(t0, color=line.get_color(), lw=0.6, ls=":",
                       label="detected onsets" if i == 0 and j == 0 else None)
    ax.set(xlabel="t [s]", ylabel="E_absorbed [mJ]",
           title="absorbed energy (26) and the detected onsets (Fig. 3)")
    ax.legend(fontsize=7)
    truth = result.metrics.get("true", {})
    panels = [(axes[0, 1], "m", "M [kg]"), (axes[1, 0], "b", "B [N s/m]"),
              (axes[1, 1], "k", "K [N/m]")]
    for ax, key, label in panels:
        for name in sessions:
            w = result.traces.get(f"{name}_windows")
            if w is None:
                continue
            ax.plot(1e3 * w["t_w"], w[key], lw=0.9, label=name)
            tw = result.metrics.get("sessions", {}).get(name[len("session"):], {}).get("t_w_ms")
            if tw is not None:
                ax.axvline(tw, color="0.5", lw=0.6, ls="--")
        if key in truth:
            ax.axhline(truth[key], color="k", lw=0.8, ls=":", label="simulated arm")
        ax.set(xlabel="window T_w [ms]", ylabel=label)
        ax.legend(fontsize=7, loc="upper left")
    ax = axes[0, 1].twinx()
    for name in sessions:
        w = result.traces.get(f"{name}_windows")
        if w is not None:
            ax.plot(1e3 * w["t_w"], w["mean_vaf"], lw=0.6, ls="--", color="0.4")
    ax.set_ylabel("mean VAF [%] (dashed)")
    axes[0, 1].set_title("identified per window, T_w* dashed (Fig. 4)", fontsize=9)
    fig.suptitle(result.name)
    fig.tight_layout()
    return fig


def lar_replay(result: Any, seconds: float = 10.0) -> Any:
    """[lar] Fig. 6: the replayed plate travel against the ideal response of the target
    impedance, with the disturbance observer (``replay_dob``) and without (``replay_none``,
    stuck by the joint's stiction), the error, and the estimated disturbance."""
    plt = _pyplot()
    dob = result.traces.get("replay_dob")
    if dob is None:
        raise KeyError(f"`{result.name}` has no `replay_dob` trace to draw")
    none = result.traces.get("replay_none")
    t = dob["t"]
    m = t <= seconds
    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True)
    ax = axes[0]
    ax.plot(t[m], 1e3 * dob["p_ideal"][m], "k", lw=1.2, label="ideal (target impedance)")
    ax.plot(t[m], 1e3 * dob["p_s"][m], "tab:blue", lw=0.8, label="replay with NDOB")
    if none is not None:
        ax.plot(none["t"][m], 1e3 * none["p_s"][m], "tab:red", lw=0.8,
                label="replay without observer")
    ax.set(ylabel="p_s [mm]", title="replay vs ideal response (Fig. 6)")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.plot(t[m], 1e3 * (dob["p_s"] - dob["p_ideal"])[m], "tab:blue", lw=0.8, label="with NDOB")
    if none is not None:
        ax.plot(none["t"][m], 1e3 * (none["p_s"] - none["p_ideal"])[m], "tab:red", lw=0.8,
                label="without observer")
    rms = result.metrics.get("replay", {}).get("dob", {}).get("rms_mm")
    ax.set(ylabel="error [mm]",
           title=f"error vs ideal (RMS with NDOB {rms:.3f} mm)" if rms is not None else "error")
    ax.legend(fontsize=7)
    ax = axes[2]
    ax.plot(t[m], dob["tau_d_hat"][m], "tab:green", lw=0.8, label="tau_d_hat (NDOB)")
    ax.plot(t[m], dob["tau_s"][m], "0.5", lw=0.6, label="tau_s (joint torque)")
    ax.set(xlabel="t [s]", ylabel="[N m]", title="estimated disturbance and joint torque")
    ax.legend(fontsize=7)
    fig.suptitle(result.name)
    fig.tight_layout()
    return fig


FIGURES = {
    "mtdpc-htr": mtdpc_htr,
    "mtdpc-eop": mtdpc_eop,
    "mtdpc-sim1": mtdpc_sim1,
    "mtdpc-sim2": mtdpc_sim2,
    "mtdpc-sim3": mtdpc_sim3,
    "projection-experiment": projection_experiment,
    "projection-task-inversion": projection_task_inversion,
    "aan-levels": aan_levels,
    "aan-nt-mapping": aan_nt_mapping,
    "aan-tremor": aan_tremor,
    "aan-adaptive-robustness": aan_adaptive_robustness,
    "mirror-til": mirror_til,
    "mirror-gvf": mirror_gvf,
    "mirror-stability": mirror_stability,
    "lar-1dof": lar_one_dof,
    "lar-replay": lar_replay,
}


def traces_overview(result: Any, most: int = 4) -> Any:
    """A generic figure: for each trace (at most three), its first ``most`` signals against
    time, one panel per trace, each line labelled with its unit. Used for a reproduction or
    scenario that has no figure of its own in :data:`FIGURES`.
    """
    plt = _pyplot()
    runs = [r for r in result.traces if len(result.traces[r]) > 1][:3]
    if not runs:
        return acceptance_overview(result)
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 2.8 * len(runs)), squeeze=False)
    for ax, run in zip(axes[:, 0], runs):
        tr = result.traces[run]
        x_name = "t" if "t" in tr else next(iter(tr))
        x = tr[x_name]
        for sig in [k for k in tr if k != x_name][:most]:
            ax.plot(x, tr[sig], lw=0.8, label=f"{sig} [{result.units.get(sig, '?')}]")
        ax.set_title(run, fontsize=9)
        ax.set_xlabel(f"{x_name} [{result.units.get(x_name, 's')}]")
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(result.name)
    fig.tight_layout()
    return fig


def acceptance_overview(result: Any) -> Any:
    """A figure of a result without traces: its acceptance lines, one row each, a green
    mark for a line that holds and a red one for a line that fails."""
    plt = _pyplot()
    lines = result.acceptance
    if not lines:
        raise KeyError(f"`{result.name}` has neither traces nor acceptance lines to draw")
    fig, ax = plt.subplots(figsize=(11, 0.45 * len(lines) + 1.0))
    for i, c in enumerate(lines):
        y = len(lines) - 1 - i
        ax.plot([0], [y], "o", color="tab:green" if c["passed"] else "tab:red", ms=9)
        ax.text(0.03, y, c["line"], va="center", fontsize=8)
    ax.set(xlim=(-0.03, 1.0), ylim=(-0.8, len(lines) - 0.2), title=f"{result.name}: acceptance")
    ax.axis("off")
    fig.tight_layout()
    return fig


def figure(result: Any) -> Any:
    """The figure of ``result``'s reproduction: its own from :data:`FIGURES`, or
    :func:`traces_overview` for one without."""
    draw = FIGURES.get(result.name, traces_overview)
    return draw(result)


def save(result: Any, path: str | os.PathLike[str]) -> pathlib.Path:
    """Draws ``result``'s figure, writes it to ``path`` (format from the extension: png, pdf,
    svg, ...) and returns the path written.

    A path that cannot be written (missing folder, no permission, unknown format) raises
    :class:`telerehab.TelerehabIOError` with ``key == "path"`` and a one-line message.
    """
    fig = figure(result)
    try:
        fig.savefig(path, dpi=100)
    except (OSError, ValueError) as e:
        lines = (e.strerror if isinstance(e, OSError) and e.strerror else str(e)).splitlines()
        reason = lines[0] if lines else type(e).__name__
        raise TelerehabIOError(
            f"cannot write the figure `{os.fspath(path)}`: {reason}",
            "path",
            os.fspath(path),
        ) from e
    finally:
        _pyplot().close(fig)
    return pathlib.Path(path)
