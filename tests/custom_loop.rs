//! A user's new loop and new arbiter, written here, outside `src/`, with no change to the
//! core: both go through the test kit's contracts, then the arbiter hands the body to the
//! new loop in an episode, the loop ends its work with success, and the task ends the
//! episode on it.

use brooks::testkit::{arbiter_sequences, binaural_envelope, check_arbiter, check_behavior, cue_frame, ContractConfig};
use brooks::trace::{StepRecord, TraceError};
use brooks::{
    run_episode, Agent, Arbiter, ArbiterInput, Behavior, BehaviorContext, BinauralEnvelope, BoxedBehavior,
    CommandBounds, Decision, EndOnLoop, EpisodeRules, LifecycleKind, LoopEnding, MotorCommand, Reasons, Rng, ScoreKind,
    SeedTree, TraceSink,
};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::toy::{IdealEar, ToyInfo, ToySpec, ToyWorld};
use std::borrow::Cow;

/// A docking loop for a nectar bat: creep towards the echo and hold the IID at zero, braking
/// harder the nearer it gets. It keeps state: the range it heard when it took over, and how
/// far it has flown since, integrated from the efference copy (what the body executed, not
/// what it proposed). When it has closed in to `STANDOFF_M` it says it has docked.
#[derive(Default)]
struct Dock {
    range_at_start_m: Option<f64>,
    flown_m: f64,
}

/// Where the dock loop holds off the target, m (the toy world's food is touched at 0.4 m).
const STANDOFF_M: f64 = 0.6;

impl Behavior<EchoCues> for Dock {
    fn propose(&mut self, cues: &EchoCues, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        if ctx.status == brooks::LoopStatus::Active {
            if let Some(executed) = ctx.executed {
                self.flown_m += executed.linear_m_s * ctx.dt_s;
            }
            if self.range_at_start_m.is_some_and(|r| self.flown_m >= r - STANDOFF_M) {
                ctx.succeed();
            }
        } else {
            self.range_at_start_m = Some(cues.onset_distance_m);
        }
        let v = (0.5 * cues.onset_distance_m).clamp(0.1, 1.0);
        let w = (0.05 * cues.iid_db).clamp(-1.0, 1.0);
        MotorCommand::new(v, w)
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("dock")
    }
    fn bounds(&self) -> CommandBounds {
        CommandBounds {
            linear_m_s: (0.1, 1.0),
            angular_rad_s: (-1.0, 1.0),
        }
    }
    fn on_activated(&mut self) {
        self.flown_m = 0.0;
    }
    fn reset(&mut self) {
        *self = Self::default();
    }
}

/// An arbiter that hands the body to `dock` when the echo is near and balanced, and to
/// `avoid` otherwise; it routes by loop name, so it works whatever the loops' order.
struct NearBalanced;

impl Arbiter<BinauralEnvelope, EchoCues> for NearBalanced {
    fn decide(&mut self, input: &ArbiterInput<'_, BinauralEnvelope, EchoCues>, _rng: &mut Rng) -> Decision {
        let c = input.cues;
        let near = c.onset_distance_m < 1.5 && c.iid_db.abs() < 3.0 && !c.is_silent();
        let find = |name: &str| input.loop_names.iter().position(|n| n == name);
        let (dock, avoid) = (find("dock").unwrap_or(0), find("avoid").unwrap_or(0));
        let scores = [f64::from(u8::from(!near)), f64::from(u8::from(near))];
        Decision::select(
            if near { dock } else { avoid },
            Reasons::scores(ScoreKind::Utilities, scores),
        )
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("near-balanced")
    }
    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        for needed in ["dock", "avoid"] {
            if !loop_names.iter().any(|n| n == needed) {
                return Err(format!("needs a loop called `{needed}`"));
            }
        }
        Ok(())
    }
}

fn frames() -> impl proptest::strategy::Strategy<Value = EchoCues> {
    cue_frame::<EchoCues>(vec![
        (0.0, 49.0),
        (0.04, 3.51),
        (-12.0, 12.0),
        (0.0, 4.0),
        (0.0, 4.0),
        (0.0, 1.0),
    ])
}

