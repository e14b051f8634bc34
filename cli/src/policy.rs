//! `brooks policy inspect FILE [--json]`: what a policy file says about itself, after its
//! checks (shapes, actions, content hash) pass.

use brooks_sen::policy;
use serde_json::json;
use std::error::Error;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PolicyArgs {
    #[command(subcommand)]
    what: PolicyCommand,
}

#[derive(clap::Subcommand)]
enum PolicyCommand {
    /// Check a policy file and print its metadata.
    Inspect {
        file: PathBuf,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(args: &PolicyArgs) -> Result<(), Box<dyn Error>> {
    let PolicyCommand::Inspect { file, json } = &args.what;
    let (weights, meta) = policy::load(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let bytes = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
    let spec_name = meta
        .training_spec
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("name = ")
                .map(|n| n.trim_matches('"').to_string())
        })
        .unwrap_or_default();
    println!(
        "{}: valid policy file ({} bytes, content hash checked)",
        file.display(),
        bytes
    );
    println!(
        "  layers      {:?}{}",
        meta.architecture.sizes(),
        if meta.architecture.dueling {
            " (dueling head)"
        } else {
            ""
        }
    );
    println!("  parameters  {}", meta.architecture.parameter_count());
    println!("  actions     {}", meta.actions.join(", "));
    println!(
        "  training    spec `{spec_name}`, seed {}, {} iterations",
        meta.seed, meta.iterations
    );
    for (k, v) in &meta.notes {
        println!("  {k:<11} {v}");
    }
    if *json {
        println!(
            "{}",
            json!({
                "file": file.display().to_string(),
                "bytes": bytes,
                "layers": meta.architecture.sizes(),
                "dueling": meta.architecture.dueling,
                "parameters": weights.flat().len(),
                "actions": meta.actions,
                "observation": meta.observation,
                "training_spec": spec_name,
                "seed": meta.seed,
                "iterations": meta.iterations,
                "notes": meta.notes,
            })
        );
    }
    Ok(())
}
