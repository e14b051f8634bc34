//! Arenas as data: the objects of a world, written in TOML as shapes of objects of named
//! classes (`specs/arenas/*.toml`, or inline in an experiment), and the regions where a
//! task's target may be placed. The reference box and donut (docs/reference-model.md §5.1–§5.3)
//! are `specs/arenas/box.toml` and `donut.toml`.
//!
//! ```toml
//! name = "meadow"
//! [[objects]]
//! kind = "line"                          # from → to, `count` objects, both ends included
//! class = "plant"
//! from = [-4.0, -4.0]
//! to = [-4.0, 4.0]
//! count = 21
//! [[objects]]
//! kind = "point"
//! class = "flower"
//! at = [1.0, 2.0]
//! orientation_deg = 90.0                 # where its opening faces (oriented classes)
//! ```
//!
//! Shapes: `point`, `line`, `arc` (both ends included), `ring` (a full circle), `rectangle`
//! (its four sides in the order x = −, x = +, y = −, y = +, each side with both corners, as
//! the reference box lists them), and `file` (a CSV of `x_m,y_m[,class[,orientation_deg]]`
//! relative to the arena's file). Objects are listed in the order written: the order of the
//! object list, on which the contact test's ties and the traces depend.

use crate::classes::{ClassId, ClassRegistry};
use crate::synthesis::Object;
use brooks::nalgebra::Point2;
use brooks::spec::{Problem, SpecError, Validate, Validator};
use brooks::Rng;
use rand::Rng as _;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// An arena as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    /// In an experiment only: the arena is this file, relative to the experiment (and the
    /// table has no other key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The arena this one adds to: a registered name (`"box"`) or a `.toml` file relative to
    /// this arena's folder. Its objects come first, then this one's; this one's food regions,
    /// when it gives any, replace the base's (a variant that moves the food); its name and
    /// description, when given, replace the base's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extends: Option<String>,
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Allow two objects of one class at exactly one place. The reference box lists its eight
    /// corner plants twice, and both copies echo (§5.1); any other overlap is refused.
    #[serde(default)]
    pub duplicates: bool,
    #[serde(default)]
    pub objects: Vec<ObjectGroup>,
    /// Where a task's target may be placed (the food strips of §5.3).
    #[serde(default)]
    pub food_regions: Vec<FoodRegion>,
}

/// A shape of objects of one class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectGroup {
    Point {
        class: String,
        at: [f64; 2],
        #[serde(default)]
        orientation_deg: Option<f64>,
    },
    /// `count` objects from `from` to `to`, both included (numpy's `linspace`).
    Line {
        class: String,
        from: [f64; 2],
        to: [f64; 2],
        count: usize,
        #[serde(default)]
        orientation_deg: Option<f64>,
    },
    /// `count` objects on a circle from `from_deg` to `to_deg` (polar angles), both included.
    Arc {
        class: String,
        #[serde(default)]
        center: [f64; 2],
        radius_m: f64,
        from_deg: f64,
        to_deg: f64,
        count: usize,
        #[serde(default)]
        orientation_deg: Option<f64>,
    },
    /// `count` objects evenly round a circle, the first at `start_deg`.
    Ring {
        class: String,
        #[serde(default)]
        center: [f64; 2],
        radius_m: f64,
        count: usize,
        #[serde(default = "minus_half_turn")]
        start_deg: f64,
        #[serde(default)]
        orientation_deg: Option<f64>,
    },
    /// The outline of an axis-aligned rectangle: four sides of `count_per_side` objects, corners
    /// on both sides that meet there.
    Rectangle {
        class: String,
        #[serde(default)]
        center: [f64; 2],
        half_size_m: [f64; 2],
        count_per_side: usize,
        #[serde(default)]
        orientation_deg: Option<f64>,
    },
    /// Objects read from a CSV file, `x_m,y_m[,class[,orientation_deg]]` per line (a header
    /// line and `#` comments are skipped); `class` and `orientation_deg` here are the default
    /// for rows without one.
    File {
        path: String,
        #[serde(default)]
        class: Option<String>,
        #[serde(default)]
        orientation_deg: Option<f64>,
    },
}

fn minus_half_turn() -> f64 {
    -180.0
}

/// A region where the target may be placed; one is drawn in proportion to its weight (the
/// reference code's candidate counts), then a point uniformly in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FoodRegion {
    /// x uniform in `x_m`, then y uniform in `y_m`.
    Rectangle { x_m: [f64; 2], y_m: [f64; 2], weight: u32 },
    /// Radius uniform in `r_m`, then polar angle uniform in (−180°, 180°), about `center`.
    Annulus {
        #[serde(default)]
        center: [f64; 2],
        r_m: [f64; 2],
        weight: u32,
    },
}

impl FoodRegion {
    fn weight(&self) -> u32 {
        match self {
            Self::Rectangle { weight, .. } | Self::Annulus { weight, .. } => *weight,
        }
    }

