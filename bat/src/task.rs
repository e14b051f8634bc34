//! The reference bat as a task of `brooks-tasks` (`foraging`): what every tool — `brooks run`,
//! `compare`, `train`, `replay`, `view` — flies it through.

use crate::assembly::{ArbiterChoice, Bat};
use crate::bank::BankSpec;
use crate::policy::{self, PolicySource};
use crate::training::{BatchCurriculumEnv, CurriculumEnv, Schedule};
use crate::training_run::run_training;
use crate::BatError;
use brooks::battery::Verdict;
use brooks::trace::read::RecordedEpisode;
use brooks_sen::train::Observer;
use brooks_tasks::driver::{bench_figures, replay_episode, time_env};
use brooks_tasks::report::{labelled, Rate};
use brooks_tasks::{
    ArbiterRequest, BankRequest, BatteryRequest, BenchFigures, BenchRequest, OutcomeLabel, Part, PerceptChannel,
    ReplayRequest, Replayed, RunLabel, Task, TaskError, TaskReport, TrainRequest, Trained,
};
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::{ExperimentSpec, World};
use brooks_worlds::outcome::{ForagingRates, Label};
use std::sync::{Arc, OnceLock};

/// The name experiments give the reference bat's task (the default of the `brooks` command).
pub const TASK: &str = "foraging";

impl From<BatError> for TaskError {
    fn from(e: BatError) -> Self {
        TaskError::task(e)
    }
}

/// The echo bank a request names, opened for `classes`.
pub fn open_bank(request: &BankRequest, classes: &Arc<ClassRegistry>) -> Result<Arc<EchoBank>, TaskError> {
    let spec: BankSpec = request.bank.parse().map_err(TaskError::task)?;
    Ok(spec.open(classes, request.seed)?)
}

/// The policy source a request names (`builtin:sen-default` or a path).
fn policy_source(policy: Option<&str>) -> Option<PolicySource> {
    policy.map(|p| {
        p.parse()
            .unwrap_or_else(|never: std::convert::Infallible| match never {})
    })
}

/// A request's run label with what this task resolved: its name, the arbiter and the policy.
fn run_label(task: &str, label: &RunLabel, choice: &ArbiterChoice) -> String {
    RunLabel {
        task: Some(task.to_string()),
        arbiter: choice.name().to_string(),
        policy: choice.policy().map(|p| p.source.to_string()),
        policy_hash: choice.policy().map(|p| p.hash.clone()),
        ..label.clone()
    }
    .to_label()
}

/// What assembles a foraging task's bat.
type MakeBat = Box<dyn Fn() -> Result<Bat, BatError> + Send + Sync>;

/// The reference bat of Nguyen & Vanderelst (SSCI 2022): foraging in EchoVR with the avoid and
/// approach loops; or, through [`ForagingTask::of_bat`], a foraging task of one's own on a bat
/// of one's own. Its parts are assembled on first use.
pub struct ForagingTask {
    name: String,
    description: String,
    make: MakeBat,
    bat: OnceLock<Result<Bat, String>>,
}

impl Default for ForagingTask {
    fn default() -> Self {
        Self::new()
    }
}

impl ForagingTask {
    /// The reference bat's task, `foraging`.
    pub fn new() -> Self {
        Self::of_bat(
            TASK,
            "the reference bat (Nguyen & Vanderelst, SSCI 2022): forage in EchoVR with avoid and approach",
            Bat::reference,
        )
    }

    /// A foraging task called `name`: the reference protocol, labels and training, flown by the
    /// bat `make` assembles (its own classes, loops, arbiters, and a world hook, say a prey
    /// that moves). Every tool serves it as it serves `foraging`. Its default policy is the
    /// reference SEN's, which flies `avoid` and `approach`: a bat of other loops gives its
    /// own with `--policy`.
    pub fn of_bat(
        name: &str,
        description: &str,
        make: impl Fn() -> Result<Bat, BatError> + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.to_string(),
            description: description.to_string(),
            make: Box::new(make),
            bat: OnceLock::new(),
        }
    }

    /// The bat's parts, assembled once.
    pub fn bat(&self) -> Result<&Bat, TaskError> {
        self.bat
            .get_or_init(|| (self.make)().map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| TaskError::Invalid(format!("the bat of task `{}` cannot be assembled: {e}", self.name)))
    }

    /// The arbiter of `request` for `spec` (its `agent.arbiter` when the request names none).
    pub fn choose(&self, spec: &ExperimentSpec, request: &ArbiterRequest) -> Result<ArbiterChoice, TaskError> {
        let bat = self.bat()?;
        let name = request.name.as_deref().or(spec.agent.arbiter.as_deref());
        let policy = policy_source(request.policy.as_deref());
        Ok(ArbiterChoice::new(&bat.arbiters, name, policy.as_ref())?)
    }
}

