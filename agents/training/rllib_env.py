"""The envs in RLlib: an id registered with Ray Tune's env registry, so that RLlib's algorithms can name it.

::

    from ray.rllib.algorithms.ppo import PPOConfig
    from agents.training.rllib_env import register_env  # installed: softsoil_agents.training.rllib_env

    name = register_env("SoftSoil/LAV8x8-DrySand-v1", course_length=1000.0)
    algo = (PPOConfig().environment(name, env_config={"gvw_klb": 32})
            .env_runners(num_env_runners=2).build_algo())
    print(algo.train()["env_runners"]["num_env_steps_sampled"])

Each RLlib env runner calls the creator, which imports :mod:`softsoil_env` (registering its
ids) and returns ``gym.make(env_id, **env_kwargs, **env_config)``: the same env as
``gym.make`` gives, seeded by RLlib's own seeding (``config.debugging(seed=...)``).
Needs Ray's RLlib (``pip install "softsoil_env[ray]"`` and RLlib's own dependencies,
``dm-tree``, ``lz4``, ``ormsgpack``; its ``ray[rllib]`` extra pins an older Gymnasium).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..common import DEFAULT_ENV_ID, AgentError, make_env


def make_creator(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> Any:
    """The env creator RLlib calls with its ``env_config``: ``gym.make(env_id, **env_kwargs, **env_config)``."""
    base = dict(env_kwargs or {})

    def creator(env_config: Mapping[str, Any] | None = None) -> Any:
        import gymnasium as gym

        import softsoil_env  # noqa: F401  (registers the ids in this worker)

        return gym.make(env_id, **{**base, **dict(env_config or {})})

    return creator


def register_env(env_id: str = DEFAULT_ENV_ID, name: str | None = None, **env_kwargs: Any) -> str:
    """Register ``env_id`` (with fixed ``env_kwargs``) for RLlib as ``name`` (default: the id itself).

    The env is made once here, so that an unknown id or a bad argument fails now, with
    the id named, rather than inside an env runner.

    Returns:
        The name to give ``AlgorithmConfig.environment``.

    Raises:
        AgentError: the env cannot be made; ImportError: Ray is not installed.
    """
    from ray.tune.registry import register_env as tune_register_env

    try:
        make_env(env_id, env_kwargs).close()
    except AgentError as err:
        raise AgentError(f"register_env: {err}") from None
    key = name or env_id
    tune_register_env(key, make_creator(env_id, env_kwargs))
    return key
