//! The task of an experiment (docs/reference-model.md §5.3–§5.5, §5.7): what touching each
//! class of object does, the target the task places and moves, levels, limits and rewards.

use crate::arena::Arena;
use brooks::spec::{Validate, Validator};
use brooks::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A food area: the polar-angle window (strict, degrees) a target's position must fall in.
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
    /// Area `areas[level mod len]`, uniform over the arena's food regions inside that area.
    Areas(Vec<FoodArea>),
    /// Always here (the heat-map protocol: food at (6, 1)).
    Fixed([f64; 2]),
    /// Anywhere in the arena's food regions, drawn by their weights (`placement =
    /// "regions"`): the placement of an arena of one's own.
    Regions,
}

/// What touching an object does (§5.5: the single nearest object within its class's contact
/// radius is the one touched).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactRole {
    /// A collision: `collision_reward`, and the episode ends.
    #[default]
    Obstacle,
    /// Food: a capture within the capture cone (`food_reward`, a level, the placed target
    /// moves on), and the episode ends on any contact when `end_on_contact`.
    Food,
    /// A goal (a flower to dock at): the episode ends, paying `goal_reward`; the step's info
    /// describes the contact (side, speed) for the task's labeller to judge.
    Goal,
}

/// The target the task places: its class and what touching it does. A trap is a plant
/// placed where the food would be (presets 2 and −2): `{ class = "plant", role = "obstacle" }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub class: String,
    pub role: ContactRole,
    pub placement: Placement,
    /// Where the target's opening faces, degrees (counter-clockwise from +x), for a class
    /// that sounds different from different sides; required for such a class.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_deg: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// The object the task places and moves (none when the arena holds all the task needs).
    #[serde(default)]
    pub target: Option<TargetSpec>,
    /// What touching each class of the arena does; classes not listed are obstacles.
    #[serde(default)]
    pub contacts: BTreeMap<String, ContactRole>,
    /// Captures allowed before the episode ends: the episode ends when level > max_level.
    pub max_level: u32,
    /// Steps allowed since the last capture (`act.steps > time_limit` ends the episode).
    pub time_limit_steps: u64,
    /// A food contact captures only within this |azimuth| (80° in training).
    pub capture_cone_deg: f64,
    /// End the episode at any food contact, captured or not (the test protocol).
    #[serde(default)]
    pub end_on_contact: bool,
    pub food_reward: f64,
    pub collision_reward: f64,
    #[serde(default)]
    pub goal_reward: f64,
    /// The first observation of an episode is all zeros (the code clears the echo buffer at
    /// reset and does not recompute it; docs/reference-model.md §5.7).
    #[serde(default = "yes")]
    pub zero_first_observation: bool,
}

fn yes() -> bool {
    true
}

impl TaskSpec {
    /// The target's role, if the task places one.
    pub fn target_role(&self) -> Option<ContactRole> {
        self.target.as_ref().map(|t| t.role)
    }
}

impl Validate for TaskSpec {
    fn validate(&self, v: &mut Validator) {
        if let Some(target) = &self.target {
            v.nested("target", |v| {
                v.require("class", !target.class.trim().is_empty(), || "must name a class".into());
                if let Some(o) = target.orientation_deg {
                    v.within("orientation_deg", o, -360.0, 360.0);
                }
                match &target.placement {
                    Placement::Areas(areas) => v.require("placement.areas", !areas.is_empty(), || {
                        "needs at least one area".into()
                    }),
                    Placement::Fixed([x, y]) => v.require("placement.fixed", x.is_finite() && y.is_finite(), || {
                        "must be finite".into()
                    }),
                    Placement::Regions => {}
                }
            });
        }
        v.require("time_limit_steps", self.time_limit_steps > 0, || {
            "must be at least 1".into()
        });
        v.within("capture_cone_deg", self.capture_cone_deg, 0.0, 180.0);
        v.within("food_reward", self.food_reward, -1e6, 1e6);
        v.within("collision_reward", self.collision_reward, -1e6, 1e6);
        v.within("goal_reward", self.goal_reward, -1e6, 1e6);
    }
}

impl Placement {
    /// The target position for `level`. Continuous uniform sampling inside the area (the
    /// code's finite candidate list is an implementation detail; docs/reference-model.md Q14).
    /// `None` when the arena has no food region to draw from, or none meets the area's window
    /// in [`Placement::MAX_DRAWS`] draws.
    pub fn position(&self, arena: &Arena, level: u32, rng: &mut Rng) -> Option<(f64, f64)> {
        match self {
            Placement::Fixed([x, y]) => Some((*x, *y)),
            Placement::Regions => arena.draw_food_candidate(rng),
            Placement::Areas(areas) => {
                let area = areas.get(level as usize % areas.len().max(1))?;
                let (lo, hi) = area.window_deg();
                // Rejection from the arena's regions; bounded, so that a window no region
                // meets is an error rather than a hang.
                for _ in 0..Self::MAX_DRAWS {
                    let (x, y) = arena.draw_food_candidate(rng)?;
                    let angle = y.atan2(x).to_degrees();
                    if angle > lo && angle < hi {
                        return Some((x, y));
                    }
                }
                None
            }
        }
    }

    /// Draws from the food regions before an area's window counts as out of reach.
    pub const MAX_DRAWS: usize = 100_000;
}
