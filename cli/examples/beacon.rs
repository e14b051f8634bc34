//! A task of your own with the whole `brooks` command: `beacon`, a bat that finds a beacon
//! among plants. Everything task-specific is the example's own: the `beacon` object class, the
//! `circle` loop it flies when nothing is heard, the `beacon-priority` arbiter that routes to
//! it, and the labels `found`, `crashed` and `lost`. It is built on the reference bat's
//! assembly (its cochlea, cues, `avoid` and `approach`) and the framework's battery runner,
//! and its `main` is one line: `brooks_cli::App::new().task(BeaconTask::new()).run()`.
//!
//! ```text
//! cargo run --example beacon -- run cli/examples/beacon.toml --episodes 50 --trace beacon.jsonl
//! cargo run --example beacon -- replay beacon.jsonl --episode 3
//! cargo run --example beacon -- view beacon.jsonl
//! ```

use brooks::battery::{EpisodeOutcome, Labeller, Verdict};
use brooks::trace::{StepRecord, TraceError};
use brooks::{
    ArbiterInput, Behavior, BehaviorContext, BinauralEnvelope, CommandBounds, EpisodeSummary, Event, MotorCommand,
    TraceSink,
};
use brooks_arbiters::{Layer, Priority};
use brooks_bat::task::open_bank;
use brooks_bat::{ArbiterChoice, Bat, BatError};
use brooks_behaviors::EchoCues;
use brooks_tasks::driver::replay_episode;
use brooks_tasks::report::{label_rates, labelled};
use brooks_tasks::{
    ArbiterRequest, BatteryRequest, OutcomeLabel, Part, ReplayRequest, Replayed, RunLabel, Task, TaskError, TaskReport,
};
use brooks_worlds::classes::{reference, ClassLook, ClassRegistry, ObjectClass, Shape};
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::{ExperimentSpec, World};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::process::ExitCode;
use std::sync::{Arc, OnceLock};

/// The task's name, as its experiments give it (`[agent] task = "beacon"`).
const TASK: &str = "beacon";
/// Its labels, in the order tables print them; `found` is the one success.
const LABELS: [&str; 3] = ["found", "crashed", "lost"];

/// The beacon: a thin post that echoes like the reference pole, touched within 0.5 m.
fn beacon() -> ObjectClass {
    ObjectClass {
        name: TASK.into(),
        // Its own folder: a measured bank has no recordings of it, the procedural one does.
        folder: TASK.into(),
        contact_radius_m: 0.5,
        // The viewer draws it as the example says: an amber diamond.
        look: Some(ClassLook {
            colour: "#ff8f00".into(),
            shape: Shape::Diamond,
        }),
        ..reference::pole()
    }
}

/// Fly a wide left-hand circle at cruising speed: 2 m/s at 1 rad/s, a 2 m radius, so that
/// the beam sweeps the field until an echo comes back.
struct Circle;

const CIRCLE_SPEED_M_S: f64 = 2.0;
const CIRCLE_TURN_RAD_S: f64 = 1.0;

impl Behavior<EchoCues> for Circle {
    fn propose(&mut self, _cues: &EchoCues, _ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        MotorCommand::new(CIRCLE_SPEED_M_S, CIRCLE_TURN_RAD_S)
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("circle")
    }
    fn bounds(&self) -> CommandBounds {
        CommandBounds {
            linear_m_s: (CIRCLE_SPEED_M_S, CIRCLE_SPEED_M_S),
            angular_rad_s: (CIRCLE_TURN_RAD_S, CIRCLE_TURN_RAD_S),
        }
    }
}

type Input<'a> = ArbiterInput<'a, BinauralEnvelope, EchoCues>;

