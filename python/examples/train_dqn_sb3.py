"""Train Stable-Baselines3's DQN on the bat's task, save it as a Brooks policy, fly it in Rust.

    pip install ./python stable-baselines3
    python python/examples/train_dqn_sb3.py --timesteps 300000 --out sb3-dqn.safetensors
    brooks run specs/experiments/box-maze.toml --policy sb3-dqn.safetensors

The network has the paper's shape (100 → 128, 128, 128, 64 → 2, ReLU), so the trained weights fit
a Brooks policy file. The curriculum is the faithful schedule's, in proportion: the two tutorials
for the first fifth of the steps each, then the final task (`default`, 11 foods in the box). The
hyperparameters are Stable-Baselines3's usual ones for a small task, not the paper's TF-Agents
settings (those are `brooks train specs/experiments/foraging-train.toml`). At the end the policy
flies the box-maze battery in Rust (`brooks.run_battery`), beside the committed SEN.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_checker import check_env

import brooks

#: The faithful schedule's phases, with the share of the training each opens at.
CURRICULUM = (("tutorial-1", 0.0), ("tutorial-2", 0.2), ("default", 0.4))


class Curriculum(BaseCallback):
    """Moves the environment to the next phase at its share of the steps, as `brooks train` does."""

    def __init__(self, total: int):
        super().__init__()
        self.total = total
        self.phase = None

    def _on_step(self) -> bool:
        phase = [name for name, share in CURRICULUM if self.num_timesteps >= share * self.total][-1]
        if phase != self.phase:
            self.phase = phase
            self.training_env.env_method("set_phase", phase)
            if self.verbose:
                print(f"step {self.num_timesteps}: phase {phase}")
        return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", default="sb3-dqn.safetensors")
    parser.add_argument("--episodes", type=int, default=500, help="box-maze episodes to evaluate with")
    parser.add_argument("--spec", default="specs/experiments/box-maze.toml")
    args = parser.parse_args()

    env = gym.make("brooks/BatForaging-v0")
    check_env(env.unwrapped)  # Stable-Baselines3's own checker
    model = DQN(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": [128, 128, 128, 64]},  # the paper's SEN
        learning_rate=1e-4,
        buffer_size=200_000,
        learning_starts=1000,
        batch_size=256,
        gamma=0.99,
        train_freq=4,
        target_update_interval=2000,
        exploration_fraction=0.3,
        exploration_final_eps=0.05,
        seed=args.seed,
        verbose=0,
    )
    started = time.time()
    model.learn(total_timesteps=args.timesteps, callback=Curriculum(args.timesteps))
    seconds = time.time() - started

    digest = brooks.save_policy(
        args.out,
        brooks.layers_from_torch(model.q_net.q_net),
        actions=env.unwrapped.loop_names,
        seed=args.seed,
        iterations=args.timesteps,
        notes={"trainer": "stable-baselines3 DQN", "script": "python/examples/train_dqn_sb3.py"},
    )
    ours = brooks.run_battery(args.out, args.spec, episodes=args.episodes, seed=1)
    committed = brooks.run_battery("builtin:sen-default", args.spec, episodes=args.episodes, seed=1)
    print(
        json.dumps(
            {
                "timesteps": args.timesteps,
                "training_seconds": round(seconds, 1),
                "policy": args.out,
                "policy_hash": digest,
                "sb3_dqn": ours,
                "committed_sen": committed,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
