//! Planar poses on nalgebra: a position (`Point2`, metres) and a heading. Heading 0 is +x
//! (east), counter-clockwise positive, so a positive turn is a turn to the LEFT
//! (docs/reference-model.md §3, §11.6).
//!
//! Distances and bearings are computed with `hypot` and `atan2` of the difference vector, as
//! they always were: the bits of every recorded trajectory depend on them (`norm()` rounds
//! differently from `hypot`).

use nalgebra::{Point2, UnitComplex, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Position in metres and heading in radians. Serialised flat, as traces have always
/// written it: `{"x_m", "y_m", "heading_rad"}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "PoseFields", into = "PoseFields")]
pub struct Pose {
    pub position: Point2<f64>,
    /// Kept in [−π, π] by the bodies (see [`wrap_half_turn`]).
    pub heading_rad: f64,
}

/// The serialised form of a [`Pose`].
#[derive(Clone, Copy, Serialize, Deserialize)]
struct PoseFields {
    x_m: f64,
    y_m: f64,
    heading_rad: f64,
}

impl From<PoseFields> for Pose {
    fn from(f: PoseFields) -> Self {
        Self::new(f.x_m, f.y_m, f.heading_rad)
    }
}

impl From<Pose> for PoseFields {
    fn from(p: Pose) -> Self {
        Self {
            x_m: p.x_m(),
            y_m: p.y_m(),
            heading_rad: p.heading_rad,
        }
    }
}

impl Pose {
    pub fn new(x_m: f64, y_m: f64, heading_rad: f64) -> Self {
        Self {
            position: Point2::new(x_m, y_m),
            heading_rad,
        }
    }

    /// A pose given with its heading in degrees, as specs and the paper write them.
    pub fn from_degrees(x_m: f64, y_m: f64, heading_deg: f64) -> Self {
        Self::new(x_m, y_m, heading_deg.to_radians())
    }

    pub fn x_m(&self) -> f64 {
        self.position.x
    }

    pub fn y_m(&self) -> f64 {
        self.position.y
    }

    pub fn heading_deg(&self) -> f64 {
        self.heading_rad.to_degrees()
    }

    /// The heading as a rotation (the body frame's x axis in the world).
    pub fn rotation(&self) -> UnitComplex<f64> {
        UnitComplex::new(self.heading_rad)
    }

    /// The vector from this pose's position to `point`, in the world frame.
    pub fn offset_to(&self, point: &Point2<f64>) -> Vector2<f64> {
        point - self.position
    }

    /// Euclidean distance to a point, in metres.
    pub fn distance_to(&self, point: &Point2<f64>) -> f64 {
        let d = self.offset_to(point);
        d.x.hypot(d.y)
    }

    /// Bearing of a point relative to the heading, in radians, wrapped to [−π, π):
    /// positive when the point is on the LEFT.
    pub fn relative_bearing(&self, point: &Point2<f64>) -> f64 {
        let d = self.offset_to(point);
        wrap_signed(d.y.atan2(d.x) - self.heading_rad)
    }

    /// This pose moved by `step_m` along a new heading (rotate, then translate: the
    /// reference kinematics, §4.3).
    pub fn turned_and_moved(&self, heading_rad: f64, step_m: f64) -> Self {
        let direction = Vector2::new(heading_rad.cos(), heading_rad.sin());
        Self {
            position: self.position + direction * step_m,
            heading_rad,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.position.x.is_finite() && self.position.y.is_finite() && self.heading_rad.is_finite()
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
        assert!(p.relative_bearing(&Point2::new(1.0, 1.0)) > 0.0);
        assert!(p.relative_bearing(&Point2::new(1.0, -1.0)) < 0.0);
        assert_relative_eq!(
            p.relative_bearing(&Point2::new(1.0, 1.0)).to_degrees(),
            45.0,
            epsilon = 1e-12
        );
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

    #[test]
    fn the_rotation_maps_the_body_axis_onto_the_heading() {
        let p = Pose::from_degrees(1.0, 2.0, 30.0);
        let ahead = p.position + p.rotation() * Vector2::new(2.0, 0.0);
        assert_relative_eq!(p.distance_to(&ahead), 2.0, epsilon = 1e-12);
        assert_relative_eq!(p.relative_bearing(&ahead), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn poses_serialise_flat_as_traces_write_them() {
        let p = Pose::new(1.5, -2.0, 0.25);
        let json = serde_json::to_string(&p).unwrap();
        assert_eq!(json, r#"{"x_m":1.5,"y_m":-2.0,"heading_rad":0.25}"#);
        assert_eq!(serde_json::from_str::<Pose>(&json).unwrap(), p);
    }
}
