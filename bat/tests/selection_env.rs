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
