"""Stable-Baselines3 interoperability (skipped where stable-baselines3 is not installed: it needs
torch). `python/examples/train_dqn_sb3.py` is the full run; this is its short form."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import brooks
from conftest import BOX_MAZE

sb3 = pytest.importorskip("stable_baselines3", reason="stable-baselines3 is not installed (pip install stable-baselines3)")
torch = pytest.importorskip("torch")


@pytest.mark.parametrize("kwargs", [{"id": "brooks/BatForaging-v0"}, {"id": "brooks/Experiment-v0", "spec": BOX_MAZE}])
def test_stable_baselines3s_checker_passes(kwargs):
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(**kwargs).unwrapped, warn=False)


def test_a_short_dqn_run_saves_a_policy_that_flies_in_rust(tmp_path):
    env = gym.make("brooks/BatForaging-v0")
    model = sb3.DQN("MlpPolicy", env, policy_kwargs={"net_arch": [128, 128, 128, 64]}, learning_starts=200, seed=1)
    model.learn(total_timesteps=1500)
    path = tmp_path / "dqn.safetensors"
    brooks.save_policy(path, brooks.layers_from_torch(model.q_net.q_net), actions=env.unwrapped.loop_names)
    policy = brooks.Policy(path)
    observations = np.random.default_rng(0).uniform(0, 1, size=(16, 100)).astype(np.float32)
    with torch.no_grad():
        expected = model.q_net(torch.as_tensor(observations)).numpy()
    for observation, q in zip(observations, expected):
        np.testing.assert_allclose(policy.q_values(observation), q, rtol=1e-5, atol=1e-5)
    result = brooks.run_battery(path, BOX_MAZE, episodes=4, seed=1)
    assert result["episodes"] == 4


def test_layers_from_torch_refuses_what_a_policy_file_cannot_hold():
    with pytest.raises(ValueError, match="Tanh"):
        brooks.layers_from_torch(torch.nn.Sequential(torch.nn.Linear(100, 8), torch.nn.Tanh(), torch.nn.Linear(8, 2)))
    with pytest.raises(ValueError, match="one ReLU between"):
        brooks.layers_from_torch(torch.nn.Sequential(torch.nn.Linear(100, 8), torch.nn.Linear(8, 2)))
