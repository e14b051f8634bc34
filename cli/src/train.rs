//! `brooks train SPEC --seed S --out DIR [--iterations N] [--resume DIR]`: the DQN training of
//! the SEN of the schedule's task (docs/reference-model.md §6), with checkpoints, metrics and
//! the final policy file in DIR. The loop is the library's (`brooks_bat::training_run`); this
//! command resolves the task and shows progress.

use brooks_sen::train::{Evaluation, Observer};
use brooks_tasks::{BankRequest, TaskRegistry, TrainRequest};
use indicatif::{ProgressBar, ProgressStyle};
use std::error::Error;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct TrainArgs {
    /// Training spec (specs/experiments/foraging-train.toml, docking/specs/dock-train.toml).
    spec: PathBuf,
    /// Seed of the run: network initialisation, exploration, sampling, every episode.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: checkpoint/, metrics.jsonl, policy.safetensors.
    #[arg(long)]
    out: PathBuf,
    /// Total iterations (over all sessions); default: the spec's budget.
    #[arg(long)]
    iterations: Option<u64>,
    /// Continue the run whose output folder this is.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Echo bank: procedural (embedded), measured:DIR or layout:DIR.
    #[arg(long, default_value = "procedural")]
    bank: String,
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The progress bar.
struct Progress {
    bar: Option<ProgressBar>,
}

impl Observer for Progress {
    fn iteration(&mut self, iteration: u64) {
        if let Some(bar) = &self.bar {
            if iteration.is_multiple_of(100) {
                bar.set_position(iteration);
            }
        }
    }

    fn evaluation(&mut self, e: &Evaluation) {
        if let Some(bar) = &self.bar {
            bar.set_message(format!("{} · last average return {:.1}", e.phase, e.average_return));
        }
    }
}

pub fn run(args: &TrainArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    let task = tasks.of_schedule(&args.spec)?;
    let request = TrainRequest {
        schedule: args.spec.clone(),
        seed: args.seed,
        out: args.out.clone(),
        iterations: args.iterations,
        resume: args.resume.clone(),
        bank: BankRequest {
            bank: args.bank.clone(),
            seed: args.bank_seed,
        },
    };
    // The bar runs to the iterations asked for, else to the schedule's budget (both capped by
    // it, as the trainer is); a resumed run's bar starts where the first report puts it.
    let spec: brooks_sen::config::TrainingSpec = brooks::spec::load(&args.spec)?;
    let until = args.iterations.unwrap_or(spec.max_iterations).min(spec.max_iterations);
    let bar = (!args.quiet).then(|| {
        let bar = ProgressBar::new(until);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos} it · {per_sec} · {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    });
    let mut progress = Progress { bar };
    let trained = task.train(&request, &mut progress)?;
    if let Some(bar) = &progress.bar {
        bar.finish();
    }
    println!(
        "trained {} iterations ({} episodes) in {:.0} s{}; policy written to {}",
        trained.iterations,
        trained.episodes,
        trained.seconds,
        trained
            .stopped_at
            .map_or(String::new(), |s| format!(", early stop at {s}")),
        trained.policy.display()
    );
    Ok(())
}
