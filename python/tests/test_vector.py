"""The vector environment: N environments stepped in Rust in parallel equal N single ones."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction, ResetNeeded
from gymnasium.vector import AutoresetMode

import brooks
from conftest import BOX_MAZE

N = 3


def make_vector(env_id="brooks/BatForaging-v0", **kwargs):
    return gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)


@pytest.mark.parametrize(
    "env_id, kwargs, threads",
    [
        ("brooks/BatForaging-v0", {"phase": "tutorial-1"}, None),
        ("brooks/Experiment-v0", {"spec": BOX_MAZE}, 1),
        ("brooks/Experiment-v0", {"spec": BOX_MAZE}, 2),
        ("brooks/Experiment-v0", {"spec": BOX_MAZE}, 3),
    ],
)
def test_the_vector_env_equals_n_single_envs(env_id, kwargs, threads):
    """Next-step autoreset: the step after an end resets that environment; singles do the same
    by hand, with the seeds the vector env gives them (s + i, then each one's own stream).
    The same on any number of threads (runs of 3, of 2 and 1, of 1 each)."""
    vector = make_vector(env_id, threads=threads, **kwargs)
    assert isinstance(vector.unwrapped, brooks.BrooksVectorEnv)
    singles = [gym.make(env_id, **kwargs).unwrapped for _ in range(N)]
    observations, infos = vector.reset(seed=40)
    for i, single in enumerate(singles):
        observation, info = single.reset(seed=40 + i)
        np.testing.assert_array_equal(observations[i], observation)
        assert tuple(infos["pose"][i]) == info["pose"]
    rng = np.random.default_rng(0)
    ended = [False] * N
    episodes_ended = 0
    for t in range(400):
        actions = rng.integers(0, 2, size=N)
        observations, rewards, terminated, truncated, infos = vector.step(actions)
        for i, single in enumerate(singles):
            if ended[i]:
                observation, info = single.reset()
                reward, term, trunc = 0.0, False, False
                assert not infos["_driver"][i] and not infos["_outcome"][i]
            else:
                observation, reward, term, trunc, info = single.step(actions[i])
                assert infos["_driver"][i] and infos["driver"][i] == info["driver"]
            np.testing.assert_array_equal(observations[i], observation, err_msg=f"step {t} env {i}")
            assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc)
            assert tuple(infos["pose"][i]) == info["pose"]
            assert infos["captures"][i] == info["captures"]
            assert infos["_outcome"][i] == ("outcome" in info)
            if "outcome" in info:
                assert infos["outcome"][i] == info["outcome"]
                assert infos["episode_return"][i] == info["episode_return"]
                episodes_ended += 1
            ended[i] = term or trunc
    assert episodes_ended >= 2, "the run crosses autoresets"


def test_the_vector_env_declares_its_spaces_and_autoreset_mode():
    vector = make_vector()
    assert vector.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert vector.num_envs == N
    assert vector.single_action_space == gym.spaces.Discrete(2)
    assert vector.action_space == gym.spaces.MultiDiscrete([2] * N)
    assert vector.observation_space.shape == (N, 100)
    observations, _ = vector.reset(seed=1)
    assert vector.observation_space.contains(observations)


def test_observations_go_into_one_preallocated_array():
    vector = brooks.BrooksVectorEnv(N, BOX_MAZE, copy=False)
    first, _ = vector.reset(seed=1)
    second = vector.step(np.ones(N, dtype=np.int64))[0]
    assert first is second and first.dtype == np.float32 and first.flags.c_contiguous
    copying = brooks.BrooksVectorEnv(N, BOX_MAZE)
    a, _ = copying.reset(seed=1)
    b = copying.step([1] * N)[0]
    assert a is not b


def test_a_bad_observation_buffer_is_refused_before_anything_moves():
    from brooks import _brooks

    core = _brooks.VectorEnv(2, BOX_MAZE)
    out = np.zeros((2, 100), dtype=np.float32)
    core.reset([1, 2], out)
    with pytest.raises(ValueError, match="holds 100 values, the environments write 200"):
        core.step([1, 1], np.zeros((1, 100), dtype=np.float32))
    fresh = _brooks.VectorEnv(2, BOX_MAZE)
    fresh_out = np.zeros((2, 100), dtype=np.float32)
    fresh.reset([1, 2], fresh_out)
    core.step([1, 1], out)
    fresh.step([1, 1], fresh_out)
    np.testing.assert_array_equal(out, fresh_out)


def test_close_stops_the_vector_env():
    """close() joins the worker threads (counted as the process's tasks, on Linux)."""
    import gc
    import os

    tasks = "/proc/self/task"
    if not os.path.isdir(tasks):
        pytest.skip("counting threads needs /proc")
    before = len(os.listdir(tasks))
    vector = brooks.BrooksVectorEnv(3, BOX_MAZE, threads=3)
    vector.reset(seed=1)
    assert len(os.listdir(tasks)) == before + 2, "the caller and two workers"
    vector.close()
    gc.collect()
    assert len(os.listdir(tasks)) == before
    assert vector.closed


def test_seeds_may_be_given_one_per_environment():
    vector = brooks.BrooksVectorEnv(N, BOX_MAZE)
    a, _ = vector.reset(seed=[7, 8, 9])
    b, _ = vector.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="2 seeds for 3"):
        vector.reset(seed=[1, 2])


def test_bad_vector_input():
    vector = brooks.BrooksVectorEnv(N, BOX_MAZE)
    with pytest.raises(ResetNeeded):
        vector.step([0] * N)
    vector.reset(seed=1)
    with pytest.raises(InvalidAction, match="2 actions for 3"):
        vector.step([0, 1])
    with pytest.raises(InvalidAction, match="action 2 is not a loop"):
        vector.step([0, 2, 1])
    with pytest.raises(InvalidAction, match="integer"):
        vector.step([0, 0.5, 1])
    with pytest.raises(ValueError, match="at least 1"):
        brooks.BrooksVectorEnv(0, BOX_MAZE)
    # The refused steps moved nothing: the next one is a fresh env's first step.
    fresh = brooks.BrooksVectorEnv(N, BOX_MAZE)
    fresh.reset(seed=1)
    np.testing.assert_array_equal(vector.step([0, 1, 1])[0], fresh.step([0, 1, 1])[0])


def test_unseeded_first_resets_are_fresh_episodes():
    a = [brooks.BrooksVectorEnv(N, BOX_MAZE).reset()[1]["pose"] for _ in range(2)]
    assert not np.array_equal(a[0], a[1]), "two unseeded vector envs start apart"
    assert len({tuple(p) for p in a[0]}) == N, "and so do their sub-environments"
    mixed = brooks.BrooksVectorEnv(N, BOX_MAZE)
    _, infos = mixed.reset(seed=[5, None, None])
    single = gym.make("brooks/Experiment-v0", spec=BOX_MAZE).unwrapped
    assert tuple(infos["pose"][0]) == single.reset(seed=5)[1]["pose"]
    assert tuple(infos["pose"][1]) != tuple(infos["pose"][2])
