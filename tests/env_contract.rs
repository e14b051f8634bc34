//! The Gymnasium contract (`testkit::check_env`) on the toy world and on the selection
//! environment built over it.

use brooks::testkit::{check_env, motor_command, ContractConfig};
use brooks::{BoxedBehavior, SelectionEnv};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::toy::{IdealEar, ToySpec, ToyWorld};
use proptest::prelude::*;

#[test]
fn the_toy_world_keeps_the_environment_contract() {
    let mut spec = ToySpec::corridor();
    spec.max_steps = 30;
    let actions = prop::collection::vec(motor_command(2.5, 20.0), 0..40);
    check_env(
        || ToyWorld::new(spec.clone()),
        actions,
        ContractConfig {
            cases: 64,
            ..Default::default()
        },
    )
    .unwrap();
}

#[test]
fn the_selection_environment_keeps_the_environment_contract() {
    let make = || {
        let mut spec = ToySpec::corridor();
        spec.max_steps = 30;
        let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
        SelectionEnv::new(ToyWorld::new(spec), IdealEar, EchoCueExtractor::default(), loops, 0.02).unwrap()
    };
    let actions = prop::collection::vec(0usize..2, 0..40);
    check_env(
        make,
        actions,
        ContractConfig {
            cases: 64,
            ..Default::default()
        },
    )
    .unwrap();
}

#[test]
fn the_selection_environment_refuses_a_loop_that_does_not_exist() {
    use brooks::{EnvError, Environment};
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    let mut env = SelectionEnv::new(
        ToyWorld::new(ToySpec::corridor()),
        IdealEar,
        EchoCueExtractor::default(),
        loops,
        0.02,
    )
    .unwrap();
    env.reset(1).unwrap();
    assert!(matches!(env.step(&2), Err(EnvError::InvalidAction(_))));
}

/// Decisions read from a script (cycled), named as the selection environment names its own.
struct Scripted {
    choices: Vec<usize>,
    at: usize,
}

impl<P, F> brooks::Arbiter<P, F> for Scripted {
    fn decide(&mut self, _input: &brooks::ArbiterInput<'_, P, F>, _rng: &mut brooks::Rng) -> brooks::Decision {
        let choice = self.choices[self.at % self.choices.len()];
        self.at += 1;
        brooks::Decision::select(choice, brooks::Reasons::rule("external"))
    }
    fn name(&self) -> std::borrow::Cow<'static, str> {
        "external".into()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A selection environment stepped with the choices an arbiter made gives the episode the
    /// runner flew, to the byte: same trace, the step cap and the world's limit included.
    #[test]
    fn a_traced_selection_episode_is_the_runners_episode(
        seed in any::<u64>(),
        choices in prop::collection::vec(0usize..2, 1..12),
        cap in 1u64..60,
        episode in 0u64..5,
    ) {
        use brooks::{run_episode, Agent, EpisodeRules, JsonlTrace, SeedTree};
        let loops = || -> Vec<BoxedBehavior<EchoCues>> { vec![Box::new(Avoid), Box::new(Approach)] };
        let world = || {
            let mut spec = ToySpec::corridor();
            spec.max_steps = 40;
            ToyWorld::new(spec)
        };
        let rules = EpisodeRules::capped(cap);

        let mut agent = Agent::new(IdealEar, EchoCueExtractor::default(), loops(), Scripted { choices: choices.clone(), at: 0 }, 0.02).unwrap();
        let mut runner_trace = JsonlTrace::new(Vec::new()).with_percepts(true);
        let node = SeedTree::new(seed);
        let summary = run_episode(&mut agent, &mut world(), episode, node, &rules, "label", &mut runner_trace).unwrap();

        let mut env = SelectionEnv::new(world(), IdealEar, EchoCueExtractor::default(), loops(), 0.02)
            .unwrap()
            .with_rules(rules)
            .unwrap();
        let mut env_trace = JsonlTrace::new(Vec::new()).with_percepts(true);
        env.reset_traced(node.value(), episode, "label", &mut env_trace).unwrap();
        let mut steps = 0;
        loop {
            let t = env.step_traced(choices[steps % choices.len()], &mut env_trace).unwrap();
            steps += 1;
            if t.terminated || t.truncated {
                prop_assert_eq!((t.terminated, t.truncated), (summary.end.terminated, summary.end.truncated));
                break;
            }
        }
        prop_assert_eq!(steps as u64, summary.end.steps);
        prop_assert!(steps as u64 <= cap);
        let (a, b) = (runner_trace.into_inner(), env_trace.into_inner());
        prop_assert_eq!(String::from_utf8_lossy(&a), String::from_utf8_lossy(&b));
    }
}