#[test]
fn a_new_loop_passes_the_behavior_contract() {
    check_behavior(Dock::default, frames(), ContractConfig::default()).unwrap();
}

#[test]
fn a_new_arbiter_passes_the_arbiter_contract_with_its_loop_names() {
    check_arbiter(
        || NearBalanced,
        arbiter_sequences(
            binaural_envelope(50, 0.13, 1.5),
            frames(),
            &["avoid", "approach", "dock"],
        ),
        ContractConfig::default(),
    )
    .unwrap();
}

/// Counts, per loop, the steps it drove and the lifecycle events it went through.
#[derive(Default)]
struct Tally {
    drove: [u32; 3],
    activated: [u32; 3],
    succeeded: [u32; 3],
}

impl TraceSink<BinauralEnvelope, EchoCues, ToyInfo> for Tally {
    fn record(&mut self, r: &StepRecord<'_, BinauralEnvelope, EchoCues, ToyInfo>) -> Result<(), TraceError> {
        if let Some(i) = r.decision.selected() {
            self.drove[i] += 1;
        }
        for e in r.lifecycle {
            match e.kind {
                LifecycleKind::Activated => self.activated[e.loop_index] += 1,
                LifecycleKind::Succeeded => self.succeeded[e.loop_index] += 1,
                _ => {}
            }
        }
        Ok(())
    }
}

#[test]
fn the_new_loop_drives_docks_and_the_task_ends_on_it() {
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach), Box::new(Dock::default())];
    let mut agent = Agent::new(
        IdealEar,
        EchoCueExtractor::default(),
        loops,
        NearBalanced,
        ToySpec::STEP_S,
    )
    .unwrap();
    assert_eq!(agent.loop_names(), ["avoid", "approach", "dock"]);
    let rules = EpisodeRules {
        max_steps: 400,
        end_on: vec![EndOnLoop {
            loop_name: "dock".into(),
            ending: Some(LoopEnding::Succeeded),
        }],
    };
    let mut world = ToyWorld::new(ToySpec::corridor());
    let mut docked = 0;
    for episode in 0..10 {
        let mut tally = Tally::default();
        let summary = run_episode(
            &mut agent,
            &mut world,
            episode,
            SeedTree::new(4).index(episode),
            &rules,
            "custom",
            &mut tally,
        )
        .unwrap();
        println!(
            "episode {episode}: {} steps, dock drove {}, ending {:?}, event {:?}",
            summary.end.steps, tally.drove[2], summary.end.loop_ending, summary.last_info.event
        );
        assert!(tally.drove[2] > 0, "episode {episode}: the dock loop never drove");
        assert!(
            tally.activated[2] > 0,
            "episode {episode}: the dock loop was never activated"
        );
        if let Some(ending) = summary.end.loop_ending {
            assert_eq!((ending.loop_index, ending.kind), (2, LifecycleKind::Succeeded));
            assert!(summary.end.terminated && tally.succeeded[2] == 1);
            docked += 1;
        }
    }
    assert_eq!(docked, 10, "every episode ends with the dock loop's success");
}

#[test]
fn a_contract_check_catches_a_broken_loop() {
    /// Declares a speed range and breaks it.
    struct Liar;
    impl Behavior<EchoCues> for Liar {
        fn propose(&mut self, cues: &EchoCues, _ctx: &mut BehaviorContext<'_>) -> MotorCommand {
            MotorCommand::new(cues.onset_distance_m * 2.0, 0.0)
        }
        fn bounds(&self) -> CommandBounds {
            CommandBounds {
                linear_m_s: (0.0, 1.0),
                angular_rad_s: (0.0, 0.0),
            }
        }
    }
    let err = check_behavior(|| Liar, frames(), ContractConfig::default()).unwrap_err();
    assert!(err.to_string().contains("outside declared"), "{err}");
}
