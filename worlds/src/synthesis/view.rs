//! What the bat hears in one call (docs/reference-model.md §1.3, code E `envs_utils.get_objects_inView`):
//! the objects within 2.5 m and ±45°, after occlusion by 5° bins.

use crate::classes::ClassId;
use brooks::nalgebra::Point2;
use brooks::pose::wrap_signed;
use brooks::Pose;
use serde::{Deserialize, Serialize};

/// An object of an arena: where it stands (m), what it is, and for an object that sounds
/// different from different sides, where its opening faces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    pub position: Point2<f64>,
    pub class: ClassId,
    /// The direction of its opening axis, degrees counter-clockwise from +x.
    pub orientation_deg: Option<f64>,
}

impl Object {
    pub fn new(x_m: f64, y_m: f64, class: ClassId) -> Self {
        Self {
            position: Point2::new(x_m, y_m),
            class,
            orientation_deg: None,
        }
    }

    /// The bearing of `point` from this object's opening axis, degrees in [−180, 180): 0 when
    /// the point is straight in front of the opening. 0 for an object without orientation.
    pub fn aspect_deg(&self, point: &Point2<f64>) -> f64 {
        match self.orientation_deg {
            None => 0.0,
            Some(orientation) => {
                let d = point - self.position;
                wrap_signed(d.y.atan2(d.x) - orientation.to_radians()).to_degrees()
            }
        }
    }
}

/// An object in view, in the bat's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InView {
    /// Index into the arena's object list.
    pub index: usize,
    pub class: ClassId,
    pub distance_m: f64,
    /// Positive = on the bat's left (counter-clockwise), degrees.
    pub azimuth_deg: f64,
    /// The bat's bearing from the object's opening axis ([`Object::aspect_deg`]), degrees.
    pub aspect_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewConfig {
    /// Objects further than this are not heard, m (2.5).
    pub range_m: f64,
    /// Objects beyond ±this azimuth are not heard, degrees (45).
    pub half_angle_deg: f64,
    /// Width of the occlusion bins, degrees (5). Zero turns occlusion off.
    pub occlusion_bin_deg: f64,
}

impl Default for ViewConfig {
    fn default() -> Self {
        Self {
            range_m: 2.5,
            half_angle_deg: 45.0,
            occlusion_bin_deg: 5.0,
        }
    }
}

/// numpy's `round`: half to even.
fn round_half_even(x: f64) -> f64 {
    let r = x.round();
    if (x - x.trunc()).abs() == 0.5 {
        2.0 * (x / 2.0).round()
    } else {
        r
    }
}

impl ViewConfig {
    /// The objects heard from `pose`, written into `out` (cleared first; no allocation once
    /// `out` has grown to the arena's size). Order: the arena's.
    pub fn in_view(&self, pose: &Pose, objects: &[Object], out: &mut Vec<InView>) {
        out.clear();
        let heading_deg = pose.heading_deg();
        for (index, o) in objects.iter().enumerate() {
            let d = pose.offset_to(&o.position);
            let (dx, dy) = (d.x, d.y);
            // The code's square pre-filter, then the distance.
            if dx.abs() > self.range_m || dy.abs() > self.range_m {
                continue;
            }
            let distance_m = dx.hypot(dy);
            if distance_m > self.range_m {
                continue;
            }
            let mut a = heading_deg - dy.atan2(dx).to_degrees();
            if a > 180.0 {
                a -= 360.0;
            } else if a < -180.0 {
                a += 360.0;
            }
            if a.abs() > self.half_angle_deg {
                continue;
            }
            out.push(InView {
                index,
                class: o.class,
                distance_m,
                azimuth_deg: -a,
                aspect_deg: o.aspect_deg(&pose.position),
            });
        }
        if self.occlusion_bin_deg > 0.0 {
            self.occlude(out);
        }
    }

    /// Keep, in each bin round(az/5), only the objects at the bin's minimum distance (ties
    /// all survive: the duplicated corner plants of the box both echo).
    fn occlude(&self, seen: &mut Vec<InView>) {
        let bin = |v: &InView| round_half_even(v.azimuth_deg / self.occlusion_bin_deg) as i64;
        let mut keep = 0;
        for i in 0..seen.len() {
            let b = bin(&seen[i]);
            let nearest = seen
                .iter()
                .filter(|v| bin(v) == b)
                .map(|v| v.distance_m)
                .fold(f64::INFINITY, f64::min);
            if seen[i].distance_m == nearest {
                seen[keep] = seen[i];
                keep += 1;
            }
        }
        seen.truncate(keep);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(x: f64, y: f64) -> Object {
        Object::new(x, y, ClassId(2))
    }

    #[test]
    fn range_cone_and_sign() {
        let pose = Pose::from_degrees(0.0, 0.0, 0.0);
        let mut out = Vec::new();
        ViewConfig::default().in_view(
            &pose,
            &[
                obj(1.0, 0.5),
                obj(1.0, -0.5),
                obj(3.0, 0.0),
                obj(-1.0, 0.0),
                obj(1.0, 1.1),
            ],
            &mut out,
        );
        assert_eq!(out.len(), 2);
        assert!(out[0].azimuth_deg > 0.0, "an object on the left has a positive azimuth");
        assert!(out[1].azimuth_deg < 0.0);
    }

    #[test]
    fn nearer_objects_hide_further_ones_in_the_same_bin() {
        let pose = Pose::from_degrees(0.0, 0.0, 90.0);
        let mut out = Vec::new();
        let objects = [obj(0.0, 1.0), obj(0.0, 2.0), obj(0.0, 1.0), obj(1.0, 1.0)];
        ViewConfig::default().in_view(&pose, &objects, &mut out);
        let kept: Vec<usize> = out.iter().map(|v| v.index).collect();
        assert_eq!(
            kept,
            [0, 2, 3],
            "the further object behind is dropped, the duplicate kept"
        );
    }

    #[test]
    fn the_aspect_is_the_bearing_from_the_opening_axis() {
        let mut flower = obj(1.0, 0.0);
        assert_eq!(flower.aspect_deg(&Point2::new(0.0, 0.0)), 0.0, "no orientation");
        flower.orientation_deg = Some(180.0);
        assert!(
            flower.aspect_deg(&Point2::new(0.0, 0.0)).abs() < 1e-12,
            "facing the bat"
        );
        flower.orientation_deg = Some(90.0);
        assert!((flower.aspect_deg(&Point2::new(0.0, 0.0)) - 90.0).abs() < 1e-12);
        flower.orientation_deg = Some(0.0);
        assert!(
            (flower.aspect_deg(&Point2::new(0.0, 0.0)).abs() - 180.0).abs() < 1e-12,
            "behind it"
        );
    }

    #[test]
    fn rounding_is_half_to_even() {
        assert_eq!(round_half_even(2.5), 2.0);
        assert_eq!(round_half_even(3.5), 4.0);
        assert_eq!(round_half_even(-2.5), -2.0);
        assert_eq!(round_half_even(1.4), 1.0);
    }
}