    /// A point of the region. The order of draws is part of the seeded contract.
    fn draw(&self, rng: &mut Rng) -> (f64, f64) {
        match self {
            Self::Rectangle { x_m, y_m, .. } => {
                let x = rng.gen_range(x_m[0]..x_m[1]);
                let y = rng.gen_range(y_m[0]..y_m[1]);
                (x, y)
            }
            Self::Annulus { center, r_m, .. } => {
                let r = rng.gen_range(r_m[0]..r_m[1]);
                let theta = rng.gen_range(-180.0f64..180.0).to_radians();
                (center[0] + r * theta.cos(), center[1] + r * theta.sin())
            }
        }
    }
}

/// numpy's `linspace(a, b, n)`: the last point is `b` exactly.
fn linspace(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    let step = if n > 1 { (b - a) / (n - 1) as f64 } else { 0.0 };
    (0..n).map(move |i| if i + 1 == n && n > 1 { b } else { a + step * i as f64 })
}

/// A point at `radius` and polar angle `deg` about `center`.
fn on_circle(center: [f64; 2], radius: f64, deg: f64) -> [f64; 2] {
    let a = deg.to_radians();
    [center[0] + radius * a.cos(), center[1] + radius * a.sin()]
}

/// One object before its class is resolved: position, class name, orientation.
type Placed = ([f64; 2], String, Option<f64>);

impl ObjectGroup {
    fn class(&self) -> Option<&str> {
        match self {
            Self::Point { class, .. }
            | Self::Line { class, .. }
            | Self::Arc { class, .. }
            | Self::Ring { class, .. }
            | Self::Rectangle { class, .. } => Some(class),
            Self::File { class, .. } => class.as_deref(),
        }
    }

    fn orientation(&self) -> Option<f64> {
        match self {
            Self::Point { orientation_deg, .. }
            | Self::Line { orientation_deg, .. }
            | Self::Arc { orientation_deg, .. }
            | Self::Ring { orientation_deg, .. }
            | Self::Rectangle { orientation_deg, .. }
            | Self::File { orientation_deg, .. } => *orientation_deg,
        }
    }

    /// The positions of a shape (not a file), in order.
    fn positions(&self) -> Vec<[f64; 2]> {
        match *self {
            Self::Point { at, .. } => vec![at],
            Self::Line { from, to, count, .. } => linspace(from[0], to[0], count)
                .zip(linspace(from[1], to[1], count))
                .map(|(x, y)| [x, y])
                .collect(),
            Self::Arc {
                center,
                radius_m,
                from_deg,
                to_deg,
                count,
                ..
            } => linspace(from_deg, to_deg, count)
                .map(|deg| on_circle(center, radius_m, deg))
                .collect(),
            Self::Ring {
                center,
                radius_m,
                count,
                start_deg,
                ..
            } => linspace(start_deg, start_deg + 360.0, count + 1)
                .take(count)
                .map(|deg| on_circle(center, radius_m, deg))
                .collect(),
            Self::Rectangle {
                center,
                half_size_m,
                count_per_side,
                ..
            } => {
                let (x0, x1) = (center[0] - half_size_m[0], center[0] + half_size_m[0]);
                let (y0, y1) = (center[1] - half_size_m[1], center[1] + half_size_m[1]);
                let n = count_per_side;
                let mut out = Vec::with_capacity(4 * n);
                for x in [x0, x1] {
                    out.extend(linspace(y0, y1, n).map(|y| [x, y]));
                }
                for y in [y0, y1] {
                    out.extend(linspace(x0, x1, n).map(|x| [x, y]));
                }
                out
            }
            Self::File { .. } => Vec::new(),
        }
    }

    fn validate(&self, v: &mut Validator) {
        let point = |v: &mut Validator, key: &str, p: [f64; 2]| {
            v.require(key, p.iter().all(|c| c.is_finite() && c.abs() <= 1e6), || {
                format!("must be two finite coordinates within ±1e6 m, got {p:?}")
            });
        };
        let count = |v: &mut Validator, key: &str, n: usize| {
            v.require(key, (1..=100_000).contains(&n), || {
                format!("must be in 1..=100000, got {n}")
            });
        };
        if let Some(o) = self.orientation() {
            v.within("orientation_deg", o, -360.0, 360.0);
        }
        match self {
            Self::Point { at, .. } => point(v, "at", *at),
            Self::Line { from, to, count: n, .. } => {
                point(v, "from", *from);
                point(v, "to", *to);
                count(v, "count", *n);
            }
            Self::Arc {
                center,
                radius_m,
                from_deg,
                to_deg,
                count: n,
                ..
            } => {
                point(v, "center", *center);
                v.within("radius_m", *radius_m, 1e-6, 1e6);
                v.within("from_deg", *from_deg, -720.0, 720.0);
                v.within("to_deg", *to_deg, -720.0, 720.0);
                count(v, "count", *n);
            }
            Self::Ring {
                center,
                radius_m,
                count: n,
                start_deg,
                ..
            } => {
                point(v, "center", *center);
                v.within("radius_m", *radius_m, 1e-6, 1e6);
                v.within("start_deg", *start_deg, -720.0, 720.0);
                count(v, "count", *n);
            }
            Self::Rectangle {
                center,
                half_size_m,
                count_per_side,
                ..
            } => {
                point(v, "center", *center);
                v.require(
                    "half_size_m",
                    half_size_m.iter().all(|h| h.is_finite() && (0.0..=1e6).contains(h)),
                    || format!("must be two finite half sizes in [0, 1e6] m, got {half_size_m:?}"),
                );
                count(v, "count_per_side", *count_per_side);
            }
            Self::File { path, .. } => {
                v.require("path", !path.trim().is_empty(), || "must name a CSV file".into());
            }
        }
    }
}

