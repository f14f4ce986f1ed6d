//! The therapist's intended square (\[mirror\]): the moving equilibrium of the simulated
//! therapist, counter-clockwise corners, each side a minimum-jerk movement then a hold.

use nalgebra::Vector2;
use serde::Deserialize;

use super::MinimumJerk;

/// The therapist's square: counter-clockwise from `(-h, -h)`, each side a minimum-jerk
/// movement then a hold.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Square {
    /// Half side `h` (m).
    pub half_side: f64,
    /// Duration of each side's movement (s).
    pub move_time: f64,
    /// Hold at each corner (s).
    pub hold_time: f64,
}

/// The therapist's intended point and velocity at `t`: counter-clockwise square from
/// `(-h, -h)`, each side a minimum-jerk movement then a hold.
pub fn square_reference(sq: &Square, t: f64) -> (Vector2<f64>, Vector2<f64>) {
    let h = sq.half_side;
    let corners = [
        Vector2::new(-h, -h),
        Vector2::new(h, -h),
        Vector2::new(h, h),
        Vector2::new(-h, h),
    ];
    let side = sq.move_time + sq.hold_time;
    let j = (t / side).floor().max(0.0);
    let i = (j as usize) % 4;
    MinimumJerk {
        from: corners[i],
        to: corners[(i + 1) % 4],
        start: j * side,
        duration: sq.move_time,
    }
    .at(t)
}
