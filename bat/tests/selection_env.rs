//! An [`ExperimentEnv`] stepped with a trace's choices from its header's seed gives the
//! trace's episode, value for value: percepts, rewards, flags, poses, events and the label the
//! battery gave it (what the Python environments promise, `python/`).

use brooks::battery::TraceMode;
use brooks::trace::read::TraceReader;
use brooks::Choice;
use brooks_bat::selection::{EpisodeLabel, ExperimentEnv, SelectionError};
use brooks_bat::training::Schedule;
use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat};
use brooks_worlds::echo_vr::EchoInfo;

/// `brooks run box-maze --arbiter ARBITER --episodes N --seed 3 --trace … --trace-percepts`,
/// replayed episode by episode through the environment.
fn replay_battery(arbiter: &str, experiment: &str, episodes: u64) {
    let bat = Bat::reference().unwrap();
    let spec = experiments::embedded(experiment).unwrap();
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1).unwrap();
    let choice = ArbiterChoice::new(&bat.arbiters, Some(arbiter), None).unwrap();
    let mut config = bat.battery_config(&spec, episodes, 3);
    config.trace = TraceMode::All;
    config.trace_percepts = true;
    let report = bat.battery(&spec, bank.clone(), &choice, &config).unwrap();

    let mut env = ExperimentEnv::experiment(&bat, &spec, bank).unwrap();
    let mut features = vec![0.0f32; env.observation_len()];
    let mut reader = TraceReader::new(report.traces.as_slice(), "battery");
    let mut kept = report.episodes.iter();
    let mut steps_compared = 0;
    while let Some(episode) = reader.next_episode().unwrap() {
        env.reset(episode.header.seed).unwrap();
        let mut label = None;
        for (t, step) in episode.steps.iter().enumerate() {
            env.write_observation(&mut features).unwrap();
            let percept: brooks::BinauralEnvelope = serde_json::from_value(step.percept.clone().unwrap()).unwrap();
            let recorded: Vec<f32> = percept.left.iter().chain(&percept.right).map(|v| *v as f32).collect();
            assert_eq!(
                features, recorded,
                "episode {} step {t}: observation",
                episode.header.episode
            );
            let Choice::Select(driver) = step.decision.choice else {
                panic!("a selection arbiter selects")
            };
            let r = env.step(driver).unwrap();
            let info: EchoInfo = step.info_as("battery").unwrap();
            assert_eq!(r.reward.to_bits(), step.reward.to_bits(), "step {t}: reward");
            assert_eq!(
                (r.terminated, r.truncated),
                (step.terminated, step.truncated),
                "step {t}: flags"
            );
            assert_eq!(r.info.pose, info.pose, "step {t}: pose");
            assert_eq!(r.info.event, info.event, "step {t}: event");
            assert_eq!(
                r.label.is_some(),
                t + 1 == episode.steps.len(),
                "a label at the last step only"
            );
            label = r.label;
            steps_compared += 1;
        }
        assert!(matches!(env.step(0), Err(SelectionError::EpisodeOver)));
        // The battery kept the episodes it did not discard, in order.
        match label.unwrap() {
            EpisodeLabel::Kept(outcome) => assert_eq!(outcome, kept.next().unwrap().outcome),
            EpisodeLabel::Discarded => {}
        }
    }
    assert!(kept.next().is_none(), "every kept episode was replayed");
    assert!(steps_compared > 100, "{steps_compared} steps compared");
}

#[test]
fn box_maze_episodes_of_the_rule_arbiter_replay_value_for_value() {
    replay_battery("rule", "box-maze", 4);
}

#[test]
fn heat_map_episodes_of_the_sen_replay_value_for_value() {
    // The heat map keeps successes only: the trace holds the discarded attempts too.
    replay_battery("sen", "heat-map", 3);
}

#[test]
fn the_curriculum_moves_through_the_training_phases() {
    let bat = Bat::reference().unwrap();
    let schedule = Schedule::embedded().unwrap();
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1).unwrap();
    let mut env = ExperimentEnv::curriculum(&bat, &schedule, bank).unwrap();
    assert_eq!(env.phase_names(), ["tutorial-1", "tutorial-2", "default"]);
    assert_eq!(env.loop_names(), ["avoid", "approach"]);
    assert!(matches!(env.step(0), Err(SelectionError::NotReset)));
    let error = env.set_phase("finals").unwrap_err().to_string();
    assert!(error.contains("tutorial-1, tutorial-2, default"), "{error}");
    let starts: Vec<EchoInfo> = ["tutorial-1", "default"]
        .iter()
        .map(|phase| {
            env.set_phase(phase).unwrap();
            env.reset(5).unwrap()
        })
        .collect();
    assert_ne!(starts[0].pose, starts[1].pose, "each phase has its own start");
    let error = env.step(2).unwrap_err().to_string();
    assert!(error.contains("0..2 (avoid, approach)"), "{error}");
    let error = env.write_observation(&mut [0.0; 7]).unwrap_err().to_string();
    assert!(error.contains("100 values; the buffer holds 7"), "{error}");
}

