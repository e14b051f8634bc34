//! Contract checks for user-written behaviors, arbiters and environments.

use crate::arbiter::{Arbiter, ArbiterInput, Choice, Layered};
use crate::batch_env::BatchSelectionEnv;
use crate::behavior::{Behavior, BehaviorContext};
use crate::cue::CueExtractor;
use crate::env::{EnvError, Environment};
use crate::lifecycle::LoopStatus;
use crate::motor::MotorCommand;
use crate::seed::SeedTree;
use crate::selection_env::SelectionEnv;
use crate::sensor::BatchSensor;
use proptest::strategy::Strategy;
use proptest::test_runner::{Config, TestCaseError, TestError, TestRunner};
use rand::Rng as _;
use serde::Serialize;
use std::borrow::Cow;
use std::fmt::Debug;
use thiserror::Error;

/// A broken contract, with the smallest input that shows it.
#[derive(Debug, Error)]
#[error("contract violated: {0}")]
pub struct ContractViolation(pub String);

/// How hard to look, and at which step length loops are run.
#[derive(Clone, Copy, Debug)]
pub struct ContractConfig {
    pub cases: u32,
    /// The step length handed to loops, s (the reference bat's 20 ms by default).
    pub dt_s: f64,
}

impl Default for ContractConfig {
    fn default() -> Self {
        Self { cases: 256, dt_s: 0.02 }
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
        let mut executed = None;
        for (step, (cues, drive)) in sequence.iter().enumerate() {
            let mut ca = BehaviorContext::new(step as u64, config.dt_s, status, executed, &mut ra);
            let out_a = a.propose(cues, &mut ca);
            let ending_a = ca.ending();
            let mut cb = BehaviorContext::new(step as u64, config.dt_s, status, executed, &mut rb);
            let out_b = b.propose(cues, &mut cb);
            if ending_a != cb.ending() {
                return Err(TestCaseError::fail(format!(
                    "step {step}: not deterministic: ending {ending_a:?} vs {:?}",
                    cb.ending()
                )));
            }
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
            // Exercise the lifecycle identically on both instances; a driving loop's command is
            // the next step's efference copy.
            if *drive {
                executed = Some(out_a);
            }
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

/// One input for an arbiter check: what an agent would hand it at one step.
#[derive(Clone, Debug)]
pub struct ArbiterCase<P, F> {
    pub percept: P,
    pub cues: F,
    pub proposals: Vec<MotorCommand>,
    pub seed: u64,
}

/// Inputs for arbiter checks: the loops' names (the user's, so that arbiters that route by
/// name are exercised on their real paths), the driver before the first step, and a
/// sequence of steps. The checks feed each step's decision back as the next step's previous
/// driver and count the steps up from `first_step`, as an agent does, so that hysteresis and
/// time-dependent rules are exercised.
#[derive(Clone, Debug)]
pub struct ArbiterSequence<P, F> {
    pub loop_names: Vec<String>,
    pub previous: Option<usize>,
    pub first_step: u64,
    pub steps: Vec<ArbiterCase<P, F>>,
}

/// Run `arbiter` over a sequence as an agent would; returns its decisions.
fn decide_sequence<P, F, A>(
    arbiter: &mut A,
    sequence: &ArbiterSequence<P, F>,
    mut check: impl FnMut(usize, &ArbiterInput<'_, P, F>, &crate::arbiter::Decision, &A) -> Result<(), TestCaseError>,
) -> Result<Vec<crate::arbiter::Decision>, TestCaseError>
where
    A: Arbiter<P, F>,
{
    let names: Vec<Cow<'static, str>> = sequence.loop_names.iter().map(|n| Cow::Owned(n.clone())).collect();
    let mut previous = sequence.previous;
    let mut decisions = Vec::with_capacity(sequence.steps.len());
    for (i, case) in sequence.steps.iter().enumerate() {
        let input = ArbiterInput {
            step: sequence.first_step + i as u64,
            percept: &case.percept,
            cues: &case.cues,
            proposals: &case.proposals,
            loop_names: &names,
            previous,
            truth: None,
        };
        let decision = arbiter.decide(&input, &mut SeedTree::new(case.seed).rng());
        check(i, &input, &decision, arbiter)?;
        previous = decision.selected();
        decisions.push(decision);
    }
    Ok(decisions)
}

/// An arbiter's contract: it accepts the loops it is checked with, a selection names an
/// existing loop, a fused command is finite, and two instances given equal sequences and
/// equal random streams decide alike.
pub fn check_arbiter<P, F, A>(
    make: impl Fn() -> A,
    sequences: impl Strategy<Value = ArbiterSequence<P, F>>,
    config: ContractConfig,
) -> Result<(), ContractViolation>
where
    P: Debug + Clone,
    F: Debug + Clone,
    A: Arbiter<P, F>,
{
    run(config, sequences, |sequence| {
        let names: Vec<Cow<'static, str>> = sequence.loop_names.iter().map(|n| Cow::Owned(n.clone())).collect();
        let (mut a, mut b) = (make(), make());
        if let Err(reason) = a.accepts(&names) {
            return Err(TestCaseError::fail(format!(
                "refuses loops {:?}: {reason}",
                sequence.loop_names
            )));
        }
        a.reset();
        b.reset();
        let valid = |i: usize, input: &ArbiterInput<'_, P, F>, d: &crate::arbiter::Decision, _: &A| match d.choice {
            Choice::Select(k) if k >= input.proposals.len() => Err(TestCaseError::fail(format!(
                "step {i}: selected loop {k} of {}",
                input.proposals.len()
            ))),
            Choice::Fuse(c) if !c.is_finite() => Err(TestCaseError::fail(format!("step {i}: fused {c:?}"))),
            _ => Ok(()),
        };
        let da = decide_sequence(&mut a, &sequence, valid)?;
        let db = decide_sequence(&mut b, &sequence, |_, _, _, _| Ok(()))?;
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
    sequences: impl Strategy<Value = ArbiterSequence<P, F>>,
    config: ContractConfig,
) -> Result<(), ContractViolation>
where
    P: Debug + Clone,
    F: Debug + Clone,
    A: Arbiter<P, F> + Layered<P, F>,
{
    run(config, sequences, |sequence| {
        let mut arbiter = make();
        arbiter.reset();
        decide_sequence(&mut arbiter, &sequence, |i, input, decision, arbiter| {
            let top = (0..arbiter.layer_count()).find(|&l| arbiter.layer_active(l, input));
            if let Some(layer) = top {
                let expected = arbiter.layer_loop(layer, input);
                if decision.selected() != expected {
                    return Err(TestCaseError::fail(format!(
                        "step {i}: layer {layer} is the highest active layer (loop {expected:?}), but the decision was {:?}",
                        decision.choice
                    )));
                }
            }
            Ok(())
        })?;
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

/// A batch's contract ([`BatchSensor`], [`BatchSelectionEnv`]): environment i of `batch`
/// gets, step after step, the percept, cues, reward, flags and info that `alone[i]` gets
/// stepped alone with the same seeds and actions. The actions are random loops drawn from
/// `seed`, and every episode's end is followed by a reset with the next seed of that
/// environment's stream. Values are compared as their exact bits (JSON with round-trip
/// floats, so −0 and 0 differ). `alone[i]` must be built like the batch's environment i.
/// Returns the number of resets, so that a test can say its episodes ended.
pub fn check_batch<E, S, X>(
    alone: &mut [SelectionEnv<E, S, X>],
    batch: &mut BatchSelectionEnv<E, S, X>,
    steps: usize,
    seed: u64,
) -> Result<usize, ContractViolation>
where
    S: BatchSensor,
    S::Percept: Serialize,
    X: CueExtractor<S::Percept>,
    X::Frame: Serialize,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: Serialize,
{
    let fail = |what: String| ContractViolation(what);
    if alone.len() != batch.len() {
        return Err(fail(format!(
            "{} environments alone, {} in the batch",
            alone.len(),
            batch.len()
        )));
    }
    let tree = SeedTree::new(seed);
    let mut episodes = vec![0u64; alone.len()];
    let episode_seed = |i: usize, k: u64| tree.child("episode").index(i as u64).index(k).value();
    for (i, env) in alone.iter_mut().enumerate() {
        let s = episode_seed(i, 0);
        env.reset(s).map_err(|e| fail(format!("env {i}: reset alone: {e}")))?;
        batch
            .reset(i, s)
            .map_err(|e| fail(format!("reset in the batch: {e}")))?;
    }
    let mut rng = tree.child("actions").rng();
    let mut actions = vec![0usize; alone.len()];
    let mut resets = 0;
    for step in 0..steps {
        for (a, env) in actions.iter_mut().zip(alone.iter()) {
            *a = rng.gen_range(0..env.loop_names().len());
        }
        let results: Vec<_> = batch
            .step(&actions)
            .map_err(|e| fail(format!("step {step}: {e}")))?
            .iter()
            .map(|r| (r.reward.to_bits(), r.terminated, r.truncated, json(&r.info)))
            .collect();
        for (i, (env, (reward, terminated, truncated, info))) in alone.iter_mut().zip(results).enumerate() {
            let t = env
                .step(&actions[i])
                .map_err(|e| fail(format!("env {i} step {step} alone: {e}")))?;
            let ended = t.terminated || t.truncated;
            let single = (
                t.reward.to_bits(),
                t.terminated,
                t.truncated,
                json(&t.info),
                json(t.observation),
            );
            let mine = batch
                .envs()
                .get(i)
                .ok_or_else(|| fail(format!("no environment {i} in the batch")))?;
            let batched = (reward, terminated, truncated, info, json(mine.observation()));
            if batched != single {
                return Err(fail(format!(
                    "env {i} step {step}: in the batch {batched:?}, alone {single:?}"
                )));
            }
            let (cues_batched, cues_alone) = (json(mine.agent().cues()), json(env.agent().cues()));
            if cues_batched != cues_alone {
                return Err(fail(format!(
                    "env {i} step {step}: cues in the batch {cues_batched}, alone {cues_alone}"
                )));
            }
            if ended {
                episodes[i] += 1;
                let s = episode_seed(i, episodes[i]);
                env.reset(s).map_err(|e| fail(format!("env {i}: reset alone: {e}")))?;
                batch
                    .reset(i, s)
                    .map_err(|e| fail(format!("reset in the batch: {e}")))?;
                resets += 1;
            }
        }
    }
    Ok(resets)
}