impl Validate for FoodRegion {
    fn validate(&self, v: &mut Validator) {
        v.require("weight", (1..=1_000_000_000).contains(&self.weight()), || {
            "must be in 1..=1000000000".into()
        });
        let range = |v: &mut Validator, key: &str, r: [f64; 2], lo: f64| {
            v.require(
                key,
                r[0].is_finite() && r[1].is_finite() && r[0] >= lo && r[0] < r[1],
                || format!("must be [low, high] with low < high (low ≥ {lo}), got {r:?}"),
            );
        };
        match self {
            Self::Rectangle { x_m, y_m, .. } => {
                range(v, "x_m", *x_m, -1e6);
                range(v, "y_m", *y_m, -1e6);
            }
            Self::Annulus { center, r_m, .. } => {
                v.require("center", center.iter().all(|c| c.is_finite()), || {
                    "must be finite".into()
                });
                range(v, "r_m", *r_m, 0.0);
            }
        }
    }
}

impl Validate for ArenaSpec {
    fn validate(&self, v: &mut Validator) {
        v.require("file", self.file.is_none(), || {
            "only an experiment's `arena` may name a file; an arena file lists its objects".into()
        });
        v.require("objects", !self.objects.is_empty() || self.extends.is_some(), || {
            "an arena needs at least one object".into()
        });
        for (i, group) in self.objects.iter().enumerate() {
            v.nested(&format!("objects[{i}]"), |v| group.validate(v));
        }
        for (i, region) in self.food_regions.iter().enumerate() {
            v.nested(&format!("food_regions[{i}]"), |v| region.validate(v));
        }
    }
}

/// An arena with its classes resolved: the object list a world holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Arena {
    pub name: String,
    pub objects: Vec<Object>,
    pub food_regions: Vec<FoodRegion>,
}

impl Arena {
    /// A target position: one region drawn by weight (no draw when there is one), then a point
    /// in it (§5.3, code S `get_food_list`).
    pub fn draw_food_candidate(&self, rng: &mut Rng) -> Option<(f64, f64)> {
        let region = match self.food_regions.as_slice() {
            [] => return None,
            [only] => only,
            regions => {
                // Summed in u64, so that no weights overflow; drawn as a u32 when the total fits
                // (the reference arenas' 1840 and 2000), which keeps their random streams.
                let total: u64 = regions.iter().map(|r| u64::from(r.weight())).sum();
                let mut pick = match u32::try_from(total) {
                    Ok(t) => u64::from(rng.gen_range(0..t.max(1))),
                    Err(_) => rng.gen_range(0..total),
                };
                let mut chosen = &regions[0];
                for r in regions {
                    let w = u64::from(r.weight());
                    if pick < w {
                        chosen = r;
                        break;
                    }
                    pick -= w;
                }
                chosen
            }
        };
        Some(region.draw(rng))
    }
}

/// The rows of a coordinates file: (line number, position, class, orientation).
/// The most objects one coordinate file may list.
const MAX_FILE_OBJECTS: usize = 1_000_000;

fn read_coordinates(path: &Path) -> Result<Vec<(usize, Placed)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut out = Vec::new();
    let mut first_row = true;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let header_allowed = std::mem::replace(&mut first_row, false);
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let number = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        match (
            fields.first().and_then(|s| number(s)),
            fields.get(1).and_then(|s| number(s)),
        ) {
            (Some(x), Some(y)) => {
                // The bounds the TOML shapes have (`ObjectGroup::validate`).
                if x.abs() > 1e6 || y.abs() > 1e6 {
                    return Err(format!(
                        "{}:{}: coordinates must be within ±1e6 m, got ({x}, {y})",
                        path.display(),
                        n + 1
                    ));
                }
                if out.len() >= MAX_FILE_OBJECTS {
                    return Err(format!("{}: more than {MAX_FILE_OBJECTS} objects", path.display()));
                }
                let class = fields.get(2).filter(|c| !c.is_empty()).map(|c| c.to_string());
                let orientation = match fields.get(3).filter(|s| !s.is_empty()) {
                    None => None,
                    Some(s) => Some(number(s).filter(|o| o.abs() <= 360.0).ok_or_else(|| {
                        format!(
                            "{}:{}: orientation `{s}` must be a number of degrees within ±360",
                            path.display(),
                            n + 1
                        )
                    })?),
                };
                out.push((n + 1, ([x, y], class.unwrap_or_default(), orientation)));
            }
            // A header (a non-numeric first row, after any comments) is skipped; a later
            // non-numeric row is an error.
            _ if header_allowed => {}
            _ => {
                return Err(format!(
                    "{}:{}: expected `x_m,y_m[,class[,orientation_deg]]`, got `{line}`",
                    path.display(),
                    n + 1
                ))
            }
        }
    }
    Ok(out)
}

