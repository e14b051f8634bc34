//! Criterion benchmarks, back to back on one machine: one step of the nectar bat's training
//! environment (the meadow: echo synthesis, the ear with its spectral stage, the cues, the
//! three loops, body and checks; random actions, resets included) beside one step of the
//! foraging bat's (the last phase of its embedded training schedule), and the ears alone.
//!
//! ```text
//! cargo bench -p brooks-docking --bench env_step
//! ```

use brooks::{Environment, SeedTree, Sensor};
use brooks_bat::{BankSpec, Bat};
use brooks_docking::ear::DockingEar;
use brooks_docking::training::DockingCurriculumEnv;
use brooks_docking::{experiments, NectarBat};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::waveform::BinauralWaveform;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::Rng as _;

/// Step `env` with random actions among `n`, resetting at each episode's end.
fn stepper<E: Environment<Action = usize>>(n: usize) -> impl FnMut(&mut E, &mut brooks::Rng, &mut u64) {
    move |env, rng, episode| {
        let action = rng.gen_range(0..n);
        let done = match env.step(&action) {
            Ok(t) => t.terminated || t.truncated,
            Err(_) => true,
        };
        if done {
            *episode += 1;
            let _ = env.reset(*episode);
        }
    }
}

fn bench(c: &mut Criterion) {
    let mut rng = SeedTree::new(1).rng();

    let bat = Bat::reference().expect("bat");
    // The foraging SEN's training task: the last phase of its embedded schedule (the box).
    let schedule = brooks_bat::training::Schedule::embedded().expect("schedule");
    let spec = schedule.phases.last().expect("a phase").clone();
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1).expect("bank");
    // Every cell built before timing, for both: the steady state, not the lazy bank's first calls.
    bank.warm().expect("warm");
    let mut foraging = bat.training_env(&spec, bank).expect("env");
    let (mut episode, mut step) = (0u64, stepper(2));
    foraging.reset(episode).expect("reset");
    for _ in 0..20_000 {
        step(&mut foraging, &mut rng, &mut episode);
    }
    c.bench_function("foraging env step (box, 2 loops)", |b| {
        b.iter(|| step(&mut foraging, &mut rng, &mut episode))
    });

    let nectar = NectarBat::new().expect("nectar bat");
    let spec = experiments::embedded("meadow").expect("meadow");
    let bank = BankSpec::Procedural.open(&nectar.catalog.classes, 1).expect("bank");
    bank.warm().expect("warm");
    let mut docking = DockingCurriculumEnv::new(&nectar, std::slice::from_ref(&spec), bank).expect("env");
    let (mut episode, mut step) = (0u64, stepper(3));
    docking.reset(episode).expect("reset");
    for _ in 0..20_000 {
        step(&mut docking, &mut rng, &mut episode);
    }
    c.bench_function("docking env step (meadow, 3 loops, spectral stage)", |b| {
        b.iter(|| step(&mut docking, &mut rng, &mut episode))
    });

    let mut wave = BinauralWaveform::zeros();
    for (i, (l, r)) in wave.left.iter_mut().zip(wave.right.iter_mut()).enumerate() {
        *l = (i as f64 * 0.84).sin() * if (1500..1900).contains(&i) { 40.0 } else { 0.6 };
        *r = *l * 0.8;
    }
    let mut cochlea = Cochlea::default();
    let mut envelope = cochlea.blank_percept();
    c.bench_function("ear: cochlea alone", |b| {
        b.iter(|| cochlea.sense(black_box(&wave), &mut envelope))
    });
    let mut ear = DockingEar::default();
    let mut percept = ear.blank_percept();
    c.bench_function("ear: cochlea and spectral stage", |b| {
        b.iter(|| ear.sense(black_box(&wave), &mut percept))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
