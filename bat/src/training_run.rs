//! The training driver every task's `brooks train` calls: the trainer of `brooks-sen` over
//! a task's environments, run (or resumed) to the budget with checkpoints, a metrics log
//! (`metrics.jsonl`, one evaluation a line) and the policy file written at the end. A task
//! builds its environments and calls [`run_training`]; the loop itself is the trainer's.

use crate::training::Schedule;
use crate::BatError;
use brooks::Features;
use brooks_sen::network::{Net, Weights};
use brooks_sen::policy::{self, PolicyMeta};
use brooks_sen::train::{Curriculum, Evaluation, Observer, Trainer, VecCurriculum};
use brooks_tasks::{TrainRequest, Trained};
use std::collections::BTreeMap;
use std::io::Write;

/// The caller's observer, with every evaluation also appended to the metrics log.
struct Logged<'a> {
    inner: &'a mut dyn Observer,
    metrics: std::fs::File,
    last: Option<Evaluation>,
}

impl Observer for Logged<'_> {
    fn iteration(&mut self, iteration: u64) {
        self.inner.iteration(iteration);
    }

    fn evaluation(&mut self, e: &Evaluation) {
        if let Ok(line) = serde_json::to_string(e) {
            let _ = writeln!(self.metrics, "{line}");
            let _ = self.metrics.flush();
        }
        self.inner.evaluation(e);
        self.last = Some(e.clone());
    }
}

/// Train on `envs` (the schedule's `dqn.envs` of them), evaluating on `eval_env`, as
/// `schedule` and `request` say, and write `policy.safetensors` into the request's folder
/// with `observation` as its description of the features. Resumes from the folder's
/// checkpoints when the request names one; stops at the request's iterations or the
/// schedule's budget, whichever is smaller.
pub fn run_training<C, V>(
    request: &TrainRequest,
    schedule: &Schedule,
    envs: C,
    eval_env: V,
    observation: serde_json::Value,
    observer: &mut dyn Observer,
) -> Result<Trained, BatError>
where
    C: VecCurriculum,
    V: Curriculum + Send,
    V::Observation: Features,
{
    let spec = schedule.spec.clone();
    let out = &request.out;
    std::fs::create_dir_all(out).map_err(|e| BatError::io(out, e))?;
    let checkpoints = out.join("checkpoint");
    let initial = Weights::initial(&spec.architecture, brooks::SeedTree::new(request.seed).child("sen"));
    let backend = schedule.backend(initial)?;
    let mut trainer = match &request.resume {
        Some(dir) => Trainer::resume(
            spec.clone(),
            schedule.text.clone(),
            &dir.join("checkpoint"),
            envs,
            eval_env,
            backend,
        )?,
        None => Trainer::new(
            spec.clone(),
            schedule.text.clone(),
            request.seed,
            envs,
            eval_env,
            backend,
        )?,
    };
    let until = request
        .iterations
        .unwrap_or(spec.max_iterations)
        .min(spec.max_iterations);
    let log = out.join("metrics.jsonl");
    let metrics = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log)
        .map_err(|e| BatError::io(&log, e))?;
    let mut logged = Logged {
        inner: observer,
        metrics,
        last: None,
    };
    trainer.run(until, &checkpoints, &mut logged)?;
    let mut notes = BTreeMap::new();
    if let Some(stop) = trainer.stopped_at() {
        notes.insert("early_stop_iteration".to_string(), stop.to_string());
    }
    // The last evaluation of the run: this session's, or (a resume that ran no evaluation)
    // the log's.
    let logged_last = || -> Option<Evaluation> {
        let text = std::fs::read_to_string(&log).ok()?;
        serde_json::from_str(text.lines().last()?).ok()
    };
    if let Some(last) = logged.last.clone().or_else(logged_last) {
        notes.insert("last_average_return".to_string(), format!("{:.2}", last.average_return));
        if let Some(c) = last.confirmation {
            notes.insert("confirmation_average_return".to_string(), format!("{c:.2}"));
        }
    }
    notes.insert("bank".to_string(), request.bank.bank.clone());
    let meta = PolicyMeta {
        architecture: spec.architecture.clone(),
        actions: schedule.actions(),
        observation,
        training_spec: schedule.text.clone(),
        seed: request.seed,
        iterations: trainer.iteration(),
        notes,
    };
    let path = out.join("policy.safetensors");
    policy::save(&path, &trainer.backend().weights(Net::Online), &meta).map_err(|source| BatError::Policy {
        path: path.display().to_string(),
        source,
    })?;
    Ok(Trained {
        iterations: trainer.iteration(),
        episodes: trainer.episodes(),
        seconds: trainer.seconds(),
        stopped_at: trainer.stopped_at(),
        policy: path,
    })
}
