//! The arenas of the reference model (docs/reference-model.md §5.1–§5.2): plants in the plane.

use crate::echo_bank::EchoClass;
use crate::synthesis::Object;
use serde::{Deserialize, Serialize};

/// Which maze.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArenaKind {
    /// Two concentric squares (±4 m and ±7 m) of plants 0.4 m apart: four 3 m tunnels with
    /// the centre line at 5.5 m (code S `ObjCoordinates`, preset ≥ 0).
    Box,
    /// Two concentric circles of plants, r = 5 m (75 plants) and r = 8 m (125): a 3 m ring
    /// (preset < 0).
    Donut,
}

/// numpy's `linspace(a, b, n)`.
fn linspace(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    let step = if n > 1 { (b - a) / (n - 1) as f64 } else { 0.0 };
    (0..n).map(move |i| if i + 1 == n && n > 1 { b } else { a + step * i as f64 })
}

fn plant(x_m: f64, y_m: f64) -> Object {
    Object::new(x_m, y_m, EchoClass::Plant)
}

impl ArenaKind {
    /// The plants, in the reference code's order. The box has 228 entries: its 8 corners
    /// appear twice, and both copies survive occlusion and echo (kept for fidelity).
    pub fn plants(self) -> Vec<Object> {
        match self {
            ArenaKind::Box => {
                let mut out = Vec::with_capacity(228);
                for (half, n) in [(4.0, 21), (7.0, 36)] {
                    for side in [-half, half] {
                        out.extend(linspace(-half, half, n).map(|y| plant(side, y)));
                    }
                    for side in [-half, half] {
                        out.extend(linspace(-half, half, n).map(|x| plant(x, side)));
                    }
                }
                out
            }
            ArenaKind::Donut => {
                let ring = |radius: f64, n: usize| {
                    linspace(-180.0, 180.0, n + 1).take(n).map(move |deg: f64| {
                        let a = deg.to_radians();
                        plant(radius * a.cos(), radius * a.sin())
                    })
                };
                ring(5.0, 75).chain(ring(8.0, 125)).collect()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_has_228_entries_with_duplicated_corners() {
        let p = ArenaKind::Box.plants();
        assert_eq!(p.len(), 228);
        let mut distinct: Vec<(i64, i64)> = p
            .iter()
            .map(|o| ((o.position.x * 1e6).round() as i64, (o.position.y * 1e6).round() as i64))
            .collect();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 220);
        // Spacing 0.4 m on both squares.
        assert!((p[1].position.y - p[0].position.y - 0.4).abs() < 1e-12);
        assert!((p[85].position.y - p[84].position.y - 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_donut_rings_have_the_papers_spacing() {
        let p = ArenaKind::Donut.plants();
        assert_eq!(p.len(), 200);
        let gap = |a: &Object, b: &Object| (a.position - b.position).norm();
        assert!((gap(&p[0], &p[1]) - 0.419).abs() < 1e-3);
        assert!((gap(&p[75], &p[76]) - 0.402).abs() < 1e-3);
    }
}