#[test]
fn the_curriculum_env_steps_as_the_trainers_env_in_every_phase() {
    use brooks::{Environment, Features, SeedTree};
    use brooks_bat::training::CurriculumEnv;
    use brooks_sen::train::Curriculum;
    use rand::Rng as _;
    let bat = Bat::reference().unwrap();
    let schedule = Schedule::embedded().unwrap();
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1).unwrap();
    let mut ours = ExperimentEnv::curriculum(&bat, &schedule, bank.clone()).unwrap();
    let mut trainers = CurriculumEnv::new(&bat, &schedule.phases, bank).unwrap();
    let mut rng = SeedTree::new(9).rng();
    let (mut a, mut b) = (vec![0.0f32; 100], vec![0.0f32; 100]);
    for phase in 0..3 {
        ours.set_phase_index(phase).unwrap();
        trainers.set_phase(phase);
        for episode in 0..3u64 {
            let seed = 100 * phase as u64 + episode;
            ours.reset(seed).unwrap();
            trainers.reset(seed).unwrap();
            for t in 0.. {
                ours.write_observation(&mut a).unwrap();
                trainers.observation().write_features(&mut b);
                assert_eq!(a, b, "phase {phase} episode {episode} step {t}");
                let action = rng.gen_range(0..2usize);
                let r = ours.step(action).unwrap();
                let s = trainers.step(&action).unwrap();
                assert_eq!(
                    (r.reward, r.terminated, r.truncated),
                    (s.reward, s.terminated, s.truncated)
                );
                assert_eq!(r.info.pose, s.info.pose);
                if r.terminated || r.truncated {
                    assert!(r.label.is_some());
                    break;
                }
            }
        }
    }
}

/// Five training environments stepped together (a cochlea call of four, in one lane group or
/// two, and one alone), each now and then left still, reset or moved to another phase, give each one's
/// bits stepped alone: observations, rewards and flags over several hundred steps.
#[test]
fn the_batch_curriculum_env_gives_each_env_the_bits_it_gives_alone() {
    use brooks::{Environment, SeedTree};
    use brooks_bat::training::{BatchCurriculumEnv, CurriculumEnv};
    use brooks_sen::train::{Curriculum, Outcome, VecCurriculum};
    use rand::Rng as _;
    const N: usize = 5;
    let bat = Bat::reference().unwrap();
    let schedule = Schedule::embedded().unwrap();
    let bank = BankSpec::Procedural.open(&bat.catalog.classes, 1).unwrap();
    let mut batch = BatchCurriculumEnv::new(&bat, &schedule.phases, bank.clone(), N).unwrap();
    let mut alone: Vec<CurriculumEnv> = (0..N)
        .map(|_| CurriculumEnv::new(&bat, &schedule.phases, bank.clone()).unwrap())
        .collect();
    assert_eq!(batch.num_envs(), N);
    let mut rng = SeedTree::new(21).rng();
    let bits = |e: &brooks::BinauralEnvelope| e.left.iter().chain(&e.right).map(|v| v.to_bits()).collect::<Vec<_>>();
    let mut seed = 0u64;
    let mut reset = |i: usize, batch: &mut BatchCurriculumEnv, alone: &mut [CurriculumEnv], rng: &mut brooks::Rng| {
        let phase = rng.gen_range(0..3usize);
        batch.set_phase_of(i, phase);
        alone[i].set_phase(phase);
        seed += 1;
        let ours = bits(batch.reset_env(i, seed).unwrap());
        assert_eq!(ours, bits(alone[i].reset(seed).unwrap().0), "env {i}: reset {seed}");
    };
    for i in 0..N {
        reset(i, &mut batch, &mut alone, &mut rng);
    }
    let (mut actions, mut outcomes) = (vec![None; N], vec![Outcome::default(); N]);
    let (mut steps, mut episodes_ended) = (0, 0);
    for t in 0..400 {
        for a in actions.iter_mut() {
            // One step in six, an environment stays still.
            *a = (rng.gen_range(0..6) > 0).then(|| rng.gen_range(0..2usize));
        }
        outcomes.fill(Outcome {
            reward: f64::NAN,
            ..Outcome::default()
        });
        batch.step_envs(&actions, &mut outcomes).unwrap();
        for i in 0..N {
            let Some(action) = actions[i] else {
                assert!(
                    outcomes[i].reward.is_nan(),
                    "env {i} step {t}: a still env's outcome is left alone"
                );
                continue;
            };
            steps += 1;
            let s = alone[i].step(&action).unwrap();
            let expected = Outcome {
                reward: s.reward,
                terminated: s.terminated,
                truncated: s.truncated,
            };
            assert_eq!(outcomes[i], expected, "env {i} step {t}");
            assert_eq!(bits(batch.observation_of(i)), bits(s.observation), "env {i} step {t}");
            if s.terminated || s.truncated {
                episodes_ended += 1;
                reset(i, &mut batch, &mut alone, &mut rng);
            }
        }
        // Now and then an environment moves to another phase in the middle of its episode.
        if t % 37 == 0 {
            let (i, phase) = (rng.gen_range(0..N), rng.gen_range(0..3usize));
            batch.set_phase_of(i, phase);
            alone[i].set_phase(phase);
        }
    }
    assert!(
        steps > 1500 && episodes_ended > 0,
        "{steps} steps, {episodes_ended} episodes ended"
    );
}
