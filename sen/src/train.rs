//! The faithful DQN trainer of the SEN (docs/reference-model.md §6), in one place and in the order it
//! runs, after CleanRL's `dqn.py`: seeding, buffer, warm-up, the loop (act ε-greedily, store,
//! sample, TD target, gradient step, target update), evaluation and early stop, checkpoints.
//!
//! Faithful defaults: ε = 0.8 constant; uniform replay of 500,000; 1000 random warm-up steps;
//! batch 1024; Adam 1e-4 (0.9, 0.999, 1e-7); γ = 0.999; squared TD error; target copied after
//! every step; one environment step and one gradient step per iteration; an extra iteration
//! for each reset; time-outs end the bootstrap. Options (ε decay, Huber, target period and τ,
//! batch size, Double DQN, dueling head, N environments per iteration) are named fields of
//! the spec. The environments are a [`VecCurriculum`]: one [`Curriculum`] in the faithful
//! run, several stepped together with `dqn.envs`.

use crate::checkpoint::{self, EpisodeProgress, TrainerState};
use crate::config::TrainingSpec;
use crate::network::{Backend, Net};
use crate::replay::{self, Batch, Replay};
use brooks::{EnvError, Environment, Features, SeedTree};
use rand::Rng as _;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TrainError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] checkpoint::CheckpointError),
    #[error("{0}")]
    Resume(String),
    #[error("the training spec collects from {spec} environments (dqn.envs), the run was given {given}")]
    Envs { spec: usize, given: usize },
}

/// An environment the trainer can move through the curriculum.
///
/// A corridor of cells whose food lies 2 cells farther each phase (action 1 steps right, 0 left):
///
/// ```
/// use brooks::{EnvError, Environment, Transition};
/// use brooks_sen::train::Curriculum;
///
/// #[derive(Default)]
/// struct Corridor {
///     cell: usize,
///     food: usize,
///     /// `None` before the first reset; `Some(true)` while an episode runs (no time limit).
///     running: Option<bool>,
/// }
///
/// impl Environment for Corridor {
///     type Observation = usize;
///     type Action = usize;
///     type Info = ();
///     fn reset(&mut self, _seed: u64) -> Result<(&usize, ()), EnvError> {
///         (self.cell, self.running) = (0, Some(true));
///         Ok((&self.cell, ()))
///     }
///     fn step(&mut self, action: &usize) -> Result<Transition<'_, usize, ()>, EnvError> {
///         match self.running {
///             None => return Err(EnvError::NotReset),
///             Some(false) => return Err(EnvError::EpisodeOver),
///             Some(true) => {}
///         }
///         self.cell = if *action == 1 { self.cell + 1 } else { self.cell.saturating_sub(1) };
///         let terminated = self.cell == self.food;
///         self.running = Some(!terminated);
///         let reward = if terminated { 1.0 } else { 0.0 };
///         Ok(Transition { observation: &self.cell, reward, terminated, truncated: false, info: () })
///     }
///     fn observation(&self) -> &usize {
///         &self.cell
///     }
/// }
///
/// impl Curriculum for Corridor {
///     fn set_phase(&mut self, phase: usize) {
///         self.food = 2 + 2 * phase;
///     }
/// }
///
/// # fn main() -> Result<(), EnvError> {
/// let mut world = Corridor::default();
/// world.set_phase(0);
/// world.reset(1)?;
/// world.step(&1)?;
/// world.set_phase(1); // in the middle of the episode: the food moves now, to cell 4
/// assert!(!world.step(&1)?.terminated); // cell 2 was the food of phase 0
/// world.step(&1)?;
/// assert!(world.step(&1)?.terminated);
/// # Ok(())
/// # }
/// ```
pub trait Curriculum: Environment<Action = usize> {
    /// Switch to phase `phase`'s task. Takes effect immediately (the reference switches in
    /// the middle of an episode, with no forced reset); start poses apply from the next reset.
    fn set_phase(&mut self, phase: usize);
}

/// What one environment's step gave the trainer: a [`brooks::Transition`] without its
/// observation (read with [`VecCurriculum::observation_of`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outcome {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
}

/// The environments a run collects from (`dqn.envs` of them), driven from outside as
/// Gymnasium's vector environments are: the trainer says, environment by environment, when
/// to reset (with which seed) and which action to take, so that the seeds and the autoreset
/// rule stay the trainer's. Environment `i` must give the bits that a [`Curriculum`]
/// stepped alone gives for the same phases, seeds and actions; an implementation is free to
/// step them together (the bat's steps its environments' echoes through one cochlea call).
///
/// Every [`Curriculum`] is a set of one: the faithful run.
pub trait VecCurriculum: Send {
    type Observation: Features + ?Sized;
    /// Environments in the set (at least 1).
    fn num_envs(&self) -> usize;
    /// Move environment `env` to phase `phase` ([`Curriculum::set_phase`]).
    fn set_phase_of(&mut self, env: usize, phase: usize);
    /// Reset environment `env` with `seed`; its first observation.
    fn reset_env(&mut self, env: usize, seed: u64) -> Result<&Self::Observation, EnvError>;
    /// Step each environment `i` whose `actions[i]` is `Some`, writing what the step gave to
    /// `outcomes[i]`; the others neither step nor change their outcome. On an error, which
    /// environments stepped is unspecified (the run stops).
    fn step_envs(&mut self, actions: &[Option<usize>], outcomes: &mut [Outcome]) -> Result<(), EnvError>;
    /// Environment `env`'s observation since its last reset or step.
    fn observation_of(&self, env: usize) -> &Self::Observation;
}

impl<E> VecCurriculum for E
where
    E: Curriculum + Send,
    E::Observation: Features,
{
    type Observation = E::Observation;

    fn num_envs(&self) -> usize {
        1
    }
    fn set_phase_of(&mut self, _env: usize, phase: usize) {
        self.set_phase(phase);
    }
    fn reset_env(&mut self, _env: usize, seed: u64) -> Result<&E::Observation, EnvError> {
        Ok(self.reset(seed)?.0)
    }
    fn step_envs(&mut self, actions: &[Option<usize>], outcomes: &mut [Outcome]) -> Result<(), EnvError> {
        if let (Some(Some(action)), Some(outcome)) = (actions.first(), outcomes.first_mut()) {
            let t = self.step(action)?;
            *outcome = Outcome {
                reward: t.reward,
                terminated: t.terminated,
                truncated: t.truncated,
            };
        }
        Ok(())
    }
    fn observation_of(&self, _env: usize) -> &E::Observation {
        self.observation()
    }
}

