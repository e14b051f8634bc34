//! The reference arenas as data (`specs/arenas/box.toml`, `donut.toml`) list exactly the
//! objects the reference code builds, in its order, bit for bit; targets are placed in the
//! arenas' food regions; a new class flies without any edit of this crate.

mod common;

use brooks::nalgebra::Point2;
use brooks::{Environment, MotorCommand, SeedTree};
use brooks_worlds::arena::{ArenaSpec, FoodRegion};
use brooks_worlds::classes::{reference, ObjectClass, ProceduralObject, WindowTable};
use brooks_worlds::echo_bank::procedural::Scene;
use brooks_worlds::echo_vr::EchoVr;
use brooks_worlds::experiment::{Catalog, ExperimentSpec};
use brooks_worlds::synthesis::windows::Window;
use brooks_worlds::task::{FoodArea, Placement};
use common::{catalog, spec};
use std::sync::Arc;

/// numpy's `linspace`, as code S's `ObjCoordinates` uses it.
fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    let step = (b - a) / (n - 1) as f64;
    (0..n)
        .map(|i| if i + 1 == n { b } else { a + step * i as f64 })
        .collect()
}

/// The plants of the box as code S lists them (preset ≥ 0): for the inner (±4, 21) and outer
/// (±7, 36) square, the sides x = −h, x = +h, then y = −h, y = +h.
fn reference_box() -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (half, n) in [(4.0, 21), (7.0, 36)] {
        for side in [-half, half] {
            out.extend(linspace(-half, half, n).into_iter().map(|y| (side, y)));
        }
        for side in [-half, half] {
            out.extend(linspace(-half, half, n).into_iter().map(|x| (x, side)));
        }
    }
    out
}

/// The plants of the donut (preset < 0): 75 on r = 5 m, 125 on r = 8 m, at
/// `linspace(-180, 180, n + 1)[:n]` degrees.
fn reference_donut() -> Vec<(f64, f64)> {
    let ring = |r: f64, n: usize| {
        linspace(-180.0, 180.0, n + 1)
            .into_iter()
            .take(n)
            .map(move |deg: f64| (r * deg.to_radians().cos(), r * deg.to_radians().sin()))
    };
    ring(5.0, 75).chain(ring(8.0, 125)).collect()
}

fn bits(points: &[(f64, f64)]) -> Vec<(u64, u64)> {
    points.iter().map(|(x, y)| (x.to_bits(), y.to_bits())).collect()
}

#[test]
fn the_reference_arenas_list_the_reference_codes_objects_in_its_order() {
    let catalog = catalog();
    for (experiment, expected) in [("box-maze", reference_box()), ("donut-maze", reference_donut())] {
        let world = spec(experiment).world(&catalog).unwrap();
        let objects: Vec<(f64, f64)> = world
            .arena
            .objects
            .iter()
            .map(|o| (o.position.x, o.position.y))
            .collect();
        assert_eq!(bits(&objects), bits(&expected), "{experiment}");
        assert!(world.arena.objects.iter().all(|o| o.class == common::PLANT));
    }
    assert_eq!(reference_box().len(), 228);
}

