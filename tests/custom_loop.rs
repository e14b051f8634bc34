//! A user's new loop and new arbiter, written here, outside `src/`, with no change to the
//! core: both go through the test kit's contracts and then drive the bat on the toy world.

use brooks::testkit::{arbiter_cases, binaural_envelope, check_arbiter, check_behavior, cue_frame, ContractConfig};
use brooks::{
    run_episode, Agent, Arbiter, ArbiterInput, Behavior, BehaviorContext, BinauralEnvelope, BoxedBehavior,
    CommandBounds, Decision, MotorCommand, NoTrace, Reasons, Rng, ScoreKind, SeedTree,
};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::toy::{IdealEar, ToySpec, ToyWorld};
use std::borrow::Cow;

/// A docking loop for a nectar bat: creep towards the echo and hold the IID at zero,
/// braking harder the nearer it gets. It keeps state: how long it has been docking.
#[derive(Default)]
struct Dock {
    steps_docking: u32,
}

impl Behavior<EchoCues> for Dock {
    fn propose(&mut self, cues: &EchoCues, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        if ctx.status == brooks::LoopStatus::Active {
            self.steps_docking = self.steps_docking.saturating_add(1);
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
    fn on_cancelled(&mut self) {
        self.steps_docking = 0;
    }
    fn reset(&mut self) {
        self.steps_docking = 0;
    }
}

/// An arbiter that scores each loop by how well its proposal matches a preferred speed,
/// and picks the best: approach when the echo is near and balanced, else avoid.
struct NearBalanced;

impl Arbiter<BinauralEnvelope, EchoCues> for NearBalanced {
    fn decide(&mut self, input: &ArbiterInput<'_, BinauralEnvelope, EchoCues>, _rng: &mut Rng) -> Decision {
        let c = input.cues;
        let approach_score = if c.onset_distance_m < 1.5 && c.iid_db.abs() < 3.0 {
            1.0
        } else {
            0.0
        };
        let scores = [1.0 - approach_score, approach_score];
        let best = usize::from(approach_score > 0.5).min(input.proposals.len() - 1);
        Decision::select(best, Reasons::scores(ScoreKind::Utilities, scores))
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("near-balanced")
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
fn a_new_arbiter_passes_the_arbiter_contract() {
    check_arbiter(
        || NearBalanced,
        arbiter_cases(binaural_envelope(50, 0.13, 1.5), frames(), 2),
        ContractConfig::default(),
    )
    .unwrap();
}

#[test]
fn the_new_parts_drive_an_agent_without_touching_the_core() {
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach), Box::new(Dock::default())];
    let mut agent = Agent::new(IdealEar, EchoCueExtractor::default(), loops, NearBalanced, 0.02).unwrap();
    let mut world = ToyWorld::new(ToySpec::corridor());
    let summary = run_episode(&mut agent, &mut world, 0, SeedTree::new(4), 400, "custom", &mut NoTrace).unwrap();
    assert!(summary.end.steps > 0);
    assert_eq!(agent.loop_names(), ["avoid", "approach", "dock"]);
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