/// Environments stepped one after the other: any [`Curriculum`] collected from N times
/// (the bat's [`VecCurriculum`] steps its environments together instead, for speed).
impl<E> VecCurriculum for Vec<E>
where
    E: Curriculum + Send,
    E::Observation: Features,
{
    type Observation = E::Observation;

    fn num_envs(&self) -> usize {
        self.len()
    }
    fn set_phase_of(&mut self, env: usize, phase: usize) {
        if let Some(e) = self.get_mut(env) {
            e.set_phase(phase);
        }
    }
    fn reset_env(&mut self, env: usize, seed: u64) -> Result<&E::Observation, EnvError> {
        let e = self
            .get_mut(env)
            .ok_or_else(|| EnvError::InvalidAction(format!("no environment {env}")))?;
        Ok(e.reset(seed)?.0)
    }
    fn step_envs(&mut self, actions: &[Option<usize>], outcomes: &mut [Outcome]) -> Result<(), EnvError> {
        for ((env, action), outcome) in self.iter_mut().zip(actions).zip(outcomes) {
            if let Some(action) = action {
                env.step_envs(std::slice::from_ref(&Some(*action)), std::slice::from_mut(outcome))?;
            }
        }
        Ok(())
    }
    fn observation_of(&self, env: usize) -> &E::Observation {
        // Never empty in a run (the trainer refuses a set of 0); past its end, the last one's.
        self[env.min(self.len().saturating_sub(1))].observation()
    }
}

/// One evaluation, as the metrics log records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub iteration: u64,
    pub phase: String,
    pub average_return: f64,
    /// Average of the confirmation episodes, when the early-stop threshold was crossed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirmation: Option<f64>,
    /// Mean loss of the gradient steps since the previous evaluation.
    pub loss: f64,
    pub epsilon: f64,
    pub episodes: u64,
    pub wall_time_s: f64,
}

/// Hooks for progress display and logs (the trainer itself only uses `tracing`). `Send`,
/// because the training loop runs on a thread of rayon's pool (see [`Trainer::run`]).
///
/// An observer that keeps the trainer's progress and the iterations it was evaluated at:
///
/// ```
/// use brooks_sen::train::{Evaluation, Observer};
/// # use brooks::{EnvError, Environment, Features, SeedTree, Transition};
/// # use brooks_sen::config::TrainingSpec;
/// # use brooks_sen::native::NativeBackend;
/// # use brooks_sen::network::Weights;
/// # use brooks_sen::train::{Curriculum, Trainer};
/// # /// Five cells, one-hot; action 1 steps right; the last cell pays 1; 20 steps at most.
/// # #[derive(Default)]
/// # struct Chain { cell: usize, steps: u32, obs: Cells }
/// # #[derive(Default)]
/// # struct Cells([f32; 5]);
/// # impl Features for Cells {
/// #     fn feature_len(&self) -> usize { 5 }
/// #     fn write_features(&self, out: &mut [f32]) { out.copy_from_slice(&self.0) }
/// # }
/// # impl Chain {
/// #     fn observe(&mut self) -> &Cells {
/// #         self.obs = Cells::default();
/// #         self.obs.0[self.cell] = 1.0;
/// #         &self.obs
/// #     }
/// # }
/// # impl Environment for Chain {
/// #     type Observation = Cells;
/// #     type Action = usize;
/// #     type Info = ();
/// #     fn reset(&mut self, _seed: u64) -> Result<(&Cells, ()), EnvError> {
/// #         (self.cell, self.steps) = (0, 0);
/// #         Ok((self.observe(), ()))
/// #     }
/// #     fn step(&mut self, a: &usize) -> Result<Transition<'_, Cells, ()>, EnvError> {
/// #         self.cell = if *a == 1 { (self.cell + 1).min(4) } else { self.cell.saturating_sub(1) };
/// #         self.steps += 1;
/// #         let terminated = self.cell == 4;
/// #         let truncated = !terminated && self.steps >= 20;
/// #         let reward = if terminated { 1.0 } else { 0.0 };
/// #         Ok(Transition { observation: self.observe(), reward, terminated, truncated, info: () })
/// #     }
/// #     fn observation(&self) -> &Cells { &self.obs }
/// # }
/// # impl Curriculum for Chain {
/// #     fn set_phase(&mut self, _phase: usize) {}
/// # }
/// # const SPEC: &str = r#"
/// # name = "chain"
/// # max_iterations = 1000
/// # checkpoint_every = 1000
/// # architecture = { inputs = 5, hidden = [8], actions = 2 }
/// # [dqn]
/// # replay_capacity = 1000
/// # warmup_steps = 50
/// # batch_size = 16
/// # gamma = 0.9
/// # target_period = 1
/// # target_tau = 1.0
/// # adam = { learning_rate = 0.001, beta1 = 0.9, beta2 = 0.999, epsilon = 1e-7 }
/// # exploration = { start = 0.5, end = 0.5, decay_iterations = 0 }
/// # [evaluation]
/// # every = 100
/// # episodes = 2
/// # stop_above = 100.0
/// # confirm_episodes = 1
/// # [[phase]]
/// # name = "all"
/// # experiment = "-"
/// # "#;
///
/// #[derive(Default)]
/// struct Progress {
///     iterations: u64,
///     evaluated_at: Vec<u64>,
/// }
///
/// impl Observer for Progress {
///     fn iteration(&mut self, iteration: u64) {
///         self.iterations += 1;
///         assert_eq!(iteration, self.iterations); // the iterations done so far
///     }
///     fn evaluation(&mut self, evaluation: &Evaluation) {
///         assert!(evaluation.average_return.is_finite());
///         self.evaluated_at.push(evaluation.iteration);
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// # let spec: TrainingSpec = brooks::spec::parse(SPEC, "chain.toml")?;
/// # let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(1)), spec.dqn.adam);
/// # let mut trainer = Trainer::new(spec, SPEC.into(), 1, Chain::default(), Chain::default(), backend)?;
/// // A small DQN on a five-cell corridor, evaluated every 100 iterations.
/// let checkpoints = tempfile::tempdir()?;
/// let mut progress = Progress::default();
/// trainer.run(300, checkpoints.path(), &mut progress)?;
/// assert_eq!(progress.iterations, 300);
/// assert_eq!(progress.evaluated_at, [100, 200, 300]);
/// # Ok(())
/// # }
/// ```
pub trait Observer: Send {
    fn iteration(&mut self, _iteration: u64) {}
    fn evaluation(&mut self, _evaluation: &Evaluation) {}
}

