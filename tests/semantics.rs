//! The proofs of `specs/semantics.md`: one test per rule, named there.

use brooks::spec::StartSpec;
use brooks::trace::{EpisodeEnd, EpisodeHeader, StepRecord, TraceError, TraceLine};
use brooks::{
    run_episode, Agent, Arbiter, ArbiterInput, Behavior, BehaviorContext, BoxedBehavior, Choice, CueContext,
    CueExtractor, CueFrame, Decision, EndOnLoop, EnvError, EnvInfo, Environment, EpisodeRules, Event, JsonlTrace,
    LifecycleKind, LoopEnding, MotorCommand, NoTrace, Pose, Reasons, Rng, SeedTree, Sensor, TraceSink, Transition,
};
use brooks_arbiters::{Fixed, RandomChoice};
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
use brooks_worlds::toy::{IdealEar, ToySpec, ToyWorld};
use rand::Rng as _;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::sync::{Arc, Mutex};

// ---------------------------------------------------------------------------------------
// A probe world and agent parts that write what happens, in order, to a shared log.

type Log = Arc<Mutex<Vec<String>>>;

fn push(log: &Log, entry: String) {
    if let Ok(mut l) = log.lock() {
        l.push(entry);
    }
}

fn entries(log: &Log) -> Vec<String> {
    log.lock().map(|l| l.clone()).unwrap_or_default()
}

/// A line world: the stimulus is the position x (m); terminated at x ≥ 3, truncated after
/// `limit` steps. Its reset draws a start from its own stream.
struct ProbeWorld {
    log: Log,
    x: f64,
    start: f64,
    steps: u64,
    limit: u64,
    over: bool,
    reset_done: bool,
    reference: f64,
}

