//! `brooks bench env`: the speed of one training-environment step in this process (echo
//! synthesis, cochlea, cues, both loops, body and checks, random actions, resets included).
//! For the medians of the hot paths, use the criterion benchmarks (`cargo bench`).

use brooks::{Environment, SeedTree};
use brooks_bat::training::{BatchCurriculumEnv, CurriculumEnv, Schedule};
use brooks_bat::{experiments, BankSpec, Bat};
use brooks_tasks::{BankRequest, BenchRequest, TaskRegistry};
use rand::Rng as _;
use serde_json::json;
use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchCommand,
}

#[derive(clap::Subcommand)]
enum BenchCommand {
    /// Time the training environment's step.
    Env(EnvArgs),
    /// Time the SEN's training loop: whole iterations, gradient steps alone, env steps alone.
    Train(TrainBenchArgs),
}

#[derive(clap::Args)]
struct TrainBenchArgs {
    /// Batch size of the gradient steps.
    #[arg(long, default_value_t = 1024)]
    batch: usize,
    /// Iterations to time (after the 1000 warm-up steps and as many untimed iterations).
    #[arg(long, default_value_t = 2000)]
    iterations: u64,
    #[arg(long, default_value = "specs/experiments/foraging-train.toml")]
    spec: PathBuf,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct EnvArgs {
    /// Steps to time.
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Untimed steps first, so that the lazy bank is built (default: as many as --steps).
    #[arg(long)]
    warmup: Option<u64>,
    /// The experiment whose training environment is timed, in its task (default: the SEN's
    /// training experiment).
    #[arg(long, default_value = "specs/experiments/foraging.toml")]
    spec: PathBuf,
    #[arg(long, default_value = "procedural")]
    bank: BankSpec,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &BenchArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    match &args.what {
        BenchCommand::Env(a) => env(a, tasks),
        BenchCommand::Train(a) => train(a),
    }
}

fn env(a: &EnvArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    let spec = experiments::load(&a.spec)?;
    let task = tasks.of_spec(&spec)?;
    let request = BenchRequest {
        steps: a.steps,
        warmup: a.warmup.unwrap_or(a.steps),
        seed: a.seed,
        bank: BankRequest {
            bank: a.bank.to_string(),
            seed: a.seed,
        },
    };
    let figures = task.bench_env(&spec, &request)?;
    let us_per_step = figures.us_per_step;
    let isa = brooks::isa::selected();
    println!(
        "{} steps of the training env ({}, task {}) in {:.2} s: {:.1} µs per step, {:.0} steps/s; bank cache {:.0} MB; kernels on {isa}",
        a.steps,
        spec.name,
        task.name(),
        figures.seconds,
        us_per_step,
        1e6 / us_per_step,
        figures.cached_bytes as f64 / 1e6
    );
    if a.json {
        println!(
            "{}",
            json!({ "steps_per_s": 1e6 / us_per_step, "us_per_step": us_per_step, "instruction_set": isa, "task": task.name() })
        );
    }
    Ok(())
}

fn train(a: &TrainBenchArgs) -> Result<(), Box<dyn Error>> {
    use brooks_sen::native::NativeBackend;
    use brooks_sen::network::{Backend, Net, Weights};
    use brooks_sen::train::Trainer;
    let mut schedule = Schedule::load(&a.spec)?;
    schedule.spec.dqn.batch_size = a.batch;
    schedule.spec.dqn.replay_capacity = schedule.spec.dqn.replay_capacity.max(a.batch);
    let spec = schedule.spec.clone();
    let bat = Bat::reference()?;
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, a.seed)?;
    bank.warm()?;
    let make = || CurriculumEnv::new(&bat, &schedule.phases, bank.clone());
    let weights = Weights::initial(&spec.architecture, SeedTree::new(a.seed).child("sen"));
    let backend = NativeBackend::new(weights.clone(), spec.dqn.adam);
    let dir = std::env::temp_dir().join(format!("brooks-bench-train-{}", std::process::id()));
    let (text, envs) = (schedule.text.clone(), spec.dqn.envs);
    let ms_per_iteration = match envs {
        1 => time_iterations(
            Trainer::new(spec.clone(), text, a.seed, make()?, make()?, backend)?,
            a.iterations,
            &dir,
        )?,
        n => {
            let batch = BatchCurriculumEnv::new(&bat, &schedule.phases, bank.clone(), n)?;
            time_iterations(
                Trainer::new(spec.clone(), text, a.seed, batch, make()?, backend)?,
                a.iterations,
                &dir,
            )?
        }
    };
    let _ = std::fs::remove_dir_all(&dir);
    // Gradient steps alone, on a fixed batch.
    let mut backend = NativeBackend::new(weights, spec.dqn.adam);
    let mut rng = SeedTree::new(a.seed).child("bench-batch").rng();
    let inputs = spec.architecture.inputs;
    let obs: Vec<f32> = (0..a.batch * inputs)
        .map(|_| {
            if rng.gen_bool(0.2) {
                rng.gen_range(0.13f32..1.5)
            } else {
                0.0
            }
        })
        .collect();
    let actions: Vec<u8> = (0..a.batch).map(|_| rng.gen_range(0..2u8)).collect();
    let targets: Vec<f32> = (0..a.batch).map(|_| rng.gen_range(-2.0f32..2.0)).collect();
    let mut q = vec![0.0f32; a.batch * spec.architecture.actions];
    let steps = 200;
    // On a worker of rayon's pool, as the trainer runs (see `Trainer::run`).
    let ms_per_gradient_step = rayon::scope(|_| {
        let started = Instant::now();
        for _ in 0..steps {
            backend.q_values(Net::Target, &obs, a.batch, &mut q);
            backend.train(&obs, &actions, &targets, spec.dqn.loss);
            backend.update_target(1.0);
        }
        1e3 * started.elapsed().as_secs_f64() / steps as f64
    });
    let mut single = [0.0f32; 2];
    let started = Instant::now();
    for i in 0..10_000 {
        backend.q_values(Net::Online, &obs[(i % a.batch) * inputs..], 1, &mut single);
    }
    let us_per_forward = 1e6 * started.elapsed().as_secs_f64() / 10_000.0;
    // Env steps alone.
    let mut env = make()?;
    env.reset(0)?;
    let started = Instant::now();
    let mut episode = 0;
    for _ in 0..5000 {
        let t = env.step(&rng.gen_range(0..2usize))?;
        if t.terminated || t.truncated {
            episode += 1;
            env.reset(episode)?;
        }
    }
    let env_us_per_step = 1e6 * started.elapsed().as_secs_f64() / 5000.0;
    let env_steps_per_s = 1e3 * envs as f64 / ms_per_iteration;
    println!(
        "batch {}, {envs} env(s): {ms_per_iteration:.2} ms per iteration, {ms_per_gradient_step:.2} ms per gradient step (with the target forward), {us_per_forward:.1} µs per single forward, {env_us_per_step:.0} µs per env step; {:.0} iterations/s, {env_steps_per_s:.0} env steps/s collected",
        a.batch,
        1e3 / ms_per_iteration
    );
    if a.json {
        println!(
            "{}",
            json!({ "ms_per_iteration": ms_per_iteration, "ms_per_gradient_step": ms_per_gradient_step, "env_us_per_step": env_us_per_step, "us_per_single_forward": us_per_forward, "envs": envs, "env_steps_per_s": env_steps_per_s })
        );
    }
    Ok(())
}

/// Milliseconds per iteration of `trainer`: `iterations` to warm up (and build the bank's
/// cells), then as many timed.
fn time_iterations<C, B, V>(
    mut trainer: brooks_sen::train::Trainer<C, B, V>,
    iterations: u64,
    dir: &std::path::Path,
) -> Result<f64, Box<dyn Error>>
where
    C: brooks_sen::train::VecCurriculum,
    B: brooks_sen::network::Backend,
    V: brooks_sen::train::Curriculum + Send,
    V::Observation: brooks::Features,
{
    trainer.run(iterations, dir, &mut ())?;
    let started = Instant::now();
    trainer.run(2 * iterations, dir, &mut ())?;
    Ok(1e3 * started.elapsed().as_secs_f64() / iterations.max(1) as f64)
}