impl Observer for () {}

/// The DQN loop. `C` is the set of environments it collects from (a [`Curriculum`] alone for
/// the faithful run), `V` the environment it evaluates the greedy policy on.
pub struct Trainer<C: VecCurriculum, B: Backend, V = C> {
    spec: TrainingSpec,
    root: SeedTree,
    envs: C,
    eval_env: V,
    backend: B,
    /// One ring per environment: an environment's steps follow one another in its ring.
    replays: Vec<Replay>,
    lanes: Vec<Lane>,
    state: TrainerState,
    /// The run's phase (the evaluation environment's), and each collecting environment's.
    phase: usize,
    env_phases: Vec<usize>,
    /// This iteration's action per environment (`None`: it resets or waits) and outcome.
    actions: Vec<Option<usize>>,
    outcomes: Vec<Outcome>,
    batch: Batch,
    targets: Vec<f32>,
    q_next: Vec<f32>,
    q_online_next: Vec<f32>,
    started: Instant,
}

/// What the loop keeps of one collecting environment between iterations.
#[derive(Clone, Debug)]
struct Lane {
    need_reset: bool,
    /// Its observation as features.
    observation: Vec<f32>,
}

/// Index of the largest value (the first on ties, as TF's argmax).
fn argmax(q: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in q.iter().enumerate() {
        if *v > q[best] {
            best = i;
        }
    }
    best
}

