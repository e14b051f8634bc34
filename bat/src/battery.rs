//! A battery of the bat: many episodes of one experiment with one arbiter, on all cores,
//! labelled by the experiment's protocol (docs/reference-model.md §5.8).

use crate::assembly::{self, ArbiterChoice, ArbiterRegistry};
use crate::BatError;
use brooks_worlds::battery::{run_battery_with_progress, BatteryConfig, BatteryReport};
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::experiment::ExperimentSpec;
use std::sync::Arc;

/// Fly `spec` with `choice` (from `registry`) for `config.episodes` episodes.
pub fn run(
    spec: &ExperimentSpec,
    bank: Arc<EchoBank>,
    registry: &ArbiterRegistry,
    choice: &ArbiterChoice,
    config: &BatteryConfig,
) -> Result<BatteryReport, BatError> {
    run_with_progress(spec, bank, registry, choice, config, &|_| {})
}

/// [`run`], calling `progress` with the number of kept episodes as they accrue.
pub fn run_with_progress(
    spec: &ExperimentSpec,
    bank: Arc<EchoBank>,
    registry: &ArbiterRegistry,
    choice: &ArbiterChoice,
    config: &BatteryConfig,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<BatteryReport, BatError> {
    Ok(run_battery_with_progress(
        spec,
        || assembly::world(spec, bank.clone()),
        || assembly::agent(spec, choice.build(registry)?),
        config,
        progress,
    )?)
}