impl ProbeWorld {
    fn new(log: &Log, limit: u64) -> Self {
        Self {
            log: log.clone(),
            x: 0.0,
            start: 0.0,
            steps: 0,
            limit,
            over: false,
            reset_done: false,
            reference: -1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
struct ProbeInfo {
    pose: Pose,
    event: Event,
    start: f64,
}

impl EnvInfo for ProbeInfo {
    fn pose(&self) -> Pose {
        self.pose
    }
    fn event(&self) -> &Event {
        &self.event
    }
}

impl ProbeWorld {
    fn info(&self, event: Event) -> ProbeInfo {
        ProbeInfo {
            pose: Pose::new(self.x, 0.0, 0.0),
            event,
            start: self.start,
        }
    }
}

impl Environment for ProbeWorld {
    type Observation = f64;
    type Action = MotorCommand;
    type Info = ProbeInfo;

    fn reset(&mut self, seed: u64) -> Result<(&f64, ProbeInfo), EnvError> {
        self.start = SeedTree::new(seed).rng().gen_range(-0.001..0.001);
        self.x = self.start;
        self.steps = 0;
        self.over = false;
        self.reset_done = true;
        push(&self.log, format!("world reset {seed}"));
        let info = self.info(Event::Nothing);
        Ok((&self.x, info))
    }

    fn step(&mut self, action: &MotorCommand) -> Result<Transition<'_, f64, ProbeInfo>, EnvError> {
        if !self.reset_done {
            return Err(EnvError::NotReset);
        }
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        self.x += action.linear_m_s * 0.02;
        self.steps += 1;
        push(&self.log, format!("world step v={}", action.linear_m_s));
        let terminated = self.x >= 3.0;
        let truncated = !terminated && self.steps >= self.limit;
        self.over = terminated || truncated;
        let event = if terminated {
            Event::Capture { object: 0 }
        } else {
            Event::Nothing
        };
        let info = self.info(event);
        Ok(Transition {
            observation: &self.x,
            reward: if terminated { 2.0 } else { 0.0 },
            terminated,
            truncated,
            info,
        })
    }

    fn observation(&self) -> &f64 {
        &self.x
    }

    fn reference_observation(&self) -> Option<&f64> {
        Some(&self.reference)
    }
}

struct ProbeSensor(Log);

impl Sensor for ProbeSensor {
    type Stimulus = f64;
    type Percept = f64;
    fn blank_percept(&self) -> f64 {
        f64::NAN
    }
    fn sense(&mut self, stimulus: &f64, percept: &mut f64) {
        push(&self.0, format!("sense {stimulus:.3}"));
        *percept = *stimulus;
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct ProbeCues {
    x_m: f64,
    background_m: f64,
    noise: f64,
}

impl CueFrame for ProbeCues {
    const NAMES: &'static [&'static str] = &["x_m", "background_m", "noise"];
    fn value(&self, i: usize) -> f64 {
        [self.x_m, self.background_m, self.noise]
            .get(i)
            .copied()
            .unwrap_or(f64::NAN)
    }
    fn set(&mut self, i: usize, v: f64) {
        match i {
            0 => self.x_m = v,
            1 => self.background_m = v,
            _ => self.noise = v,
        }
    }
}

/// What each part saw of the previous step's executed command (its speed), in order.
type Efference = Arc<Mutex<Vec<(&'static str, Option<f64>)>>>;

struct ProbeCueExtractor {
    log: Log,
    background: Option<f64>,
    efference: Efference,
}

impl CueExtractor<f64> for ProbeCueExtractor {
    type Frame = ProbeCues;
    fn reset(&mut self, reference: Option<&f64>) {
        push(&self.log, format!("cues reset {reference:?}"));
        self.background = reference.copied();
    }
    fn extract(&mut self, percept: &f64, ctx: &mut CueContext<'_>, frame: &mut ProbeCues) {
        push(&self.log, format!("cues {percept:.3}"));
        if let Ok(mut e) = self.efference.lock() {
            e.push(("cues", ctx.executed.map(|c| c.linear_m_s)));
        }
        *frame = ProbeCues {
            x_m: *percept,
            background_m: self.background.unwrap_or(f64::NAN),
            noise: ctx.rng.gen(),
        };
    }
}

/// A loop that proposes a constant speed plus a draw from its stream, logs its hooks and
/// what it saw executed, and ends its work at step `end_at` with that ending.
struct ProbeLoop {
    name: &'static str,
    speed: f64,
    log: Log,
    draws: Arc<Mutex<Vec<f64>>>,
    efference: Efference,
    end_at: Option<(u64, LoopEnding)>,
}

impl Behavior<ProbeCues> for ProbeLoop {
    fn propose(&mut self, cues: &ProbeCues, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        let draw: f64 = ctx.rng.gen();
        if let Ok(mut d) = self.draws.lock() {
            d.push(draw);
        }
        if let Ok(mut e) = self.efference.lock() {
            e.push((self.name, ctx.executed.map(|c| c.linear_m_s)));
        }
        match self.end_at {
            Some((step, LoopEnding::Succeeded)) if step == ctx.step => ctx.succeed(),
            Some((step, LoopEnding::Failed)) if step == ctx.step => ctx.fail(),
            _ => {}
        }
        push(
            &self.log,
            format!("propose {} x={:.3} step={}", self.name, cues.x_m, ctx.step),
        );
        MotorCommand::new(self.speed, draw)
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed(self.name)
    }
    fn on_activated(&mut self) {
        push(&self.log, format!("activated {}", self.name));
    }
    fn on_cancelled(&mut self) {
        push(&self.log, format!("cancelled {}", self.name));
    }
    fn on_finished(&mut self) {
        push(&self.log, format!("finished {}", self.name));
    }
    fn on_ended(&mut self, ending: LoopEnding) {
        push(&self.log, format!("ended {} {ending:?}", self.name));
    }
}

/// An arbiter that follows a script of choices and logs what it saw.
struct Script {
    log: Log,
    choices: Vec<Choice>,
    t: usize,
}

impl Arbiter<f64, ProbeCues> for Script {
    fn decide(&mut self, input: &ArbiterInput<'_, f64, ProbeCues>, _rng: &mut Rng) -> Decision {
        let speeds: Vec<String> = input.proposals.iter().map(|p| format!("{}", p.linear_m_s)).collect();
        push(
            &self.log,
            format!("decide proposals=[{}] previous={:?}", speeds.join(","), input.previous),
        );
        let choice = self.choices[self.t.min(self.choices.len() - 1)];
        self.t += 1;
        Decision {
            choice,
            reasons: Reasons::rule("script"),
        }
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("script")
    }
}

struct Probe {
    log: Log,
    draws: [Arc<Mutex<Vec<f64>>>; 2],
    efference: Efference,
}

fn probe_agent(choices: Vec<Choice>) -> (Agent<ProbeSensor, ProbeCueExtractor, Script>, Probe) {
    probe_agent_ending(choices, [None, None])
}

/// A probe agent whose loops (slow, fast) end their work at the given steps.
fn probe_agent_ending(
    choices: Vec<Choice>,
    end_at: [Option<(u64, LoopEnding)>; 2],
) -> (Agent<ProbeSensor, ProbeCueExtractor, Script>, Probe) {
    let log: Log = Arc::default();
    let draws = [Arc::<Mutex<Vec<f64>>>::default(), Arc::default()];
    let efference: Efference = Arc::default();
    let loops: Vec<BoxedBehavior<ProbeCues>> = vec![
        Box::new(ProbeLoop {
            name: "slow",
            speed: 10.0,
            log: log.clone(),
            draws: draws[0].clone(),
            efference: efference.clone(),
            end_at: end_at[0],
        }),
        Box::new(ProbeLoop {
            name: "fast",
            speed: 40.0,
            log: log.clone(),
            draws: draws[1].clone(),
            efference: efference.clone(),
            end_at: end_at[1],
        }),
    ];
    let agent = Agent::new(
        ProbeSensor(log.clone()),
        ProbeCueExtractor {
            log: log.clone(),
            background: None,
            efference: efference.clone(),
        },
        loops,
        Script {
            log: log.clone(),
            choices,
            t: 0,
        },
        0.02,
    )
    .unwrap();
    (agent, Probe { log, draws, efference })
}

/// A sink that keeps the records as JSON values.
#[derive(Default)]
struct Keep {
    headers: Vec<EpisodeHeader>,
    steps: Vec<serde_json::Value>,
    ends: Vec<EpisodeEnd>,
}

impl<P: Serialize, F: Serialize, I: Serialize> TraceSink<P, F, I> for Keep {
    fn begin_episode(&mut self, header: &EpisodeHeader) -> Result<(), TraceError> {
        self.headers.push(header.clone());
        Ok(())
    }
    fn record(&mut self, record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        self.steps.push(serde_json::to_value(record)?);
        Ok(())
    }
    fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
        self.ends.push(end.clone());
        Ok(())
    }
}

use Choice::Select;

fn run_probe(choices: Vec<Choice>, limit: u64, seed: u64) -> (Probe, Keep) {
    let (mut agent, probe) = probe_agent(choices);
    let mut world = ProbeWorld::new(&probe.log, limit);
    let mut keep = Keep::default();
    run_episode(
        &mut agent,
        &mut world,
        0,
        SeedTree::new(seed),
        &EpisodeRules::capped(1000),
        "probe",
        &mut keep,
    )
    .unwrap();
    (probe, keep)
}

// ---------------------------------------------------------------------------------------
// Rule 0

#[test]
fn reset_derives_streams_and_hands_the_reference_to_the_cues() {
    let seed = SeedTree::new(5);
    let (probe, keep) = run_probe(vec![Select(0)], 2, 5);
    let log = entries(&probe.log);
    assert_eq!(log[0], format!("world reset {}", seed.child("world").value()));
    // The reference (−1) is sensed and given to the cue extractor before any extraction.
    assert_eq!(log[1], "sense -1.000");
    assert_eq!(log[2], "cues reset Some(-1.0)");
    assert!(log[3].starts_with("sense ") && log[4].starts_with("cues "));
    assert_eq!(keep.steps[0]["cues"]["background_m"], -1.0);
    // The loops' streams are the agent seed's children "loop"/<name>.
    let expected: f64 = seed.child("agent").child("loop").child("slow").rng().gen();
    assert_eq!(probe.draws[0].lock().unwrap()[0], expected);
    let expected_cue: f64 = seed.child("agent").child("cues").rng().gen();
    assert_eq!(keep.steps[0]["cues"]["noise"], expected_cue);
}

// Rule 1

#[test]
fn the_percept_is_sensed_from_the_current_observation() {
    let (probe, keep) = run_probe(vec![Select(0)], 3, 1);
    let log = entries(&probe.log);
    let start = keep.steps[0]["info"]["start"].as_f64().unwrap();
    // The first percept is the reset observation, the next ones the observation after each step.
    let senses: Vec<&String> = log.iter().filter(|l| l.starts_with("sense ")).skip(1).collect();
    assert_eq!(senses[0], &format!("sense {start:.3}"));
    assert_eq!(senses[1], &format!("sense {:.3}", start + 10.0 * 0.02));
    assert_eq!(senses[2], &format!("sense {:.3}", start + 20.0 * 0.02));
}

// Rule 2

#[test]
fn cues_are_extracted_before_loops_propose() {
    let (probe, _) = run_probe(vec![Select(0)], 3, 1);
    let log = entries(&probe.log);
    for (i, l) in log.iter().enumerate() {
        if l.starts_with("propose slow") {
            let last_cue = log[..i]
                .iter()
                .rposition(|e| e.starts_with("cues ") && !e.starts_with("cues reset"))
                .unwrap();
            let last_sense = log[..i].iter().rposition(|e| e.starts_with("sense ")).unwrap();
            let last_decide = log[..i].iter().rposition(|e| e.starts_with("decide")).unwrap_or(0);
            assert!(last_sense < last_cue && last_cue > last_decide, "{log:#?}");
        }
    }
}

// Rule 2b and 3b

#[test]
fn loops_and_cues_see_the_command_executed_at_the_previous_step() {
    let fused = MotorCommand::new(25.0, 0.0);
    let (probe, _) = run_probe(vec![Select(1), Select(0), Choice::Fuse(fused)], 4, 3);
    let seen = probe.efference.lock().unwrap().clone();
    // Per step: the cue extractor, then both loops, driving or not.
    let step = |t: usize| seen[3 * t..3 * t + 3].to_vec();
    assert_eq!(step(0), [("cues", None), ("slow", None), ("fast", None)]);
    assert_eq!(
        step(1),
        [("cues", Some(40.0)), ("slow", Some(40.0)), ("fast", Some(40.0))]
    );
    assert_eq!(
        step(2),
        [("cues", Some(10.0)), ("slow", Some(10.0)), ("fast", Some(10.0))]
    );
    assert_eq!(
        step(3),
        [("cues", Some(25.0)), ("slow", Some(25.0)), ("fast", Some(25.0))]
    );
}

// Rule 3

#[test]
fn every_loop_proposes_every_step_from_its_own_stream() {
    let (a, ka) = run_probe(vec![Select(0)], 4, 9);
    let (b, _) = run_probe(vec![Select(1), Select(0), Select(1), Select(0)], 4, 9);
    let proposals = entries(&a.log).iter().filter(|l| l.starts_with("propose")).count();
    assert_eq!(proposals, 2 * ka.steps.len(), "both loops propose at every step");
    // The same seed gives each loop the same draws whatever the arbiter chose.
    let draws = |p: &Probe, i: usize| p.draws[i].lock().unwrap().clone();
    assert_eq!(draws(&a, 0), draws(&b, 0));
    assert_eq!(draws(&a, 1), draws(&b, 1));
    assert_ne!(draws(&a, 0), draws(&a, 1));
}

// Rule 4

#[test]
fn the_arbiter_sees_every_proposal_and_the_previous_driver() {
    let (probe, _) = run_probe(vec![Select(1), Select(1), Select(0)], 3, 2);
    let decides: Vec<String> = entries(&probe.log)
        .into_iter()
        .filter(|l| l.starts_with("decide"))
        .collect();
    assert_eq!(decides[0], "decide proposals=[10,40] previous=None");
    assert_eq!(decides[1], "decide proposals=[10,40] previous=Some(1)");
    assert_eq!(decides[2], "decide proposals=[10,40] previous=Some(1)");
}

// Rule 5

#[test]
fn cancellation_precedes_activation_after_arbitration() {
    let (probe, keep) = run_probe(vec![Select(0), Select(1)], 2, 2);
    let log = entries(&probe.log);
    let pos = |s: &str| {
        log.iter()
            .position(|l| l == s)
            .unwrap_or_else(|| panic!("{s} missing in {log:#?}"))
    };
    let second_decide = log
        .iter()
        .enumerate()
        .filter(|(_, l)| l.starts_with("decide"))
        .nth(1)
        .unwrap()
        .0;
    let second_step = log
        .iter()
        .enumerate()
        .filter(|(_, l)| l.starts_with("world step"))
        .nth(1)
        .unwrap()
        .0;
    assert!(second_decide < pos("cancelled slow"));
    assert!(pos("cancelled slow") < pos("activated fast"));
    assert!(pos("activated fast") < second_step);
    let events = &keep.steps[1]["lifecycle"];
    assert_eq!(events[0]["kind"], "cancelled");
    assert_eq!(events[1]["kind"], "activated");
}

// Rule 5b

#[test]
fn a_driving_loop_ends_its_work_and_a_resting_one_cannot() {
    // Both loops say they succeeded at step 1; only the fast one drives then.
    let success = |step| Some((step, LoopEnding::Succeeded));
    let (mut agent, probe) = probe_agent_ending(vec![Select(1)], [success(1), success(1)]);
    let mut world = ProbeWorld::new(&probe.log, 3);
    let mut keep = Keep::default();
    run_episode(
        &mut agent,
        &mut world,
        0,
        SeedTree::new(2),
        &EpisodeRules::capped(10),
        "ending",
        &mut keep,
    )
    .unwrap();
    let events = |t: usize| keep.steps[t]["lifecycle"].as_array().cloned().unwrap_or_default();
    assert_eq!(events(1).len(), 1);
    assert_eq!(
        (events(1)[0]["loop"].as_u64(), events(1)[0]["kind"].as_str()),
        (Some(1), Some("succeeded"))
    );
    // Its work done, it rests: chosen again, it is activated afresh.
    assert_eq!(
        (events(2)[0]["loop"].as_u64(), events(2)[0]["kind"].as_str()),
        (Some(1), Some("activated"))
    );
    assert!(keep.ends[0].loop_ending.is_none(), "no rule ends the episode on it");
    // Its hook is called once, for the driving loop only.
    let log = probe.log.lock().unwrap().clone();
    let ended: Vec<&String> = log.iter().filter(|l| l.starts_with("ended")).collect();
    assert_eq!(ended, ["ended fast Succeeded"]);
}

// Rule 8b

#[test]
fn a_task_ends_the_episode_on_a_loop_ending_it_names() {
    let rules = EpisodeRules {
        max_steps: 10,
        end_on: vec![EndOnLoop {
            loop_name: "fast".into(),
            ending: Some(LoopEnding::Succeeded),
        }],
    };
    let (mut agent, probe) = probe_agent_ending(vec![Select(1)], [None, Some((1, LoopEnding::Succeeded))]);
    let mut world = ProbeWorld::new(&probe.log, 100);
    let mut keep = Keep::default();
    let s = run_episode(&mut agent, &mut world, 0, SeedTree::new(2), &rules, "ending", &mut keep).unwrap();
    assert_eq!((s.end.steps, s.end.terminated, s.end.truncated), (2, true, false));
    let ending = s.end.loop_ending.unwrap();
    assert_eq!((ending.loop_index, ending.kind), (1, LifecycleKind::Succeeded));
    assert_eq!(keep.steps[1]["terminated"], true);
    // The loop was told by its ending (rule 5b), and is not also finished (rule 9).
    let log = probe.log.lock().unwrap().clone();
    assert!(log.iter().any(|l| l == "ended fast Succeeded"), "{log:?}");
    assert!(!log.iter().any(|l| l.starts_with("finished")), "{log:?}");
    // A failure does not match a rule that asks for success: the episode runs on, past step 2,
    // to the world's own end.
    let (mut agent, probe) = probe_agent_ending(vec![Select(1)], [None, Some((1, LoopEnding::Failed))]);
    let mut world = ProbeWorld::new(&probe.log, 100);
    let mut keep = Keep::default();
    let s = run_episode(&mut agent, &mut world, 0, SeedTree::new(2), &rules, "x", &mut keep).unwrap();
    assert_eq!(keep.steps[1]["lifecycle"][0]["kind"], "failed", "the failure happened");
    assert!(s.end.loop_ending.is_none() && s.end.steps > 2, "{:?}", s.end);
    // A rule for either ending matches it.
    let either = EpisodeRules {
        max_steps: 10,
        end_on: vec![EndOnLoop {
            loop_name: "fast".into(),
            ending: None,
        }],
    };
    let (mut agent, probe) = probe_agent_ending(vec![Select(1)], [None, Some((1, LoopEnding::Failed))]);
    let mut world = ProbeWorld::new(&probe.log, 100);
    let s = run_episode(&mut agent, &mut world, 0, SeedTree::new(2), &either, "x", &mut NoTrace).unwrap();
    assert_eq!(s.end.loop_ending.map(|e| e.kind), Some(LifecycleKind::Failed));
    // A rule for a missing loop is refused.
    let bad = EpisodeRules {
        max_steps: 10,
        end_on: vec![EndOnLoop {
            loop_name: "dock".into(),
            ending: None,
        }],
    };
    let err = run_episode(&mut agent, &mut world, 0, SeedTree::new(2), &bad, "x", &mut NoTrace).unwrap_err();
    assert!(err.to_string().contains("loop `dock`"), "{err}");
}

// Rule 6

#[test]
fn the_body_executes_exactly_the_decided_command() {
    let fused = MotorCommand::new(25.0, 0.0);
    let (probe, keep) = run_probe(vec![Select(1), Choice::Fuse(fused), Select(7)], 3, 2);
    let steps: Vec<String> = entries(&probe.log)
        .into_iter()
        .filter(|l| l.starts_with("world step"))
        .collect();
    assert_eq!(steps, ["world step v=40", "world step v=25", "world step v=0"]);
    assert_eq!(
        keep.steps[1]["lifecycle"][0]["kind"], "activated",
        "fusion drives every loop"
    );
    assert_eq!(keep.steps[2]["decision"]["reasons"]["rule"], "invalid selection");
}

// Rule 7

#[test]
fn the_next_percept_comes_from_the_observation_after_the_move() {
    let (probe, keep) = run_probe(vec![Select(1)], 2, 3);
    let log = entries(&probe.log);
    let first_step = log.iter().position(|l| l.starts_with("world step")).unwrap();
    let x_after = keep.steps[0]["info"]["pose"]["x_m"].as_f64().unwrap();
    assert_eq!(log[first_step + 1], format!("sense {x_after:.3}"));
    assert_eq!(keep.steps[1]["cues"]["x_m"].as_f64().unwrap(), x_after);
}

// Rule 8

#[test]
fn termination_and_truncation_are_exclusive_and_final() {
    // Reaching x ≥ 3 at 40 m/s takes 4 steps: terminated, not truncated.
    let (_, keep) = run_probe(vec![Select(1)], 100, 1);
    let last = keep.steps.last().unwrap();
    assert_eq!(
        (last["terminated"].as_bool(), last["truncated"].as_bool()),
        (Some(true), Some(false))
    );
    assert_eq!(keep.steps.len(), 4);
    // The world's limit truncates.
    let (_, keep) = run_probe(vec![Select(0)], 3, 1);
    assert_eq!(keep.ends[0].steps, 3);
    assert!(keep.ends[0].truncated && !keep.ends[0].terminated);
    // The runner's cap truncates too.
    let (mut agent, probe) = probe_agent(vec![Select(0)]);
    let mut world = ProbeWorld::new(&probe.log, 100);
    let s = run_episode(
        &mut agent,
        &mut world,
        0,
        SeedTree::new(1),
        &EpisodeRules::capped(5),
        "cap",
        &mut NoTrace,
    )
    .unwrap();
    assert_eq!((s.end.steps, s.end.truncated, s.end.terminated), (5, true, false));
    // After the end, the world refuses to step until reset.
    let mut world = ProbeWorld::new(&probe.log, 1);
    assert!(matches!(world.step(&MotorCommand::STOP), Err(EnvError::NotReset)));
    world.reset(0).unwrap();
    world.step(&MotorCommand::STOP).unwrap();
    assert!(matches!(world.step(&MotorCommand::STOP), Err(EnvError::EpisodeOver)));
}

// Rule 9

#[test]
fn the_driving_loop_finishes_when_the_episode_ends() {
    let (probe, keep) = run_probe(vec![Select(0), Select(1)], 3, 4);
    let log = entries(&probe.log);
    assert_eq!(log.last().map(String::as_str), Some("finished fast"));
    assert_eq!(keep.ends[0].lifecycle.len(), 1);
    assert_eq!(keep.ends[0].lifecycle[0].kind, LifecycleKind::Finished);
    assert_eq!(keep.ends[0].lifecycle[0].loop_index, 1);
}

// Rule 10

fn bat_on_toy(
    arbiter: Box<dyn Arbiter<brooks::BinauralEnvelope, EchoCues> + Send>,
    seed: u64,
    percepts: bool,
) -> Vec<u8> {
    let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
    let mut agent = Agent::new(IdealEar, EchoCueExtractor::default(), loops, arbiter, 0.02).unwrap();
    let mut world = ToyWorld::new(ToySpec::corridor());
    let mut trace = JsonlTrace::new(Vec::new()).with_percepts(percepts);
    run_episode(
        &mut agent,
        &mut world,
        0,
        SeedTree::new(seed),
        &EpisodeRules::capped(400),
        "toy-corridor",
        &mut trace,
    )
    .unwrap();
    trace.into_inner()
}

#[test]
fn equal_seeds_give_identical_traces() {
    let a = bat_on_toy(Box::new(RandomChoice), 11, true);
    let b = bat_on_toy(Box::new(RandomChoice), 11, true);
    assert_eq!(a, b);
    assert_ne!(a, bat_on_toy(Box::new(RandomChoice), 12, true));
}

#[test]
fn world_streams_do_not_depend_on_the_arbiter() {
    let first_info = |trace: &[u8]| -> serde_json::Value {
        let line = trace.split(|b| *b == b'\n').nth(2).unwrap();
        let v: serde_json::Value = serde_json::from_slice(line).unwrap();
        v["cues"].clone()
    };
    // The first percept (at the jittered start pose) is the world's alone.
    let a = bat_on_toy(Box::new(Fixed::new("avoid")), 21, false);
    let b = bat_on_toy(Box::new(RandomChoice), 21, false);
    assert_eq!(first_info(&a)["onset_bin"], first_info(&b)["onset_bin"]);
    let start = |trace: &[u8]| {
        let mut world = ToyWorld::new(ToySpec::corridor());
        let (world_seed, _) = brooks::episode::episode_seeds(SeedTree::new(21));
        world.reset(world_seed).unwrap();
        let _ = trace;
        world.pose()
    };
    assert_eq!(start(&a), start(&b));
}

// Rule 11

#[test]
fn a_trace_has_a_header_one_line_per_step_and_an_end() {
    let trace = bat_on_toy(Box::new(Fixed::new("approach")), 3, true);
    let lines: Vec<TraceLine> = trace
        .split(|b| *b == b'\n')
        .filter(|l| !l.is_empty())
        .map(|l| serde_json::from_slice(l).unwrap())
        .collect();
    let TraceLine::Episode(header) = &lines[0] else {
        panic!("first line is not the header")
    };
    assert_eq!(header.loops, ["avoid", "approach"]);
    assert_eq!(header.arbiter, "fixed:approach");
    assert_eq!(header.seed, 3);
    let TraceLine::Reset { episode: 0, info } = &lines[1] else {
        panic!("second line is not the reset")
    };
    assert!(info["pose"]["x_m"].is_number());
    let TraceLine::End(end) = lines.last().unwrap() else {
        panic!("last line is not the end")
    };
    assert_eq!(end.steps as usize, lines.len() - 3);
    for line in &lines[2..lines.len() - 1] {
        let TraceLine::Step(step) = line else {
            panic!("middle lines are steps")
        };
        for key in [
            "percept",
            "cues",
            "proposals",
            "decision",
            "command",
            "reward",
            "terminated",
            "truncated",
            "info",
        ] {
            assert!(step.contains_key(key), "missing {key}");
        }
    }
}

#[test]
fn the_golden_toy_trace_does_not_drift() {
    let trace = bat_on_toy(Box::new(RandomChoice), 1, false);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/toy-corridor-random-seed1.jsonl");
    if std::env::var_os("BROOKS_BLESS").is_some() {
        std::fs::write(&path, &trace).unwrap();
    }
    let golden = std::fs::read(&path).expect("golden trace missing: run with BROOKS_BLESS=1 to create it");
    assert!(
        golden == trace,
        "the trace drifted from {}; if intended, re-bless with BROOKS_BLESS=1",
        path.display()
    );
}

#[test]
fn start_jitter_follows_the_spec() {
    let spec = StartSpec {
        x_m: 1.0,
        y_m: 2.0,
        heading_deg: 90.0,
        jitter_xy_m: 0.0,
        jitter_heading_deg: 0.0,
    };
    assert_eq!(
        spec.sample(&mut SeedTree::new(0).rng()),
        Pose::from_degrees(1.0, 2.0, 90.0)
    );
}
