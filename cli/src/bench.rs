//! `brooks bench env`: the speed of one training-environment step in this process (echo
//! synthesis, cochlea, cues, both loops, body and checks, random actions, resets included).
//! For the medians of the hot paths, use the criterion benchmarks (`cargo bench`).

use crate::bat::{self, BankSpec};
use brooks::{Environment, SeedTree};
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
}

#[derive(clap::Args)]
struct EnvArgs {
    /// Steps to time.
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Untimed steps first, so that the lazy bank is built (default: as many as --steps).
    #[arg(long)]
    warmup: Option<u64>,
    /// The task (default: the SEN's training task).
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

pub fn run(args: &BenchArgs) -> Result<(), Box<dyn Error>> {
    match &args.what {
        BenchCommand::Env(a) => env(a),
    }
}

fn env(a: &EnvArgs) -> Result<(), Box<dyn Error>> {
    let spec = bat::load_experiment(&a.spec)?;
    let bank = a.bank.open(a.seed)?;
    let mut env = bat::training_env(&spec, bank.clone())?;
    let mut rng = SeedTree::new(a.seed).child("bench-actions").rng();
    let mut episode = 0u64;
    env.reset(episode)?;
    let mut step = |env: &mut bat::TrainingEnv| -> Result<(), Box<dyn Error>> {
        let action = rng.gen_range(0..2usize);
        let t = env.step(&action)?;
        if t.terminated || t.truncated {
            episode += 1;
            env.reset(episode)?;
        }
        Ok(())
    };
    for _ in 0..a.warmup.unwrap_or(a.steps) {
        step(&mut env)?;
    }
    let started = Instant::now();
    for _ in 0..a.steps {
        step(&mut env)?;
    }
    let seconds = started.elapsed().as_secs_f64();
    let us_per_step = 1e6 * seconds / a.steps.max(1) as f64;
    println!(
        "{} steps of the training env ({}) in {:.2} s: {:.1} µs per step, {:.0} steps/s; bank cache {:.0} MB",
        a.steps,
        spec.name,
        seconds,
        us_per_step,
        1e6 / us_per_step,
        bank.cached_bytes() as f64 / 1e6
    );
    if a.json {
        println!(
            "{}",
            json!({ "steps_per_s": 1e6 / us_per_step, "us_per_step": us_per_step })
        );
    }
    Ok(())
}
