//! Contract checks for user-written behaviors, arbiters and environments.

use crate::arbiter::{Arbiter, ArbiterInput, Choice, Layered};
use crate::behavior::{Behavior, BehaviorContext};
use crate::env::{EnvError, Environment};
use crate::lifecycle::LoopStatus;
use crate::motor::MotorCommand;
use crate::seed::SeedTree;
use proptest::strategy::Strategy;
use proptest::test_runner::{Config, TestCaseError, TestError, TestRunner};
use serde::Serialize;
use std::borrow::Cow;
use std::fmt::Debug;
use thiserror::Error;

/// A broken contract, with the smallest input that shows it.
#[derive(Debug, Error)]
#[error("contract violated: {0}")]
pub struct ContractViolation(pub String);

/// How hard to look.
#[derive(Clone, Copy, Debug)]
pub struct ContractConfig {
    pub cases: u32,
}

impl Default for ContractConfig {
    fn default() -> Self {
        Self { cases: 256 }
    }
}

fn run<V: Debug>(
    config: ContractConfig,
    strategy: impl Strategy<Value = V>,
    test: impl Fn(V) -> Result<(), TestCaseError>,
) -> Result<(), ContractViolation> {
    let mut runner = TestRunner::new(Config {
        cases: config.cases,
        failure_persistence: None,
        ..Config::default()
    });
    runner.run(&strategy, test).map_err(|e| match e {
        TestError::Fail(why, value) => ContractViolation(format!("{why} (input: {value:?})")),
        TestError::Abort(why) => ContractViolation(format!("aborted: {why}")),
    })
}

fn bits(c: &MotorCommand) -> (u64, u64) {
    (c.linear_m_s.to_bits(), c.angular_rad_s.to_bits())
}

/// A behavior's contract: over any sequence of cue frames (and lifecycle transitions),
/// commands are finite, inside the declared bounds, and equal for two instances fed equal
/// inputs and equal random streams.
pub fn check_behavior<F, B>(
    make: impl Fn() -> B,
    frames: impl Strategy<Value = F>,
    config: ContractConfig,
) -> Result<(), ContractViolation>
where
    F: Debug + Clone,
    B: Behavior<F>,
{
    let sequences = (
        proptest::collection::vec((frames, proptest::bool::ANY), 1..24),
        proptest::num::u64::ANY,
    );
    run(config, sequences, |(sequence, seed)| {
        let (mut a, mut b) = (make(), make());
        a.reset();
        b.reset();
        let (mut ra, mut rb) = (SeedTree::new(seed).rng(), SeedTree::new(seed).rng());
        let bounds = a.bounds();
        let mut status = LoopStatus::Inactive;
        for (step, (cues, drive)) in sequence.iter().enumerate() {
            let mut ca = BehaviorContext {
                step: step as u64,
                dt_s: 0.02,
                status,
                rng: &mut ra,
            };
            let out_a = a.propose(cues, &mut ca);
            let mut cb = BehaviorContext {
                step: step as u64,
                dt_s: 0.02,
                status,
                rng: &mut rb,
            };
            let out_b = b.propose(cues, &mut cb);
            if !out_a.is_finite() {
                return Err(TestCaseError::fail(format!(
                    "step {step}: non-finite command {out_a:?}"
                )));
            }
            if !bounds.contains(&out_a) {
                return Err(TestCaseError::fail(format!(
                    "step {step}: {out_a:?} outside declared {bounds:?}"
                )));
            }
            if bits(&out_a) != bits(&out_b) {
                return Err(TestCaseError::fail(format!(
                    "step {step}: not deterministic: {out_a:?} vs {out_b:?}"
                )));
            }
            // Exercise the lifecycle identically on both instances.
            match (status, *drive) {
                (LoopStatus::Inactive, true) => {
                    a.on_activated();
                    b.on_activated();
                    status = LoopStatus::Active;
                }
                (LoopStatus::Active, false) => {
                    a.on_cancelled();
                    b.on_cancelled();
                    status = LoopStatus::Inactive;
                }
                _ => {}
            }
        }
        Ok(())
    })
}

/// One input for an arbiter check.
#[derive(Clone, Debug)]
pub struct ArbiterCase<P, F> {
    pub percept: P,
    pub cues: F,
    pub proposals: Vec<MotorCommand>,
    pub seed: u64,
}

fn names(n: usize) -> Vec<Cow<'static, str>> {
    (0..n).map(|i| Cow::Owned(format!("loop{i}"))).collect()
}

