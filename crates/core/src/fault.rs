//! Fault flags raised by a step when its input could not be used as given.

/// A small set of fault flags. `Fault::NONE` means the step used its input as given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fault(u8);

impl Fault {
    /// No fault.
    pub const NONE: Fault = Fault(0);
    /// An input was NaN or infinite; the safe output was returned.
    pub const NON_FINITE_INPUT: Fault = Fault(1);
    /// An input exceeded its configured sanity limit; the safe output was returned.
    pub const INPUT_OUT_OF_RANGE: Fault = Fault(1 << 1);
    /// The output was limited by a saturation.
    pub const SATURATED: Fault = Fault(1 << 2);
    /// The controller could not remove the whole energy deficit this sample
    /// (zero velocity, damping limit or saturation); the rest is carried to the next sample.
    pub const DEFICIT_CARRIED: Fault = Fault(1 << 3);

    /// The raw bits.
    pub const fn bits(self) -> u8 {
        self.0
    }
    /// True when no flag is set.
    pub const fn is_none(self) -> bool {
        self.0 == 0
    }
    /// True when every flag of `other` is set in `self`.
    pub const fn contains(self, other: Fault) -> bool {
        self.0 & other.0 == other.0
    }
    /// The union of two flag sets.
    pub const fn union(self, other: Fault) -> Fault {
        Fault(self.0 | other.0)
    }
    /// True when the flags say the input was refused (non-finite or out of range).
    pub const fn input_refused(self) -> bool {
        self.0 & (Self::NON_FINITE_INPUT.0 | Self::INPUT_OUT_OF_RANGE.0) != 0
    }
}

impl core::ops::BitOr for Fault {
    type Output = Fault;
    fn bitor(self, rhs: Fault) -> Fault {
        self.union(rhs)
    }
}

impl core::ops::BitOrAssign for Fault {
    fn bitor_assign(&mut self, rhs: Fault) {
        *self = self.union(rhs);
    }
}
