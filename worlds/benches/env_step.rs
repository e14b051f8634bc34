//! Criterion benchmarks of one step of the training environment (docs/reference-model.md §5–§6):
//! echo synthesis, cochlea, cues, both loops, body and checks, with random actions and the
//! resets the episodes need. The bank is warmed first, so the figure is the steady state.

#[path = "../tests/common/mod.rs"]
mod common;

use brooks::{BatchSelectionEnv, BoxedBehavior, Environment, SeedTree, SelectionEnv, Sensor};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_vr::EchoVr;
use brooks_worlds::experiment::ExperimentSpec;
use brooks_worlds::synthesis::{EchoSynth, SynthConfig};
use brooks_worlds::waveform::BinauralWaveform;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::Rng as _;

fn spec() -> ExperimentSpec {
    let mut spec = common::spec("foraging");
    // The cochlea reads 50 bins = 6250 samples; later samples cannot change the percept.
    spec.synthesis.samples = 6250;
    spec
}

fn bench(c: &mut Criterion) {
    let bank = common::bank();
    // Every cell rendered first (the lazy bank renders a cell the first time it is heard),
    // so that every figure is the steady state.
    bank.warm().expect("warm the bank");
    println!("hot kernels on {}", brooks::isa::selected());
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    let world = common::echo_vr(&spec());
    let mut env = SelectionEnv::new(world, Cochlea::default(), EchoCueExtractor::default(), loops, 0.02).expect("env");
    let mut rng = SeedTree::new(1).rng();
    let mut episode = 0u64;
    env.reset(episode).expect("reset");
    let mut step = |env: &mut SelectionEnv<EchoVr, Cochlea, EchoCueExtractor>, rng: &mut brooks::Rng| {
        let action = rng.gen_range(0..2usize);
        let done = match env.step(&action) {
            Ok(t) => t.terminated || t.truncated,
            Err(_) => true,
        };
        if done {
            episode += 1;
            let _ = env.reset(episode);
        }
    };
    // Warm the environment's buffers.
    for _ in 0..2_000 {
        step(&mut env, &mut rng);
    }
    c.bench_function("training env step (random actions, resets included)", |b| {
        b.iter(|| step(&mut env, &mut rng))
    });

    // The same steps in batches: per batch step, every environment steps once (divide by the
    // batch size for the time per environment step).
    for n in [4usize, 8] {
        let envs = (0..n)
            .map(|_| {
                let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
                SelectionEnv::new(
                    common::echo_vr(&spec()),
                    Cochlea::default(),
                    EchoCueExtractor::default(),
                    loops,
                    0.02,
                )
                .expect("env")
            })
            .collect();
        let mut batch = BatchSelectionEnv::new(envs, Cochlea::default()).expect("batch");
        for i in 0..n {
            batch.reset(i, i as u64).expect("reset");
        }
        let mut episodes = n as u64;
        let mut actions = vec![0usize; n];
        let mut step_batch = |batch: &mut BatchSelectionEnv<EchoVr, Cochlea, EchoCueExtractor>,
                              rng: &mut brooks::Rng| {
            actions.iter_mut().for_each(|a| *a = rng.gen_range(0..2usize));
            let ended: Vec<usize> = match batch.step(&actions) {
                Ok(results) => results
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| r.terminated || r.truncated)
                    .map(|(i, _)| i)
                    .collect(),
                Err(e) => vec![e.index],
            };
            for i in ended {
                episodes += 1;
                let _ = batch.reset(i, episodes);
            }
        };
        c.bench_function(&format!("batch of {n} training envs, one step each"), |b| {
            b.iter(|| step_batch(&mut batch, &mut rng))
        });
    }

    let mut synth = EchoSynth::new(
        bank,
        SynthConfig {
            samples: 6250,
            ..SynthConfig::default()
        },
    );
    let world = common::echo_vr(&spec());
    let objects = world.objects().to_vec();
    let pose = brooks::Pose::from_degrees(5.5, -1.0, 80.0);
    let mut out = BinauralWaveform::zeros();
    c.bench_function("echo synthesis, east tunnel", |b| {
        b.iter(|| {
            synth
                .synthesize(black_box(&pose), &objects, &mut rng, &mut out)
                .expect("synth")
        })
    });
    let mut cochlea = Cochlea::default();
    let mut percept = cochlea.blank_percept();
    c.bench_function("cochlea both ears, 50 bins", |b| {
        b.iter(|| cochlea.sense(black_box(&out), &mut percept))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
