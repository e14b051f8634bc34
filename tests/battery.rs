//! The framework's battery runner on a world that is not EchoVR, with a labeller of the
//! user's that keeps what it needs (the commands executed, the contacts), with outcome labels
//! of its own; the same results whatever the number of threads, and shards that merge into
//! the whole; and the same again when its episodes fly side by side (`run_battery_batched`),
//! also when an episode fails or the battery is cancelled.

use brooks::battery::{
    run_battery, run_battery_batched, BatteryConfig, BatteryError, BatteryReport, EpisodeOutcome, Labeller, Verdict,
};
use brooks::trace::{StepRecord, TraceError};
use brooks::{Agent, AssemblyError, BinauralEnvelope, BoxedBehavior, EpisodeRules, EpisodeSummary, Event, TraceSink};
use brooks_arbiters::RandomChoice;
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::toy::{IdealEar, ToyInfo, ToySpec, ToyWorld};
use serde::{Deserialize, Serialize};

/// A task's own outcome: how the episode ended, and the fastest command the body executed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Corridor {
    label: String,
    top_speed_m_s: f64,
}

impl EpisodeOutcome for Corridor {
    fn label(&self) -> &str {
        &self.label
    }
}

/// Keeps the commands while the episode runs; labels it at the end by its last event.
#[derive(Clone, Default)]
struct CorridorLabeller {
    top_speed_m_s: f64,
}

impl TraceSink<BinauralEnvelope, EchoCues, ToyInfo> for CorridorLabeller {
    fn reset(&mut self, _episode: u64, _info: &ToyInfo) -> Result<(), TraceError> {
        self.top_speed_m_s = 0.0;
        Ok(())
    }
    fn record(&mut self, r: &StepRecord<'_, BinauralEnvelope, EchoCues, ToyInfo>) -> Result<(), TraceError> {
        self.top_speed_m_s = self.top_speed_m_s.max(r.command.linear_m_s);
        Ok(())
    }
}

impl Labeller<BinauralEnvelope, EchoCues, ToyInfo> for CorridorLabeller {
    type Outcome = Corridor;
    fn outcome(&mut self, summary: &EpisodeSummary<ToyInfo>) -> Verdict<Corridor> {
        let label = match summary.last_info.event {
            Event::Capture { .. } => "fed",
            Event::Collision { .. } => "crashed",
            _ => "timed_out",
        };
        Verdict::Keep(Corridor {
            label: label.into(),
            top_speed_m_s: self.top_speed_m_s,
        })
    }
}

type Toy = Agent<IdealEar, EchoCueExtractor, RandomChoice>;

fn agent() -> Result<Toy, AssemblyError> {
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    Agent::new(
        IdealEar,
        EchoCueExtractor::default(),
        loops,
        RandomChoice,
        ToySpec::STEP_S,
    )
}

/// Flies the corridor battery, one episode at a time (`lanes` `None`) or side by side.
fn battery_in(threads: usize, shard: (u64, u64), lanes: Option<usize>) -> BatteryReport<Corridor> {
    let mut config = BatteryConfig::new(24, 5);
    config.name = "corridor".into();
    config.rules = EpisodeRules::capped(400);
    config.shard = shard;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let world = || ToyWorld::new(ToySpec::corridor());
    pool.install(|| match lanes {
        None => run_battery(world, agent, CorridorLabeller::default, &config, &|_| {}),
        Some(n) => {
            config.lanes = n;
            run_battery_batched(world, agent, CorridorLabeller::default, &config, &|_| {})
        }
    })
    .unwrap()
}

fn battery(threads: usize, shard: (u64, u64)) -> BatteryReport<Corridor> {
    battery_in(threads, shard, None)
}

#[test]
fn any_world_runs_with_a_users_labeller_and_labels() {
    let report = battery(2, (0, 1));
    assert_eq!(report.episodes.len(), 24);
    assert_eq!(report.loops, ["avoid", "approach"]);
    let labels: Vec<String> = ["fed", "crashed", "timed_out"].iter().map(|s| s.to_string()).collect();
    let rates = report.label_rates(&labels);
    let total: f64 = rates.iter().map(|(_, r)| r).sum();
    assert!((total - 1.0).abs() < 1e-12, "{rates:?}");
    // The labeller saw the commands: the loops cruise at 2.5 m/s.
    assert!(report
        .episodes
        .iter()
        .all(|e| (e.outcome.top_speed_m_s - 2.5).abs() < 1e-9));
    // Every step's driver is recorded.
    assert!(report.episodes.iter().all(|e| e.selections.len() as u64 == e.steps));
    let shares: f64 = report.loop_shares().iter().map(|(_, s)| s).sum();
    assert!((shares - 1.0).abs() < 1e-12);
}

