//! The experiment specs of `specs/experiments` load, and a short battery of the box maze runs
//! end to end with the bat's loops, deterministically and whatever the number of threads.

mod common;

use brooks::battery::{run_battery, run_battery_batched, BatteryConfig, TraceMode};
use brooks::battery::{EpisodeOutcome, Labeller, Verdict};
use brooks::trace::{StepRecord, TraceError};
use brooks::{Agent, AssemblyError, BinauralEnvelope, BoxedBehavior};
use brooks::{EpisodeSummary, Event, TraceSink};
use brooks_arbiters::{EchoRule, EchoRuleConfig, Oracle, OracleConfig};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::ExperimentSpec;
use common::{echo_vr, spec};
use std::path::PathBuf;

type Arb = Box<dyn brooks::Arbiter<BinauralEnvelope, EchoCues> + Send>;

fn agent(arbiter: Arb) -> Result<Agent<Cochlea, EchoCueExtractor, Arb>, AssemblyError> {
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    Agent::new(Cochlea::default(), EchoCueExtractor::default(), loops, arbiter, 0.02)
}

#[test]
fn every_experiment_spec_loads() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../specs/experiments");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml")
            && !path.file_name().unwrap().to_string_lossy().contains("train")
        {
            ExperimentSpec::load(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 6);
}

#[test]
fn a_bad_spec_names_the_file_key_and_reason() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../specs/experiments/box-maze.toml");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("time_limit_steps = 600", "time_limit_steps = 0");
    assert!(ExperimentSpec::parse(&text, "x.toml").is_err());
    let err = ExperimentSpec::parse(&text, "box-maze.toml").unwrap_err().to_string();
    assert!(
        err.contains("box-maze.toml") && err.contains("task.time_limit_steps") && err.contains("at least 1"),
        "{err}"
    );
    let text = text.replace("time_limit_steps = 0", "time_limit_steps = 600\ntime_limit_s = 12");
    let err = ExperimentSpec::parse(&text, "box-maze.toml").unwrap_err().to_string();
    assert!(err.contains("time_limit_s"), "{err}");
    // Relaxed success is the contacts the environment rewards: its cone is the task's.
    let text = text
        .replace("\ntime_limit_s = 12", "")
        .replace("relaxed_cone_deg = 80.0", "relaxed_cone_deg = 60.0");
    let err = ExperimentSpec::parse(&text, "box-maze.toml").unwrap_err().to_string();
    assert!(
        err.contains("protocol.labels.relaxed_cone_deg") && err.contains("capture_cone_deg (80)"),
        "{err}"
    );
    // The old rule's key is refused, by name.
    let text = text.replace(
        "relaxed_cone_deg = 60.0",
        "relaxed_distance_m = 0.4, relaxed_cone_deg = 80.0",
    );
    let err = ExperimentSpec::parse(&text, "box-maze.toml").unwrap_err().to_string();
    assert!(err.contains("relaxed_distance_m"), "{err}");
}

/// A labeller of the tests' own (the reference bat's is `brooks-bat`'s): how the episode ended,
/// and where; with `captures_only`, it keeps captures only and discards the rest, so that a
/// battery re-draws attempts.
#[derive(Clone, Copy)]
struct EndOf {
    captures_only: bool,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Ended {
    label: String,
    x_m: f64,
    y_m: f64,
}

impl EpisodeOutcome for Ended {
    fn label(&self) -> &str {
        &self.label
    }
}

fn labels() -> Vec<String> {
    ["capture", "collision", "other"].map(String::from).into()
}

impl<P, F> TraceSink<P, F, EchoInfo> for EndOf {
    fn record(&mut self, _record: &StepRecord<'_, P, F, EchoInfo>) -> Result<(), TraceError> {
        Ok(())
    }
}

impl<P, F> Labeller<P, F, EchoInfo> for EndOf {
    type Outcome = Ended;

    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<Ended> {
        let info = &summary.last_info;
        let label = match info.event {
            Event::Capture { .. } => "capture",
            Event::Collision { .. } => "collision",
            _ => "other",
        };
        if self.captures_only && label != "capture" {
            return Verdict::Discard;
        }
        Verdict::Keep(Ended {
            label: label.into(),
            x_m: info.pose.x_m(),
            y_m: info.pose.y_m(),
        })
    }
}

#[test]
fn a_box_maze_battery_runs_and_does_not_depend_on_the_thread_count() {
    let spec = spec("box-maze");
    let mut config = BatteryConfig::new(6, 7);
    config.rules = spec.run.rules();
    let make = || agent(Box::new(Oracle::new(OracleConfig::default(), "avoid", "approach")));
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let world = || echo_vr(&spec);
    let labeller = || EndOf { captures_only: false };
    let a = one
        .install(|| run_battery(world, make, labeller, &config, &|_| {}))
        .unwrap();
    let b = two
        .install(|| run_battery(world, make, labeller, &config, &|_| {}))
        .unwrap();
    assert_eq!(a.episodes, b.episodes);
    assert_eq!(a.episodes.len(), 6);
    println!("oracle, 6 episodes: {:?}", a.label_rates(&labels()));
    for e in &a.episodes {
        assert_eq!(e.selections.len() as u64, e.steps);
        assert!(e.steps > 10, "an episode of {} steps", e.steps);
    }
    // The echo-only rule runs too.
    let rule = run_battery(
        world,
        || agent(Box::new(EchoRule::new(EchoRuleConfig::default(), "avoid", "approach"))),
        labeller,
        &config,
        &|_| {},
    )
    .unwrap();
    println!("rule, 6 episodes: {:?}", rule.label_rates(&labels()));
}

/// Episodes flown side by side, their stimuli sensed together, give the report of episodes
/// flown one at a time: the same episodes, attempts and traces (with percepts), whatever the
/// number of threads and lanes, and under a protocol that keeps successes only (so that
/// attempts are drawn until enough are kept).
#[test]
fn a_batched_battery_equals_the_single_one_whatever_the_threads_and_lanes() {
    let spec = spec("box-maze");
    let mut config = BatteryConfig::new(9, 11);
    config.rules = spec.run.rules();
    config.discards = true;
    config.trace = TraceMode::First(4);
    config.trace_percepts = true;
    let make = || agent(Box::new(EchoRule::new(EchoRuleConfig::default(), "avoid", "approach")));
    let world = || echo_vr(&spec);
    let labeller = || EndOf { captures_only: true };
    let alone = run_battery(world, make, labeller, &config, &|_| {}).unwrap();
    assert!(
        alone.attempts > 9,
        "the protocol re-drew no episode: {}",
        alone.attempts
    );
    for (threads, lanes) in [(1, 1), (1, 4), (2, 3), (2, 0)] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        config.lanes = lanes;
        let batched = pool
            .install(|| run_battery_batched(world, make, labeller, &config, &|_| {}))
            .unwrap();
        let at = format!("{threads} threads, {lanes} lanes");
        assert_eq!(batched.episodes, alone.episodes, "{at}");
        // (`reached`, how far the last parallel chunk ran ahead, depends on the threads.)
        assert_eq!(
            (batched.attempts, batched.wanted),
            (alone.attempts, alone.wanted),
            "{at}"
        );
        assert!(batched.traces == alone.traces, "{at}: the traces differ");
    }
}