impl ArenaSpec {
    /// Parse and validate an arena's TOML (the shapes; classes are resolved by
    /// [`ArenaSpec::build`]).
    pub fn parse(text: &str, origin: &str) -> Result<Self, SpecError> {
        brooks::spec::parse(text, origin)
    }

    /// Resolve the classes and lay out the objects. `dir` is the folder relative to which
    /// coordinate files are read; `origin` and `key` name the spec and the arena's key in
    /// errors. Refuses an unknown class, an oriented class without an orientation, an empty
    /// arena, and an object standing inside another.
    pub fn build(
        &self,
        classes: &ClassRegistry,
        dir: Option<&Path>,
        origin: &str,
        key: &str,
    ) -> Result<Arena, SpecError> {
        let mut problems = Vec::new();
        let mut problem = |k: String, reason: String| problems.push(Problem { key: k, reason });
        let at = |k: &str| {
            if key.is_empty() {
                k.to_string()
            } else {
                format!("{key}.{k}")
            }
        };
        let mut placed: Vec<(String, Placed)> = Vec::new();
        let mut unreadable = false;
        for (i, group) in self.objects.iter().enumerate() {
            let group_key = at(&format!("objects[{i}]"));
            match group {
                ObjectGroup::File { path, .. } => {
                    let full: PathBuf = dir.map_or_else(|| PathBuf::from(path), |d| d.join(path));
                    match read_coordinates(&full) {
                        Ok(rows) => {
                            for (line, (p, class, orientation)) in rows {
                                let class = if class.is_empty() {
                                    group.class().unwrap_or_default().to_string()
                                } else {
                                    class
                                };
                                let orientation = orientation.or(group.orientation());
                                placed.push((
                                    format!("{group_key} ({}:{line})", full.display()),
                                    (p, class, orientation),
                                ));
                            }
                        }
                        Err(reason) => {
                            unreadable = true;
                            problem(format!("{group_key}.path"), reason);
                        }
                    }
                }
                shape => {
                    let class = shape.class().unwrap_or_default().to_string();
                    for p in shape.positions() {
                        placed.push((group_key.clone(), (p, class.clone(), shape.orientation())));
                    }
                }
            }
        }
        // Shapes hold at least one object each (validated); files may hold none. A file that
        // could not be read has already been reported.
        if placed.is_empty() && !unreadable {
            problem(
                at("objects"),
                "an arena needs at least one object; its files list none".into(),
            );
        }
        let mut objects = Vec::with_capacity(placed.len());
        let mut reported = std::collections::BTreeSet::new();
        for (group_key, (p, class_name, orientation)) in &placed {
            let id = match classes.resolve(class_name) {
                Ok(id) if id != ClassId::BACKGROUND => id,
                Ok(_) => {
                    if reported.insert(format!("{group_key}.class")) {
                        problem(format!("{group_key}.class"), "the background is not an object".into());
                    }
                    continue;
                }
                Err(e) => {
                    if reported.insert(format!("{group_key}.class")) {
                        problem(format!("{group_key}.class"), e.to_string());
                    }
                    continue;
                }
            };
            let class = classes.class(id);
            if class.is_oriented() && orientation.is_none() && reported.insert(format!("{group_key}.orientation_deg")) {
                problem(
                    format!("{group_key}.orientation_deg"),
                    format!(
                        "class `{}` sounds different from different sides: give where its opening faces",
                        class.name
                    ),
                );
            }
            objects.push(Object {
                position: Point2::new(p[0], p[1]),
                class: id,
                orientation_deg: orientation.filter(|_| class.is_oriented()),
            });
        }
        if let Some(reason) = self.overlap(&objects, classes) {
            problem(at("objects"), reason);
        }
        if problems.is_empty() {
            Ok(Arena {
                name: self.name.clone(),
                objects,
                food_regions: self.food_regions.clone(),
            })
        } else {
            Err(SpecError::Invalid {
                file: origin.to_string(),
                problems,
            })
        }
    }

