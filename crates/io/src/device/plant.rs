//! Simulated plants behind a trait, so a rapier multibody robot can replace the 1-DOF LTI
//! plant without touching the device process.

use crate::wire::MAX_DOF;

/// What a simulated device reports after a step (first `dof` slots used).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantOutput {
    /// Joint positions (m or rad).
    pub q: [f64; MAX_DOF],
    /// Joint velocities.
    pub qdot: [f64; MAX_DOF],
    /// Handle position (m).
    pub x: [f64; MAX_DOF],
    /// Handle velocity (m/s).
    pub xdot: [f64; MAX_DOF],
    /// Force the human applies to the handle (N).
    pub wrench: [f64; MAX_DOF],
}

/// A simulated device with its simulated human, advanced at a fixed physics step.
pub trait SimPlant: Send {
    /// Degrees of freedom (<= [`MAX_DOF`]).
    fn dof(&self) -> usize;
    /// Advances by `dt` seconds from simulation time `t` under actuator force `f_act` (N or
    /// N*m per joint; the device applies it to the handle).
    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]);
    /// The current output.
    fn output(&self) -> PlantOutput;
}

/// Voluntary force of the simulated patient, seed 000 Table I (N):
/// `f_p*(t) = 2 (sin 0.5t + sin t - sin 1.5t - sin 2t)`.
pub fn voluntary_force(t: f64) -> f64 {
    2.0 * ((0.5 * t).sin() + t.sin() - (1.5 * t).sin() - (2.0 * t).sin())
}

/// The 1-DOF LTI plant of seed 000 Table I: master robot `V/F = 1/(2s + 2)` held rigidly by
/// the patient's limb `V/F = 1/(s + 8)` driven by the voluntary force [`voluntary_force`].
///
/// With the hand on the handle both move with velocity `v`:
/// master `2 v' + 2 v = f_act + f_h` and limb `v' + 8 v = f_p* - f_h`, where `f_h` is the
/// force the hand applies to the handle. Summed: `3 v' = f_act + f_p* - 10 v`, integrated with
/// RK4 at the physics step; `f_h = f_p* - v' - 8 v` is what a handle sensor reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LtiPlant {
    /// Master inertia (kg) and damping (N*s/m).
    pub master: (f64, f64),
    /// Limb inertia (kg) and damping (N*s/m).
    pub limb: (f64, f64),
    /// Amplitude scale of the voluntary force (1 = the paper's).
    pub voluntary_gain: f64,
    x: f64,
    v: f64,
    f_h: f64,
}

impl Default for LtiPlant {
    fn default() -> Self {
        Self::new()
    }
}

impl LtiPlant {
    /// The paper's plant at rest.
    pub fn new() -> Self {
        Self {
            master: (2.0, 2.0),
            limb: (1.0, 8.0),
            voluntary_gain: 1.0,
            x: 0.0,
            v: 0.0,
            f_h: 0.0,
        }
    }

    fn accel(&self, t: f64, v: f64, f_act: f64) -> f64 {
        let m = self.master.0 + self.limb.0;
        let b = self.master.1 + self.limb.1;
        (f_act + self.voluntary_gain * voluntary_force(t) - b * v) / m
    }

    /// Position (m) and velocity (m/s).
    pub fn position_velocity(&self) -> (f64, f64) {
        (self.x, self.v)
    }
}

impl SimPlant for LtiPlant {
    fn dof(&self) -> usize {
        1
    }

    fn step(&mut self, t: f64, dt: f64, f_act: &[f64; MAX_DOF]) {
        let f = f_act[0];
        // RK4 on (x, v); the actuator force is held over the step (zero-order hold).
        let (x0, v0) = (self.x, self.v);
        let k1v = self.accel(t, v0, f);
        let k1x = v0;
        let k2v = self.accel(t + dt / 2.0, v0 + dt / 2.0 * k1v, f);
        let k2x = v0 + dt / 2.0 * k1v;
        let k3v = self.accel(t + dt / 2.0, v0 + dt / 2.0 * k2v, f);
        let k3x = v0 + dt / 2.0 * k2v;
        let k4v = self.accel(t + dt, v0 + dt * k3v, f);
        let k4x = v0 + dt * k3v;
        self.v = v0 + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        self.x = x0 + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let a = self.accel(t + dt, self.v, f);
        self.f_h =
            self.voluntary_gain * voluntary_force(t + dt) - self.limb.0 * a - self.limb.1 * self.v;
    }

