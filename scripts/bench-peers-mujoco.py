"""MuJoCo's `mj_step` on the shipped URDF robots, through its C rollout (no Python call per step).

Run by `scripts/bench-peers` inside its own venv (`.venv-peers/`); prints one JSON object:
`{"version": ..., "robots": {<robot>: {<euler|rk4>: {"us": median us per step, ...}}}}`, in the
calling thread's CPU time (`time.thread_time_ns`), as the Rust side measures.

The model is MuJoCo's own reading of the URDF (`MjSpec.from_string`: masses, inertias, joint
axes, limits, `<dynamics damping>` as joint damping and `friction` as `frictionloss`), plus what
our plant adds that URDF cannot say: the per-joint armature, gravity (0, 0, -9.81), the time
step, no contacts (our plant has collisions off). The inputs are the same as the Rust bench's:
constant joint torques (as `qfrc_applied`) from a moving initial state.

    python scripts/bench-peers-mujoco.py --urdf-dir crates/sim/robots --dt 0.001
"""

import argparse
import json
import statistics
import time

import mujoco
import mujoco.rollout
import numpy as np

# Same values as telerehab_sim::robot::Device::armature and the Rust bench's inputs.
ROBOTS = {
    "planar2": {"armature": [0.0161, 0.0161], "q0": [0.2, 0.3], "qd0": [0.5, -0.5], "tau": [0.1, -0.05]},
    "phantom3": {
        "armature": [1.5e-4] * 3,
        "q0": [0.1, 0.3, 0.2],
        "qd0": [0.5, -0.5, 0.3],
        "tau": [0.01, -0.02, 0.01],
    },
    "handle1": {"armature": [0.0], "q0": [0.2], "qd0": [0.5], "tau": [0.1]},
}


def model_of(urdf: str, robot: str, dt: float, integrator: int, frictionloss: bool) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(urdf)
    spec.option.timestep = dt
    spec.option.integrator = integrator
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    arm = ROBOTS[robot]["armature"]
    joints = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    if len(joints) != len(arm):
        raise SystemExit(f"{robot}: MuJoCo read {len(joints)} hinge joints, expected {len(arm)}")
    for j, a in zip(joints, arm):
        j.armature = a
        if not frictionloss:
            j.frictionloss = 0.0
    return spec.compile()


def time_rollout(m: mujoco.MjModel, robot: str, nstep: int, repeats: int) -> list[float]:
    d = mujoco.MjData(m)
    r = ROBOTS[robot]
    d.qpos[:] = r["q0"]
    d.qvel[:] = r["qd0"]
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    control_spec = mujoco.mjtState.mjSTATE_QFRC_APPLIED
    control = np.tile(np.asarray(r["tau"], dtype=float), (1, nstep, 1))
    state_out = np.empty((1, nstep, state0.size))
    sens_out = np.empty((1, nstep, m.nsensordata))
    args = dict(control_spec=control_spec, skip_checks=False, nstep=nstep, state=state_out, sensordata=sens_out)
    mujoco.rollout.rollout(m, d, state0[None, :], control, **args)  # warm up
    per_step_us = []
    for _ in range(repeats):
        # The calling thread's CPU time, as the Rust side (the rollout runs in this thread).
        t0 = time.thread_time_ns()
        mujoco.rollout.rollout(m, d, state0[None, :], control, **args)
        per_step_us.append((time.thread_time_ns() - t0) / nstep * 1e-3)
    if not np.all(np.isfinite(state_out)):
        raise SystemExit(f"{robot}: MuJoCo rollout diverged")
    return per_step_us


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--urdf-dir", required=True)
    p.add_argument("--dt", type=float, default=1e-3)
    p.add_argument("--nstep", type=int, default=20000)
    p.add_argument("--repeats", type=int, default=15)
    a = p.parse_args()
    out: dict = {"version": mujoco.__version__, "dt": a.dt, "nstep": a.nstep, "repeats": a.repeats, "robots": {}}
    integrators = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4}
    for robot in ROBOTS:
        with open(f"{a.urdf_dir}/{robot}.urdf") as f:
            urdf = f.read()
        out["robots"][robot] = {}
        for name, integ in integrators.items():
            row = {}
            for fl in (True, False):
                m = model_of(urdf, robot, a.dt, integ, fl)
                t = time_rollout(m, robot, a.nstep, a.repeats)
                key = "us" if fl else "us_no_frictionloss"
                row[key] = statistics.median(t)
                if fl:
                    row["us_min"] = min(t)
                    row["nv"] = m.nv
            out["robots"][robot][name] = row
    print(json.dumps(out))


if __name__ == "__main__":
    main()