/// The rates of a foraging battery: each label (strict), both kinds of collision together,
/// and relaxed success (none in a trap).
fn foraging_rates(spec: &ExperimentSpec, report: &crate::battery::ForagingReport) -> Result<Vec<Rate>, TaskError> {
    let rates = report.rates();
    let mut rows: Vec<Rate> = Label::ALL.iter().map(|l| Rate::new(l.name(), rates.of(*l))).collect();
    rows.push(Rate {
        note: "both kinds".into(),
        ..Rate::new("collision", rates.collision)
    });
    let Some(labels) = &spec.protocol.labels else {
        return Err(TaskError::Key {
            origin: spec.origin.clone(),
            key: "protocol.labels".into(),
            reason: "the foraging protocol needs its label thresholds".into(),
        });
    };
    rows.push(if labels.trap {
        Rate {
            key: "relaxed_success".into(),
            value: None,
            note: "trap: no success".into(),
        }
    } else {
        Rate {
            note: format!(
                "food contact within {}°, as the paper counts by our reading",
                labels.relaxed_cone_deg
            ),
            ..Rate::new("relaxed_success", rates.relaxed_success)
        }
    });
    Ok(rows)
}

impl Task for ForagingTask {
    fn name(&self) -> &str {
        &self.name
    }

    fn description(&self) -> &str {
        &self.description
    }

    fn outcomes(&self) -> Vec<OutcomeLabel> {
        Label::ALL
            .iter()
            .map(|l| match l {
                Label::Success => OutcomeLabel::success(l.name()),
                _ => OutcomeLabel::failure(l.name()),
            })
            .collect()
    }

    fn table_columns(&self) -> Vec<String> {
        ["success", "relaxed_success", "collision", "miss", "bail", "wrong_way"]
            .map(String::from)
            .into()
    }

    fn loops(&self) -> Vec<Part> {
        self.bat().map(|b| Part::all_of(&b.loops)).unwrap_or_default()
    }

    fn arbiters(&self) -> Vec<Part> {
        self.bat().map(|b| Part::all_of(&b.arbiters)).unwrap_or_default()
    }

    fn cues(&self) -> Vec<Part> {
        self.bat().map(|b| Part::all_of(&b.cues)).unwrap_or_default()
    }

    fn arenas(&self) -> Vec<String> {
        self.bat()
            .map(|b| b.catalog.arenas.names().map(String::from).collect())
            .unwrap_or_default()
    }

    fn labellers(&self) -> Vec<String> {
        vec!["foraging".to_string()]
    }

    /// The reference comparison, less what this task's bat does not register (a bat of one's
    /// own may drop or rename arbiters; `--arbiters` names any of its own).
    fn compared_arbiters(&self) -> Vec<String> {
        ["sen", "rule", "oracle", "priority", "fixed:avoid", "random"]
            .into_iter()
            .filter(|n| self.bat().is_ok_and(|b| b.arbiters.contains(n)))
            .map(String::from)
            .collect()
    }

    fn takes_policy(&self, name: &str) -> bool {
        ArbiterChoice::takes_policy(name)
    }

    fn classes(&self) -> Result<Arc<ClassRegistry>, TaskError> {
        Ok(self.bat()?.catalog.classes.clone())
    }

    fn percept_channels(&self) -> Vec<PerceptChannel> {
        vec![PerceptChannel {
            name: "envelope".into(),
            pointer: String::new(),
            description: "the cochlear envelope of the left and right ear, 50 bins each".into(),
        }]
    }

    fn default_policy(&self) -> Option<String> {
        Some(PolicySource::Default.to_string())
    }

    fn check(&self, spec: &ExperimentSpec) -> Result<(), TaskError> {
        let bat = self.bat()?;
        if !bat.cues.contains(&spec.agent.cues) {
            return Err(TaskError::Key {
                origin: spec.origin.clone(),
                key: "agent.cues".into(),
                reason: format!(
                    "task `{}` has no cue extractor `{}` (its cues: {}); does the experiment name its task with `{}`?",
                    self.name,
                    spec.agent.cues,
                    bat.cues.names().collect::<Vec<_>>().join(", "),
                    brooks_tasks::TASK_KEY
                ),
            });
        }
        bat.labeller(spec)?;
        Ok(())
    }

