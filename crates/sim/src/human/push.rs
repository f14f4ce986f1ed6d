//! A patient's push on a handle (the \[lar\] sessions' pushes).

/// One push of the patient: raised-cosine rise, hold, raised-cosine fall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    /// Start (s).
    pub start: f64,
    /// Rise time (s).
    pub rise: f64,
    /// Hold time (s).
    pub hold: f64,
    /// Fall time (s).
    pub fall: f64,
    /// Peak force (N).
    pub force: f64,
}

impl Push {
    /// The force at `t` (N).
    pub fn at(&self, t: f64) -> f64 {
        let x = t - self.start;
        let pi = std::f64::consts::PI;
        if x <= 0.0 {
            0.0
        } else if x < self.rise {
            self.force * 0.5 * (1.0 - (pi * x / self.rise).cos())
        } else if x < self.rise + self.hold {
            self.force
        } else if x < self.rise + self.hold + self.fall {
            let y = x - self.rise - self.hold;
            self.force * 0.5 * (1.0 + (pi * y / self.fall).cos())
        } else {
            0.0
        }
    }
}