    /// The first object standing inside another's body (its centre within the other's body
    /// radius), unless it is an allowed exact duplicate.
    fn overlap(&self, objects: &[Object], classes: &ClassRegistry) -> Option<String> {
        // A grid of cells as large as the largest body, so that only neighbours are compared.
        let reach = objects
            .iter()
            .map(|o| classes.class(o.class).body_radius_m)
            .fold(0.0f64, f64::max);
        if reach <= 0.0 {
            return None;
        }
        let cell = |p: &Point2<f64>| ((p.x / reach).floor() as i64, (p.y / reach).floor() as i64);
        let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
        for (i, o) in objects.iter().enumerate() {
            grid.entry(cell(&o.position)).or_default().push(i);
        }
        for (j, b) in objects.iter().enumerate() {
            let (cx, cy) = cell(&b.position);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for &i in grid.get(&(cx + dx, cy + dy)).into_iter().flatten().filter(|i| **i < j) {
                        let a = &objects[i];
                        let d = (a.position - b.position).norm();
                        if self.duplicates && d == 0.0 && a.class == b.class {
                            continue;
                        }
                        let (ca, cb) = (classes.class(a.class), classes.class(b.class));
                        let inside = d < ca.body_radius_m.max(cb.body_radius_m);
                        if inside {
                            return Some(format!(
                                "object {j} ({} at ({}, {})) stands inside object {i} ({} at ({}, {})), {d:.3} m apart{}",
                                cb.name,
                                b.position.x,
                                b.position.y,
                                ca.name,
                                a.position.x,
                                a.position.y,
                                if d == 0.0 && !self.duplicates {
                                    "; set `duplicates = true` to keep exact duplicates"
                                } else {
                                    ""
                                }
                            ));
                        }
                    }
                }
            }
        }
        None
    }
}

/// Where an experiment's arena comes from: a registered name (`arena = "box"`), a file
/// (`arena = { file = "../arenas/meadow.toml" }`, relative to the experiment), or inline
/// (`[arena]` with `objects`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ArenaRef {
    Named(String),
    File { file: String },
    Inline(ArenaSpec),
}

