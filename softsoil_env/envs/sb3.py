"""A stable-baselines3 ``VecEnv`` over the native batched environment.

``SB3VecEnv("SoftSoil/LAV8x8-DrySand-v1", n_envs=8, seed=0)`` gives SB3 all the
sub-environments of one :class:`~softsoil_env.envs.vector_env.SoftSoilVectorEnv`, stepped
together, with SB3's conventions: ``dones = terminated | truncated``, the sub-env
reset in the same step, ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]``, and ``infos[i]["episode"]`` (return ``r``, length
``l``, time ``t``) at the end of each episode as SB3's ``Monitor`` writes it, so the
training log shows episode returns without another wrapper. Needs stable-baselines3
(``pip install softsoil_env[train]``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

try:
    from stable_baselines3.common.vec_env import VecEnv
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn
except ImportError as err:  # pragma: no cover - optional dependency
    raise ImportError("softsoil_env.envs.sb3 needs stable-baselines3: pip install 'softsoil_env[train]'") from err

from .vector_env import SoftSoilVectorEnv

#: Per-step info keys copied into each sub-env's info dict (besides SB3's own).
INFO_KEYS = ("time_s", "position_m", "speed_mps", "mean_slip", "drive_energy_J", "reached_goal", "immobilised",
             "pitched_over", "out_of_bounds")


class SB3VecEnv(VecEnv):
    """stable-baselines3 view of a :class:`SoftSoilVectorEnv` (same-step autoreset).

    Args:
        env_id: A registered SoftSoil id (its kwargs apply; episodes end at the env's
            ``time_limit`` [s]).
        n_envs: Number of sub-environments.
        seed: Seed of the first reset (sub-env i gets ``seed + i``); ``None`` = random.
        **kwargs: Overrides of the env's arguments.

    It pickles and deep-copies as its :class:`SoftSoilVectorEnv` does (rebuilt and
    replayed, bit for bit), with its episode returns and lengths.
    """

    def __init__(self, env_id: str, n_envs: int = 1, seed: int | None = None, **kwargs: Any) -> None:
        spec = gym.spec(env_id)
        if spec.vector_entry_point is None:
            raise ValueError(f"{env_id!r} has no native batched env (vector_entry_point); use SB3's DummyVecEnv")
        venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                            autoreset_mode=AutoresetMode.SAME_STEP, **kwargs).unwrapped
        if not isinstance(venv, SoftSoilVectorEnv):
            raise ValueError(f"{env_id!r}: make_vec gave {type(venv).__name__}, expected SoftSoilVectorEnv")
        self.venv = venv
        self.render_mode = self.venv.render_mode
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(n_envs)
        self._lengths = np.zeros(n_envs, dtype=np.int64)
        self._t0 = time.time()
        if seed is not None:
            self.seed(seed)

    def reset(self) -> VecEnvObs:
        seeds = self._seeds
        options = self._options[0] if self._options and self._options[0] else None
        obs, _ = self.venv.reset(seed=None if all(s is None for s in seeds) else seeds, options=options)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        columns = [info[k] for k in INFO_KEYS]
        infos: list[dict[str, Any]] = [{k: c[i] for k, c in zip(INFO_KEYS, columns)} for i in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            d = infos[i]
            final = info["final_info"]
            for k in INFO_KEYS:
                d[k] = final[k][i]
            d["terminal_observation"] = info["final_obs"][i]
            d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            d["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]),
                            "t": round(time.time() - self._t0, 6)}
            self._returns[i] = 0.0
            self._lengths[i] = 0
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    # ------------------------------------------------------------------ attribute access

    def _targets(self, indices: VecEnvIndices) -> list[Any]:
        return [_SubEnv(self.venv, i) for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":
            return [self.venv.render_mode for _ in self._get_indices(indices)]
        return [getattr(e, attr_name) for e in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for e in self._targets(indices):
            setattr(e, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        return [getattr(e, method_name)(*method_args, **method_kwargs) for e in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


class _SubEnv:
    """Sub-env ``i`` of a :class:`SoftSoilVectorEnv` as SB3's attribute access sees it: its own
    simulation (``sim``) and generator (``np_random``); every other attribute and method is the
    vector env's, shared by all its sub-envs (one spec)."""

    def __init__(self, venv: SoftSoilVectorEnv, i: int) -> None:
        object.__setattr__(self, "_venv", venv)
        object.__setattr__(self, "_i", i)

    #: What acts on the whole batch, so cannot be called for one sub-env.
    BATCH_ONLY = ("reset", "step", "render", "close")

    def __getattr__(self, name: str) -> Any:
        if name == "sim":
            return self._venv.sims[self._i]
        if name == "np_random":
            return self._venv.np_randoms[self._i]
        if name in self.BATCH_ONLY:
            raise AttributeError(f"{name!r} acts on every sub-env of the batch at once: call it on the VecEnv, "
                                 f"not through env_method for sub-env {self._i}")
        return getattr(self._venv, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "np_random":
            self._venv.np_randoms[self._i] = value
            return
        if name == "sim":
            raise AttributeError(f"sub-env {self._i}'s simulation is the batch's: it cannot be replaced")
        setattr(self._venv, name, value)
