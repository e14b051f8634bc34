"""Brooks policy files (``brooks-sen/1`` safetensors, checked by content hash) from Python."""

from __future__ import annotations

import os
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from brooks import _brooks

#: The bat's loops, in the order the paper's SEN chooses between them.
BAT_LOOPS = ("avoid", "approach")


class Policy:
    """A policy file flown as a callable: ``policy(observation)`` is the loop with the highest
    Q-value (the first on ties, as the SEN arbiter chooses). ``source`` is a path or
    ``"builtin:sen-default"``, the committed policy."""

    def __init__(self, source: str | os.PathLike = "builtin:sen-default"):
        self._core = _brooks.Policy(os.fspath(source))

    @property
    def source(self) -> str:
        return self._core.source

    @property
    def hash(self) -> str:
        """The verified content hash, ``sha256:…``."""
        return self._core.hash

    @property
    def actions(self) -> tuple[str, ...]:
        """The loops, in action order."""
        return tuple(self._core.actions)

    def layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(weight inputs × outputs, bias) of each layer, as :func:`save_policy` takes them."""
        return self._core.layers()

    def q_values(self, observation: np.ndarray) -> np.ndarray:
        return self._core.q_values(np.ascontiguousarray(observation, dtype=np.float32))

    def __call__(self, observation: np.ndarray) -> int:
        return int(np.argmax(self.q_values(observation)))


def save_policy(
    path: str | os.PathLike,
    layers: Iterable[tuple[Any, Any]],
    actions: Sequence[str] = BAT_LOOPS,
    *,
    seed: int = 0,
    iterations: int = 0,
    training_spec: str = "",
    notes: Mapping[str, Any] | None = None,
) -> str:
    """Write a policy file that ``brooks run --policy PATH`` flies and return its content hash.

    ``layers``: (weight, bias) pairs, weight of shape (inputs, outputs) — y = x·W + b, ReLU
    between layers — the first taking the 100 observation values, the last giving one Q-value per
    action. ``notes`` are free text the file keeps (how it was trained)."""
    arrays = [
        (np.ascontiguousarray(w, dtype=np.float32), np.ascontiguousarray(b, dtype=np.float32).reshape(-1))
        for w, b in layers
    ]
    notes = {str(k): str(v) for k, v in (notes or {}).items()}
    return _brooks.save_policy(
        os.fspath(path), arrays, list(actions), seed=seed, iterations=iterations, training_spec=training_spec, notes=notes
    )


#: Layers of a torch network that keep a policy file's arithmetic (x·W + b, then ReLU).
_NEUTRAL = {"Flatten", "Identity", "Sequential", "ReLU"}


def layers_from_torch(module) -> list[tuple[np.ndarray, np.ndarray]]:
    """The (weight, bias) pairs of a torch MLP of ``Linear`` layers with ``ReLU`` between them
    (e.g. Stable-Baselines3 DQN's ``model.q_net.q_net``), in :func:`save_policy`'s form.
    Refuses any other layer, whose arithmetic a policy file cannot hold."""
    layers = []
    kinds = []
    for child in module.modules():
        kind = type(child).__name__
        if kind == "Linear":
            weight = child.weight.detach().cpu().numpy().T
            bias = child.bias.detach().cpu().numpy()
            layers.append((weight, bias))
            kinds.append(kind)
        elif kind == "ReLU":
            kinds.append(kind)
        elif kind not in _NEUTRAL:
            raise ValueError(f"a policy file holds Linear layers with ReLU between them; {kind} is neither")
    expected = ["Linear" if i % 2 == 0 else "ReLU" for i in range(2 * len(layers) - 1)]
    if kinds != expected:
        raise ValueError(f"a policy file holds Linear layers with one ReLU between each two; this network has {kinds}")
    return layers
