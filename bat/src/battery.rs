//! A battery of the bat: many episodes of one experiment with one arbiter, on all cores,
//! labelled by the experiment's protocol (docs/reference-model.md §5.8), through the
//! framework's battery runner ([`brooks::battery`]).

use crate::assembly::{ArbiterChoice, Bat, BatArbiter};
use crate::BatError;
use brooks::battery::{run_battery_batched, BatteryConfig, BatteryReport, Labeller};
use brooks::{AssemblyError, BinauralEnvelope};
use brooks_arbiters::{Disagreements, Shadowed};
use brooks_behaviors::EchoCues;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::ExperimentSpec;
use brooks_worlds::outcome::ForagingEpisode;
use std::sync::Arc;

/// A battery's results under the foraging protocol.
pub type ForagingReport = BatteryReport<ForagingEpisode>;

/// A battery's results as `brooks run --json` prints them and `brooks.run_battery` (Python)
/// returns them: the experiment, the kept episodes, the label rates and the loops' shares.
pub fn summary(spec: &ExperimentSpec, report: &ForagingReport) -> serde_json::Value {
    let shares: std::collections::BTreeMap<String, f64> = report.loop_shares().into_iter().collect();
    serde_json::json!({
        "experiment": spec.name,
        "episodes": report.episodes.len(),
        "rates": brooks_worlds::outcome::ForagingRates::rates(report),
        "loop_shares": shares,
    })
}

impl Bat {
    /// A battery config for `spec`: `episodes` episodes from `seed`, named after the
    /// experiment, with its step cap, its loop endings, and whether its protocol discards.
    pub fn battery_config(&self, spec: &ExperimentSpec, episodes: u64, seed: u64) -> BatteryConfig {
        let mut config = BatteryConfig::new(episodes, seed);
        config.name = spec.name.clone();
        config.rules = spec.run.rules();
        config.discards = spec.protocol.discards();
        config
    }

    /// Fly `spec` with `choice` for `config.episodes` episodes.
    pub fn battery(
        &self,
        spec: &ExperimentSpec,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        config: &BatteryConfig,
    ) -> Result<ForagingReport, BatError> {
        self.battery_with_progress(spec, bank, choice, config, &|_| {})
    }

    /// [`Bat::battery`], calling `progress` with the number of kept episodes as they accrue.
    pub fn battery_with_progress(
        &self,
        spec: &ExperimentSpec,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        config: &BatteryConfig,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<ForagingReport, BatError> {
        let labeller = self.labeller(spec)?;
        self.battery_labelled(spec, bank, choice, config, || labeller.clone(), progress)
    }

    /// [`Bat::battery`], asking each of `shadows` on every step what it would have chosen:
    /// the report (the driver's episodes, as it flies them alone), and how often each shadow
    /// chose otherwise.
    pub fn battery_shadowed(
        &self,
        spec: &ExperimentSpec,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        shadows: &[ArbiterChoice],
        config: &BatteryConfig,
    ) -> Result<(ForagingReport, Arc<Disagreements>), BatError> {
        let labeller = self.labeller(spec)?;
        let world = self.world_of(spec)?;
        let counts = Disagreements::new(shadows.len());
        let build = || -> Result<BatArbiter, AssemblyError> {
            let others = shadows
                .iter()
                .map(|s| s.build(&self.arbiters))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(Shadowed::around(choice.build(&self.arbiters)?, others, &counts))
        };
        // Assemble one agent first, so that an error names the spec and its key.
        self.agent(spec, build()?)?;
        let report = run_battery_batched(
            || self.echo_vr(spec, &world, bank.clone()),
            || self.battery_agent(spec, build()?),
            || labeller.clone(),
            config,
            &|_| {},
        )?;
        Ok((report, counts))
    }

    /// Fly `spec` with `choice`, labelling every episode with a labeller of the caller's
    /// (one per thread, from `make_labeller`): a task with outcomes of its own runs on the
    /// bat's assembly and the framework's runner, keeping what its labeller keeps.
    pub fn battery_labelled<L>(
        &self,
        spec: &ExperimentSpec,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        config: &BatteryConfig,
        make_labeller: impl Fn() -> L + Sync,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<BatteryReport<L::Outcome>, BatError>
    where
        L: Labeller<BinauralEnvelope, EchoCues, EchoInfo>,
    {
        let world = self.world_of(spec)?;
        // Assemble one agent first, so that an error names the spec and its key.
        self.agent(spec, choice.build(&self.arbiters)?)?;
        // Episodes side by side, `config.lanes` per thread, their echoes through the
        // cochlea together: the report of one at a time, sooner.
        Ok(run_battery_batched(
            || self.echo_vr(spec, &world, bank.clone()),
            || self.agent_for_battery(spec, choice),
            make_labeller,
            config,
            progress,
        )?)
    }
}
