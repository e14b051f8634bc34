"""The vector environment: N Brooks environments stepped in Rust on every core, the GIL released.

Sub-environment ``i`` is the single environment reset with seed ``s + i`` after
``reset(seed=s)``; it then continues its own seed stream, as a single environment does. Autoreset
is Gymnasium's next-step mode (``metadata["autoreset_mode"]``): the step after an episode's last
one resets that sub-environment, ignores its action and returns reward 0 and neither flag.
Observations are written into one preallocated float32 array (``copy=False`` returns it itself).
"""

from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from brooks import _brooks
from brooks.envs import _phase_option, check_render_mode, draw_seeds, observation_space

#: The info keys whose values are strings (object arrays).
_TEXT_KEYS = ("event", "phase", "driver", "outcome")


class BrooksVectorEnv(VectorEnv):
    """``num_envs`` environments of ``spec`` (an experiment) or, without one, the SEN's curriculum,
    on ``threads`` threads, the caller's included (default: one per core). The caller's thread
    steps the first run of environments, a worker each other run, always the same one; idle
    workers spin a little before they sleep (``python/src/crew.rs``), so that back-to-back steps
    find them awake. ``close()`` stops the workers."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        spec: str | os.PathLike | None = None,
        *,
        schedule: str | os.PathLike | None = None,
        phase: str | None = None,
        bank: str = "procedural",
        bank_seed: int = 1,
        copy: bool = True,
        threads: int | None = None,
        render_mode: str | None = None,
    ):
        check_render_mode(render_mode)
        self.render_mode = None
        self._core = _brooks.VectorEnv(
            num_envs,
            None if spec is None else os.fspath(spec),
            schedule=None if schedule is None else os.fspath(schedule),
            phase=phase,
            bank=bank,
            bank_seed=bank_seed,
            threads=threads,
        )
        self.num_envs = num_envs
        self.copy = copy
        self.loop_names: tuple[str, ...] = tuple(self._core.loop_names)
        self.single_observation_space = observation_space()
        self.single_action_space = spaces.Discrete(len(self.loop_names))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._observations = np.zeros((num_envs, _brooks.OBSERVATION_LEN), dtype=np.float32)
        self._seeded = False

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        """Sub-environment ``i`` gets ``seed + i``, or ``seed[i]``; ``None`` continues its stream,
        or before any seeded reset draws a seed from ``np_random``."""
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = [None] * self.num_envs if seed is None else list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
        if not self._seeded:
            drawn = draw_seeds(self.np_random, self.num_envs)
            seeds = [d if s is None else s for s, d in zip(seeds, drawn)]
        return [None if s is None else int(s) for s in seeds]

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        if isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))  # seeds np_random, as Gymnasium's vector envs do
        seeds = self._seeds(seed)
        infos = self._core.reset(seeds, self._observations, _phase_option(options))
        self._seeded = True
        return self._out(), self._infos(infos)

    def step(self, actions):
        rewards, terminated, truncated, infos = self._core.step(actions, self._observations)
        return self._out(), rewards, terminated, truncated, self._infos(infos)

    def close_extras(self, **kwargs) -> None:
        self._core = None  # the Rust side stops and joins its workers when dropped

    def _out(self) -> np.ndarray:
        return self._observations.copy() if self.copy else self._observations

    @staticmethod
    def _infos(infos: dict) -> dict:
        for key in _TEXT_KEYS:
            values = np.empty(len(infos[key]), dtype=object)
            values[:] = infos[key]
            infos[key] = values
        return infos


class BatForagingVectorEnv(BrooksVectorEnv):
    """``brooks/BatForaging-v0`` vectorised (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)."""

    def __init__(self, num_envs: int, phase: str | None = None, schedule=None, **kwargs):
        super().__init__(num_envs, None, schedule=schedule, phase=phase, **kwargs)


class ExperimentVectorEnv(BrooksVectorEnv):
    """``brooks/Experiment-v0`` vectorised."""

    def __init__(self, num_envs: int, spec, **kwargs):
        super().__init__(num_envs, spec, **kwargs)
