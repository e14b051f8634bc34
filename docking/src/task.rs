//! Nectar docking as a task of `brooks-tasks` (`docking`): what every tool — `brooks run`,
//! `compare`, `train`, `replay`, `view` — flies it through.

use crate::assembly::{ArbiterChoice, NectarBat, DEFAULT_POLICY};
use crate::labeller::{DockingLabeller, LABELS};
use crate::training::{observation, DockingCurriculumEnv};
use crate::DockingError;
use brooks::battery::Verdict;
use brooks::trace::read::RecordedEpisode;
use brooks_bat::task::open_bank;
use brooks_bat::training::Schedule;
use brooks_bat::training_run::run_training;
use brooks_bat::PolicySource;
use brooks_sen::train::Observer;
use brooks_tasks::driver::{bench_figures, replay_episode, time_env};
use brooks_tasks::report::{label_rates, labelled};
use brooks_tasks::{
    ArbiterRequest, BatteryRequest, BenchFigures, BenchRequest, OutcomeLabel, Part, PerceptChannel, ReplayRequest,
    Replayed, RunLabel, Task, TaskError, TaskReport, TrainRequest, Trained,
};
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::{ExperimentSpec, World};
use std::sync::{Arc, OnceLock};

/// The name docking experiments give their task (`[agent] task = "docking"`).
pub const TASK: &str = "docking";

/// The arbiter a docking battery flies when neither the command line nor the experiment
/// names one: the graded hand-coded one.
pub const DEFAULT_ARBITER: &str = "utility";

impl From<DockingError> for TaskError {
    fn from(e: DockingError) -> Self {
        TaskError::task(e)
    }
}

/// The nectar bat: find a flower by its echo among plants, slow down and dock at its opening.
/// Its parts (and the flower templates) are assembled on first use.
#[derive(Default)]
pub struct DockingTask {
    nectar: OnceLock<Result<NectarBat, String>>,
}

impl DockingTask {
    pub fn new() -> Self {
        Self::default()
    }

    /// The nectar bat's parts, assembled once.
    pub fn nectar(&self) -> Result<&NectarBat, TaskError> {
        self.nectar
            .get_or_init(|| NectarBat::new().map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| TaskError::Invalid(format!("the nectar bat cannot be assembled: {e}")))
    }

    /// The arbiter of `request` for `spec`: its name, else the experiment's `agent.arbiter`,
    /// else `sen` for a policy and [`DEFAULT_ARBITER`] without.
    pub fn choose(&self, spec: &ExperimentSpec, request: &ArbiterRequest) -> Result<ArbiterChoice, TaskError> {
        let policy = request.policy.as_deref().map(|p| match p.parse::<PolicySource>() {
            Ok(source) => source,
            Err(never) => match never {},
        });
        let name = match (request.name.as_deref().or(spec.agent.arbiter.as_deref()), &policy) {
            (Some(name), _) => name,
            (None, Some(_)) => "sen",
            (None, None) => DEFAULT_ARBITER,
        };
        if policy.is_some() && name != "sen" {
            return Err(TaskError::Invalid(format!(
                "a policy flies the SEN; it cannot be combined with arbiter `{name}`"
            )));
        }
        Ok(self.nectar()?.choose(name, policy.as_ref())?)
    }
}

/// A request's run label with what this task resolved: its name, the arbiter and the policy.
fn run_label(label: &RunLabel, choice: &ArbiterChoice) -> String {
    RunLabel {
        task: Some(TASK.to_string()),
        arbiter: choice.name().to_string(),
        policy: choice.policy_origin().map(String::from),
        policy_hash: choice.policy_hash().map(String::from),
        ..label.clone()
    }
    .to_label()
}

fn labels() -> Vec<String> {
    LABELS.map(String::from).into()
}

impl Task for DockingTask {
    fn name(&self) -> &str {
        TASK
    }

    fn description(&self) -> &str {
        "nectar docking: find a flower by its echo among plants, slow down and dock at its opening"
    }

    fn outcomes(&self) -> Vec<OutcomeLabel> {
        LABELS
            .iter()
            .map(|l| match *l {
                crate::labeller::DOCKED => OutcomeLabel::success(l),
                _ => OutcomeLabel::failure(l),
            })
            .collect()
    }

    fn loops(&self) -> Vec<Part> {
        self.nectar().map(|n| Part::all_of(&n.loops)).unwrap_or_default()
    }

    fn arbiters(&self) -> Vec<Part> {
        self.nectar().map(|n| Part::all_of(&n.arbiters)).unwrap_or_default()
    }

    fn cues(&self) -> Vec<Part> {
        vec![Part::new(
            crate::assembly::CUES,
            "echo onset, IID and how flower-like the first echo's spectrum is",
        )]
    }

    fn arenas(&self) -> Vec<String> {
        self.nectar()
            .map(|n| n.catalog.arenas.names().map(String::from).collect())
            .unwrap_or_default()
    }

    fn labellers(&self) -> Vec<String> {
        vec![crate::assembly::LABELLER.to_string()]
    }

    fn compared_arbiters(&self) -> Vec<String> {
        ["utility", "subsumption", "sen", "random"].map(String::from).into()
    }

    fn classes(&self) -> Result<Arc<ClassRegistry>, TaskError> {
        Ok(self.nectar()?.catalog.classes.clone())
    }

