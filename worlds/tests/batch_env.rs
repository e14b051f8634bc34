//! A batch of EchoVR environments, sensed by one cochlea in SIMD lanes, gives each
//! environment the bits it gets stepped alone (`brooks::testkit::check_batch`: percepts,
//! cues, rewards, flags and infos), over hundreds of steps and resets, in every arena and
//! with every class of the reference model.

mod common;

use brooks::{BatchSelectionEnv, BoxedBehavior, Environment, SelectionEnv};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_vr::EchoVr;

type Env = SelectionEnv<EchoVr, Cochlea, EchoCueExtractor>;

/// The box (foraging, box maze) and the donut arenas; poles as food and plants as walls and
/// as the trap's target.
const EXPERIMENTS: [&str; 4] = ["foraging", "donut-maze", "trap-box", "box-maze"];

fn env(experiment: &str) -> Env {
    let mut spec = common::spec(experiment);
    // What the bat's assembly does: synthesise only the samples the cochlea reads.
    spec.synthesis.samples = Cochlea::default().samples_read();
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    SelectionEnv::new(
        common::echo_vr(&spec),
        Cochlea::default(),
        EchoCueExtractor::default(),
        loops,
        0.02,
    )
    .unwrap()
    .with_rules(brooks::EpisodeRules::capped(120))
    .unwrap()
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn a_batch_gives_each_environment_the_bits_it_gets_alone() {
    // Seven environments: sensor calls of four and three, in lane groups of four (AVX-512) or
    // two (AVX2), then two and one alone.
    let n = 7;
    let mut alone: Vec<Env> = (0..n).map(|i| env(EXPERIMENTS[i % EXPERIMENTS.len()])).collect();
    let together: Vec<Env> = (0..n).map(|i| env(EXPERIMENTS[i % EXPERIMENTS.len()])).collect();
    let mut batch = BatchSelectionEnv::new(together, Cochlea::default()).unwrap();
    let resets = brooks::testkit::check_batch(&mut alone, &mut batch, 400, 9).unwrap();
    // 120-step caps at the latest: every environment was reset several times.
    assert!(resets >= 3 * n, "{resets} resets");
}

#[test]
fn a_batch_refuses_what_an_environment_refuses_and_the_others_go_on() {
    let envs: Vec<Env> = (0..3).map(|_| env("box-maze")).collect();
    let mut batch = BatchSelectionEnv::new(envs, Cochlea::default()).unwrap();
    assert!(BatchSelectionEnv::new(Vec::<Env>::new(), Cochlea::default()).is_err());
    batch.reset(0, 1).unwrap();
    batch.reset(2, 3).unwrap();
    // Environment 1 was never reset: refused, by index; the others stepped.
    let before = batch.env(0).unwrap().observation().clone();
    let err = batch.step(&[0, 0, 1]).unwrap_err();
    assert_eq!(err.index, 1);
    assert!(err.to_string().contains("environment 1"), "{err}");
    assert_ne!(batch.env(0).unwrap().observation(), &before, "environment 0 stepped");
    batch.reset(1, 2).unwrap();
    assert!(batch.step(&[0, 0]).unwrap_err().to_string().contains("2 actions for 3"));
    let err = batch.step(&[0, 5, 0]).unwrap_err();
    assert_eq!(err.index, 1);
    assert!(batch.reset(3, 1).is_err());
    assert_eq!(batch.step(&[1, 1, 1]).unwrap().len(), 3);
}

#[test]
fn an_environment_that_acted_waits_for_its_percept() {
    let mut twin = env("box-maze");
    let mut env = env("box-maze");
    env.reset(4).unwrap();
    twin.reset(4).unwrap();
    env.act(1).unwrap();
    assert!(env.awaits_percept());
    assert!(matches!(env.act(1), Err(brooks::EnvError::NotPerceived)));
    assert!(matches!(env.step(&1), Err(brooks::EnvError::NotPerceived)));
    // Perceived by a batch's sensor: the bits of a whole step.
    brooks::perceive_all(&mut Cochlea::default(), [&mut env]);
    assert!(!env.awaits_percept());
    let t = twin.step(&1).unwrap();
    assert_eq!(bits(&env.observation().left), bits(&t.observation.left));
    assert_eq!(env.agent().cues(), twin.agent().cues());
    assert!(env.step(&0).is_ok());
}