#[test]
fn targets_are_placed_in_the_arenas_food_regions_by_area() {
    let catalog = catalog();
    let boxed = spec("box-maze").world(&catalog).unwrap().arena;
    let donut = spec("donut-maze").world(&catalog).unwrap().arena;
    let mut rng = SeedTree::new(1).rng();
    let p = Placement::Areas(vec![FoodArea::I, FoodArea::II, FoodArea::III, FoodArea::IV]);
    for level in 0..400 {
        let (x, y) = p.position(&boxed, level, &mut rng).unwrap();
        match level % 4 {
            0 => assert!((5.0..6.0).contains(&x) && y > 0.0 && y < x * 30f64.to_radians().tan()),
            1 => assert!((5.0..6.0).contains(&y) && x < 0.0 && -x < y * 30f64.to_radians().tan()),
            2 => assert!((-6.0..-5.0).contains(&x) && y < 0.0),
            _ => assert!((-6.0..-5.0).contains(&y) && x > 0.0),
        }
    }
    let t = Placement::Areas(vec![FoodArea::Tutorial]);
    for _ in 0..100 {
        let (x, y) = t.position(&boxed, 0, &mut rng).unwrap();
        assert!((5.0..6.0).contains(&x) && y > 0.0 && y < 0.53);
    }
    for _ in 0..100 {
        let (x, y) = p.position(&donut, 0, &mut rng).unwrap();
        let r = x.hypot(y);
        assert!((6.0..7.0).contains(&r) && y > 0.0 && y.atan2(x) < 30f64.to_radians());
    }
    // `regions`: anywhere in the regions, by their weights (box: north and south 520 each,
    // east and west 400 each, of 1840).
    let (mut north, n) = (0, 4000);
    for _ in 0..n {
        let (x, y) = Placement::Regions.position(&boxed, 0, &mut rng).unwrap();
        let in_band = |v: f64| (5.0..6.0).contains(&v.abs());
        assert!(in_band(x) || in_band(y), "({x}, {y})");
        // The north band away from the corners, where no other region reaches.
        north += usize::from((5.0..6.0).contains(&y) && x.abs() < 5.0);
    }
    let expected = n as f64 * 520.0 / 1840.0 * 10.0 / 12.0;
    assert!(
        (north as f64 - expected).abs() < 4.0 * expected.sqrt(),
        "{north} of {n}"
    );
    // An area whose window no region meets is no position (an error at reset), not a guess.
    let mut east_only = boxed.clone();
    east_only
        .food_regions
        .retain(|r| matches!(r, FoodRegion::Rectangle { x_m, .. } if x_m[0] >= 5.0));
    assert_eq!(east_only.food_regions.len(), 1);
    let north_area = Placement::Areas(vec![FoodArea::II]);
    assert_eq!(north_area.position(&east_only, 0, &mut rng), None);
    let mut no_regions = boxed.clone();
    no_regions.food_regions.clear();
    assert_eq!(Placement::Regions.position(&no_regions, 0, &mut rng), None);
}

/// The reference catalog with a user's class added.
fn catalog_with(class: ObjectClass) -> Catalog {
    let mut classes = catalog().classes.as_ref().clone();
    classes.register(class).unwrap();
    Catalog {
        classes: Arc::new(classes),
        arenas: catalog().arenas,
    }
}

/// Why the world of an experiment's `text` cannot be built.
fn world_error(text: &str, origin: &str, catalog: &Catalog) -> String {
    ExperimentSpec::parse(text, origin)
        .unwrap()
        .world(catalog)
        .unwrap_err()
        .to_string()
}

/// A bush: a class of a user's, with its own echo model (one broad reflector) and a table
/// of windows. Nothing of `brooks-worlds` is edited to fly it.
struct Bush;

impl ProceduralObject for Bush {
    fn reflections(&self, scene: &mut Scene<'_>) {
        let (dir, _) = scene.axes();
        let d = scene.distance_m();
        let rho = scene.range_of(d * dir.0, d * dir.1, 0.0);
        let az = scene.azimuth_deg();
        scene.reflect(rho, 30.0, 1.5, 0.0, az, 0.0);
    }
}

fn bush() -> ObjectClass {
    let distances: Vec<f64> = (2..=10).map(|i| 0.25 * i as f64).collect();
    let windows = distances
        .iter()
        .map(|d| {
            (
                *d,
                Window {
                    start_m: d - 0.2,
                    end_m: d + 0.3,
                },
            )
        })
        .collect();
    ObjectClass {
        name: "bush".into(),
        folder: "bush".into(),
        aliases: Vec::new(),
        contact_radius_m: 0.3,
        body_radius_m: 0.3,
        distances_m: distances,
        aspects_deg: vec![0],
        windows: Arc::new(WindowTable { windows }),
        model: Arc::new(Bush),
        look: None,
    }
}