impl<C, B, V> Trainer<C, B, V>
where
    C: VecCurriculum,
    V: Curriculum + Send,
    V::Observation: Features,
    B: Backend,
{
    /// A fresh run collecting from `envs` (as many as the spec's `dqn.envs`) and evaluating
    /// on `eval_env`: warm-up collection happens in the first [`Trainer::run`].
    pub fn new(
        spec: TrainingSpec,
        spec_text: String,
        seed: u64,
        envs: C,
        eval_env: V,
        backend: B,
    ) -> Result<Self, TrainError> {
        let n = envs.num_envs();
        if n != spec.dqn.envs || n == 0 {
            return Err(TrainError::Envs {
                spec: spec.dqn.envs,
                given: n,
            });
        }
        let root = SeedTree::new(seed);
        let width = backend.architecture().inputs;
        let state = TrainerState {
            spec: spec_text.clone(),
            seed,
            iteration: 0,
            gradient_steps: 0,
            episodes: 0,
            evaluations: 0,
            rng: root.child("trainer").rng(),
            online: backend.weights(Net::Online),
            target: backend.weights(Net::Target),
            optimizer: backend.optimizer_state(),
            current: None,
            other_envs: vec![None; n - 1],
            stopped_at: None,
            loss_sum: 0.0,
            loss_count: 0,
            seconds: 0.0,
        };
        let lane = Lane {
            need_reset: true,
            observation: vec![0.0; width],
        };
        Ok(Self {
            replays: vec![Replay::new(spec.dqn.capacity_per_env(), width); n],
            lanes: vec![lane; n],
            spec,
            root,
            envs,
            eval_env,
            backend,
            state,
            phase: usize::MAX,
            env_phases: vec![usize::MAX; n],
            actions: vec![None; n],
            outcomes: vec![Outcome::default(); n],
            batch: Batch::default(),
            targets: Vec::new(),
            q_next: Vec::new(),
            q_online_next: Vec::new(),
            started: Instant::now(),
        })
    }

    /// Continue from a checkpoint folder. The spec must be the one the run started with.
    pub fn resume(
        spec: TrainingSpec,
        spec_text: String,
        dir: &Path,
        envs: C,
        eval_env: V,
        mut backend: B,
    ) -> Result<Self, TrainError> {
        let (state, replays) = checkpoint::load(dir)?;
        if state.spec != spec_text {
            return Err(TrainError::Resume(format!(
                "{} was written with another training spec",
                dir.display()
            )));
        }
        let expected = checkpoint::Expected {
            architecture: backend.architecture(),
            replay_capacity: spec.dqn.capacity_per_env(),
            phases: spec.phases.len(),
            envs: spec.dqn.envs,
        };
        checkpoint::check(dir, &state, &replays, expected)?;
        backend.set_weights(&state.online, &state.target);
        backend.set_optimizer_state(state.optimizer.clone());
        let mut t = Self::new(spec, spec_text, state.seed, envs, eval_env, backend)?;
        t.replays = replays;
        t.state = state;
        // Rebuild each episode under way by re-stepping it from its seed, its environment
        // alone (the others keep their phases).
        for lane in 0..t.lanes.len() {
            let Some(progress) = t.progress_of(lane).clone() else {
                continue;
            };
            // The reset must see the task it saw then (start pose, food placement).
            let reset_phase = progress.reset_phase.or(progress.steps.first().map(|s| s.1));
            let phase = reset_phase.map_or_else(|| t.spec.phase_of(t.state.iteration), usize::from);
            t.enter_phase_of(lane, phase);
            t.reset_lane(lane, progress.episode)?;
            for &(action, phase) in &progress.steps {
                t.enter_phase_of(lane, phase as usize);
                t.actions.iter_mut().for_each(|a| *a = None);
                t.actions[lane] = Some(action as usize);
                t.envs.step_envs(&t.actions, &mut t.outcomes)?;
                t.envs
                    .observation_of(lane)
                    .write_features(&mut t.lanes[lane].observation);
            }
            *t.progress_of(lane) = Some(progress);
            t.lanes[lane].need_reset = false;
        }
        let phase = t.spec.phase_of(t.state.iteration);
        t.enter_phase(phase);
        Ok(t)
    }

    pub fn iteration(&self) -> u64 {
        self.state.iteration
    }
    pub fn stopped_at(&self) -> Option<u64> {
        self.state.stopped_at
    }
    pub fn backend(&self) -> &B {
        &self.backend
    }
    /// The first environment's replay ring (the whole buffer of a faithful run).
    pub fn replay(&self) -> &Replay {
        &self.replays[0]
    }
    /// Every environment's replay ring, in order.
    pub fn replays(&self) -> &[Replay] {
        &self.replays
    }
    pub fn episodes(&self) -> u64 {
        self.state.episodes
    }
    /// Wall time of the run so far, over all sessions, s.
    pub fn seconds(&self) -> f64 {
        self.state.seconds + self.started.elapsed().as_secs_f64()
    }

    /// The episode under way in environment `lane`, as checkpoints keep it.
    fn progress_of(&mut self, lane: usize) -> &mut Option<EpisodeProgress> {
        match lane.checked_sub(1) {
            None => &mut self.state.current,
            Some(other) => &mut self.state.other_envs[other],
        }
    }

    /// Move the run, and every environment not there yet, to `phase`.
    fn enter_phase(&mut self, phase: usize) {
        if phase != self.phase {
            self.eval_env.set_phase(phase);
            self.phase = phase;
        }
        for lane in 0..self.lanes.len() {
            self.enter_phase_of(lane, phase);
        }
    }

    fn enter_phase_of(&mut self, lane: usize, phase: usize) {
        if self.env_phases[lane] != phase {
            self.envs.set_phase_of(lane, phase);
            self.env_phases[lane] = phase;
        }
    }

    /// Start episode `episode` in environment `lane` (its seed is the run's
    /// `train`/`episode` child, whichever environment plays it).
    fn reset_lane(&mut self, lane: usize, episode: u64) -> Result<(), TrainError> {
        let seed = self.root.child("train").index(episode).value();
        let observation = self.envs.reset_env(lane, seed)?;
        observation.write_features(&mut self.lanes[lane].observation);
        let reset_phase = Some(self.env_phases[lane].min(255) as u8);
        *self.progress_of(lane) = Some(EpisodeProgress {
            episode,
            reset_phase,
            steps: Vec::new(),
        });
        Ok(())
    }

    fn greedy(backend: &mut B, observation: &[f32]) -> usize {
        let mut q = [0.0f32; 16];
        let n = backend.architecture().actions.min(16);
        backend.q_values(Net::Online, observation, 1, &mut q[..n]);
        argmax(&q[..n])
    }

    /// One interaction with each environment, in order: a reset when one is due (which
    /// spends the environment's iteration when `reset_iteration` says so), otherwise an
    /// ε-greedy (or random) action; then every environment with an action steps (together),
    /// and each step is stored in that environment's ring. With one environment this is the
    /// faithful loop's interaction, draw for draw.
    fn collect(&mut self, random_policy: bool) -> Result<(), TrainError> {
        let epsilon = self.spec.dqn.exploration.epsilon(self.state.iteration);
        let n_actions = self.backend.architecture().actions;
        for lane in 0..self.lanes.len() {
            self.actions[lane] = None;
            if self.lanes[lane].need_reset {
                let episode = self.state.episodes;
                self.state.episodes += 1;
                self.reset_lane(lane, episode)?;
                self.replays[lane].start_episode(&self.lanes[lane].observation);
                self.lanes[lane].need_reset = false;
                if self.spec.dqn.reset_iteration {
                    continue;
                }
            }
            let explore = random_policy || self.state.rng.gen::<f64>() < epsilon;
            self.actions[lane] = Some(if explore {
                self.state.rng.gen_range(0..n_actions)
            } else {
                Self::greedy(&mut self.backend, &self.lanes[lane].observation)
            });
        }
        if self.actions.iter().all(Option::is_none) {
            return Ok(());
        }
        self.envs.step_envs(&self.actions, &mut self.outcomes)?;
        for lane in 0..self.lanes.len() {
            let Some(action) = self.actions[lane] else {
                continue;
            };
            let step = self.outcomes[lane];
            let over = step.terminated || step.truncated;
            let terminal = step.terminated || (step.truncated && self.spec.dqn.timeouts_terminal);
            let observation = &mut self.lanes[lane].observation;
            self.envs.observation_of(lane).write_features(observation);
            self.replays[lane].push_step(action as u8, step.reward as f32, observation, terminal, over);
            let phase = self.env_phases[lane].min(255) as u8;
            if let Some(progress) = self.progress_of(lane).as_mut() {
                progress.steps.push((action as u8, phase));
            }
            if over {
                self.lanes[lane].need_reset = true;
                *self.progress_of(lane) = None;
            }
        }
        Ok(())
    }

    /// One gradient step on a sampled batch, then the target update.
    fn learn(&mut self) {
        let d = &self.spec.dqn;
        if !replay::sample_from(&self.replays, d.batch_size, &mut self.state.rng, &mut self.batch) {
            return;
        }
        let n = self.batch.actions.len();
        let a = self.backend.architecture().actions;
        self.q_next.resize(n * a, 0.0);
        self.backend
            .q_values(Net::Target, &self.batch.next_observations, n, &mut self.q_next);
        if d.double_dqn {
            self.q_online_next.resize(n * a, 0.0);
            self.backend
                .q_values(Net::Online, &self.batch.next_observations, n, &mut self.q_online_next);
        }
        self.targets.clear();
        for i in 0..n {
            let next = &self.q_next[i * a..(i + 1) * a];
            let value = if d.double_dqn {
                next[argmax(&self.q_online_next[i * a..(i + 1) * a])]
            } else {
                next[argmax(next)]
            };
            let bootstrap = if self.batch.ends[i] {
                0.0
            } else {
                d.gamma as f32 * value
            };
            self.targets.push(self.batch.rewards[i] + bootstrap);
        }
        let loss = self
            .backend
            .train(&self.batch.observations, &self.batch.actions, &self.targets, d.loss);
        self.state.loss_sum += loss as f64;
        self.state.loss_count += 1;
        self.state.gradient_steps += 1;
        if self.state.gradient_steps.is_multiple_of(d.target_period) {
            self.backend.update_target(d.target_tau);
        }
    }

    /// The average return of `episodes` greedy episodes on the evaluation environment.
    fn evaluate(&mut self, episodes: u64) -> Result<f64, TrainError> {
        let mut total = 0.0;
        let mut obs = vec![0.0; self.backend.architecture().inputs];
        for j in 0..episodes {
            let seed = self.root.child("eval").index(self.state.evaluations).index(j).value();
            let (o, _) = self.eval_env.reset(seed)?;
            o.write_features(&mut obs);
            for _ in 0..1_000_000 {
                let action = Self::greedy(&mut self.backend, &obs);
                let t = self.eval_env.step(&action)?;
                total += t.reward;
                t.observation.write_features(&mut obs);
                if t.terminated || t.truncated {
                    break;
                }
            }
        }
        self.state.evaluations += 1;
        Ok(total / episodes.max(1) as f64)
    }

    fn save(&mut self, dir: &Path) -> Result<(), TrainError> {
        self.state.online = self.backend.weights(Net::Online);
        self.state.target = self.backend.weights(Net::Target);
        self.state.optimizer = self.backend.optimizer_state();
        let mut state = self.state.clone();
        state.seconds = self.seconds();
        Ok(checkpoint::save(dir, &state, &self.replays)?)
    }

    /// Train until iteration `until` (a total over all sessions), the early stop, or the
    /// spec's budget; checkpoints go to `checkpoints` every `checkpoint_every` iterations and
    /// at the end.
    ///
    /// The loop runs on a thread of rayon's global pool: the backend splits every batch with
    /// `rayon::join`, and a join started from outside the pool waits for two worker wake-ups
    /// (one to take the job, one to steal its second half) where one started on a worker waits
    /// for one. That was 0.4 ms of a 3.3 ms iteration on this machine. Results do not change.
    /// The loop's `tracing` events go to the global subscriber (a thread-local one, set with
    /// `tracing::subscriber::with_default`, does not see them unless already on a worker).
    pub fn run(&mut self, until: u64, checkpoints: &Path, observer: &mut dyn Observer) -> Result<(), TrainError> {
        rayon::scope(|_| self.run_on_worker(until, checkpoints, observer))
    }

    fn run_on_worker(&mut self, until: u64, checkpoints: &Path, observer: &mut dyn Observer) -> Result<(), TrainError> {
        let until = until.min(self.spec.max_iterations);
        if self.state.iteration == 0 && self.replays.iter().all(Replay::is_empty) {
            // Warm-up: random-policy steps before the first iteration (TF-Agents'
            // initial collect driver); they do not count as iterations. With N environments,
            // the warm-up's steps are shared among them (rounded up).
            self.enter_phase(self.spec.phase_of(0));
            let rounds = self.spec.dqn.warmup_steps.div_ceil(self.lanes.len() as u64);
            for _ in 0..rounds {
                self.collect(true)?;
            }
        }
        while self.state.iteration < until && self.state.stopped_at.is_none() {
            let i = self.state.iteration;
            self.enter_phase(self.spec.phase_of(i));
            self.collect(false)?;
            self.learn();
            self.state.iteration += 1;
            observer.iteration(self.state.iteration);
            let e = self.spec.evaluation;
            if self.state.iteration.is_multiple_of(e.every) {
                let average_return = self.evaluate(e.episodes)?;
                let confirmation = if average_return > e.stop_above {
                    Some(self.evaluate(e.confirm_episodes)?)
                } else {
                    None
                };
                if confirmation.is_some_and(|c| c > e.stop_above) {
                    self.state.stopped_at = Some(self.state.iteration);
                }
                let record = Evaluation {
                    iteration: self.state.iteration,
                    phase: self
                        .spec
                        .phases
                        .get(self.phase)
                        .map(|p| p.name.clone())
                        .unwrap_or_default(),
                    average_return,
                    confirmation,
                    loss: if self.state.loss_count > 0 {
                        self.state.loss_sum / self.state.loss_count as f64
                    } else {
                        0.0
                    },
                    epsilon: self.spec.dqn.exploration.epsilon(self.state.iteration),
                    episodes: self.state.episodes,
                    wall_time_s: self.seconds(),
                };
                tracing::info!(
                    iteration = record.iteration,
                    average_return,
                    loss = record.loss,
                    "evaluation"
                );
                self.state.loss_sum = 0.0;
                self.state.loss_count = 0;
                observer.evaluation(&record);
            }
            if self.state.iteration.is_multiple_of(self.spec.checkpoint_every) {
                self.save(checkpoints)?;
            }
        }
        self.save(checkpoints)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{BackendKind, DqnConfig, EvaluationConfig, Exploration, Phase, TrainingSpec};
    use crate::native::NativeBackend;
    use crate::network::{AdamConfig, Architecture, Loss, Weights};
    use brooks::{EnvError, Transition};

    /// A corridor of 6 cells: action 1 steps right, action 0 left; cell 5 pays +2 and ends
    /// the episode; 20 steps at most. The observation is the one-hot cell.
    #[derive(Default)]
    struct Chain {
        cell: usize,
        steps: u32,
        obs: ChainObs,
        over: bool,
        /// The start cell of the current phase (phase k starts at cell k).
        start: usize,
    }

    #[derive(Clone, Default, PartialEq, Debug)]
    struct ChainObs([f32; 6]);

    impl Features for ChainObs {
        fn feature_len(&self) -> usize {
            6
        }
        fn write_features(&self, out: &mut [f32]) {
            out.copy_from_slice(&self.0);
        }
    }

    impl Chain {
        fn observe(&mut self) {
            self.obs = ChainObs::default();
            self.obs.0[self.cell] = 1.0;
        }
    }

    impl Environment for Chain {
        type Observation = ChainObs;
        type Action = usize;
        type Info = ();
        fn reset(&mut self, _seed: u64) -> Result<(&ChainObs, ()), EnvError> {
            (self.cell, self.steps, self.over) = (self.start, 0, false);
            self.observe();
            Ok((&self.obs, ()))
        }
        fn step(&mut self, action: &usize) -> Result<Transition<'_, ChainObs, ()>, EnvError> {
            if self.over {
                return Err(EnvError::EpisodeOver);
            }
            self.cell = if *action == 1 {
                (self.cell + 1).min(5)
            } else {
                self.cell.saturating_sub(1)
            };
            self.steps += 1;
            self.observe();
            let terminated = self.cell == 5;
            let truncated = !terminated && self.steps >= 20;
            self.over = terminated || truncated;
            Ok(Transition {
                observation: &self.obs,
                reward: if terminated { 2.0 } else { 0.0 },
                terminated,
                truncated,
                info: (),
            })
        }
        fn observation(&self) -> &ChainObs {
            &self.obs
        }
    }

    impl Curriculum for Chain {
        fn set_phase(&mut self, phase: usize) {
            self.start = phase.min(4);
        }
    }

    fn spec(exploration: f64) -> TrainingSpec {
        TrainingSpec {
            name: "chain".into(),
            description: String::new(),
            architecture: Architecture {
                inputs: 6,
                hidden: vec![16, 16],
                actions: 2,
                dueling: false,
            },
            backend: BackendKind::Native,
            dqn: DqnConfig {
                replay_capacity: 5000,
                warmup_steps: 100,
                batch_size: 32,
                gamma: 0.9,
                adam: AdamConfig {
                    learning_rate: 1e-3,
                    ..AdamConfig::default()
                },
                loss: Loss::Squared,
                target_period: 1,
                target_tau: 1.0,
                exploration: Exploration {
                    start: exploration,
                    end: exploration,
                    decay_iterations: 0,
                },
                double_dqn: false,
                timeouts_terminal: true,
                reset_iteration: true,
                envs: 1,
            },
            evaluation: EvaluationConfig {
                every: 1000,
                episodes: 3,
                stop_above: 100.0,
                confirm_episodes: 3,
            },
            max_iterations: 100_000,
            checkpoint_every: 5000,
            phases: vec![Phase {
                name: "all".into(),
                experiment: "-".into(),
                iterations: None,
            }],
            paper: None,
        }
    }

    fn trainer(spec: &TrainingSpec, seed: u64) -> Trainer<Chain, NativeBackend> {
        let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(seed)), spec.dqn.adam);
        Trainer::new(
            spec.clone(),
            "chain".into(),
            seed,
            Chain::default(),
            Chain::default(),
            backend,
        )
        .unwrap()
    }

    #[test]
    fn a_tiny_run_learns_the_chain() {
        let spec = spec(0.5);
        let mut t = trainer(&spec, 1);
        let dir = tempfile::tempdir().unwrap();
        t.run(4000, dir.path(), &mut ()).unwrap();
        assert_goes_straight_to_the_reward(t.backend().weights(Net::Online), &spec);
    }

    /// Greedy from the start, `weights` go straight to the reward in 5 steps.
    fn assert_goes_straight_to_the_reward(weights: Weights, spec: &TrainingSpec) {
        let mut env = Chain::default();
        let (o, _) = env.reset(0).unwrap();
        let mut obs = vec![0.0; 6];
        o.write_features(&mut obs);
        let mut backend = NativeBackend::new(weights, spec.dqn.adam);
        for step in 0..5 {
            let a = Trainer::<Chain, NativeBackend>::greedy(&mut backend, &obs);
            assert_eq!(a, 1, "step {step}: the greedy policy should move right");
            env.step(&a).unwrap().observation.write_features(&mut obs);
        }
    }

    /// `spec` with two phases, the first `first` iterations long.
    fn two_phases(spec: &TrainingSpec, first: u64) -> TrainingSpec {
        let phase = |name: &str, iterations| Phase {
            name: name.into(),
            experiment: "-".into(),
            iterations,
        };
        let mut phased = spec.clone();
        phased.phases = vec![phase("a", Some(first)), phase("b", None)];
        phased
    }

    /// A run of `spec` (seed 8) collecting from `envs()`, stopped at each of `until` and
    /// resumed from its checkpoint; the trainer at the end.
    fn in_sessions<C: VecCurriculum<Observation = ChainObs>>(
        spec: &TrainingSpec,
        envs: impl Fn() -> C,
        until: &[u64],
    ) -> Trainer<C, NativeBackend, Chain> {
        let dir = tempfile::tempdir().unwrap();
        let mut last = None;
        for u in until {
            let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(8)), spec.dqn.adam);
            let (text, eval) = ("phased".to_string(), Chain::default());
            let mut t = match last {
                None => Trainer::new(spec.clone(), text, 8, envs(), eval, backend).unwrap(),
                Some(_) => Trainer::resume(spec.clone(), text, dir.path(), envs(), eval, backend).unwrap(),
            };
            t.run(*u, dir.path(), &mut ()).unwrap();
            last = Some(t);
        }
        last.unwrap()
    }

    #[test]
    fn the_target_is_copied_after_every_step_with_period_one() {
        let spec = spec(1.0);
        let mut t = trainer(&spec, 2);
        let dir = tempfile::tempdir().unwrap();
        t.run(50, dir.path(), &mut ()).unwrap();
        let before = t.backend().weights(Net::Online);
        t.learn();
        assert_ne!(
            t.backend().weights(Net::Online),
            before,
            "the step moved the online network"
        );
        assert_eq!(t.backend().weights(Net::Target), t.backend().weights(Net::Online));
        // Terminal samples are not bootstrapped.
        for i in 0..t.batch.actions.len() {
            if t.batch.ends[i] {
                assert_eq!(t.targets[i], t.batch.rewards[i]);
            }
        }
    }

    #[test]
    fn the_td_target_is_r_plus_gamma_max_q_target() {
        let spec = spec(1.0);
        let mut t = trainer(&spec, 3);
        let dir = tempfile::tempdir().unwrap();
        t.run(20, dir.path(), &mut ()).unwrap();
        // Freeze a distinct target network, then take one step and check every target.
        let frozen = Weights::initial(&spec.architecture, SeedTree::new(99));
        let online = t.backend().weights(Net::Online);
        t.backend.set_weights(&online, &frozen);
        t.spec.dqn.target_period = 1_000_000;
        t.learn();
        for i in 0..t.batch.actions.len() {
            let mut q = [0.0f32; 2];
            frozen.q_values(&t.batch.next_observations[i * 6..(i + 1) * 6], &mut q);
            let expected = if t.batch.ends[i] {
                t.batch.rewards[i]
            } else {
                t.batch.rewards[i] + 0.9 * q[0].max(q[1])
            };
            assert!(
                (t.targets[i] - expected).abs() < 1e-5,
                "sample {i}: {} vs {expected}",
                t.targets[i]
            );
        }
        assert_eq!(
            t.backend().weights(Net::Target),
            frozen,
            "no target update before the period"
        );
    }

    /// The actions the agent took (warm-up excluded) over `steps` interactions.
    fn actions_taken(t: &mut Trainer<Chain, NativeBackend>, steps: usize) -> Vec<(u8, usize)> {
        let mut taken = Vec::new();
        for _ in 0..steps {
            let greedy = Trainer::<Chain, NativeBackend>::greedy(&mut t.backend, &t.lanes[0].observation.clone());
            let before = t.state.current.as_ref().map_or(0, |p| p.steps.len());
            t.collect(false).unwrap();
            if let Some(p) = &t.state.current {
                if p.steps.len() > before {
                    taken.push((p.steps[before].0, greedy));
                }
            }
        }
        taken
    }

    #[test]
    fn epsilon_greedy_explores_at_the_configured_rate() {
        // ε = 1: uniform over both actions.
        let mut t = trainer(&spec(1.0), 5);
        let taken = actions_taken(&mut t, 4000);
        let share = taken.iter().filter(|(a, _)| *a == 0).count() as f64 / taken.len() as f64;
        assert!((0.45..0.55).contains(&share), "ε = 1 picks uniformly: {share}");
        // ε = 0: always the greedy action.
        let mut t = trainer(&spec_greedy(), 5);
        let taken = actions_taken(&mut t, 500);
        assert!(!taken.is_empty() && taken.iter().all(|(a, g)| *a as usize == *g));
        // ε = 0.8 (faithful): 80 % random, so ≈ 40 % of actions differ from a fixed greedy one.
        let mut t = trainer(&spec(0.8), 5);
        let taken = actions_taken(&mut t, 4000);
        let off = taken.iter().filter(|(a, g)| *a as usize != *g).count() as f64 / taken.len() as f64;
        assert!((0.35..0.45).contains(&off), "ε = 0.8: {off} of actions are not greedy");
    }

    fn spec_greedy() -> TrainingSpec {
        spec(0.0)
    }

    #[test]
    fn a_checkpoint_that_does_not_fit_the_run_is_refused_not_resumed() {
        let spec = spec(0.5);
        let dir = tempfile::tempdir().unwrap();
        trainer(&spec, 9).run(1_000, dir.path(), &mut ()).unwrap();
        let resume = |dir: &Path| {
            let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(9)), spec.dqn.adam);
            Trainer::resume(
                spec.clone(),
                "chain".into(),
                dir,
                Chain::default(),
                Chain::default(),
                backend,
            )
            .map(|_| ())
        };
        assert!(resume(dir.path()).is_ok());
        let (state, replays) = checkpoint::load(dir.path()).unwrap();
        let replay = replays[0].clone();
        // Each tampering is refused, naming the file that does not fit.
        let tampered = |file: &str, edit: &dyn Fn(&mut TrainerState, &mut Replay)| {
            let d = tempfile::tempdir().unwrap();
            let (mut s, mut r) = (state.clone(), replay.clone());
            edit(&mut s, &mut r);
            checkpoint::save(d.path(), &s, std::slice::from_ref(&r)).unwrap();
            let err = resume(d.path()).err().map(|e| e.to_string());
            assert!(
                matches!(&err, Some(m) if m.contains("checkpoint") && m.contains(file)),
                "{err:?}"
            );
        };
        tampered("state.json", &|s, _| {
            s.online.layers[0].w.pop();
        });
        tampered("state.json", &|s, _| s.target.layers.truncate(1));
        tampered("state.json", &|s, _| s.optimizer.m.truncate(3));
        tampered("replay.bin", &|_, r| *r = Replay::new(5000, 7));
        tampered("replay.bin", &|_, r| *r = Replay::new(10, 6));
        tampered("state.json", &|s, _| {
            s.current = Some(EpisodeProgress {
                episode: 0,
                reset_phase: Some(0),
                steps: vec![(2, 0)],
            })
        });
        tampered("state.json", &|s, _| {
            s.current = Some(EpisodeProgress {
                episode: 0,
                reset_phase: Some(1),
                steps: vec![],
            })
        });
        // Files that do not decode.
        std::fs::write(dir.path().join("replay.bin"), b"not a buffer").unwrap();
        assert!(resume(dir.path()).unwrap_err().to_string().contains("replay.bin"));
        std::fs::write(dir.path().join("state.json"), b"{").unwrap();
        assert!(resume(dir.path()).unwrap_err().to_string().contains("state.json"));
    }

    #[test]
    fn resuming_is_bit_identical() {
        let spec = spec(0.5);
        let straight_dir = tempfile::tempdir().unwrap();
        let mut straight = trainer(&spec, 7);
        straight.run(20_000, straight_dir.path(), &mut ()).unwrap();
        let first_dir = tempfile::tempdir().unwrap();
        let mut first = trainer(&spec, 7);
        first.run(10_000, first_dir.path(), &mut ()).unwrap();
        drop(first);
        let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(7)), spec.dqn.adam);
        let mut resumed = Trainer::resume(
            spec.clone(),
            "chain".into(),
            first_dir.path(),
            Chain::default(),
            Chain::default(),
            backend,
        )
        .unwrap();
        resumed.run(20_000, first_dir.path(), &mut ()).unwrap();
        assert_eq!(resumed.iteration(), 20_000);
        assert_eq!(
            resumed.backend().weights(Net::Online),
            straight.backend().weights(Net::Online)
        );
        assert_eq!(
            resumed.backend().weights(Net::Target),
            straight.backend().weights(Net::Target)
        );
        assert_eq!(resumed.replay(), straight.replay());
        // With a curriculum whose phases change the start, a resume mid-episode re-runs the
        // episode under the phase it was reset in.
        let phased = two_phases(&spec, 5_000);
        let online = |until: &[u64]| {
            in_sessions(&phased, Chain::default, until)
                .backend()
                .weights(Net::Online)
        };
        assert_eq!(
            online(&[5_020]),
            online(&[5_008, 5_020]),
            "resume in the second phase, mid-episode"
        );
        // A different spec is refused.
        let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(7)), spec.dqn.adam);
        assert!(Trainer::resume(
            spec,
            "other".into(),
            first_dir.path(),
            Chain::default(),
            Chain::default(),
            backend
        )
        .is_err());
    }

    /// Several chains, each stepped alone: a set of environments that steps nothing
    /// together, so that what the trainer does with N of them is all that is tested.
    type Chains = Vec<Chain>;

    fn chains(n: usize) -> Chains {
        (0..n).map(|_| Chain::default()).collect()
    }

    fn with_envs(spec: &TrainingSpec, n: usize) -> TrainingSpec {
        let mut spec = spec.clone();
        spec.dqn.envs = n;
        spec
    }

    fn vec_trainer(spec: &TrainingSpec, seed: u64) -> Trainer<Chains, NativeBackend, Chain> {
        let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(seed)), spec.dqn.adam);
        let envs = chains(spec.dqn.envs);
        Trainer::new(spec.clone(), "chains".into(), seed, envs, Chain::default(), backend).unwrap()
    }

    #[test]
    fn a_set_of_one_environment_is_the_faithful_loop() {
        let spec = spec(0.5);
        let dir = tempfile::tempdir().unwrap();
        let mut alone = trainer(&spec, 4);
        alone.run(3_000, dir.path(), &mut ()).unwrap();
        let mut set = vec_trainer(&spec, 4);
        set.run(3_000, dir.path(), &mut ()).unwrap();
        assert_eq!(set.backend().weights(Net::Online), alone.backend().weights(Net::Online));
        assert_eq!(set.replays(), alone.replays());
        assert_eq!(set.episodes(), alone.episodes());
    }

    #[test]
    fn each_of_n_environments_steps_once_an_iteration_into_its_own_ring() {
        let spec = with_envs(&spec(1.0), 3);
        let dir = tempfile::tempdir().unwrap();
        let mut t = vec_trainer(&spec, 6);
        t.run(400, dir.path(), &mut ()).unwrap();
        // Warm-up: 100 steps shared by 3 environments, 34 rounds; then 400 iterations. Every
        // round stores one observation per environment (a reset's or a step's).
        let rings = t.replays();
        assert_eq!(rings.len(), 3);
        for ring in rings {
            assert_eq!(ring.len(), 434);
            assert_eq!(ring.capacity(), 5000_usize.div_ceil(3));
        }
        // Each ring is one environment's trajectory: a stored step from a cell reaches a
        // neighbouring cell, which it would not if the rings were interleaved.
        let mut batch = Batch::default();
        for ring in rings {
            assert!(ring.sample(500, &mut SeedTree::new(1).rng(), &mut batch));
            for i in 0..500 {
                let from = batch.observations[i * 6..(i + 1) * 6].iter().position(|v| *v == 1.0);
                let to = batch.next_observations[i * 6..(i + 1) * 6]
                    .iter()
                    .position(|v| *v == 1.0);
                let (from, to) = (from.unwrap(), to.unwrap());
                let moved = if batch.actions[i] == 1 {
                    (from + 1).min(5)
                } else {
                    from.saturating_sub(1)
                };
                assert_eq!(to, moved, "transition {i}");
            }
        }
        // Episodes are numbered across the environments, each index played once.
        let mut played: Vec<u64> = std::iter::once(&t.state.current)
            .chain(&t.state.other_envs)
            .flatten()
            .map(|p| p.episode)
            .collect();
        played.sort_unstable();
        played.dedup();
        assert!(played.iter().all(|e| *e < t.episodes()));
    }

    #[test]
    fn n_environments_learn_the_chain_and_resume_bit_identically() {
        let spec = with_envs(&spec(0.5), 4);
        let dir = tempfile::tempdir().unwrap();
        let mut straight = vec_trainer(&spec, 7);
        straight.run(1_500, dir.path(), &mut ()).unwrap();
        assert_goes_straight_to_the_reward(straight.backend().weights(Net::Online), &spec);
        // Stopped and resumed in the middle of several episodes, in a second phase.
        let phased = two_phases(&spec, 600);
        let under_way = |t: &Trainer<Chains, NativeBackend, Chain>| {
            std::iter::once(&t.state.current)
                .chain(&t.state.other_envs)
                .flatten()
                .count()
        };
        let stopped = in_sessions(&phased, || chains(4), &[603]);
        assert!(
            under_way(&stopped) >= 2,
            "the checkpoint holds several episodes under way"
        );
        let resumed = in_sessions(&phased, || chains(4), &[603, 1_000]);
        let straight = in_sessions(&phased, || chains(4), &[1_000]);
        assert_eq!(
            resumed.backend().weights(Net::Online),
            straight.backend().weights(Net::Online)
        );
        assert_eq!(resumed.replays(), straight.replays());
        // A checkpoint of 4 environments does not resume a run of 2.
        let dir = tempfile::tempdir().unwrap();
        vec_trainer(&spec, 9).run(200, dir.path(), &mut ()).unwrap();
        let two = with_envs(&spec, 2);
        let backend = NativeBackend::new(Weights::initial(&two.architecture, SeedTree::new(9)), two.dqn.adam);
        let err = Trainer::resume(two, "chains".into(), dir.path(), chains(2), Chain::default(), backend)
            .err()
            .map(|e| e.to_string());
        assert!(matches!(&err, Some(m) if m.contains("4 environments")), "{err:?}");
    }

    #[test]
    fn a_run_refuses_a_set_of_another_size_than_its_spec() {
        let spec = with_envs(&spec(0.5), 3);
        let backend = NativeBackend::new(Weights::initial(&spec.architecture, SeedTree::new(1)), spec.dqn.adam);
        let err = Trainer::new(spec, "chains".into(), 1, chains(2), Chain::default(), backend).err();
        assert!(matches!(err, Some(TrainError::Envs { spec: 3, given: 2 })), "{err:?}");
    }
}
