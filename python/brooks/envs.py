"""The Gymnasium environments: one Brooks experiment stepped by loop choice, in Rust.

The contract is Gymnasium's (``gymnasium.Env``): ``reset(seed=s)`` starts the episode whose seed
is ``s`` — the episode a ``brooks run`` trace header with seed ``s`` records — and a reset without a
seed continues the stream of the last seeded one. ``terminated`` is the task's end (a collision,
the last food, a boundary, a loop ending the task names); ``truncated`` a limit outside it (the
task's time limit, the experiment's step cap). ``info`` holds ``pose`` (x m, y m, heading rad),
``event``, ``captures``, ``phase``, after a step ``driver`` (the loop that drove), and at an
episode's last step ``outcome`` (the label ``brooks run`` counts), ``episode_return`` and
``episode_length``.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from brooks import _brooks

#: A seed drawn for an unseeded first reset lies in [0, 2**63).
_SEED_BOUND = 2**63


def draw_seeds(rng: np.random.Generator, n: int) -> list[int]:
    """Episode seeds for resets without one, from the environment's ``np_random`` (itself seeded
    from entropy unless a seed was given): an unseeded first reset is a fresh episode."""
    return [int(s) for s in rng.integers(_SEED_BOUND, size=n)]


def check_render_mode(render_mode: str | None) -> None:
    """The environments draw nothing (``brooks view`` shows a recorded episode)."""
    if render_mode is not None:
        raise ValueError(
            f"render_mode={render_mode!r}: Brooks environments do not render; record a trace and "
            "open it with `brooks view`"
        )


def observation_space() -> spaces.Box:
    """The SEN's percept: 100 non-negative float32 envelope values (left ear, then right)."""
    return spaces.Box(low=0.0, high=np.inf, shape=(_brooks.OBSERVATION_LEN,), dtype=np.float32)


def _phase_option(options: dict[str, Any] | None) -> str | None:
    if not options:
        return None
    unknown = sorted(set(options) - {"phase"})
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; the option is 'phase' (a phase name)")
    phase = options["phase"]
    if not isinstance(phase, str):
        raise ValueError(f"options['phase'] is a phase name, got {phase!r}")
    return phase


class _SelectionEnv(gym.Env):
    """A Brooks experiment stepped by loop choice (the Rust ``ExperimentEnv``)."""

    metadata = {"render_modes": []}

    def __init__(self, core: _brooks.Env):
        self._core = core
        self.render_mode = None
        #: The loops, in action order.
        self.loop_names: tuple[str, ...] = tuple(core.loop_names)
        #: The phases one can reset into (``options={"phase": name}``).
        self.phase_names: tuple[str, ...] = tuple(core.phase_names)
        self.action_space = spaces.Discrete(len(self.loop_names))
        self.observation_space = observation_space()
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        phase = _phase_option(options)
        if seed is None and not self._seeded:
            (seed,) = draw_seeds(self.np_random, 1)
        self._seeded = True
        return self._core.reset(seed, phase)

    def step(self, action):
        return self._core.step(action)

    @property
    def phase(self) -> str:
        """The phase the next episode runs in."""
        return self._core.phase

    def set_phase(self, phase: str) -> None:
        """Move to ``phase`` (one of :attr:`phase_names`) at once, as the Rust trainer moves
        through its curriculum: the phase's task rules now, its start at the next reset. The
        running episode keeps the outcome labels of the phase it started in."""
        self._core.set_phase(phase)


class BatForagingEnv(_SelectionEnv):
    """The SEN's task: the bat of the paper in the box, choosing between avoid and approach.

    Reward, termination and phases are those of the Rust training environment: the faithful
    curriculum (``specs/experiments/foraging-train.toml``, embedded) or ``schedule``, starting in
    ``phase`` (default: the first, ``tutorial-1``; the paper's final task is ``default``).
    """

    def __init__(
        self,
        phase: str | None = None,
        schedule: str | os.PathLike | None = None,
        bank: str = "procedural",
        bank_seed: int = 1,
        render_mode: str | None = None,
    ):
        check_render_mode(render_mode)
        schedule = None if schedule is None else os.fspath(schedule)
        super().__init__(_brooks.Env(None, schedule=schedule, phase=phase, bank=bank, bank_seed=bank_seed))


class ExperimentEnv(_SelectionEnv):
    """Any experiment TOML (``spec``: a path, or an embedded experiment's name like ``box-maze``),
    with its agent's loops as the actions and its own episode rules and outcome labels."""

    def __init__(
        self, spec: str | os.PathLike, bank: str = "procedural", bank_seed: int = 1, render_mode: str | None = None
    ):
        check_render_mode(render_mode)
        super().__init__(_brooks.Env(os.fspath(spec), bank=bank, bank_seed=bank_seed))
        #: The experiment spec this environment runs.
        self.spec_path = os.fspath(spec)