/// The reference bat with the beacon class, the `circle` loop and the `beacon-priority`
/// arbiter: an echo within 0.6 m → `avoid`, any other echo → `approach`, silence → `circle`.
fn beacon_bat() -> Result<Bat, BatError> {
    let invalid = |e: brooks::registry::RegistryError| BatError::Invalid(e.to_string());
    let mut bat = Bat::reference()?;
    let mut classes = ClassRegistry::clone(&bat.catalog.classes);
    classes.register(beacon()).map_err(invalid)?;
    bat.catalog.classes = Arc::new(classes);
    bat.loops
        .register(
            "circle",
            "a wide circle at cruising speed while nothing is heard",
            |_, _| Ok(Box::new(Circle)),
        )
        .map_err(invalid)?;
    bat.arbiters
        .register(
            "beacon-priority",
            "echo within 0.6 m → avoid, another echo → approach, silence → circle",
            |_, _| {
                Ok(Box::new(Priority::new(
                    vec![
                        Layer::new("echo-near", "avoid", |i: &Input<'_>| {
                            !i.cues.is_silent() && i.cues.onset_distance_m <= 0.6
                        }),
                        Layer::new("echo", "approach", |i: &Input<'_>| !i.cues.is_silent()),
                        Layer::new("silence", "circle", |i: &Input<'_>| i.cues.is_silent()),
                    ],
                    "avoid",
                )))
            },
        )
        .map_err(invalid)?;
    Ok(bat)
}

/// How a beacon episode ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct BeaconOutcome {
    label: String,
}

impl EpisodeOutcome for BeaconOutcome {
    fn label(&self) -> &str {
        &self.label
    }
}

/// Labels an episode by how it ended: touching the beacon is `found`, touching anything else
/// `crashed`, running out of time `lost`. It needs only the last step's info, so it labels
/// live episodes and recorded ones (`brooks view`) alike.
struct BeaconLabeller;

impl BeaconLabeller {
    fn judge(info: &EchoInfo) -> BeaconOutcome {
        let label = match (&info.event, &info.contact) {
            (Event::Contact { .. }, Some(c)) if c.class == TASK => "found",
            (Event::Contact { .. } | Event::Collision { .. } | Event::Capture { .. }, _) => "crashed",
            _ => "lost",
        };
        BeaconOutcome { label: label.into() }
    }
}

impl<P, F> TraceSink<P, F, EchoInfo> for BeaconLabeller {
    fn record(&mut self, _record: &StepRecord<'_, P, F, EchoInfo>) -> Result<(), TraceError> {
        Ok(())
    }
}

impl<P, F> Labeller<P, F, EchoInfo> for BeaconLabeller {
    type Outcome = BeaconOutcome;

    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<BeaconOutcome> {
        Verdict::Keep(Self::judge(&summary.last_info))
    }
}

/// The task every tool serves: the bat above, assembled on first use.
#[derive(Default)]
struct BeaconTask {
    bat: OnceLock<Result<Bat, String>>,
}

impl BeaconTask {
    fn new() -> Self {
        Self::default()
    }

    fn bat(&self) -> Result<&Bat, TaskError> {
        self.bat
            .get_or_init(|| beacon_bat().map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| TaskError::Invalid(format!("the beacon bat cannot be assembled: {e}")))
    }

    /// The arbiter asked for, else the experiment's, else `beacon-priority`.
    fn choose(&self, spec: &ExperimentSpec, request: &ArbiterRequest) -> Result<ArbiterChoice, TaskError> {
        if request.policy.is_some() {
            return Err(self.unsupported("has no learned arbiter to give a policy to"));
        }
        let name = request
            .name
            .as_deref()
            .or(spec.agent.arbiter.as_deref())
            .unwrap_or("beacon-priority");
        Ok(ArbiterChoice::new(&self.bat()?.arbiters, Some(name), None)?)
    }
}

impl Task for BeaconTask {
    fn name(&self) -> &str {
        TASK
    }

    fn description(&self) -> &str {
        "the example's own task: find a beacon among plants, circling while nothing is heard"
    }

