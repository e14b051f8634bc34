"""Brooks from Python: EchoVR and every Brooks experiment as Gymnasium environments, stepped in Rust.

Importing the package registers the environments::

    import gymnasium as gym
    import brooks

    env = gym.make("brooks/BatForaging-v0")           # the SEN's task (the training curriculum)
    env = gym.make("brooks/Experiment-v0", spec="specs/experiments/box-maze.toml")
    envs = gym.make_vec("brooks/BatForaging-v0", num_envs=8, vectorization_mode="vector_entry_point")

The action is which loop drives (``Discrete(n)``, in the order of ``env.unwrapped.loop_names``);
the observation is the SEN's percept, both ears' 50 cochlear envelope bins (float32, 100 values).
"""

from brooks._brooks import OBSERVATION_LEN, embedded_experiments
from brooks.battery import run_battery
from brooks.envs import BatForagingEnv, ExperimentEnv
from brooks.policy import Policy, layers_from_torch, save_policy
from brooks.vector import BrooksVectorEnv

__all__ = [
    "OBSERVATION_LEN",
    "BatForagingEnv",
    "BrooksVectorEnv",
    "ExperimentEnv",
    "Policy",
    "embedded_experiments",
    "layers_from_torch",
    "register_envs",
    "run_battery",
    "save_policy",
]

#: The environments this package registers with Gymnasium.
ENV_IDS = ("brooks/BatForaging-v0", "brooks/Experiment-v0")


def register_envs() -> None:
    """Register ``brooks/BatForaging-v0`` and ``brooks/Experiment-v0`` (done on import)."""
    import gymnasium

    entries = {
        "brooks/BatForaging-v0": ("brooks.envs:BatForagingEnv", "brooks.vector:BatForagingVectorEnv"),
        "brooks/Experiment-v0": ("brooks.envs:ExperimentEnv", "brooks.vector:ExperimentVectorEnv"),
    }
    for env_id, (entry_point, vector_entry_point) in entries.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point)


register_envs()