#[test]
fn results_do_not_depend_on_threads_or_shards() {
    let whole = battery(2, (0, 1));
    let single = battery(1, (0, 1));
    assert_eq!(whole.episodes, single.episodes);
    let merged = BatteryReport::merge(vec![battery(2, (1, 2)), battery(1, (0, 2))]).unwrap();
    assert_eq!(merged.episodes, whole.episodes);
    assert!(
        BatteryReport::merge(vec![battery(2, (1, 2))]).is_err(),
        "a missing shard is refused"
    );
    // Side by side, in lanes of any number, and in shards.
    for (threads, lanes) in [(1, 1), (1, 5), (2, 3), (2, 0)] {
        assert_eq!(
            battery_in(threads, (0, 1), Some(lanes)).episodes,
            whole.episodes,
            "{threads} threads, {lanes} lanes"
        );
    }
    let merged = BatteryReport::merge(vec![battery_in(2, (1, 2), Some(2)), battery_in(1, (0, 2), Some(4))]).unwrap();
    assert_eq!(merged.episodes, whole.episodes);
}

/// The corridor, failing at the 30th step of every episode whose world seed is 3 mod 5.
struct Failing {
    world: ToyWorld,
    fails: bool,
    steps: u64,
}

impl brooks::Environment for Failing {
    type Observation = BinauralEnvelope;
    type Action = brooks::MotorCommand;
    type Info = ToyInfo;

    fn reset(&mut self, seed: u64) -> Result<(&BinauralEnvelope, ToyInfo), brooks::EnvError> {
        (self.fails, self.steps) = (seed % 5 == 3, 0);
        self.world.reset(seed)
    }

    fn step(
        &mut self,
        action: &brooks::MotorCommand,
    ) -> Result<brooks::Transition<'_, BinauralEnvelope, ToyInfo>, brooks::EnvError> {
        self.steps += 1;
        if self.fails && self.steps == 30 {
            return Err(brooks::EnvError::InvalidAction("the 30th step fails".into()));
        }
        self.world.step(action)
    }

    fn observation(&self) -> &BinauralEnvelope {
        self.world.observation()
    }

    fn reference_observation(&self) -> Option<&BinauralEnvelope> {
        self.world.reference_observation()
    }
}

/// An episode that fails fails the battery with the same error, the lowest index's, however
/// the episodes fly; the others still fly to their ends.
#[test]
fn a_failing_episode_fails_the_battery_alike_one_at_a_time_and_side_by_side() {
    let mut config = BatteryConfig::new(40, 5);
    config.rules = EpisodeRules::capped(400);
    let world = || Failing {
        world: ToyWorld::new(ToySpec::corridor()),
        fails: false,
        steps: 0,
    };
    let alone = run_battery(world, agent, CorridorLabeller::default, &config, &|_| {});
    let Err(BatteryError::Episode { index, .. }) = &alone else {
        panic!("no episode failed: {:?}", alone.map(|r| r.episodes.len()));
    };
    assert!(*index > 0, "the first failing episode is {index}");
    for (threads, lanes) in [(1, 3), (2, 4)] {
        config.lanes = lanes;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let batched = pool.install(|| run_battery_batched(world, agent, CorridorLabeller::default, &config, &|_| {}));
        assert_eq!(
            format!("{:?}", batched.err()),
            format!("{:?}", alone.as_ref().err()),
            "{threads} threads, {lanes} lanes"
        );
    }
}

#[test]
fn a_cancelled_battery_stops_before_its_next_episodes() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    for batched in [false, true] {
        let cancel = Arc::new(AtomicBool::new(false));
        let mut config = BatteryConfig::new(100_000, 5);
        config.rules = EpisodeRules::capped(400);
        config.cancel = Some(cancel.clone());
        let episodes = std::sync::atomic::AtomicU64::new(0);
        // The progress callback, called after each chunk of episodes, cancels after the first.
        let progress = |kept| {
            episodes.store(kept, Ordering::Relaxed);
            cancel.store(true, Ordering::Relaxed);
        };
        let world = || ToyWorld::new(ToySpec::corridor());
        let result = if batched {
            run_battery_batched(world, agent, CorridorLabeller::default, &config, &progress)
        } else {
            run_battery(world, agent, CorridorLabeller::default, &config, &progress)
        };
        assert!(
            matches!(result, Err(BatteryError::Cancelled)),
            "batched {batched}: {:?}",
            result.err()
        );
        let ran = episodes.load(Ordering::Relaxed);
        assert!(
            ran > 0 && ran < 100_000,
            "batched {batched}: one chunk ran ({ran} episodes), then it stopped"
        );
    }
}