#[test]
fn a_users_class_and_inline_arena_fly_without_editing_the_library() {
    let catalog = catalog_with(bush());
    let text = std::fs::read_to_string(common::root().join("specs/experiments/box-maze.toml"))
        .unwrap()
        .replace(
            "arena = \"box\"",
            "arena = { objects = [{ kind = \"line\", class = \"bush\", from = [1.5, -6.0], to = [1.5, -5.0], count = 3 }], food_regions = [{ kind = \"rectangle\", x_m = [5.0, 6.0], y_m = [0.0, 1.0], weight = 1 }] }",
        );
    let spec = ExperimentSpec::parse(&text, "bush.toml").unwrap();
    let world = spec.world(&catalog).unwrap();
    assert_eq!(world.arena.objects.len(), 3);
    // A target drawn from the regions of an arena that has none is refused by key.
    let bare = text.replace(
        ", food_regions = [{ kind = \"rectangle\", x_m = [5.0, 6.0], y_m = [0.0, 1.0], weight = 1 }]",
        "",
    );
    let err = world_error(&bare, "bush.toml", &catalog);
    assert!(
        err.contains("bush.toml") && err.contains("task.target.placement") && err.contains("has none"),
        "{err}"
    );
    let bank = common::bank_of(catalog.classes.clone());
    let mut env = EchoVr::new(&spec, &world, bank);
    env.reset(3).unwrap();
    // Fly straight from the start (0, −5.5, east) at the line of bushes 1.5 m ahead: they are
    // heard, then touched (a class the task does not list is an obstacle).
    let (mut heard, mut last) = (false, None);
    for _ in 0..400 {
        let t = env.step(&MotorCommand::new(1.0, 0.0)).unwrap();
        heard |= t.info.objects_in_view > 0;
        if t.terminated || t.truncated {
            last = Some(t.info.event.clone());
            break;
        }
    }
    assert!(heard, "the bushes were never heard");
    assert!(
        matches!(last, Some(brooks::Event::Collision { object }) if object < 3),
        "{last:?}"
    );
    // An unknown class in an arena names the key and what is registered.
    let bad = text.replace("class = \"bush\"", "class = \"busch\"");
    let err = world_error(&bad, "bush.toml", &catalog);
    assert!(
        err.contains("bush.toml")
            && err.contains("arena.objects[0].class")
            && err.contains("registered: pole, plant, bush"),
        "{err}"
    );
    // The synthesiser hears a bush straight ahead.
    let mut synth = common::synth_of(catalog.classes.clone());
    let id = catalog.classes.resolve("bush").unwrap();
    let objects = [brooks_worlds::synthesis::Object {
        position: Point2::new(1.2, 0.0),
        class: id,
        orientation_deg: None,
    }];
    let mut wave = brooks_worlds::waveform::BinauralWaveform::zeros();
    synth
        .synthesize(
            &brooks::Pose::new(0.0, 0.0, 0.0),
            &objects,
            &mut SeedTree::new(1).rng(),
            &mut wave,
        )
        .unwrap();
    assert_eq!(synth.in_view().len(), 1);
    assert_eq!(synth.in_view()[0].class, id);
}

#[test]
fn box_and_donut_parse_as_arena_files() {
    for name in ["box", "donut"] {
        let path = common::root().join(format!("specs/arenas/{name}.toml"));
        let spec: ArenaSpec = brooks::spec::load(&path).unwrap();
        assert_eq!(spec.name, name);
        assert!(!spec.food_regions.is_empty());
    }
    let _ = reference::CONTACT_RADIUS_M;
}

