//! Food (or trap) placement and the level structure of the task (docs/reference-model.md §5.3–§5.4).

use crate::arena::ArenaKind;
use brooks::spec::{Validate, Validator};
use brooks::Rng;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// A food area: the polar-angle window (strict, degrees) a food's position must fall in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FoodArea {
    /// (0°, 30°): the east tunnel, above the x axis.
    I,
    /// (90°, 120°): the north tunnel, left of the y axis.
    II,
    /// (−180°, −150°): the west tunnel, below the x axis.
    III,
    /// (−90°, −60°): the south tunnel, right of the y axis.
    IV,
    /// (0°, 5°): 1.5–2 m ahead of the tutorial start (preset 11).
    #[serde(rename = "tutorial")]
    Tutorial,
}

impl FoodArea {
    pub fn window_deg(self) -> (f64, f64) {
        match self {
            FoodArea::I => (0.0, 30.0),
            FoodArea::II => (90.0, 120.0),
            FoodArea::III => (-180.0, -150.0),
            FoodArea::IV => (-90.0, -60.0),
            FoodArea::Tutorial => (0.0, 5.0),
        }
    }
}

/// Where the target goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Placement {
    /// Area `areas[level mod len]`, uniform over the arena's food strips inside that area.
    Areas(Vec<FoodArea>),
    /// Always here (the heat-map protocol: food at (6, 1)).
    Fixed([f64; 2]),
}

/// Is the target food or a trap (a plant where the food would be, presets 2 and −2)?
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    #[default]
    Food,
    Trap,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    pub target: TargetKind,
    pub placement: Placement,
    /// Captures allowed before the episode ends: the episode ends when level > max_level.
    pub max_level: u32,
    /// Steps allowed since the last capture (`act.steps > time_limit` ends the episode).
    pub time_limit_steps: u64,
    pub capture_radius_m: f64,
    pub collision_radius_m: f64,
    /// A food contact captures only within this |azimuth| (80° in training).
    pub capture_cone_deg: f64,
    /// End the episode at any food contact, captured or not (the test protocol).
    #[serde(default)]
    pub end_on_contact: bool,
    pub food_reward: f64,
    pub collision_reward: f64,
    /// The first observation of an episode is all zeros (the code clears the echo buffer at
    /// reset and does not recompute it; docs/reference-model.md §5.7).
    #[serde(default = "yes")]
    pub zero_first_observation: bool,
}

fn yes() -> bool {
    true
}

impl Validate for TaskSpec {
    fn validate(&self, v: &mut Validator) {
        if let Placement::Areas(areas) = &self.placement {
            v.require("placement.areas", !areas.is_empty(), || {
                "needs at least one area".into()
            });
        }
        if let Placement::Fixed([x, y]) = &self.placement {
            v.require("placement.fixed", x.is_finite() && y.is_finite(), || {
                "must be finite".into()
            });
        }
        v.require("time_limit_steps", self.time_limit_steps > 0, || {
            "must be at least 1".into()
        });
        v.within("capture_radius_m", self.capture_radius_m, 1e-3, 10.0);
        v.within("collision_radius_m", self.collision_radius_m, 1e-3, 10.0);
        v.within("capture_cone_deg", self.capture_cone_deg, 0.0, 180.0);
        v.within("food_reward", self.food_reward, -1e6, 1e6);
        v.within("collision_reward", self.collision_reward, -1e6, 1e6);
    }
}

/// Strips of candidate food positions per arena (code S `get_food_list`), with the code's
/// candidate counts as weights. Box: north y∈(5,6), south y∈(−6,−5) (x∈(−6,6), 520 each); east
/// x∈(5,6), west x∈(−6,−5) (y∈(−6,6), 400 each). Donut: r∈(6,7), θ∈(−180°,180°).
fn draw_candidate(arena: ArenaKind, rng: &mut Rng) -> (f64, f64) {
    match arena {
        ArenaKind::Box => {
            let pick = rng.gen_range(0..1840);
            let u = |rng: &mut Rng, a: f64, b: f64| rng.gen_range(a..b);
            if pick < 520 {
                (u(rng, -6.0, 6.0), u(rng, 5.0, 6.0))
            } else if pick < 1040 {
                (u(rng, -6.0, 6.0), u(rng, -6.0, -5.0))
            } else if pick < 1440 {
                (u(rng, 5.0, 6.0), u(rng, -6.0, 6.0))
            } else {
                (u(rng, -6.0, -5.0), u(rng, -6.0, 6.0))
            }
        }
        ArenaKind::Donut => {
            let r = rng.gen_range(6.0..7.0);
            let theta = rng.gen_range(-180.0f64..180.0).to_radians();
            (r * theta.cos(), r * theta.sin())
        }
    }
}

impl Placement {
    /// The target position for `level`. Continuous uniform sampling inside the area (the
    /// code's finite candidate list is an implementation detail; docs/reference-model.md Q14).
    pub fn position(&self, arena: ArenaKind, level: u32, rng: &mut Rng) -> (f64, f64) {
        match self {
            Placement::Fixed([x, y]) => (*x, *y),
            Placement::Areas(areas) => {
                let Some(area) = areas.get(level as usize % areas.len().max(1)) else {
                    return (0.0, 0.0);
                };
                let (lo, hi) = area.window_deg();
                // Rejection from the strips; every window meets a strip, and the loop is
                // bounded so that an impossible window cannot hang a run.
                for _ in 0..100_000 {
                    let (x, y) = draw_candidate(arena, rng);
                    let angle = y.atan2(x).to_degrees();
                    if angle > lo && angle < hi {
                        return (x, y);
                    }
                }
                let mid = (0.5 * (lo + hi)).to_radians();
                (5.5 * mid.cos(), 5.5 * mid.sin())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::SeedTree;

    #[test]
    fn areas_lie_in_their_tunnels() {
        let mut rng = SeedTree::new(1).rng();
        let p = Placement::Areas(vec![FoodArea::I, FoodArea::II, FoodArea::III, FoodArea::IV]);
        for level in 0..400 {
            let (x, y) = p.position(ArenaKind::Box, level, &mut rng);
            match level % 4 {
                0 => assert!((5.0..6.0).contains(&x) && y > 0.0 && y < x * 30f64.to_radians().tan()),
                1 => assert!((5.0..6.0).contains(&y) && x < 0.0 && -x < y * 30f64.to_radians().tan()),
                2 => assert!((-6.0..-5.0).contains(&x) && y < 0.0),
                _ => assert!((-6.0..-5.0).contains(&y) && x > 0.0),
            }
        }
        let t = Placement::Areas(vec![FoodArea::Tutorial]);
        for _ in 0..100 {
            let (x, y) = t.position(ArenaKind::Box, 0, &mut rng);
            assert!((5.0..6.0).contains(&x) && y > 0.0 && y < 0.53);
        }
        for _ in 0..100 {
            let (x, y) = p.position(ArenaKind::Donut, 0, &mut rng);
            let r = x.hypot(y);
            assert!((6.0..7.0).contains(&r) && y > 0.0 && y.atan2(x) < 30f64.to_radians());
        }
    }
}
