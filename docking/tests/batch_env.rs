//! A batch of docking environments, sensed by one docking ear (the cochlea in SIMD lanes,
//! then the spectral stage per recording), gives each environment the bits it gets stepped
//! alone (`brooks::testkit::check_batch`), over hundreds of steps and resets, in the three
//! arenas, with flowers and plants.

use brooks::{BatchSelectionEnv, EpisodeRules, SelectionEnv};
use brooks_bat::BankSpec;
use brooks_docking::ear::DockingEar;
use brooks_docking::training::DockingSelectionEnv;
use brooks_docking::{experiments, NectarBat};
use brooks_worlds::echo_bank::EchoBank;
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

#[test]
fn a_docking_batch_gives_each_environment_the_bits_it_gets_alone() {
    let nectar = NectarBat::new().unwrap();
    let bank = BankSpec::Procedural.open(&nectar.catalog.classes, 1).unwrap();
    let arenas = ["meadow", "hedge", "two-flowers"];
    // Five environments: a sensor call of four (one lane group with AVX-512, two with AVX2)
    // and one alone.
    let n = 5;
    let mut alone: Vec<_> = (0..n).map(|i| env(&nectar, arenas[i % 3], &bank)).collect();
    let together = (0..n).map(|i| env(&nectar, arenas[i % 3], &bank)).collect();
    let mut batch = BatchSelectionEnv::new(together, DockingEar::default()).unwrap();
    let resets = brooks::testkit::check_batch(&mut alone, &mut batch, 300, 2).unwrap();
    assert!(resets >= n, "{resets} resets");
}