/// An arbiter's contract: a selection names an existing loop, a fused command is finite, and
/// two instances given equal inputs and equal random streams decide alike.
pub fn check_arbiter<P, F, A>(
    make: impl Fn() -> A,
    cases: impl Strategy<Value = ArbiterCase<P, F>>,
    config: ContractConfig,
) -> Result<(), ContractViolation>
where
    P: Debug + Clone,
    F: Debug + Clone,
    A: Arbiter<P, F>,
{
    run(config, cases, |case| {
        let loop_names = names(case.proposals.len());
        let input = ArbiterInput {
            step: 0,
            percept: &case.percept,
            cues: &case.cues,
            proposals: &case.proposals,
            loop_names: &loop_names,
            previous: None,
            truth: None,
        };
        let (mut a, mut b) = (make(), make());
        let da = a.decide(&input, &mut SeedTree::new(case.seed).rng());
        let db = b.decide(&input, &mut SeedTree::new(case.seed).rng());
        match da.choice {
            Choice::Select(i) if i >= case.proposals.len() => {
                return Err(TestCaseError::fail(format!(
                    "selected loop {i} of {}",
                    case.proposals.len()
                )))
            }
            Choice::Fuse(c) if !c.is_finite() => return Err(TestCaseError::fail(format!("fused {c:?}"))),
            _ => {}
        }
        if da != db {
            return Err(TestCaseError::fail(format!("not deterministic: {da:?} vs {db:?}")));
        }
        Ok(())
    })
}

/// Subsumption: while any layer's condition holds, the loop of the highest active layer
/// drives; a lower layer never wins over an active higher one.
pub fn check_subsumption<P, F, A>(
    make: impl Fn() -> A,
    cases: impl Strategy<Value = ArbiterCase<P, F>>,
    config: ContractConfig,
) -> Result<(), ContractViolation>
where
    P: Debug + Clone,
    F: Debug + Clone,
    A: Arbiter<P, F> + Layered<P, F>,
{
    run(config, cases, |case| {
        let loop_names = names(case.proposals.len());
        let input = ArbiterInput {
            step: 0,
            percept: &case.percept,
            cues: &case.cues,
            proposals: &case.proposals,
            loop_names: &loop_names,
            previous: None,
            truth: None,
        };
        let mut arbiter = make();
        let decision = arbiter.decide(&input, &mut SeedTree::new(case.seed).rng());
        let top = (0..arbiter.layer_count()).find(|&l| arbiter.layer_active(l, &input));
        if let Some(layer) = top {
            let expected = arbiter.layer_loop(layer, &input);
            if decision.selected() != expected {
                return Err(TestCaseError::fail(format!(
                    "layer {layer} is the highest active layer (loop {expected:?}), but the decision was {:?}",
                    decision.choice
                )));
            }
        }
        Ok(())
    })
}

fn json<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_else(|e| format!("<unserialisable: {e}>"))
}

/// Gymnasium's environment contract (after `gymnasium/utils/env_checker.py`): equal seeds
/// and actions give equal observations, rewards, flags and infos, on fresh instances and on
/// a reused one; `terminated` and `truncated` are never both set; rewards are finite;
/// stepping after the end is refused until the next reset.
pub fn check_env<E>(
    make: impl Fn() -> E,
    actions: impl Strategy<Value = Vec<E::Action>>,
    config: ContractConfig,
) -> Result<(), ContractViolation>
where
    E: Environment,
    E::Observation: Clone + PartialEq + Debug + Sized,
    E::Action: Clone + Debug + Sized,
    E::Info: Serialize,
{
    let cases = (actions, proptest::num::u64::ANY);
    run(config, cases, |(actions, seed)| {
        let (mut a, mut b) = (make(), make());
        if let Some(first) = actions.first() {
            if !matches!(a.step(first), Err(EnvError::NotReset)) {
                return Err(TestCaseError::fail("step before reset was not refused with NotReset"));
            }
        }
        let episode_a = play(&mut a, seed, &actions)?;
        let episode_b = play(&mut b, seed, &actions)?;
        if episode_a != episode_b {
            return Err(TestCaseError::fail(
                "two instances with the same seed and actions diverged",
            ));
        }
        let again = play(&mut a, seed, &actions)?;
        if again != episode_a {
            return Err(TestCaseError::fail(
                "a reused instance reset with the same seed diverged",
            ));
        }
        Ok(())
    })
}

type Played<O> = Vec<(O, u64, bool, bool, String)>;

fn play<E>(env: &mut E, seed: u64, actions: &[E::Action]) -> Result<Played<E::Observation>, TestCaseError>
where
    E: Environment,
    E::Observation: Clone + Sized,
    E::Action: Sized,
    E::Info: Serialize,
{
    let (obs, info) = env
        .reset(seed)
        .map_err(|e| TestCaseError::fail(format!("reset failed: {e}")))?;
    let mut out = vec![(obs.clone(), 0, false, false, json(&info))];
    for (i, action) in actions.iter().enumerate() {
        let t = env
            .step(action)
            .map_err(|e| TestCaseError::fail(format!("step {i} failed: {e}")))?;
        if t.terminated && t.truncated {
            return Err(TestCaseError::fail(format!(
                "step {i}: terminated and truncated both set"
            )));
        }
        if !t.reward.is_finite() {
            return Err(TestCaseError::fail(format!("step {i}: reward {}", t.reward)));
        }
        let end = t.terminated || t.truncated;
        out.push((
            t.observation.clone(),
            t.reward.to_bits(),
            t.terminated,
            t.truncated,
            json(&t.info),
        ));
        if end {
            if let Some(next) = actions.get(i + 1) {
                if !matches!(env.step(next), Err(EnvError::EpisodeOver)) {
                    return Err(TestCaseError::fail(format!(
                        "step after the end (step {i}) was not refused"
                    )));
                }
            }
            break;
        }
    }
    Ok(out)
}
