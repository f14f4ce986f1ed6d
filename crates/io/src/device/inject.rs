//! Fault injection of a simulated device: a failed sensor. For a window of device time the
//! device publishes NaN in one field of its state (`q` the joint angles, `qdot` their
//! velocities, `wrench` the force sensor), in every used slot, while its physics runs on
//! (the plant itself stays finite). The daemon's receiver rejects such a state (a
//! non-finite value, `device_rx.non_finite`), so the daemon sees the device as silent for
//! that window (docs/devices.md). For safety tests: the CLI flag `--inject-non-finite
//! FIELD:START:DURATION` (repeatable), the session key `inject_non_finite = [{ field,
//! start, duration }]` of a `[[patient.devices]]` or `[[therapist.devices]]` entry.

use serde::{Deserialize, Serialize};

use crate::wire::{DeviceState, MAX_DOF};

/// The fields a fault can make non-finite.
pub const FIELDS: [&str; 3] = ["q", "qdot", "wrench"];

/// One window of NaN in one field of the device state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonFiniteFault {
    /// The field: `q` (joint angles), `qdot` (joint velocities) or `wrench` (the force
    /// sensor).
    pub field: String,
    /// Start of the window (s of device time, the state's `device_time`), in [0, 86400].
    pub start: f64,
    /// Length of the window (s), in (0, 3600].
    pub duration: f64,
}

impl NonFiniteFault {
    /// Checks the fault; errors name `key.field`, `key.start`, `key.duration`.
    pub fn validate(&self, key: &str) -> Result<(), String> {
        self.check()
            .map_err(|(sub, e)| format!("key `{key}.{sub}`: {e}"))
    }

    /// The bad part of the fault (`field`, `start`, `duration`) and why.
    fn check(&self) -> Result<(), (&'static str, String)> {
        if !FIELDS.contains(&self.field.as_str()) {
            return Err((
                "field",
                format!("`{}` is not one of `q`, `qdot`, `wrench`", self.field),
            ));
        }
        if !(self.start.is_finite() && (0.0..=86_400.0).contains(&self.start)) {
            return Err(("start", format!("{} s is outside [0, 86400]", self.start)));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err((
                "duration",
                format!("{} s is outside (0, 3600]", self.duration),
            ));
        }
        Ok(())
    }

    /// The fault of a `--inject-non-finite FIELD:START:DURATION` argument, checked.
    pub fn parse(arg: &str) -> Result<Self, String> {
        let key = "--inject-non-finite";
        let parts: Vec<&str> = arg.split(':').collect();
        let [field, start, duration] = parts[..] else {
            return Err(format!("{key}: `{arg}` is not FIELD:START:DURATION"));
        };
        let num = |what: &str, s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| format!("{key}: `{s}` ({what}, s) is not a number"))
        };
        let f = Self {
            field: field.trim().to_string(),
            start: num("START", start)?,
            duration: num("DURATION", duration)?,
        };
        f.check()
            .map_err(|(sub, e)| format!("{key} `{arg}`: {}: {e}", sub.to_uppercase()))?;
        Ok(f)
    }

    /// The `--inject-non-finite` argument of the fault.
    pub fn to_arg(&self) -> String {
        format!("{}:{}:{}", self.field, self.start, self.duration)
    }

    /// Writes NaN into the field's first `dof` slots of `st` when its `device_time` is in
    /// the window `[start, start + duration)`; true when it did.
    pub fn apply(&self, st: &mut DeviceState, dof: usize) -> bool {
        let t = st.device_time;
        if !(t >= self.start && t < self.start + self.duration) {
            return false;
        }
        let v = match self.field.as_str() {
            "q" => &mut st.q,
            "qdot" => &mut st.qdot,
            "wrench" => &mut st.wrench,
            _ => return false,
        };
        for x in v.iter_mut().take(dof.min(MAX_DOF)) {
            *x = f64::NAN;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::Wire;

    #[test]
    fn a_fault_makes_its_field_non_finite_in_its_window_only() {
        let f = NonFiniteFault::parse("wrench:1.5:0.01").unwrap();
        assert_eq!(NonFiniteFault::parse(&f.to_arg()).unwrap(), f);
        let mut hit = 0;
        for k in 0..3000 {
            let mut st = DeviceState {
                dof: 1,
                device_time: 1e-3 * (k + 1) as f64,
                ..Default::default()
            };
            let on = f.apply(&mut st, 1);
            assert_eq!(on, !st.all_finite());
            assert!(st.q[0].is_finite() && st.wrench[1] == 0.0);
            hit += usize::from(on);
        }
        assert!((9..=11).contains(&hit), "{hit} states in a 10 ms window");
        let mut st = DeviceState {
            device_time: 0.5,
            ..Default::default()
        };
        let q = NonFiniteFault::parse("q:0.5:1").unwrap();
        assert!(q.apply(&mut st, 2));
        assert!(st.q[0].is_nan() && st.q[1].is_nan() && st.q[2] == 0.0);
    }

    #[test]
    fn bad_faults_are_refused_naming_the_key() {
        for (arg, want) in [
            ("angle:1:1", "--inject-non-finite `angle:1:1`: FIELD"),
            ("q:-1:1", "START: -1 s"),
            ("q:nan:1", "START: NaN s"),
            ("q:1:0", "DURATION: 0 s"),
            ("q:1:inf", "DURATION: inf s"),
            ("q:1", "FIELD:START:DURATION"),
            ("q:x:1", "is not a number"),
        ] {
            let e = NonFiniteFault::parse(arg).unwrap_err();
            assert!(e.contains(want), "{arg}: {e}");
        }
        let f = NonFiniteFault {
            field: "qdot".into(),
            start: 1.0,
            duration: 4000.0,
        };
        let e = f
            .validate("patient.devices[0].inject_non_finite[1]")
            .unwrap_err();
        assert!(
            e.contains("`patient.devices[0].inject_non_finite[1].duration`"),
            "{e}"
        );
    }
}