    fn percept_channels(&self) -> Vec<PerceptChannel> {
        vec![
            PerceptChannel {
                name: "envelope".into(),
                pointer: "/envelope".into(),
                description: "the cochlear envelope of the left and right ear, 50 bins each".into(),
            },
            PerceptChannel {
                name: "spectrum".into(),
                pointer: "/spectrum/power".into(),
                description: "the first echo's power per band bin, both ears summed".into(),
            },
        ]
    }

    fn default_policy(&self) -> Option<String> {
        Some(DEFAULT_POLICY.to_string())
    }

    fn check(&self, spec: &ExperimentSpec) -> Result<(), TaskError> {
        self.nectar()?.check(spec)?;
        Ok(())
    }

    fn world(&self, spec: &ExperimentSpec) -> Result<World, TaskError> {
        Ok(self.nectar()?.world_of(spec)?)
    }

    fn battery(&self, spec: &ExperimentSpec, request: &BatteryRequest) -> Result<TaskReport, TaskError> {
        request.check()?;
        let nectar = self.nectar()?;
        let choice = self.choose(spec, &request.arbiter)?;
        let shadows = request
            .shadows
            .iter()
            .map(|a| self.choose(spec, a))
            .collect::<Result<Vec<_>, _>>()?;
        let bank = open_bank(&request.bank, &nectar.catalog.classes)?;
        let mut config = nectar.battery_config(spec, request.episodes, request.seed);
        request.trace_into(&mut config);
        if let Some(label) = &request.label {
            config.label = run_label(label, &choice);
        }
        let (report, counts) = nectar.battery_shadowed(spec, bank, &choice, &shadows, &config)?;
        let rates = label_rates(&report, &labels());
        let shares: std::collections::BTreeMap<String, f64> = report.loop_shares().into_iter().collect();
        let summary = serde_json::json!({
            "experiment": spec.name,
            "task": TASK,
            "episodes": report.episodes.len(),
            "rates": rates.iter().map(|r| (r.key.clone(), r.value)).collect::<std::collections::BTreeMap<_, _>>(),
            "loop_shares": shares,
        });
        Ok(TaskReport {
            arbiter: choice.name().to_string(),
            policy: choice.policy_origin().map(String::from),
            rates,
            summary,
            disagreements: (0..shadows.len()).map(|i| counts.share(i)).collect(),
            report: labelled(report),
        })
    }

    fn replay(&self, spec: &ExperimentSpec, request: &ReplayRequest) -> Result<Replayed, TaskError> {
        let nectar = self.nectar()?;
        nectar.check(spec)?;
        let bank = open_bank(&request.bank, &nectar.catalog.classes)?;
        let choice = self.choose(spec, &request.arbiter)?;
        let arbiter = nectar.arbiter_of(&choice)?;
        let mut agent = nectar.agent(spec, arbiter)?;
        let mut world = nectar.echo_vr(spec, &nectar.world_of(spec)?, bank);
        let lines = replay_episode(&mut agent, &mut world, &spec.run.rules(), request).map_err(TaskError::task)?;
        Ok(Replayed {
            lines,
            policy_hash: choice.policy_hash().map(String::from),
        })
    }

    fn label_recorded(
        &self,
        spec: &ExperimentSpec,
        path: &str,
        episode: &RecordedEpisode,
    ) -> Result<Verdict<String>, TaskError> {
        let rules = self.nectar()?.check(spec)?;
        let mut labeller = DockingLabeller::new(rules);
        Ok(
            match episode
                .label::<EchoInfo, _>(path, &mut labeller)
                .map_err(TaskError::task)?
            {
                Verdict::Keep(outcome) => Verdict::Keep(brooks::battery::EpisodeOutcome::label(&outcome).to_string()),
                Verdict::Discard => Verdict::Discard,
            },
        )
    }

    fn train(&self, request: &TrainRequest, observer: &mut dyn Observer) -> Result<Trained, TaskError> {
        let schedule = Schedule::load(&request.schedule)?;
        let nectar = self.nectar()?;
        let bank = open_bank(&request.bank, &nectar.catalog.classes)?;
        // The schedule's `dqn.envs` to collect from, and one more (the last) to evaluate on.
        let mut envs = Vec::with_capacity(schedule.spec.dqn.envs + 1);
        for _ in 0..=schedule.spec.dqn.envs {
            envs.push(DockingCurriculumEnv::new(nectar, &schedule.phases, bank.clone())?);
        }
        let described = observation(&nectar.blank_percept());
        let eval_env = envs
            .pop()
            .ok_or_else(|| TaskError::Invalid("no evaluation environment".into()))?;
        Ok(match envs.len() {
            1 => {
                let env = envs
                    .pop()
                    .ok_or_else(|| TaskError::Invalid("no training environment".into()))?;
                run_training(request, &schedule, env, eval_env, described, observer)?
            }
            // The nectar bat's environments step one after the other.
            _ => run_training(request, &schedule, envs, eval_env, described, observer)?,
        })
    }

    fn bench_env(&self, spec: &ExperimentSpec, request: &BenchRequest) -> Result<BenchFigures, TaskError> {
        let nectar = self.nectar()?;
        let bank = open_bank(&request.bank, &nectar.catalog.classes)?;
        bank.warm().map_err(TaskError::task)?;
        let mut env = DockingCurriculumEnv::new(nectar, std::slice::from_ref(spec), bank.clone())?;
        let timing = time_env(&mut env, spec.agent.loops.len(), request).map_err(TaskError::task)?;
        Ok(bench_figures(timing, bank.cached_bytes()))
    }
}
