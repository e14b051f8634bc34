"""Batteries from Python equal `brooks run`'s, whatever flies them: a policy file, a callable, a
policy saved from Python."""

from __future__ import annotations

import _thread
import signal
import threading
import time

import numpy as np
import pytest
from gymnasium.error import InvalidAction

import brooks
from conftest import BOX_MAZE

EPISODES = ["--episodes", "12", "--seed", "2"]


def test_a_policy_file_flies_as_brooks_run_flies_it(brooks_cli):
    ours = brooks.run_battery("builtin:sen-default", BOX_MAZE, episodes=12, seed=2)
    assert ours == brooks_cli.run_json("run", BOX_MAZE, "--arbiter", "sen", *EPISODES)
    assert ours["episodes"] == 12 and set(ours["loop_shares"]) == {"avoid", "approach"}


def test_a_callable_flies_as_the_arbiter_it_imitates(brooks_cli):
    def always_avoid(observation):
        assert observation.shape == (100,) and observation.dtype == np.float32
        return 0

    ours = brooks.run_battery(always_avoid, BOX_MAZE, episodes=12, seed=2)
    assert ours == brooks_cli.run_json("run", BOX_MAZE, "--arbiter", "fixed:avoid", *EPISODES)


def test_the_policy_as_a_python_callable_equals_the_sen_in_rust():
    policy = brooks.Policy()
    assert policy.actions == ("avoid", "approach") and policy.hash.startswith("sha256:")
    in_rust = brooks.run_battery(policy, BOX_MAZE, episodes=8, seed=3)
    from_python = brooks.run_battery(lambda observation: policy(observation), BOX_MAZE, episodes=8, seed=3)
    assert from_python["rates"] == in_rust["rates"]
    assert from_python["loop_shares"] == in_rust["loop_shares"]


def test_a_policy_saved_from_python_flies_in_brooks_run(brooks_cli, tmp_path):
    """The committed policy's layers, written back by save_policy: `brooks run --policy` flies the
    new file as it flies the original, and `brooks policy inspect` accepts it."""
    path = tmp_path / "from-python.safetensors"
    layers = brooks.Policy().layers()
    assert [w.shape for w, _ in layers] == [(100, 128), (128, 128), (128, 128), (128, 64), (64, 2)]
    digest = brooks.save_policy(path, layers, notes={"trained": "in Python"}, iterations=7)
    assert digest == brooks.Policy(path).hash
    inspected = brooks_cli.run_json("policy", "inspect", str(path))
    assert inspected["actions"] == ["avoid", "approach"]
    ours = brooks_cli.run_json("run", BOX_MAZE, "--policy", str(path), *EPISODES)
    assert ours == brooks_cli.run_json("run", BOX_MAZE, "--arbiter", "sen", *EPISODES)
    observation = np.linspace(0, 1, 100, dtype=np.float32)
    np.testing.assert_array_equal(brooks.Policy(path).q_values(observation), brooks.Policy().q_values(observation))


def test_a_named_arbiter_and_the_specs_default():
    rule = brooks.run_battery(None, BOX_MAZE, episodes=6, seed=1, arbiter="rule")
    assert rule["episodes"] == 6
    assert brooks.run_battery(None, BOX_MAZE, episodes=6, seed=1) == rule, "box-maze names no arbiter: rule"


def test_errors_of_a_callable_reach_the_caller():
    class Boom(Exception):
        pass

    def explode(observation):
        raise Boom("from the policy")

    with pytest.raises(Boom, match="from the policy"):
        brooks.run_battery(explode, BOX_MAZE, episodes=3)
    with pytest.raises(InvalidAction, match=r"action 7 is not a loop: the actions are 0\.\.2 \(avoid, approach\)"):
        brooks.run_battery(lambda o: 7, BOX_MAZE, episodes=3)
    with pytest.raises(InvalidAction, match="integer"):
        brooks.run_battery(lambda o: "avoid", BOX_MAZE, episodes=3)
    with pytest.raises(TypeError, match="policy must be"):
        brooks.run_battery(3.5, BOX_MAZE, episodes=3)
    with pytest.raises(ValueError, match="one of a callable"):
        brooks._brooks.run_battery(BOX_MAZE, callable=lambda o: 0, arbiter="rule")


def test_a_failing_callable_cancels_the_battery():
    calls = []

    def fail_once(observation):
        calls.append(1)
        raise KeyError("nope")

    started = time.perf_counter()
    with pytest.raises(KeyError):
        brooks.run_battery(fail_once, BOX_MAZE, episodes=100_000)
    assert len(calls) <= 8, "no calls after the first error (one per worker at most)"
    assert time.perf_counter() - started < 30, "the battery stopped, it did not fly 100,000 episodes"


def test_ctrl_c_interrupts_a_battery():
    """An interrupt (as Ctrl-C sends) while a long battery flies in Rust stops it. Python's own
    SIGINT handler is installed for the test: a process started in the background (CI) may
    have SIGINT ignored, and then Python never sees one."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(1.0, _thread.interrupt_main)
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            # About a minute on two cores if the interrupt were not heard.
            brooks.run_battery(None, BOX_MAZE, episodes=5000, arbiter="rule")
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - started < 20
