"""Batteries from Python: many episodes of an experiment, flown in Rust on every core."""

from __future__ import annotations

import json
import os
from typing import Any, Callable, Union

import numpy as np

from brooks import _brooks
from brooks.policy import Policy

#: What flies a battery: a callable (observation -> loop index), a policy file, or a Policy.
PolicyLike = Union[Callable[[np.ndarray], int], str, os.PathLike, Policy, None]


def run_battery(
    policy: PolicyLike,
    spec: str | os.PathLike,
    episodes: int | None = None,
    seed: int = 1,
    *,
    arbiter: str | None = None,
    bank: str = "procedural",
    bank_seed: int = 1,
) -> dict[str, Any]:
    """Fly ``spec`` for ``episodes`` kept episodes from ``seed`` and return what
    ``brooks run SPEC --episodes N --seed S --json`` prints: ``experiment``, ``episodes``,
    ``rates`` (each label's share, both countings) and ``loop_shares``.

    ``policy`` is any callable taking the SEN's observation (float32, 100 values) and returning
    the loop that drives; or a Brooks policy file (a path, ``"builtin:sen-default"`` or a
    :class:`Policy`), flown by the SEN in Rust; or ``None`` with ``arbiter`` naming a registered
    arbiter (``rule``, ``oracle``, ``priority``, ``fixed:avoid``, ``random``; default: the spec's).
    Episodes are the same as ``brooks run``'s for the same seed. A callable is called from the
    battery's worker threads, one at a time (each call holds the GIL), in an order that depends
    on the threads: its results are deterministic when it keeps no state between calls. An
    exception it raises cancels the battery and is raised here; so does Ctrl-C.
    """
    spec = os.fspath(spec)
    if isinstance(policy, Policy):
        policy = policy.source
    if policy is None:
        text = _brooks.run_battery(spec, episodes=episodes, seed=seed, arbiter=arbiter, bank=bank, bank_seed=bank_seed)
    elif isinstance(policy, (str, os.PathLike)):
        text = _brooks.run_battery(
            spec, episodes=episodes, seed=seed, policy=os.fspath(policy), arbiter=arbiter, bank=bank, bank_seed=bank_seed
        )
    elif callable(policy):
        text = _brooks.run_battery(spec, episodes=episodes, seed=seed, callable=policy, arbiter=arbiter, bank=bank, bank_seed=bank_seed)
    else:
        raise TypeError(f"policy must be a callable, a policy file or a brooks.Policy, not {type(policy).__name__}")
    return json.loads(text)
