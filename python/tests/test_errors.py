"""Bad input raises the exceptions Gymnasium users expect, with messages that say what is wrong;
a Rust panic never crosses into Python."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction, ResetNeeded

import brooks
from brooks import _brooks
from conftest import BOX_MAZE


@pytest.fixture(params=["wrapped", "unwrapped"])
def env(request):
    env = gym.make("brooks/Experiment-v0", spec=BOX_MAZE)
    return env if request.param == "wrapped" else env.unwrapped


def test_step_before_reset(env):
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(0)


def test_step_after_the_episode_ended(env):
    env.reset(seed=2)
    while True:
        _, _, terminated, truncated, _ = env.step(1)
        if terminated or truncated:
            break
    with pytest.raises(ResetNeeded, match="ended|reset"):
        env.step(1)
    env.reset()
    env.step(1)  # a reset starts again


@pytest.mark.parametrize("action", [2, -1, 10**30])
def test_an_action_out_of_range(env, action):
    env.reset(seed=2)
    with pytest.raises(InvalidAction, match=r"0\.\.2 \(avoid, approach\)"):
        env.step(action)


@pytest.mark.parametrize("action", [1.0, "1", None, [1], np.float32(1)])
def test_an_action_of_the_wrong_type(env, action):
    env.reset(seed=2)
    with pytest.raises(InvalidAction, match="integer"):
        env.step(action)


@pytest.mark.parametrize("action", [1, np.int64(1), np.uint8(1), np.array(1)])
def test_what_discrete_contains_is_an_action(env, action):
    assert gym.spaces.Discrete(2).contains(action)
    env.reset(seed=2)
    env.step(action)


def test_an_unknown_spec_path():
    with pytest.raises(FileNotFoundError, match="no-such.toml.*box-maze"):
        gym.make("brooks/Experiment-v0", spec="specs/experiments/no-such.toml")


def test_an_unknown_key_in_a_spec(tmp_path):
    spec = tmp_path / "typo.toml"
    spec.write_text(open(BOX_MAZE).read().replace("max_steps", "max_stepz"))
    with pytest.raises(ValueError, match=r"typo\.toml.*max_stepz"):
        gym.make("brooks/Experiment-v0", spec=str(spec))


def test_an_unknown_phase_and_an_unknown_option():
    with pytest.raises(ValueError, match="finals.*tutorial-1, tutorial-2, default"):
        gym.make("brooks/BatForaging-v0", phase="finals")
    env = gym.make("brooks/BatForaging-v0")
    with pytest.raises(ValueError, match="finals"):
        env.reset(seed=1, options={"phase": "finals"})
    with pytest.raises(ValueError, match="speed"):
        env.reset(seed=1, options={"speed": 2})


def test_an_unknown_bank():
    with pytest.raises(ValueError, match="bank `nowhere`"):
        gym.make("brooks/Experiment-v0", spec=BOX_MAZE, bank="nowhere")
    with pytest.raises(ValueError, match="/no/such/folder: cannot read the folder"):
        gym.make("brooks/Experiment-v0", spec=BOX_MAZE, bank="measured:/no/such/folder")


def test_a_schedule_for_another_number_of_loops(tmp_path):
    schedule = tmp_path / "train.toml"
    text = brooks_schedule_text().replace("actions = 2", "actions = 3")
    schedule.write_text(text)
    for phase in ("tutorial-1.toml", "tutorial-2.toml", "foraging.toml"):
        (tmp_path / phase).write_text(open(BOX_MAZE.replace("box-maze.toml", phase)).read())
    with pytest.raises(ValueError, match=r"architecture\.actions.*3 actions.*2 loops"):
        gym.make("brooks/BatForaging-v0", schedule=str(schedule))


def brooks_schedule_text() -> str:
    return open(BOX_MAZE.replace("box-maze.toml", "foraging-train.toml")).read()


def test_a_rust_panic_reaches_python_as_a_runtime_error():
    with pytest.raises(RuntimeError, match="internal error in Brooks.*deliberate"):
        _brooks._panic_inside_brooks()
    # The extension still works afterwards.
    gym.make("brooks/Experiment-v0", spec=BOX_MAZE).reset(seed=1)


def test_bad_policies(tmp_path):
    with pytest.raises(FileNotFoundError):
        brooks.Policy("no/such/policy.safetensors")
    never = tmp_path / "never.safetensors"
    with pytest.raises(ValueError, match="layer 0.*100 come in"):
        brooks.save_policy(never, [(np.zeros((50, 2)), np.zeros(2))])
    with pytest.raises(ValueError, match="2 Q-values.*3 actions"):
        brooks.save_policy(never, [(np.zeros((100, 2)), np.zeros(2))], actions=["a", "b", "c"])
    with pytest.raises(FileNotFoundError, match="no folder"):
        brooks.save_policy(tmp_path / "missing" / "p.safetensors", brooks.Policy().layers())
    assert not never.exists()
    broken = tmp_path / "broken.safetensors"
    broken.write_bytes(b"not a policy")
    with pytest.raises(ValueError, match="broken.safetensors"):
        brooks.Policy(broken)


@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes")
def test_rendering_is_refused_with_a_pointer_to_the_viewer():
    with pytest.raises(ValueError, match="brooks view"):
        gym.make("brooks/Experiment-v0", spec=BOX_MAZE, render_mode="human")
    with pytest.raises(ValueError, match="brooks view"):
        gym.make_vec("brooks/BatForaging-v0", num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array")


def test_one_environment_serves_one_thread_at_a_time():
    """A second thread gets a clear error instead of waiting (which could deadlock on the GIL)."""
    import threading

    env = gym.make("brooks/Experiment-v0", spec=BOX_MAZE).unwrapped
    env.reset(seed=1)
    errors, stop = [], threading.Event()

    def other_thread():
        while not stop.is_set():
            try:
                env.phase
            except RuntimeError as e:
                errors.append(str(e))
                return

    thread = threading.Thread(target=other_thread)
    thread.start()
    try:
        for _ in range(3000):
            _, _, terminated, truncated, _ = env.step(1)
            if terminated or truncated:
                env.reset()
            if errors:
                break
    finally:
        stop.set()
        thread.join(timeout=10)
    assert not thread.is_alive(), "no deadlock"
    assert errors and "another thread" in errors[0]