    fn outcomes(&self) -> Vec<OutcomeLabel> {
        vec![
            OutcomeLabel::success("found"),
            OutcomeLabel::failure("crashed"),
            OutcomeLabel::failure("lost"),
        ]
    }

    fn loops(&self) -> Vec<Part> {
        self.bat().map(|b| Part::all_of(&b.loops)).unwrap_or_default()
    }

    fn arbiters(&self) -> Vec<Part> {
        self.bat().map(|b| Part::all_of(&b.arbiters)).unwrap_or_default()
    }

    fn cues(&self) -> Vec<Part> {
        self.bat().map(|b| Part::all_of(&b.cues)).unwrap_or_default()
    }

    fn labellers(&self) -> Vec<String> {
        vec![TASK.into()]
    }

    fn compared_arbiters(&self) -> Vec<String> {
        ["beacon-priority", "fixed:approach", "random"].map(String::from).into()
    }

    fn takes_policy(&self, _name: &str) -> bool {
        false
    }

    fn classes(&self) -> Result<Arc<ClassRegistry>, TaskError> {
        Ok(self.bat()?.catalog.classes.clone())
    }

    fn check(&self, spec: &ExperimentSpec) -> Result<(), TaskError> {
        let bat = self.bat()?;
        bat.loop_names(spec).map_err(BatError::from)?;
        if spec.protocol.labeller != TASK {
            return Err(TaskError::Key {
                origin: spec.origin.clone(),
                key: "protocol.labeller".into(),
                reason: format!("task `{TASK}` labels with `{TASK}`, not `{}`", spec.protocol.labeller),
            });
        }
        Ok(())
    }

    fn world(&self, spec: &ExperimentSpec) -> Result<World, TaskError> {
        Ok(self.bat()?.world_of(spec)?)
    }

    fn battery(&self, spec: &ExperimentSpec, request: &BatteryRequest) -> Result<TaskReport, TaskError> {
        request.check()?;
        self.check(spec)?;
        let bat = self.bat()?;
        let choice = self.choose(spec, &request.arbiter)?;
        let bank = open_bank(&request.bank, &bat.catalog.classes)?;
        let mut config = bat.battery_config(spec, request.episodes, request.seed);
        request.trace_into(&mut config);
        if let Some(label) = &request.label {
            config.label = RunLabel {
                task: Some(TASK.into()),
                arbiter: choice.name().into(),
                ..label.clone()
            }
            .to_label();
        }
        let report = bat.battery_labelled(spec, bank, &choice, &config, || BeaconLabeller, &|_| {})?;
        let rates = label_rates(&report, &LABELS.map(String::from));
        let summary = serde_json::json!({
            "experiment": spec.name,
            "task": TASK,
            "episodes": report.episodes.len(),
            "rates": rates.iter().map(|r| (r.key.clone(), r.value)).collect::<std::collections::BTreeMap<_, _>>(),
        });
        Ok(TaskReport {
            arbiter: choice.name().into(),
            policy: None,
            rates,
            summary,
            disagreements: Vec::new(),
            report: labelled(report),
        })
    }

    fn replay(&self, spec: &ExperimentSpec, request: &ReplayRequest) -> Result<Replayed, TaskError> {
        let bat = self.bat()?;
        let bank = open_bank(&request.bank, &bat.catalog.classes)?;
        let choice = self.choose(spec, &request.arbiter)?;
        let mut agent = bat.agent(spec, choice.build(&bat.arbiters).map_err(BatError::from)?)?;
        let mut world = bat.echo_vr(spec, &bat.world_of(spec)?, bank);
        let lines = replay_episode(&mut agent, &mut world, &spec.run.rules(), request).map_err(TaskError::task)?;
        Ok(Replayed {
            lines,
            policy_hash: None,
        })
    }