    fn output(&self) -> PlantOutput {
        let mut o = PlantOutput::default();
        o.q[0] = self.x;
        o.qdot[0] = self.v;
        o.x[0] = self.x;
        o.xdot[0] = self.v;
        o.wrench[0] = self.f_h;
        o
    }
}

/// A rapier multibody arm of telerehab-sim (`planar2`, `phantom3`, `handle1`) held by a
/// simple simulated hand: the voluntary force [`voluntary_force`] along the robot's drive
/// axis (y for the revolute `handle1`, whose lever points along x; x otherwise) plus a limb
/// damping of 8 N*s/m on the handle velocity, applied at the end effector. The device's
/// command is a Cartesian force at the handle, applied there too (equivalent to the joint
/// torques `J^T f`).
///
/// Wire slot `i` of `x`, `xdot`, `wrench` and of the command is Cartesian axis `axes[i]`:
/// the drive axis first, so a 1-DOF device's slot 0 is the direction its handle moves
/// (y for `handle1`); `planar2` uses (x, y), `phantom3` (x, y, z).
pub struct RapierPlant {
    arm: telerehab_sim::robot::MultibodyArm,
    dof: usize,
    axes: [usize; 3],
    f_h: [f64; 3],
}

impl RapierPlant {
    /// Limb damping of the simulated hand (N*s/m).
    pub const LIMB_DAMPING: f64 = 8.0;

    /// The shipped device `name`.
    pub fn new(name: &str) -> Result<Self, String> {
        let dev = telerehab_sim::robot::Device::from_name(name)
            .ok_or_else(|| format!("unknown rapier robot `{name}`"))?;
        let arm = dev.plant().map_err(|e| format!("robot `{name}`: {e}"))?;
        let dof = arm.ndofs();
        if dof > MAX_DOF {
            return Err(format!(
                "robot `{name}` has {dof} joints, more than {MAX_DOF}"
            ));
        }
        // Slot order: the drive axis, then the others (only the first `dof` are used).
        let axes = if name == "handle1" {
            [1, 0, 2]
        } else {
            [0, 1, 2]
        };
        if dof > axes.len() {
            return Err(format!(
                "robot `{name}` has {dof} joints, more than the 3 Cartesian axes of its handle"
            ));
        }
        Ok(Self {
            arm,
            dof,
            axes,
            f_h: [0.0; 3],
        })
    }
}

impl SimPlant for RapierPlant {
    fn dof(&self) -> usize {
        self.dof
    }

    fn step(&mut self, t: f64, _dt: f64, f_act: &[f64; MAX_DOF]) {
        let xd = self.arm.xd();
        let mut f_h = [
            -Self::LIMB_DAMPING * xd[0],
            -Self::LIMB_DAMPING * xd[1],
            -Self::LIMB_DAMPING * xd[2],
        ];
        f_h[self.axes[0]] += voluntary_force(t);
        self.f_h = f_h;
        let mut f_ext = nalgebra::Vector3::new(f_h[0], f_h[1], f_h[2]);
        for (slot, &axis) in self.axes.iter().enumerate().take(self.dof) {
            f_ext[axis] += f_act[slot];
        }
        let tau = [0.0; MAX_DOF];
        // A refused step (non-finite input) leaves the arm as it was; the state says so.
        let _ = self.arm.step(&tau[..self.dof], f_ext);
    }

    fn output(&self) -> PlantOutput {
        let mut o = PlantOutput::default();
        for (i, (q, qd)) in self.arm.q().iter().zip(self.arm.qd().iter()).enumerate() {
            o.q[i] = *q;
            o.qdot[i] = *qd;
        }
        let (x, xd) = (self.arm.x(), self.arm.xd());
        for (slot, &axis) in self.axes.iter().enumerate().take(self.dof) {
            o.x[slot] = x[axis];
            o.xdot[slot] = xd[axis];
            o.wrench[slot] = self.f_h[axis];
        }
        o
    }
}

/// The simulated robots and the `dof` each publishes: the LTI plant, then the rapier
/// robots of telerehab-sim. `lti` and `1dof` are accepted for `lti1`.
pub const ROBOTS: [(&str, u32); 4] = [("lti1", 1), ("planar2", 2), ("phantom3", 3), ("handle1", 1)];

