//! A batch of docking environments, sensed by one docking ear (the cochlea in SIMD lanes,
//! then the spectral stage per recording), gives each environment the bits it gets stepped
//! alone, over hundreds of steps and resets, in the three arenas, with flowers and plants.

use brooks::{BatchSelectionEnv, Environment, EpisodeRules, SeedTree, SelectionEnv};
use brooks_bat::BankSpec;
use brooks_docking::ear::DockingEar;
use brooks_docking::training::DockingSelectionEnv;
use brooks_docking::{experiments, NectarBat};
use brooks_worlds::echo_bank::EchoBank;
use rand::Rng as _;
use std::sync::Arc;

fn env(nectar: &NectarBat, arena: &str, bank: &Arc<EchoBank>) -> DockingSelectionEnv {
    let spec = experiments::embedded(arena).unwrap();
    let world = nectar.world_of(&spec).unwrap();
    SelectionEnv::new(
        nectar.echo_vr(&spec, &world, bank.clone()),
        DockingEar::default(),
        nectar.cue_extractor(),
        nectar.loops_of(&spec).unwrap(),
        spec.run.dt_s(),
    )
    .unwrap()
    .with_rules(EpisodeRules::capped(150))
    .unwrap()
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn a_docking_batch_gives_each_environment_the_bits_it_gets_alone() {
    let nectar = NectarBat::new().unwrap();
    let bank = BankSpec::Procedural.open(&nectar.catalog.classes, 1).unwrap();
    let arenas = ["meadow", "hedge", "two-flowers"];
    // Five environments: a lane group of four and one alone.
    let n = 5;
    let mut alone: Vec<_> = (0..n).map(|i| env(&nectar, arenas[i % 3], &bank)).collect();
    let together = (0..n).map(|i| env(&nectar, arenas[i % 3], &bank)).collect();
    let mut batch = BatchSelectionEnv::new(together, DockingEar::default()).unwrap();
    let mut seeds: Vec<u64> = (0..n as u64).map(|i| 7 + i).collect();
    for (i, env) in alone.iter_mut().enumerate() {
        env.reset(seeds[i]).unwrap();
        batch.reset(i, seeds[i]).unwrap();
    }
    let mut rng = SeedTree::new(2).rng();
    let mut resets = 0;
    for step in 0..300 {
        // Mostly search and dock, so that episodes reach flowers.
        let actions: Vec<usize> = (0..n).map(|_| rng.gen_range(0..3usize)).collect();
        let results = batch.step(&actions).unwrap().to_vec();
        for (i, env) in alone.iter_mut().enumerate() {
            let t = env.step(&actions[i]).unwrap();
            let r = &results[i];
            let at = format!("env {i} step {step}");
            assert_eq!(r.reward.to_bits(), t.reward.to_bits(), "{at}: reward");
            assert_eq!(
                (r.terminated, r.truncated, &r.info),
                (t.terminated, t.truncated, &t.info),
                "{at}"
            );
            let (ended, percept) = (t.terminated || t.truncated, t.observation.clone());
            let mine = batch.env(i).unwrap().observation();
            assert_eq!(bits(&mine.envelope.left), bits(&percept.envelope.left), "{at}: left");
            assert_eq!(bits(&mine.envelope.right), bits(&percept.envelope.right), "{at}: right");
            assert_eq!(mine.spectrum.onset_sample, percept.spectrum.onset_sample, "{at}: onset");
            assert_eq!(
                bits(&mine.spectrum.power),
                bits(&percept.spectrum.power),
                "{at}: spectrum"
            );
            assert_eq!(batch.env(i).unwrap().agent().cues(), env.agent().cues(), "{at}: cues");
            if ended {
                seeds[i] += 100;
                env.reset(seeds[i]).unwrap();
                batch.reset(i, seeds[i]).unwrap();
                resets += 1;
            }
        }
    }
    assert!(resets >= n, "{resets} resets");
}