#[test]
fn a_world_replaces_its_objects_between_steps() {
    let catalog = catalog();
    let spec = spec("box-maze");
    let world = spec.world(&catalog).unwrap();
    let bank = common::bank_of(catalog.classes.clone());
    let mut env = EchoVr::new(&spec, &world, bank);
    env.reset(3).unwrap();
    let target = *env.objects().last().unwrap();
    // One plant 1 m ahead of the bat, in place of the maze: flying straight hits it.
    let pose = env.pose();
    let ahead = pose.position + brooks::nalgebra::Vector2::new(pose.heading_rad.cos(), pose.heading_rad.sin());
    let mut arena = env.arena().clone();
    arena.objects = vec![brooks_worlds::synthesis::Object {
        position: ahead,
        class: common::PLANT,
        orientation_deg: None,
    }];
    env.set_arena(arena.clone()).unwrap();
    assert_eq!(env.objects().len(), 2);
    assert_eq!(*env.objects().last().unwrap(), target, "the target stays, last");
    let mut event = None;
    for _ in 0..100 {
        let t = env.step(&MotorCommand::new(1.0, 0.0)).unwrap();
        if t.terminated || t.truncated {
            event = Some(t.info.event.clone());
            break;
        }
    }
    assert_eq!(event, Some(brooks::Event::Collision { object: 0 }));
    // A class the bank does not know is refused, and nothing changes.
    env.reset(3).unwrap();
    let mut bad = arena;
    bad.objects[0].class = brooks_worlds::classes::ClassId(99);
    let err = env.set_arena(bad).unwrap_err().to_string();
    assert!(err.contains("object 0 has class 99"), "{err}");
    assert_eq!(env.objects().len(), 2);
    // So is a food region that cannot be drawn from.
    let mut empty_region = env.arena().clone();
    empty_region.food_regions = vec![FoodRegion::Rectangle {
        x_m: [1.0, 1.0],
        y_m: [0.0, 1.0],
        weight: 1,
    }];
    let err = env.set_arena(empty_region).unwrap_err().to_string();
    assert!(err.contains("food_regions[0].x_m"), "{err}");
}

#[test]
fn an_oriented_target_needs_its_facing_and_arena_objects_cannot_be_food() {
    let catalog = catalog_with(ObjectClass {
        name: "dish".into(),
        folder: "dish".into(),
        aspects_deg: vec![-90, 0, 90],
        ..reference::pole()
    });
    let text = std::fs::read_to_string(common::root().join("specs/experiments/box-maze.toml")).unwrap();
    let dish = text.replace("class = \"pole\"", "class = \"dish\"");
    let err = world_error(&dish, "dish.toml", &catalog);
    assert!(
        err.contains("task.target.orientation_deg") && err.contains("dish"),
        "{err}"
    );
    let facing = dish.replace("role = \"food\",", "role = \"food\", orientation_deg = 180.0,");
    let spec = ExperimentSpec::parse(&facing, "dish.toml").unwrap();
    let world = spec.world(&catalog).unwrap();
    assert_eq!(world.task.target.as_ref().and_then(|t| t.orientation_deg), Some(180.0));
    // The placed target carries its facing into the world.
    let bank = common::bank_of(catalog.classes.clone());
    let env = EchoVr::new(&spec, &world, bank);
    assert_eq!(env.objects().last().and_then(|o| o.orientation_deg), Some(180.0));
    // An arena object touched as food would be captured at every step: refused by key.
    let food_plants = text.replace("[run]", "contacts = { plant = \"food\" }\n\n[run]");
    let err = world_error(&food_plants, "x.toml", &catalog);
    assert!(
        err.contains("task.contacts.plant") && err.contains("placed target"),
        "{err}"
    );
}

#[test]
fn a_class_whose_windows_are_empty_or_past_the_recording_synthesises_without_panic() {
    let windows = (2..=10)
        .map(|i| {
            let d = 0.25 * f64::from(i);
            // Backwards, and far past the 7000 samples (10 m of travel).
            let w = if i % 2 == 0 {
                Window {
                    start_m: d + 0.3,
                    end_m: d - 0.2,
                }
            } else {
                Window {
                    start_m: 40.0,
                    end_m: 45.0,
                }
            };
            (d, w)
        })
        .collect();
    let classes = catalog_with(ObjectClass {
        windows: Arc::new(WindowTable { windows }),
        ..bush()
    })
    .classes;
    let mut synth = common::synth_of(classes.clone());
    let id = classes.resolve("bush").unwrap();
    let mut wave = brooks_worlds::waveform::BinauralWaveform::zeros();
    for distance in [0.6, 1.2, 2.3] {
        let objects = [brooks_worlds::synthesis::Object {
            position: Point2::new(distance, 0.0),
            class: id,
            orientation_deg: None,
        }];
        synth
            .synthesize(
                &brooks::Pose::new(0.0, 0.0, 0.0),
                &objects,
                &mut SeedTree::new(1).rng(),
                &mut wave,
            )
            .unwrap();
        assert!(wave.left.iter().chain(&wave.right).all(|v| v.is_finite()));
    }
}