/// The table entry of robot `name` (aliases resolved), or an error listing the robots.
fn lookup(name: &str) -> Result<(&'static str, u32), String> {
    let name = match name {
        "lti" | "1dof" => "lti1",
        n => n,
    };
    ROBOTS
        .iter()
        .find(|(n, _)| *n == name)
        .copied()
        .ok_or_else(|| {
            let names: Vec<&str> = ROBOTS.iter().map(|(n, _)| *n).collect();
            format!(
                "unknown simulated robot `{name}` (available: {})",
                names.join(", ")
            )
        })
}

/// Builds a simulated plant by name: `lti1`, or a rapier robot of telerehab-sim
/// (`planar2`, `phantom3`, `handle1`; 1 kHz physics).
pub fn by_name(name: &str) -> Result<Box<dyn SimPlant>, String> {
    match lookup(name)? {
        ("lti1", _) => Ok(Box::new(LtiPlant::new())),
        (rapier, _) => Ok(Box::new(RapierPlant::new(rapier)?)),
    }
}

/// Degrees of freedom of the simulated robot `name` without building it (what the device
/// publishes as `dof`; [`ROBOTS`]).
pub fn dof_of(name: &str) -> Result<u32, String> {
    lookup(name).map(|(_, dof)| dof)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_plant_matches_the_closed_form_step_response() {
        // No voluntary force, constant actuator force 10 N: v(t) = 1 - exp(-10 t / 3).
        let mut p = LtiPlant::new();
        p.voluntary_gain = 0.0;
        let dt = 1e-3;
        let f = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for k in 0..1000 {
            p.step(k as f64 * dt, dt, &f);
        }
        let (_, v) = p.position_velocity();
        let exact = 1.0 - (-10.0f64 / 3.0).exp();
        assert!((v - exact).abs() < 1e-9, "v = {v}, exact = {exact}");
        // Steady hand force: f_h = -8 v - v' (no voluntary force).
        let o = p.output();
        assert!(o.wrench[0] < 0.0);
    }

    #[test]
    fn rapier_robots_move_under_the_simulated_hand() {
        // Slot 0 is the drive axis of every robot (y of the world for handle1).
        for (name, axis) in [("handle1", 0), ("planar2", 0)] {
            let mut p = by_name(name).unwrap();
            let f = [0.0; MAX_DOF];
            let mut peak = 0.0f64;
            for k in 0..2000 {
                p.step(k as f64 * 1e-3, 1e-3, &f);
                let o = p.output();
                assert!(o.xdot.iter().all(|v| v.is_finite()));
                peak = peak.max(o.xdot[axis].abs());
            }
            assert!(peak > 1e-3, "{name}: peak handle speed {peak} m/s");
        }
    }

    #[test]
    fn a_slot_zero_command_moves_the_handle_along_slot_zero() {
        // A steady +5 N in slot 0 with the hand's voluntary force cancelled out by
        // comparison: the handle ends up faster along slot 0 (positive) than without it.
        for name in ["handle1", "planar2", "phantom3"] {
            let run = |f0: f64| {
                let mut p = by_name(name).unwrap();
                let mut f = [0.0; MAX_DOF];
                f[0] = f0;
                for k in 0..300 {
                    p.step(k as f64 * 1e-3, 1e-3, &f);
                }
                p.output()
            };
            let (pushed, free) = (run(5.0), run(0.0));
            assert!(
                pushed.xdot[0] - free.xdot[0] > 1e-3,
                "{name}: slot-0 speed {} with 5 N vs {} without",
                pushed.xdot[0],
                free.xdot[0]
            );
            let dof = p_dof(name);
            assert!(
                pushed.xdot[dof..].iter().all(|v| *v == 0.0),
                "{name}: unused slots"
            );
        }
    }

    fn p_dof(name: &str) -> usize {
        by_name(name).unwrap().dof()
    }

    #[test]
    fn the_dof_table_matches_the_built_robots() {
        for name in ["lti1", "handle1", "planar2", "phantom3"] {
            assert_eq!(
                dof_of(name).unwrap() as usize,
                by_name(name).unwrap().dof(),
                "{name}"
            );
        }
        assert!(dof_of("planar9").unwrap_err().contains("planar9"));
    }

    #[test]
    fn unknown_robot_is_refused_by_name() {
        assert!(by_name("lti1").is_ok());
        assert!(by_name("planar9").err().unwrap().contains("planar9"));
    }
}
