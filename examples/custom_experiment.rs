//! An experiment of your own, written as data: `examples/experiments/glade.toml` describes its
//! arena inline (a ring, an arc, a file of coordinates), a class of the example's own (a
//! bush, registered here with its echo model and windows), a pole to reach as a goal, and
//! outcome labels of its own, which a labeller written here assigns while keeping the
//! arrival speed. The bat's assembly and the framework's battery runner fly it unchanged.
//!
//! ```text
//! cargo run --release --example custom_experiment -- [EPISODES]
//! ```

use brooks::battery::{BatteryReport, EpisodeOutcome, Labeller, Verdict};
use brooks::trace::{StepRecord, TraceError};
use brooks::{BinauralEnvelope, EpisodeSummary, Event, TraceSink};
use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat, BatError};
use brooks_behaviors::EchoCues;
use brooks_worlds::classes::{ObjectClass, ProceduralObject, WindowTable};
use brooks_worlds::echo_bank::procedural::Scene;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::synthesis::windows::Window;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// A bush: one broad, strong reflector (dense foliage, no glints), heard from 0.5 to 2.5 m.
struct Bush;

impl ProceduralObject for Bush {
    fn reflections(&self, scene: &mut Scene<'_>) {
        let (dir, _) = scene.axes();
        let d = scene.distance_m();
        let range = scene.range_of(d * dir.0, d * dir.1, 0.0);
        let azimuth = scene.azimuth_deg();
        scene.reflect(range, 30.0, 1.5, 0.0, azimuth, 0.0);
    }
}

fn bush() -> ObjectClass {
    let distances: Vec<f64> = (2..=10).map(|i| 0.25 * f64::from(i)).collect();
    let windows = distances
        .iter()
        .map(|&d| {
            (
                d,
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

/// How an episode in the glade ended, and how fast the bat was flying when it did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Arrival {
    label: String,
    speed_m_s: f64,
}

impl EpisodeOutcome for Arrival {
    fn label(&self) -> &str {
        &self.label
    }
}

/// Keeps the last executed speed; labels the episode by the world's last event.
#[derive(Clone, Default)]
struct ArrivalLabeller {
    speed_m_s: f64,
}

impl TraceSink<BinauralEnvelope, EchoCues, EchoInfo> for ArrivalLabeller {
    fn reset(&mut self, _episode: u64, _info: &EchoInfo) -> Result<(), TraceError> {
        self.speed_m_s = 0.0;
        Ok(())
    }
    fn record(&mut self, r: &StepRecord<'_, BinauralEnvelope, EchoCues, EchoInfo>) -> Result<(), TraceError> {
        self.speed_m_s = r.info.contact.as_ref().map_or(r.command.linear_m_s, |c| c.speed_m_s);
        Ok(())
    }
}

impl Labeller<BinauralEnvelope, EchoCues, EchoInfo> for ArrivalLabeller {
    type Outcome = Arrival;
    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<Arrival> {
        let label = match summary.last_info.event {
            Event::Contact { .. } => "reached",
            Event::Collision { .. } => "collided",
            _ => "timed_out",
        };
        Verdict::Keep(Arrival {
            label: label.into(),
            speed_m_s: self.speed_m_s,
        })
    }
}

/// The glade, flown `episodes` times by `arbiter`.
fn fly(arbiter: &str, episodes: u64) -> Result<BatteryReport<Arrival>, BatError> {
    let mut bat = Bat::reference()?;
    let mut classes = bat.catalog.classes.as_ref().clone();
    classes.register(bush()).map_err(|e| BatError::Invalid(e.to_string()))?;
    bat.catalog.classes = Arc::new(classes);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/experiments/glade.toml");
    let spec = experiments::load(&path)?;
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1)?;
    let choice = ArbiterChoice::new(&bat.arbiters, Some(arbiter), None)?;
    let config = bat.battery_config(&spec, episodes, 1);
    bat.battery_labelled(&spec, bank, &choice, &config, ArrivalLabeller::default, &|_| {})
}

fn main() -> Result<(), BatError> {
    let episodes = std::env::args().nth(1).and_then(|n| n.parse().ok()).unwrap_or(20);
    let arbiter = std::env::args().nth(2).unwrap_or_else(|| "rule".into());
    let report = fly(&arbiter, episodes)?;
    println!("glade, {episodes} episodes, arbiter {arbiter}");
    let labels: Vec<String> = ["reached", "collided", "timed_out"].map(String::from).into();
    for (label, rate) in report.label_rates(&labels) {
        println!("  {label:>9} {:5.1} %", 100.0 * rate);
    }
    let arrivals: Vec<f64> = report
        .episodes
        .iter()
        .filter(|e| e.outcome.label == "reached")
        .map(|e| e.outcome.speed_m_s)
        .collect();
    if !arrivals.is_empty() {
        println!(
            "  mean speed on arrival {:.2} m/s",
            arrivals.iter().sum::<f64>() / arrivals.len() as f64
        );
    }
    Ok(())
}

#[test]
fn the_glade_flies_with_its_own_class_arena_and_labels() {
    let report = fly("rule", 10).unwrap();
    assert_eq!(report.episodes.len(), 10);
    let labels: Vec<String> = ["reached", "collided", "timed_out"].map(String::from).into();
    let rates = report.label_rates(&labels);
    // The goal is reached, with the contact's speed kept (at most the loops' 2.5 m/s, to
    // rounding: it is measured from the poses), and the bushes are obstacles.
    let count = |label: &str| report.episodes.iter().filter(|e| e.outcome.label == label).count();
    assert!(count("reached") > 0 && count("collided") > 0, "{rates:?}");
    for e in report.episodes.iter().filter(|e| e.outcome.label == "reached") {
        assert!(
            e.outcome.speed_m_s > 0.0 && e.outcome.speed_m_s < 2.5 + 1e-9,
            "{:?}",
            e.outcome
        );
    }
}

#[test]
fn the_glade_lists_its_objects_in_order_with_the_users_class() {
    let mut bat = Bat::reference().unwrap();
    let mut classes = bat.catalog.classes.as_ref().clone();
    classes.register(bush()).unwrap();
    bat.catalog.classes = Arc::new(classes);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/experiments/glade.toml");
    let spec = experiments::load(&path).unwrap();
    let world = bat.world_of(&spec).unwrap();
    let bush = bat.catalog.classes.resolve("bush").unwrap();
    assert_eq!(world.arena.objects.len(), 90 + 8 + 4);
    assert!(world.arena.objects[98..].iter().all(|o| o.class == bush));
    // Without the bush registered, the file's default class is refused by name and key.
    let err = Bat::reference().unwrap().world_of(&spec).unwrap_err().to_string();
    assert!(
        err.contains("glade.toml") && err.contains("unknown object class `bush`"),
        "{err}"
    );
}
