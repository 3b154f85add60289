"""TorchRL reads the envs as they are: every ``info`` value numeric, so its specs come out of a rollout.

Skipped as a whole when torchrl is not installed (it is in the ``test`` extra).
"""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

torchrl_envs = pytest.importorskip("torchrl.envs")
torchrl_utils = pytest.importorskip("torchrl.envs.utils")

import softsoil_env  # noqa: E402,F401  (registers the ids)

PAGE = Path(__file__).resolve().parent.parent / "docs" / "tutorials" / "torchrl.md"
ENV_ID = "SoftSoil/LAV8x8-MixedEval-v1"  # a mixed course: terrain_id and the layout arrays change along it


def test_single_env_specs_info_and_rollout() -> None:
    env = torchrl_envs.GymEnv(ENV_ID)
    env.auto_register_info_dict()
    torchrl_utils.check_env_specs(env)
    td = env.rollout(12)
    nxt = td["next"]
    assert td.batch_size == (12,)
    assert nxt["slip"].shape == (12, 8) and nxt["position_m"].shape == (12,)
    names = env.unwrapped.terrain_names
    assert names == ("dry_sand", "lean_clay", "sandy_loam", "clayey_soil")
    ids = nxt["terrain_id"].numpy()
    assert ids.dtype == np.int64 and np.all((ids >= 0) & (ids < len(names)))
    assert nxt["segment_terrain_ids"].shape[0] == 12 and nxt["mean_depth_m"].shape == (12,)
    assert bool(nxt["time_s"][-1] > nxt["time_s"][0])
    env.close()


def test_vector_env_num_envs_2() -> None:
    """TorchRL's own batching of the id (Gymnasium's AsyncVectorEnv: fresh processes, so the id names
    its module, as the environments page's SubprocVecEnv note says) reads the info arrays."""
    env = torchrl_envs.GymEnv(f"softsoil_env:{ENV_ID}", num_envs=2)
    torchrl_utils.check_env_specs(env)
    td = env.rollout(6)
    assert td.batch_size == (2, 6)
    assert td["next", "slip"].shape == (2, 6, 8) and td["next", "terrain_id"].shape == (2, 6)
    env.close()


def test_native_vector_env_with_same_step_autoreset() -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-DrySand-v1", num_envs=2, autoreset_mode="SameStep")
    env = torchrl_envs.GymWrapper(venv)
    torchrl_utils.check_env_specs(env)
    td = env.rollout(6)
    assert td.batch_size == (2, 6) and td["next", "depth_m"].shape == (2, 6, 8)
    assert np.all(td["next", "terrain_id"].numpy() == 0)
    env.close()


def test_the_torchrl_tutorial_runs(capsys: pytest.CaptureFixture[str]) -> None:
    """The TorchRL tutorial's block, run as written, prints what its comments say."""
    blocks = re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), flags=re.S)
    snippet = [b for b in blocks if "from torchrl" in b]
    assert len(snippet) == 1, "expected one TorchRL block in the tutorial"
    exec(compile(snippet[0], "docs/tutorials/torchrl.md", "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    assert "torch.Size([4, 20, 8])" in out
    assert any(name in out for name in ("dry_sand", "lean_clay", "sandy_loam", "clayey_soil"))
