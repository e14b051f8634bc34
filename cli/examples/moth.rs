//! A world that changes while the bat flies: `moth`, the reference bat pursuing a moth on a
//! random walk. The moth is the task's target, a class of the example's own; a [`WorldHook`]
//! moves it before every step, so its echo, the step's `EchoInfo.target`, the ground truth and
//! the oracle all follow it. The task is the reference foraging task on a bat of the example's
//! own (`ForagingTask::of_bat`), so every tool serves it: `run`, `compare`, `train`, `replay`
//! and `view`, through a `main` of one line.
//!
//! ```text
//! cargo run --example moth -- run cli/examples/moth.toml --episodes 50 --trace moth.jsonl
//! cargo run --example moth -- compare cli/examples/moth.toml --arbiters rule,oracle --episodes 50
//! cargo run --example moth -- train cli/examples/moth-train.toml --out moth-run --iterations 2000
//! cargo run --example moth -- replay moth.jsonl --episode 3
//! ```

use brooks::{EnvError, Rng};
use brooks_bat::{Bat, BatError, ForagingTask};
use brooks_worlds::classes::{reference, ClassRegistry, ObjectClass};
use brooks_worlds::echo_vr::{EchoVr, WorldHook};
use rand::Rng as _;
use std::process::ExitCode;
use std::sync::Arc;

/// The task's name, as its experiments give it (`[agent] task = "moth"`).
const TASK: &str = "moth";

/// The moth flies at 0.4 m/s (the bat cruises faster, so that it can catch it), turning by up
/// to ±0.3 rad per step at random, and turns back toward where it started once 1.5 m away.
const MOTH_SPEED_M_S: f64 = 0.4;
const MOTH_TURN_RAD: f64 = 0.3;
const MOTH_RANGE_M: f64 = 1.5;

/// A moth: small, and heard like the reference pole (the procedural bank models its echo).
fn moth() -> ObjectClass {
    ObjectClass {
        name: TASK.into(),
        folder: TASK.into(),
        contact_radius_m: 0.3,
        ..reference::pole()
    }
}

/// The moth's flight: its heading, and where it started (the centre of its range).
#[derive(Default)]
struct MothFlight {
    heading_rad: f64,
    home: (f64, f64),
}

impl WorldHook for MothFlight {
    fn reset(&mut self, world: &mut EchoVr, rng: &mut Rng) -> Result<(), EnvError> {
        let at = world
            .target_position()
            .ok_or_else(|| EnvError::World("the moth task needs a placed target".into()))?;
        self.home = (at.x, at.y);
        self.heading_rad = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
        Ok(())
    }

    fn before_step(&mut self, world: &mut EchoVr, _step: u64, rng: &mut Rng) -> Result<(), EnvError> {
        let Some(at) = world.target_position() else {
            return Ok(());
        };
        let (dx, dy) = (at.x - self.home.0, at.y - self.home.1);
        self.heading_rad = if dx.hypot(dy) > MOTH_RANGE_M {
            (-dy).atan2(-dx)
        } else {
            self.heading_rad + rng.gen_range(-MOTH_TURN_RAD..MOTH_TURN_RAD)
        };
        let step_m = MOTH_SPEED_M_S * world.dt_s();
        world.move_target(
            at.x + step_m * self.heading_rad.cos(),
            at.y + step_m * self.heading_rad.sin(),
        )
    }
}

/// The reference bat with the moth class and the moth's flight in every world it builds.
fn moth_bat() -> Result<Bat, BatError> {
    let mut bat = Bat::reference()?;
    let mut classes = ClassRegistry::clone(&bat.catalog.classes);
    classes.register(moth()).map_err(|e| BatError::Invalid(e.to_string()))?;
    bat.catalog.classes = Arc::new(classes);
    bat.world_hook = Some(Arc::new(|| Box::new(MothFlight::default())));
    Ok(bat)
}

fn moth_task() -> ForagingTask {
    ForagingTask::of_bat(
        TASK,
        "the example's own: pursue a moth that flies a random walk",
        moth_bat,
    )
}