impl<'de> Deserialize<'de> for ArenaRef {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = ArenaRef;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an arena's name, `{ file = \"…\" }`, or a table with `objects`")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ArenaRef, E> {
                Ok(ArenaRef::Named(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<ArenaRef, A::Error> {
                let mut arena = ArenaSpec::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                match arena.file.take() {
                    Some(file) if arena == ArenaSpec::default() => Ok(ArenaRef::File { file }),
                    Some(_) => Err(serde::de::Error::custom(
                        "an arena is either `{ file = \"…\" }` or written inline, not both",
                    )),
                    None => Ok(ArenaRef::Inline(arena)),
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// How deep `extends` may go: far beyond any real variant, and a cycle ends here.
const MAX_EXTENDS: usize = 8;

/// `spec` with the arena it extends (and what that extends) merged in. `dir` is `spec`'s
/// folder, `origin` and `key` where it was written, for errors.
fn extended(
    mut spec: ArenaSpec,
    dir: Option<&Path>,
    registry: &ArenaRegistry,
    origin: &str,
    key: &str,
    depth: usize,
) -> Result<ArenaSpec, SpecError> {
    let Some(base_name) = spec.extends.take() else {
        return Ok(spec);
    };
    let fault = |reason: String| SpecError::Invalid {
        file: origin.to_string(),
        problems: vec![Problem {
            key: if key.is_empty() {
                "extends".into()
            } else {
                format!("{key}.extends")
            },
            reason,
        }],
    };
    if depth >= MAX_EXTENDS {
        return Err(fault(format!(
            "arenas extend each other more than {MAX_EXTENDS} deep (a cycle?)"
        )));
    }
    let (base, base_dir, base_origin) = if base_name.ends_with(".toml") {
        let path = dir.map_or_else(|| PathBuf::from(&base_name), |d| d.join(&base_name));
        let base: ArenaSpec = brooks::spec::load(&path)?;
        let parent = path.parent().map(Path::to_path_buf);
        (base, parent, path.display().to_string())
    } else {
        let base = registry.get(&base_name).cloned().ok_or_else(|| {
            fault(format!(
                "unknown arena `{base_name}`; registered: {} (or name a `.toml` file)",
                registry.names().collect::<Vec<_>>().join(", ")
            ))
        })?;
        (base, None, format!("arena `{base_name}`"))
    };
    let mut base = extended(base, base_dir.as_deref(), registry, &base_origin, "", depth + 1)?;
    // The base's coordinate files are read from the base's folder, not this one's.
    if let Some(base_dir) = &base_dir {
        for group in &mut base.objects {
            if let ObjectGroup::File { path, .. } = group {
                // Absolute: the extending arena's folder is joined to it later.
                let joined = base_dir.join(&*path);
                *path = std::path::absolute(&joined).unwrap_or(joined).display().to_string();
            }
        }
    }
    base.objects.append(&mut spec.objects);
    if !spec.food_regions.is_empty() {
        base.food_regions = spec.food_regions;
    }
    if !spec.name.is_empty() {
        base.name = spec.name;
    }
    if !spec.description.is_empty() {
        base.description = spec.description;
    }
    base.duplicates |= spec.duplicates;
    Ok(base)
}

/// Named arenas (the reference box and donut, registered by `brooks-bat`; a user's own).
#[derive(Clone, Debug, Default)]
pub struct ArenaRegistry {
    arenas: BTreeMap<String, ArenaSpec>,
}

impl ArenaRegistry {
    pub fn register(&mut self, name: &str, arena: ArenaSpec) -> Result<(), brooks::RegistryError> {
        if self.arenas.contains_key(name) {
            return Err(brooks::RegistryError::Duplicate {
                kind: "arena",
                name: name.to_string(),
            });
        }
        self.arenas.insert(name.to_string(), arena);
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&ArenaSpec> {
        self.arenas.get(name)
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.arenas.keys().map(String::as_str)
    }
}

impl ArenaRef {
    /// The arena as written, with what it extends merged in, where it was written (for its
    /// files and its errors), from `registry` or `dir` (the experiment's folder).
    pub fn spec(
        &self,
        registry: &ArenaRegistry,
        dir: Option<&Path>,
        origin: &str,
    ) -> Result<(ArenaSpec, Option<PathBuf>, String, String), SpecError> {
        let (spec, base, where_, key) = self.written(registry, dir, origin)?;
        let spec = extended(spec, base.as_deref(), registry, &where_, &key, 0)?;
        Ok((spec, base, where_, key))
    }

    fn written(
        &self,
        registry: &ArenaRegistry,
        dir: Option<&Path>,
        origin: &str,
    ) -> Result<(ArenaSpec, Option<PathBuf>, String, String), SpecError> {
        match self {
            ArenaRef::Named(name) => registry
                .get(name)
                .map(|a| (a.clone(), None, format!("arena `{name}`"), String::new()))
                .ok_or_else(|| SpecError::Invalid {
                    file: origin.to_string(),
                    problems: vec![Problem {
                        key: "arena".into(),
                        reason: format!(
                            "unknown arena `{name}`; registered: {}",
                            registry.names().collect::<Vec<_>>().join(", ")
                        ),
                    }],
                }),
            ArenaRef::File { file } => {
                let path = dir.map_or_else(|| PathBuf::from(file), |d| d.join(file));
                let spec: ArenaSpec = brooks::spec::load(&path)?;
                let parent = path.parent().map(Path::to_path_buf);
                Ok((spec, parent, path.display().to_string(), String::new()))
            }
            ArenaRef::Inline(spec) => {
                let mut v = Validator::new();
                v.nested("arena", |v| spec.validate(v));
                let problems = v.finish();
                if problems.is_empty() {
                    Ok((
                        spec.clone(),
                        dir.map(Path::to_path_buf),
                        origin.to_string(),
                        "arena".into(),
                    ))
                } else {
                    Err(SpecError::Invalid {
                        file: origin.to_string(),
                        problems,
                    })
                }
            }
        }
    }

    /// [`ArenaRef::spec`], then [`ArenaSpec::build`].
    pub fn build(
        &self,
        registry: &ArenaRegistry,
        classes: &ClassRegistry,
        dir: Option<&Path>,
        origin: &str,
    ) -> Result<Arena, SpecError> {
        let (spec, base, where_, key) = self.spec(registry, dir, origin)?;
        spec.build(classes, base.as_deref(), &where_, &key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classes::reference;

    fn classes() -> ClassRegistry {
        let mut c = ClassRegistry::new();
        c.register(reference::pole()).unwrap();
        c.register(reference::plant()).unwrap();
        c
    }

    fn arena(text: &str) -> Result<Arena, SpecError> {
        ArenaSpec::parse(text, "test.toml")?.build(&classes(), None, "test.toml", "")
    }

    #[test]
    fn shapes_lay_out_in_order() {
        let a = arena(
            r#"
[[objects]]
kind = "line"
class = "plant"
from = [0.0, 0.0]
to = [0.0, 2.0]
count = 3
[[objects]]
kind = "ring"
class = "plant"
radius_m = 5.0
count = 4
[[objects]]
kind = "point"
class = "pole"
at = [2.0, 0.0]
"#,
        )
        .unwrap();
        let xy: Vec<(f64, f64)> = a.objects.iter().map(|o| (o.position.x, o.position.y)).collect();
        assert_eq!(xy[..3], [(0.0, 0.0), (0.0, 1.0), (0.0, 2.0)]);
        assert!((xy[3].0 + 5.0).abs() < 1e-12 && xy[3].1.abs() < 1e-9, "{:?}", xy[3]);
        assert!((xy[4].1 + 5.0).abs() < 1e-12);
        assert_eq!(xy[7], (2.0, 0.0));
        assert_eq!(a.objects[7].class, classes().resolve("pole").unwrap());
    }

    #[test]
    fn bad_arenas_name_the_key_and_reason() {
        let err = |text: &str| arena(text).unwrap_err().to_string();
        let e = err("[[objects]]\nkind = \"point\"\nclass = \"flowr\"\nat = [0.0, 0.0]\n");
        assert!(
            e.contains("objects[0].class") && e.contains("unknown object class `flowr`; registered: pole, plant"),
            "{e}"
        );
        let e = err("name = \"empty\"\n");
        assert!(e.contains("objects") && e.contains("at least one object"), "{e}");
        let e = err("[[objects]]\nkind = \"line\"\nclass = \"plant\"\nfrom = [0.0, 0.0]\nto = [1.0, 0.0]\ncount = 0\n");
        assert!(e.contains("objects[0].count"), "{e}");
        let e = err("[[objects]]\nkind = \"pointy\"\nclass = \"plant\"\nat = [0.0, 0.0]\n");
        assert!(e.contains("test.toml") && e.contains("pointy"), "{e}");
        let e = err("[[objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\nsize = 3\n");
        assert!(e.contains("size"), "{e}");
        // Objects inside one another.
        let e = err("[[objects]]\nkind = \"line\"\nclass = \"plant\"\nfrom = [0.0, 0.0]\nto = [0.2, 0.0]\ncount = 2\n");
        assert!(e.contains("stands inside object 0"), "{e}");
        let e = err("[[objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\n[[objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\n");
        assert!(e.contains("duplicates = true"), "{e}");
        assert!(arena("duplicates = true\n[[objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\n[[objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\n").is_ok());
    }

    #[test]
    fn an_oriented_class_needs_an_orientation() {
        let mut c = classes();
        c.register(crate::classes::ObjectClass {
            name: "dish".into(),
            folder: "dish".into(),
            aspects_deg: vec![-90, 0, 90],
            ..reference::pole()
        })
        .unwrap();
        let spec = ArenaSpec::parse(
            "[[objects]]\nkind = \"point\"\nclass = \"dish\"\nat = [0.0, 0.0]\n",
            "a.toml",
        )
        .unwrap();
        let e = spec.build(&c, None, "a.toml", "").unwrap_err().to_string();
        assert!(e.contains("objects[0].orientation_deg") && e.contains("dish"), "{e}");
        let spec = ArenaSpec::parse(
            "[[objects]]\nkind = \"point\"\nclass = \"dish\"\nat = [0.0, 0.0]\norientation_deg = 45.0\n",
            "a.toml",
        )
        .unwrap();
        assert_eq!(
            spec.build(&c, None, "a.toml", "").unwrap().objects[0].orientation_deg,
            Some(45.0)
        );
    }

    #[test]
    fn coordinate_files_are_read_relative_to_the_arena_with_line_numbers_in_errors() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("plants.csv"),
            "# two objects\nx_m,y_m,class\n1.0,2.0\n3.0,4.0,pole\n# done\n",
        )
        .unwrap();
        let spec = ArenaSpec::parse(
            "[[objects]]\nkind = \"file\"\nclass = \"plant\"\npath = \"plants.csv\"\n",
            "a.toml",
        )
        .unwrap();
        let a = spec.build(&classes(), Some(dir.path()), "a.toml", "").unwrap();
        assert_eq!(a.objects.len(), 2);
        assert_eq!(a.objects[1].class, classes().resolve("pole").unwrap());
        std::fs::write(dir.path().join("plants.csv"), "1.0,2.0\nthree,4.0\n").unwrap();
        let e = spec
            .build(&classes(), Some(dir.path()), "a.toml", "")
            .unwrap_err()
            .to_string();
        assert!(e.contains("plants.csv:2") && e.contains("objects[0].path"), "{e}");
        // A file that lists nothing leaves the arena empty: refused like an empty arena.
        std::fs::write(dir.path().join("plants.csv"), "# none yet\nx_m,y_m\n").unwrap();
        let e = spec
            .build(&classes(), Some(dir.path()), "a.toml", "")
            .unwrap_err()
            .to_string();
        assert!(e.contains("objects") && e.contains("at least one object"), "{e}");
        // Rows keep the shapes' bounds: coordinates within ±1e6 m, orientations within ±360°.
        for (row, reason) in [("3e300,1.0", "within ±1e6 m"), ("1.0,2.0,plant,720", "within ±360")] {
            std::fs::write(dir.path().join("plants.csv"), format!("{row}\n")).unwrap();
            let e = spec
                .build(&classes(), Some(dir.path()), "a.toml", "")
                .unwrap_err()
                .to_string();
            assert!(e.contains("plants.csv:1") && e.contains(reason), "{row}: {e}");
        }
    }

    #[test]
    fn food_region_weights_are_bounded_and_summed_without_overflow() {
        let region = |w: u32| FoodRegion::Rectangle {
            x_m: [0.0, 1.0],
            y_m: [0.0, 1.0],
            weight: w,
        };
        let text = "[[objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\n[[food_regions]]\nkind = \"rectangle\"\nx_m = [0.0, 1.0]\ny_m = [0.0, 1.0]\nweight = 4000000000\n";
        let e = ArenaSpec::parse(text, "a.toml").unwrap_err().to_string();
        assert!(e.contains("food_regions[0].weight"), "{e}");
        // Built in code, unvalidated: two weights whose sum passes u32::MAX still draw.
        let arena = Arena {
            name: "big".into(),
            objects: Vec::new(),
            food_regions: vec![region(u32::MAX), region(u32::MAX)],
        };
        let mut rng = brooks::SeedTree::new(1).rng();
        for _ in 0..100 {
            let (x, y) = arena.draw_food_candidate(&mut rng).unwrap();
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
        }
    }

    #[test]
    fn an_arena_extends_a_registered_one_or_a_file_and_adds_objects() {
        #[derive(Deserialize)]
        struct Holder {
            arena: ArenaRef,
        }
        let mut registry = ArenaRegistry::default();
        let room = "name = \"room\"\n[[objects]]\nkind = \"line\"\nclass = \"plant\"\nfrom = [0.0, 0.0]\nto = [4.0, 0.0]\ncount = 5\n\
                    [[food_regions]]\nkind = \"rectangle\"\nx_m = [0.0, 1.0]\ny_m = [1.0, 2.0]\nweight = 1\n";
        registry
            .register("room", ArenaSpec::parse(room, "room.toml").unwrap())
            .unwrap();
        // A variant: the room, one plant more, the food elsewhere.
        let variant: Holder = toml::from_str(
            "[arena]\nextends = \"room\"\n[[arena.objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [2.0, 3.0]\n\
             [[arena.food_regions]]\nkind = \"rectangle\"\nx_m = [3.0, 4.0]\ny_m = [1.0, 2.0]\nweight = 1\n",
        )
        .unwrap();
        let arena = variant.arena.build(&registry, &classes(), None, "v.toml").unwrap();
        assert_eq!(arena.name, "room");
        assert_eq!(arena.objects.len(), 6);
        assert_eq!((arena.objects[5].position.x, arena.objects[5].position.y), (2.0, 3.0));
        assert_eq!(arena.food_regions.len(), 1);
        assert!(matches!(
            arena.food_regions[0],
            FoodRegion::Rectangle { x_m: [3.0, 4.0], .. }
        ));

        // A file in another folder, whose coordinate file is read from its own folder.
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("base")).unwrap();
        std::fs::write(dir.path().join("base/posts.csv"), "x_m,y_m\n1.0,1.0\n-1.0,1.0\n").unwrap();
        std::fs::write(
            dir.path().join("base/posts.toml"),
            "extends = \"room\"\n[[objects]]\nkind = \"file\"\npath = \"posts.csv\"\nclass = \"pole\"\n",
        )
        .unwrap();
        let on_file: Holder = toml::from_str("[arena]\nname = \"posts\"\nextends = \"base/posts.toml\"\n").unwrap();
        let arena = on_file
            .arena
            .build(&registry, &classes(), Some(dir.path()), "e.toml")
            .unwrap();
        assert_eq!((arena.name.as_str(), arena.objects.len()), ("posts", 7));

        // What it extends must exist, and extending must end.
        let unknown: Holder = toml::from_str("[arena]\nextends = \"hall\"\n").unwrap();
        let e = unknown
            .arena
            .build(&registry, &classes(), None, "u.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("arena.extends") && e.contains("unknown arena `hall`; registered: room"),
            "{e}"
        );
        std::fs::write(dir.path().join("a.toml"), "extends = \"b.toml\"\n").unwrap();
        std::fs::write(dir.path().join("b.toml"), "extends = \"a.toml\"\n").unwrap();
        let cycle: Holder = toml::from_str("arena = { file = \"a.toml\" }").unwrap();
        let e = cycle
            .arena
            .build(&registry, &classes(), Some(dir.path()), "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("extends") && e.contains("cycle"), "{e}");
    }

    #[test]
    fn arenas_are_named_files_or_inline() {
        #[derive(Deserialize)]
        struct Holder {
            arena: ArenaRef,
        }
        let named: Holder = toml::from_str("arena = \"box\"").unwrap();
        assert_eq!(named.arena, ArenaRef::Named("box".into()));
        let file: Holder = toml::from_str("arena = { file = \"a.toml\" }").unwrap();
        assert_eq!(file.arena, ArenaRef::File { file: "a.toml".into() });
        let inline: Holder =
            toml::from_str("[arena]\n[[arena.objects]]\nkind = \"point\"\nclass = \"plant\"\nat = [0.0, 0.0]\n")
                .unwrap();
        assert!(matches!(inline.arena, ArenaRef::Inline(ref a) if a.objects.len() == 1));
        let bad = toml::from_str::<Holder>(
            "[arena]\n[[arena.objects]]\nkind = \"point\"\nclas = \"plant\"\nat = [0.0, 0.0]\n",
        );
        assert!(bad.is_err());
    }
}