    fn world(&self, spec: &ExperimentSpec) -> Result<World, TaskError> {
        Ok(self.bat()?.world_of(spec)?)
    }

    fn battery(&self, spec: &ExperimentSpec, request: &BatteryRequest) -> Result<TaskReport, TaskError> {
        request.check()?;
        let bat = self.bat()?;
        let choice = self.choose(spec, &request.arbiter)?;
        let shadows = request
            .shadows
            .iter()
            .map(|a| self.choose(spec, a))
            .collect::<Result<Vec<_>, _>>()?;
        let bank = open_bank(&request.bank, &bat.catalog.classes)?;
        let mut config = bat.battery_config(spec, request.episodes, request.seed);
        request.trace_into(&mut config);
        if let Some(label) = &request.label {
            config.label = run_label(&self.name, label, &choice);
        }
        let (report, counts) = bat.battery_shadowed(spec, bank, &choice, &shadows, &config)?;
        Ok(TaskReport {
            arbiter: choice.name().to_string(),
            policy: choice.policy().map(|p| p.source.to_string()),
            rates: foraging_rates(spec, &report)?,
            summary: crate::battery::summary(spec, &report),
            disagreements: (0..shadows.len()).map(|i| counts.share(i)).collect(),
            report: labelled(report),
        })
    }

    fn replay(&self, spec: &ExperimentSpec, request: &ReplayRequest) -> Result<Replayed, TaskError> {
        let bat = self.bat()?;
        let bank = open_bank(&request.bank, &bat.catalog.classes)?;
        let choice = self.choose(spec, &request.arbiter)?;
        let mut agent = bat.agent(spec, choice.build(&bat.arbiters).map_err(BatError::from)?)?;
        let mut world = bat.echo_vr(spec, &bat.world_of(spec)?, bank);
        let lines = replay_episode(&mut agent, &mut world, &spec.run.rules(), request).map_err(TaskError::task)?;
        Ok(Replayed {
            lines,
            policy_hash: choice.policy().map(|p| p.hash.clone()),
        })
    }

    fn label_recorded(
        &self,
        spec: &ExperimentSpec,
        path: &str,
        episode: &RecordedEpisode,
    ) -> Result<Verdict<String>, TaskError> {
        let mut labeller = self.bat()?.labeller(spec)?;
        Ok(
            match episode
                .label::<EchoInfo, _>(path, &mut labeller)
                .map_err(TaskError::task)?
            {
                Verdict::Keep(outcome) => Verdict::Keep(outcome.outcome.label.name().to_string()),
                Verdict::Discard => Verdict::Discard,
            },
        )
    }

    fn train(&self, request: &TrainRequest, observer: &mut dyn Observer) -> Result<Trained, TaskError> {
        let schedule = Schedule::load(&request.schedule)?;
        let bat = self.bat()?;
        let bank = open_bank(&request.bank, &bat.catalog.classes)?;
        bank.warm().map_err(TaskError::task)?;
        let eval_env = CurriculumEnv::new(bat, &schedule.phases, bank.clone())?;
        let observation = policy::observation();
        Ok(match schedule.spec.dqn.envs {
            1 => {
                let env = CurriculumEnv::new(bat, &schedule.phases, bank)?;
                run_training(request, &schedule, env, eval_env, observation, observer)?
            }
            // The bat's environments step together, their echoes sensed in one cochlea call.
            n => {
                let envs = BatchCurriculumEnv::new(bat, &schedule.phases, bank, n)?;
                run_training(request, &schedule, envs, eval_env, observation, observer)?
            }
        })
    }

    fn bench_env(&self, spec: &ExperimentSpec, request: &BenchRequest) -> Result<BenchFigures, TaskError> {
        let bat = self.bat()?;
        let bank = open_bank(&request.bank, &bat.catalog.classes)?;
        bank.warm().map_err(TaskError::task)?;
        let mut env = bat.training_env(spec, bank.clone())?;
        let timing = time_env(&mut env, spec.agent.loops.len(), request).map_err(TaskError::task)?;
        Ok(bench_figures(timing, bank.cached_bytes()))
    }
}
