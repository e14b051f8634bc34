//! `brooks replay TRACE.jsonl --episode K`: re-run one recorded episode from its seed and check
//! that it reproduces the trace exactly, line for line, in the task the trace names.

use brooks::trace::{EpisodeHeader, TraceLine};
use brooks_tasks::{ArbiterRequest, BankRequest, ReplayRequest, RunLabel, TaskRegistry};
use std::error::Error;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ReplayArgs {
    trace: PathBuf,
    /// The episode index (as in its `episode` line).
    #[arg(long)]
    episode: u64,
    /// Use this policy instead of the one the trace names.
    #[arg(long)]
    policy: Option<PathBuf>,
}

pub fn run(args: &ReplayArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    let text = std::fs::read_to_string(&args.trace).map_err(|e| format!("{}: {e}", args.trace.display()))?;
    // The recorded lines of the episode, from its header to its end.
    let mut recorded: Vec<&str> = Vec::new();
    let mut header: Option<EpisodeHeader> = None;
    for line in text.lines() {
        match serde_json::from_str::<TraceLine>(line) {
            Ok(TraceLine::Episode(h)) if header.is_none() && h.episode == args.episode => {
                header = Some(h);
                recorded.push(line);
            }
            Ok(TraceLine::End(e)) if header.is_some() && e.episode == args.episode => {
                recorded.push(line);
                break;
            }
            Ok(_) if header.is_some() => recorded.push(line),
            _ => {}
        }
    }
    let header = header.ok_or_else(|| format!("{}: no episode {}", args.trace.display(), args.episode))?;
    let path = args.trace.display().to_string();
    let label = RunLabel::parse(&header.label).map_err(|_| {
        format!(
            "{path}: episode {} has no run label brooks can rebuild from (its header's `label` is not one `brooks run` writes)",
            args.episode
        )
    })?;
    let spec = label.experiment_spec(&format!("{} (from {path})", label.experiment))?;
    let task = tasks.of_label(&label, &spec, &path)?;
    // The policy the trace names, unless the user gives another; the trace's must still be
    // the one it was recorded with.
    let policy = args
        .policy
        .as_ref()
        .map(|p| p.display().to_string())
        .or(label.policy.clone());
    let request = ReplayRequest {
        arbiter: ArbiterRequest {
            name: Some(label.arbiter.clone()),
            policy,
        },
        bank: BankRequest {
            bank: label.bank.clone(),
            seed: label.bank_seed,
        },
        episode: header.episode,
        seed: header.seed,
        label: header.label.clone(),
        percepts: recorded.iter().any(|l| l.contains("\"percept\":")),
    };
    let replayed = task.replay(&spec, &request)?;
    if args.policy.is_none() && replayed.policy_hash != label.policy_hash {
        return Err(format!(
            "{} is not the policy the trace was recorded with (content hash differs)",
            label.policy.as_deref().unwrap_or("the default policy")
        )
        .into());
    }
    let replayed = String::from_utf8(replayed.lines)?;
    let replayed: Vec<&str> = replayed.lines().collect();
    for (i, (a, b)) in recorded.iter().zip(&replayed).enumerate() {
        if a != b {
            return Err(format!(
                "episode {}: line {} differs\n  recorded: {}\n  replayed: {}",
                args.episode,
                i + 1,
                truncate(a),
                truncate(b)
            )
            .into());
        }
    }
    if recorded.len() != replayed.len() {
        return Err(format!(
            "episode {}: {} lines recorded, {} replayed",
            args.episode,
            recorded.len(),
            replayed.len()
        )
        .into());
    }
    println!(
        "episode {} of {} reproduced exactly: {} lines ({} steps)",
        args.episode,
        label.experiment,
        recorded.len(),
        recorded.len().saturating_sub(3)
    );
    Ok(())
}

fn truncate(s: &str) -> String {
    s.chars().take(240).collect()
}
