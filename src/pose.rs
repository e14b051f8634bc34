//! Planar poses. Heading 0 is +x (east), counter-clockwise positive, so a positive turn is a
//! turn to the LEFT (REFERENCE_MODEL §3, §11.6).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Position in metres and heading in radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x_m: f64,
    pub y_m: f64,
    /// Kept in [−π, π] by the bodies (see [`wrap_half_turn`]).
    pub heading_rad: f64,
}

impl Pose {
    pub const fn new(x_m: f64, y_m: f64, heading_rad: f64) -> Self {
        Self { x_m, y_m, heading_rad }
    }

    /// A pose given with its heading in degrees, as specs and the paper write them.
    pub fn from_degrees(x_m: f64, y_m: f64, heading_deg: f64) -> Self {
        Self::new(x_m, y_m, heading_deg.to_radians())
    }

    pub fn heading_deg(&self) -> f64 {
        self.heading_rad.to_degrees()
    }

    /// Euclidean distance to a point, in metres.
    pub fn distance_to(&self, x_m: f64, y_m: f64) -> f64 {
        (x_m - self.x_m).hypot(y_m - self.y_m)
    }

    /// Bearing of a point relative to the heading, in radians, wrapped to [−π, π):
    /// positive when the point is on the LEFT.
    pub fn relative_bearing(&self, x_m: f64, y_m: f64) -> f64 {
        let bearing = (y_m - self.y_m).atan2(x_m - self.x_m);
        wrap_signed(bearing - self.heading_rad)
    }

    pub fn is_finite(&self) -> bool {
        self.x_m.is_finite() && self.y_m.is_finite() && self.heading_rad.is_finite()
    }
}

/// The reference kinematics' wrap (`S coordinate_utils`): one correction by a full turn when
/// the heading leaves (−π, π]. Used after every turn so that headings stay in range without
/// the rounding of a modulo.
pub fn wrap_half_turn(mut heading_rad: f64) -> f64 {
    if heading_rad > PI {
        heading_rad -= 2.0 * PI;
    } else if heading_rad <= -PI {
        heading_rad += 2.0 * PI;
    }
    heading_rad
}

/// Any angle → [−π, π).
pub fn wrap_signed(angle_rad: f64) -> f64 {
    let wrapped = (angle_rad + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2π for tiny negative inputs; fold it back.
    if wrapped >= PI {
        wrapped - 2.0 * PI
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn left_is_positive() {
        let p = Pose::from_degrees(0.0, 0.0, 0.0);
        assert!(p.relative_bearing(1.0, 1.0) > 0.0);
        assert!(p.relative_bearing(1.0, -1.0) < 0.0);
        assert_relative_eq!(p.relative_bearing(1.0, 1.0).to_degrees(), 45.0, epsilon = 1e-12);
    }

    #[test]
    fn wraps_stay_in_range() {
        for a in [-10.0, -PI, -3.0, 0.0, 3.0, PI, 10.0, 1e-17, -1e-17] {
            let w = wrap_signed(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
        }
        assert_relative_eq!(wrap_half_turn(PI + 0.1), -PI + 0.1, epsilon = 1e-12);
        assert_relative_eq!(wrap_half_turn(-PI - 0.1), PI - 0.1, epsilon = 1e-12);
    }
}
