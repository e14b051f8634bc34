//! `brooks train SPEC --seed S --out DIR [--iterations N] [--resume DIR]`: the SEN's DQN
//! training (docs/reference-model.md §6) on the EchoVR training environment, with checkpoints,
//! metrics and the final policy file in DIR.

use brooks::Features;
use brooks_bat::training::{BatchCurriculumEnv, CurriculumEnv, Schedule};
use brooks_bat::{BankSpec, Bat};
use brooks_docking::training::DockingCurriculumEnv;
use brooks_sen::network::{Net, Weights};
use brooks_sen::policy::{self, PolicyMeta};
use brooks_sen::train::{Curriculum, Evaluation, Observer, Trainer, VecCurriculum};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::error::Error;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct TrainArgs {
    /// Training spec (specs/experiments/foraging-train.toml).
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
    bank: BankSpec,
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Progress bar and metrics log.
struct Progress {
    bar: Option<ProgressBar>,
    metrics: std::fs::File,
    evaluations: Vec<Evaluation>,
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
        if let Ok(line) = serde_json::to_string(e) {
            let _ = writeln!(self.metrics, "{line}");
            let _ = self.metrics.flush();
        }
        if let Some(bar) = &self.bar {
            bar.set_message(format!("{} · last average return {:.1}", e.phase, e.average_return));
        }
        self.evaluations.push(e.clone());
    }
}

pub fn run(args: &TrainArgs) -> Result<(), Box<dyn Error>> {
    let schedule = Schedule::load(&args.spec)?;
    // The nectar bat (`brooks-docking`) trains on the schedules whose phases name its cues.
    let docking = schedule
        .phases
        .first()
        .is_some_and(|p| p.agent.cues == brooks_docking::assembly::CUES);
    if docking {
        let nectar = brooks_docking::NectarBat::new()?;
        let bank = args.bank.open(&nectar.catalog.classes, args.bank_seed)?;
        // The spec's `dqn.envs` to collect from, and one more (the last) to evaluate on.
        let mut envs = Vec::with_capacity(schedule.spec.dqn.envs + 1);
        for _ in 0..=schedule.spec.dqn.envs {
            envs.push(DockingCurriculumEnv::new(&nectar, &schedule.phases, bank.clone())?);
        }
        let observation = brooks_docking::training::observation(&nectar.blank_percept());
        let eval_env = envs.pop().ok_or("no evaluation environment")?;
        return match envs.len() {
            1 => {
                let env = envs.pop().ok_or("no training environment")?;
                train(args, env, eval_env, observation, schedule)
            }
            // The nectar bat's environments step one after the other.
            _ => train(args, envs, eval_env, observation, schedule),
        };
    }
    let bat = Bat::reference()?;
    let bank = args.bank.open(&bat.catalog.classes, args.bank_seed)?;
    bank.warm()?;
    let eval_env = CurriculumEnv::new(&bat, &schedule.phases, bank.clone())?;
    let observation = brooks_bat::policy::observation();
    match schedule.spec.dqn.envs {
        1 => {
            let env = CurriculumEnv::new(&bat, &schedule.phases, bank)?;
            train(args, env, eval_env, observation, schedule)
        }
        // The bat's environments step together, their echoes sensed in one cochlea call.
        n => {
            let envs = BatchCurriculumEnv::new(&bat, &schedule.phases, bank, n)?;
            train(args, envs, eval_env, observation, schedule)
        }
    }
}

/// Train on `envs` (the spec's `dqn.envs` of them; evaluating on `eval_env`) as `schedule`
/// says, and write the policy file with `observation` as its description of the features.
fn train<C, V>(
    args: &TrainArgs,
    envs: C,
    eval_env: V,
    observation: serde_json::Value,
    schedule: Schedule,
) -> Result<(), Box<dyn Error>>
where
    C: VecCurriculum,
    V: Curriculum + Send,
    V::Observation: Features,
{
    let spec = schedule.spec.clone();
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let checkpoints = args.out.join("checkpoint");
    let initial = Weights::initial(&spec.architecture, brooks::SeedTree::new(args.seed).child("sen"));
    let backend = schedule.backend(initial)?;
    let mut trainer = match &args.resume {
        Some(dir) => Trainer::resume(
            spec.clone(),
            schedule.text.clone(),
            &dir.join("checkpoint"),
            envs,
            eval_env,
            backend,
        )?,
        None => Trainer::new(spec.clone(), schedule.text.clone(), args.seed, envs, eval_env, backend)?,
    };
    let until = args.iterations.unwrap_or(spec.max_iterations).min(spec.max_iterations);
    let metrics = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(args.out.join("metrics.jsonl"))
        .map_err(|e| format!("{}: {e}", args.out.join("metrics.jsonl").display()))?;
    let bar = (!args.quiet).then(|| {
        let bar = ProgressBar::new(until);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} it · {per_sec} · eta {eta} · {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_position(trainer.iteration());
        bar
    });
    let mut progress = Progress {
        bar,
        metrics,
        evaluations: Vec::new(),
    };
    trainer.run(until, &checkpoints, &mut progress)?;
    if let Some(bar) = &progress.bar {
        bar.finish();
    }
    let mut notes = BTreeMap::new();
    if let Some(stop) = trainer.stopped_at() {
        notes.insert("early_stop_iteration".to_string(), stop.to_string());
    }
    // The last evaluation of the run: this session's, or (a resume that ran no evaluation)
    // the log's.
    let logged = || -> Option<Evaluation> {
        let text = std::fs::read_to_string(args.out.join("metrics.jsonl")).ok()?;
        serde_json::from_str(text.lines().last()?).ok()
    };
    if let Some(last) = progress.evaluations.last().cloned().or_else(logged) {
        notes.insert("last_average_return".to_string(), format!("{:.2}", last.average_return));
        if let Some(c) = last.confirmation {
            notes.insert("confirmation_average_return".to_string(), format!("{c:.2}"));
        }
    }
    notes.insert("bank".to_string(), args.bank.to_string());
    let meta = PolicyMeta {
        architecture: spec.architecture.clone(),
        actions: schedule.actions(),
        observation,
        training_spec: schedule.text,
        seed: args.seed,
        iterations: trainer.iteration(),
        notes,
    };
    let path = args.out.join("policy.safetensors");
    policy::save(&path, &trainer.backend().weights(Net::Online), &meta)?;
    println!(
        "trained {} iterations ({} episodes) in {:.0} s{}; policy written to {}",
        trainer.iteration(),
        trainer.episodes(),
        trainer.seconds(),
        trainer
            .stopped_at()
            .map_or(String::new(), |s| format!(", early stop at {s}")),
        path.display()
    );
    Ok(())
}
