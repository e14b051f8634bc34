"""The registered environments: Gymnasium's contract, determinism, and value-for-value equality
with the episodes `brooks run` records."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import brooks
from conftest import BOX_MAZE, SPECS, read_trace

ENVS = {
    "brooks/BatForaging-v0": {},
    "brooks/Experiment-v0": {"spec": BOX_MAZE},
}


@pytest.mark.parametrize("env_id", sorted(ENVS))
def test_gymnasiums_checker_passes_on_every_registered_env(env_id):
    env = gym.make(env_id, **ENVS[env_id])
    check_env(env.unwrapped, skip_render_check=True)
    # And through the wrappers `make` adds (the passive checker, order enforcing).
    observation, _ = env.reset(seed=3)
    assert env.observation_space.contains(observation)
    env.step(env.action_space.sample())


def test_every_registered_id_is_ours():
    assert set(ENVS) == set(brooks.ENV_IDS) <= set(gym.registry)


def test_spaces_and_info_say_what_the_bat_does():
    env = gym.make("brooks/Experiment-v0", spec=BOX_MAZE)
    assert env.action_space == gym.spaces.Discrete(2)
    assert env.observation_space.shape == (100,) and env.observation_space.dtype == np.float32
    assert env.unwrapped.loop_names == ("avoid", "approach")
    observation, info = env.reset(seed=11)
    assert observation.dtype == np.float32 and observation.shape == (100,)
    assert set(info) == {"pose", "event", "captures", "phase"}
    x, y, heading = info["pose"]
    assert -6.0 < y < -5.0, "box-maze starts in the south tunnel"
    ended = False
    for t in range(700):
        observation, reward, terminated, truncated, info = env.step(t % 2)
        assert info["driver"] == ("avoid", "approach")[t % 2]
        assert not (terminated and truncated), "terminated and truncated are kept apart"
        if terminated or truncated:
            ended = True
            break
        assert "outcome" not in info, "the outcome comes with the last step"
    assert ended, "box-maze ends within its 600-step limit"
    assert info["outcome"] in {"success", "miss", "bail", "wrong_way", "collision_intentional", "collision_accidental"}
    assert info["episode_length"] == t + 1


def test_an_experiment_is_named_by_path_or_by_its_embedded_name():
    by_path = gym.make("brooks/Experiment-v0", spec=BOX_MAZE).unwrapped
    by_name = gym.make("brooks/Experiment-v0", spec="box-maze").unwrapped
    a, _ = by_path.reset(seed=4)
    b, _ = by_name.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    assert "box-maze" in brooks.embedded_experiments()


def episode(env, seed, actions):
    """Everything an episode returns, for a seed and an action sequence (cycled)."""
    out = [env.reset(seed=seed)]
    for t in range(2000):
        step = env.step(actions[t % len(actions)])
        out.append(step)
        if step[2] or step[3]:
            return out
    raise AssertionError("no end in 2000 steps")


def assert_same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]


@pytest.mark.parametrize("env_id", sorted(ENVS))
def test_same_seed_and_actions_give_the_same_episode(env_id):
    actions = [1, 1, 0, 1, 0, 0, 1]
    first = episode(gym.make(env_id, **ENVS[env_id]), 21, actions)
    env = gym.make(env_id, **ENVS[env_id])
    episode(env, 5, actions)  # another episode in between changes nothing
    assert_same(first, episode(env, 21, actions))
    assert len(first) > 5


def test_unseeded_resets_continue_the_seeded_stream():
    def three(env):
        starts = [env.reset(seed=8)[0]]
        starts += [env.reset()[0] for _ in range(2)]
        return starts

    env = gym.make("brooks/Experiment-v0", spec=BOX_MAZE)
    a, b = three(env), three(env)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    poses = [gym.make("brooks/Experiment-v0", spec=BOX_MAZE).unwrapped]
    infos = [poses[0].reset(seed=8)[1]["pose"], poses[0].reset()[1]["pose"]]
    assert infos[0] != infos[1], "the next episode starts elsewhere"


def test_unseeded_first_resets_are_fresh_episodes():
    starts = [gym.make("brooks/Experiment-v0", spec=BOX_MAZE).reset()[1]["pose"] for _ in range(2)]
    assert starts[0] != starts[1]


def test_the_foraging_task_is_the_foraging_experiment():
    """BatForaging-v0's final phase (no cap, as the trainer steps it) and Experiment-v0 on
    foraging.toml (whose cap the episodes never reach) give the same episodes."""
    actions = [1, 0, 1, 1, 0]
    task = gym.make("brooks/BatForaging-v0", phase="default").unwrapped
    experiment = gym.make("brooks/Experiment-v0", spec=str(SPECS / "foraging.toml")).unwrapped
    a, b = episode(task, 9, actions), episode(experiment, 9, actions)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:-1] == y[1:-1]
        assert {k: v for k, v in x[-1].items() if k != "phase"} == {k: v for k, v in y[-1].items() if k != "phase"}
    assert len(a) == len(b) > 20


def test_phases_are_reset_options_and_make_arguments():
    env = gym.make("brooks/BatForaging-v0")
    assert env.unwrapped.phase_names == ("tutorial-1", "tutorial-2", "default")
    assert env.reset(seed=1)[1]["phase"] == "tutorial-1"
    assert env.reset(seed=1, options={"phase": "default"})[1]["phase"] == "default"
    assert env.reset(seed=1)[1]["phase"] == "default", "a phase stays until changed"
    later = gym.make("brooks/BatForaging-v0", phase="default")
    np.testing.assert_array_equal(later.reset(seed=1)[0], env.reset(seed=1)[0])


@pytest.mark.parametrize(
    "arbiter, spec",
    [("rule", "box-maze.toml"), ("sen", "box-maze.toml"), ("sen", "heat-map.toml")],
)
def test_a_rust_trace_replays_value_for_value(brooks_cli, tmp_path, arbiter, spec):
    """`brooks run` flies and records; the environment, reset with each header's seed and stepped
    with the recorded choices, gives every percept, reward, flag, pose, event and label."""
    trace = tmp_path / "trace.jsonl"
    args = [str(SPECS / spec), "--arbiter", arbiter, "--episodes", "4", "--seed", "5"]
    rates = brooks_cli.run_json("run", *args, "--trace", str(trace), "--trace-percepts")
    env = gym.make("brooks/Experiment-v0", spec=str(SPECS / spec)).unwrapped
    labels, steps = [], 0
    for recorded in read_trace(trace):
        observation, info = env.reset(seed=recorded["header"]["seed"])
        assert info["pose"] == tuple(recorded["reset"]["info"]["pose"].values())
        for step in recorded["steps"]:
            percept = np.array(step["percept"]["left"] + step["percept"]["right"], dtype=np.float32)
            np.testing.assert_array_equal(observation, percept)
            action = step["decision"]["choice"]["select"]
            observation, reward, terminated, truncated, info = env.step(action)
            assert (reward, terminated, truncated) == (step["reward"], step["terminated"], step["truncated"])
            assert info["pose"] == tuple(step["info"]["pose"].values())
            assert info["event"] == step["info"]["event"]["kind"]
            assert info["captures"] == step["info"]["level"]
            assert info["driver"] == recorded["header"]["loops"][action]
            steps += 1
        assert terminated or truncated
        assert info["episode_length"] == recorded["end"]["steps"]
        assert info["episode_return"] == recorded["end"]["total_reward"]
        labels.append(info["outcome"])
    kept = [label for label in labels if label != "discarded"]
    assert len(kept) == rates["episodes"] == 4
    for label in {"success", "miss", "bail", "wrong_way"}:
        assert kept.count(label) / len(kept) == rates["rates"][label], label
    assert steps > 100
