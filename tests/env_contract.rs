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