    fn label_recorded(
        &self,
        _spec: &ExperimentSpec,
        path: &str,
        episode: &brooks::trace::read::RecordedEpisode,
    ) -> Result<Verdict<String>, TaskError> {
        let verdict = episode
            .label::<EchoInfo, _>(path, &mut BeaconLabeller)
            .map_err(TaskError::task)?;
        Ok(match verdict {
            Verdict::Keep(outcome) => Verdict::Keep(outcome.label),
            Verdict::Discard => Verdict::Discard,
        })
    }
}

fn main() -> ExitCode {
    brooks_cli::App::new().task(BeaconTask::new()).run()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn spec_path() -> String {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("examples/beacon.toml")
            .display()
            .to_string()
    }

    fn brooks(args: &[&str]) -> Result<(), brooks_cli::AppError> {
        let args = std::iter::once("brooks").chain(args.iter().copied());
        brooks_cli::App::new().task(BeaconTask::new()).try_run_with(args)
    }

    #[test]
    fn the_beacon_task_runs_views_and_replays_through_its_own_main() {
        let dir = tempfile::tempdir().unwrap();
        let trace = dir.path().join("beacon.jsonl");
        let page = dir.path().join("beacon.html");
        let (trace_s, page_s) = (trace.display().to_string(), page.display().to_string());
        let spec = spec_path();
        brooks(&["run", &spec, "--episodes", "12", "--seed", "3", "--trace", &trace_s]).unwrap();

        let text = std::fs::read_to_string(&trace).unwrap();
        assert!(text.contains(r#"\"task\":\"beacon\""#), "the run label names the task");
        // Episodes are flown again from their seeds, line for line.
        for episode in ["0", "5", "11"] {
            brooks(&["replay", &trace_s, "--episode", episode]).unwrap();
        }
        brooks(&["view", &trace_s, "--out", &page_s]).unwrap();
        let html = std::fs::read_to_string(&page).unwrap();
        assert!(html.contains("\"beacon\""), "the page draws the beacon class");
        assert!(
            html.contains(r##""colour":"#ff8f00","shape":"diamond""##),
            "as it declares"
        );
        assert!(
            LABELS.iter().any(|l| html.contains(&format!("\"{l}\""))),
            "the page labels outcomes"
        );
    }

    #[test]
    fn the_circle_loop_drives_and_beacons_are_found() {
        let task = BeaconTask::new();
        let spec = ExperimentSpec::load(std::path::Path::new(&spec_path())).unwrap();
        let report = task
            .battery(&spec, &BatteryRequest::new(ArbiterRequest::default(), 20, 1))
            .unwrap();
        let shares = report.report.loop_shares();
        let circle = shares.iter().find(|(n, _)| n == "circle").map_or(0.0, |s| s.1);
        assert!(circle > 0.0, "circle never drove: {shares:?}");
        let found = report.rate("found").unwrap();
        assert!(found > 0.0, "no beacon found in 20 episodes: {:?}", report.rates);
        let total: f64 = LABELS.iter().filter_map(|l| report.rate(l)).sum();
        assert!((total - 1.0).abs() < 1e-9, "the labels cover every episode: {total}");
    }

    #[test]
    fn episodes_are_labelled_by_how_they_ended() {
        let info = |event: Event, class: Option<&str>| EchoInfo {
            pose: brooks::Pose::new(0.0, 0.0, 0.0),
            event,
            target: None,
            contact_azimuth_deg: None,
            contact: class.map(|c| brooks_worlds::echo_vr::Contact {
                object: 0,
                class: c.into(),
                azimuth_deg: 0.0,
                aspect_deg: 0.0,
                speed_m_s: 1.0,
            }),
            level: 0,
            steps_since_capture: 0,
            objects_in_view: 0,
        };
        let label = |i: EchoInfo| BeaconLabeller::judge(&i).label;
        assert_eq!(label(info(Event::Contact { object: 0 }, Some("beacon"))), "found");
        assert_eq!(label(info(Event::Collision { object: 1 }, None)), "crashed");
        assert_eq!(label(info(Event::TimeLimit, None)), "lost");
    }
}