fn main() -> ExitCode {
    brooks_cli::App::new().task(moth_task()).run()
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::trace::read::TraceReader;
    use std::path::{Path, PathBuf};

    fn example(name: &str) -> String {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("examples")
            .join(name)
            .display()
            .to_string()
    }

    fn brooks(args: &[&str]) -> Result<(), brooks_cli::AppError> {
        let args = std::iter::once("brooks").chain(args.iter().copied());
        brooks_cli::App::new().task(moth_task()).try_run_with(args)
    }

    fn path(p: &Path) -> &str {
        p.to_str().unwrap()
    }

    #[test]
    fn the_target_moves_every_step_and_the_info_follows_it() {
        let dir = tempfile::tempdir().unwrap();
        let trace = dir.path().join("moth.jsonl");
        let spec = example("moth.toml");
        brooks(&["run", &spec, "--episodes", "6", "--seed", "2", "--trace", path(&trace)]).unwrap();
        let file = std::fs::File::open(&trace).unwrap();
        let episodes: Vec<_> = TraceReader::new(std::io::BufReader::new(file), "moth.jsonl")
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(episodes.len(), 6);
        let step_m = MOTH_SPEED_M_S * 0.02;
        for episode in &episodes {
            let at = |i: &serde_json::Value| (i["target_x_m"].as_f64().unwrap(), i["target_y_m"].as_f64().unwrap());
            let mut last = at(&episode.reset);
            for s in &episode.steps {
                let now = at(&s.info);
                // It moved by its speed over one step, and the info's range is to where it is.
                let moved = (now.0 - last.0).hypot(now.1 - last.1);
                assert!((moved - step_m).abs() < 1e-9, "moved {moved} m in a step");
                let pose = &s.info["pose"];
                let range = (now.0 - pose["x_m"].as_f64().unwrap()).hypot(now.1 - pose["y_m"].as_f64().unwrap());
                let reported = s.info["target_distance_m"].as_f64().unwrap();
                assert!((range - reported).abs() < 1e-9, "{range} vs {reported}");
                last = now;
            }
        }
        // Episodes flown again from their seeds give the same lines, the moth's flight too.
        for k in ["0", "3", "5"] {
            brooks(&["replay", path(&trace), "--episode", k]).unwrap();
        }
        let page = dir.path().join("moth.html");
        brooks(&["view", path(&trace), "--out", path(&page)]).unwrap();
        assert!(std::fs::read_to_string(&page).unwrap().contains("\"moth\""));
    }

    #[test]
    fn compare_and_train_fly_the_moving_target() {
        let dir = tempfile::tempdir().unwrap();
        let spec = example("moth.toml");
        brooks(&[
            "compare",
            &spec,
            "--arbiters",
            "rule,oracle",
            "--episodes",
            "4",
            "--json",
        ])
        .unwrap();
        // The schedule names its phase relative to itself: write it beside a copy of the spec.
        std::fs::copy(&spec, dir.path().join("moth.toml")).unwrap();
        let schedule = dir.path().join("moth-train.toml");
        std::fs::copy(example("moth-train.toml"), &schedule).unwrap();
        let out = dir.path().join("run");
        brooks(&[
            "train",
            path(&schedule),
            "--out",
            path(&out),
            "--iterations",
            "300",
            "--quiet",
        ])
        .unwrap();
        let policy = out.join("policy.safetensors");
        assert!(policy.exists());
        brooks(&["run", &spec, "--policy", path(&policy), "--episodes", "2"]).unwrap();
    }

    #[test]
    fn the_moth_starts_where_the_target_is_placed_and_moves_only_to_finite_places() {
        let mut flight = MothFlight::default();
        let spec = brooks_bat::experiments::embedded("box-maze").unwrap();
        let bat = Bat::reference().unwrap();
        let world = bat.world_of(&spec).unwrap();
        let bank = brooks_bat::BankSpec::Procedural.open(&bat.catalog.classes, 1).unwrap();
        let mut env = bat.echo_vr(&spec, &world, bank);
        let mut rng = brooks::SeedTree::new(1).rng();
        // The box maze places a target: the moth starts where it is.
        brooks::Environment::reset(&mut env, 1).unwrap();
        flight.reset(&mut env, &mut rng).unwrap();
        let at = env.target_position().unwrap();
        assert_eq!(flight.home, (at.x, at.y));
        assert!(env.move_target(f64::NAN, 0.0).is_err());
    }
}
