"""Steps per second of the Python environments, back to back with `brooks bench env`.

    python python/benchmarks/bench_env.py --brooks target/release/brooks

Every figure is the same task (`specs/experiments/foraging.toml`, the SEN's final phase), random
actions drawn beforehand, resets included, after as many untimed warm-up steps, as `brooks bench
env` times the Rust training environment. The single environment is `gymnasium.make`'s, with the
wrappers it adds; the vector environment steps `--num-envs` environments on every core.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time

import gymnasium as gym
import numpy as np

import brooks  # noqa: F401  (registers the environments)


def single(steps: int, seed: int) -> float:
    env = gym.make("brooks/BatForaging-v0", phase="default")
    actions = np.random.default_rng(seed).integers(0, 2, size=2 * steps).tolist()
    env.reset(seed=0)
    episode = 0

    def run(chunk):
        nonlocal episode
        step = env.step
        for action in chunk:
            _, _, terminated, truncated, _ = step(action)
            if terminated or truncated:
                episode += 1
                env.reset(seed=episode)

    run(actions[:steps])
    started = time.perf_counter()
    run(actions[steps:])
    return steps / (time.perf_counter() - started)


def vector(steps: int, num_envs: int, seed: int) -> float:
    envs = gym.make_vec(
        "brooks/BatForaging-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", phase="default", copy=False
    )
    calls = max(1, steps // num_envs)
    actions = np.random.default_rng(seed).integers(0, 2, size=(2 * calls, num_envs))
    envs.reset(seed=0)
    for a in actions[:calls]:
        envs.step(a)
    started = time.perf_counter()
    for a in actions[calls:]:
        envs.step(a)
    return calls * num_envs / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--num-envs", type=int, nargs="+", default=[2, 4, 8, 16])
    parser.add_argument("--brooks", default="target/release/brooks", help="the brooks binary (release build)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    rust = subprocess.run(
        [args.brooks, "bench", "env", "--steps", str(args.steps), "--spec", "specs/experiments/foraging.toml", "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    rust_steps = json.loads(rust.stdout.strip().splitlines()[-1])["steps_per_s"]
    one = single(args.steps, args.seed)
    result = {
        "brooks_bench_env_steps_per_s": round(rust_steps),
        "python_single_steps_per_s": round(one),
        "single_vs_rust": round(one / rust_steps, 3),
        "python_us_per_step": round(1e6 / one, 1),
        "vs_tf_agents_26_2_ms": round(26.2e-3 * one, 1),
    }
    for n in args.num_envs:
        rate = vector(args.steps, n, args.seed)
        result[f"vector_{n}_steps_per_s"] = round(rate)
        result[f"vector_{n}_vs_single"] = round(rate / one, 2)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
