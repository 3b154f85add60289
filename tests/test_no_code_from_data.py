"""Configs and policy directories are data: nothing in them runs.

A training YAML's ``policy_kwargs`` and ``normalize`` are parsed into a typed schema (never
evaluated), on a first start and on ``--resume`` alike; a policy directory is read without
running code from it (:mod:`agents.policy_files`), and a file that would need more is refused
with a message that says why; the trust step is explicit.
"""

from __future__ import annotations

import base64
import json
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml
from torch import nn

import softsoil_env  # noqa: F401
from agents.common import POLICIES_DIR, AgentError
from agents.evaluation import evaluate as ev
from agents.training import train as tr
from agents.training.train_config import algo_kwargs, config_from_dict, load_config

SAND = "SoftSoil/LAV8x8-DrySand-v1"
#: SB3 policy directories of an earlier release, kept as fixtures of the loaders (not shipped).
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "policies"


class _Payload:
    """A pickle that, when loaded, runs ``os.system`` (what a malicious file would hold)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return os.system, (f"touch {self.marker}",)


def _config(tmp_path: Path, **block: Any) -> Path:
    hp = {"n_envs": 2, "n_timesteps": 64, "policy": "MlpPolicy", "n_steps": 32, "batch_size": 32, **block}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({SAND: hp, "softsoil": {"eval_freq": 0, "checkpoint_freq": 0}}))
    return path


def _main(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    rc = tr.main(argv)
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("key", ["policy_kwargs", "normalize"])
def test_a_config_string_that_would_run_a_command_is_refused_and_runs_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], key: str) -> None:
    marker = tmp_path / "ran"
    cfg = _config(tmp_path, **{key: f"nn.modules.module.torch.os.system('touch {marker}') or dict()"})
    rc, err = _main(capsys, ["--config", str(cfg), "--out", str(tmp_path / "run"), "--no-progress"])
    assert rc == 2 and err.count("\n") == 1 and "is not data" in err and key in err, err
    assert not marker.exists() and not (tmp_path / "run").exists()


def test_resume_reads_the_run_directorys_config_as_data(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Someone else's run directory: its config.yaml is parsed as the first start's was, so a command
    written in it never runs."""
    marker = tmp_path / "ran"
    run = tmp_path / "run"
    run.mkdir()
    hp = {"n_envs": 2, "n_timesteps": 64, "n_steps": 32, "batch_size": 32,
          "policy_kwargs": f"__import__('os').system('touch {marker}') or dict()"}
    (run / "config.yaml").write_text(yaml.safe_dump({SAND: hp}))
    (run / "meta.json").write_text(json.dumps({"algo": "ppo", "env_id": SAND, "timesteps": 0}))
    rc, err = _main(capsys, ["--resume", "--out", str(run), "--no-progress"])
    assert rc == 2 and "is not data" in err, err
    assert not marker.exists()


def test_policy_kwargs_as_a_string_and_as_a_mapping_give_the_same_network() -> None:
    from agents.policy_kwargs import policy_kwargs, to_sb3

    text = "dict(log_std_init=-3.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
    mapping = {"log_std_init": -3.0, "ortho_init": False, "activation_fn": "tanh",
               "net_arch": {"pi": [64, 64], "vf": [64, 64]}}
    a, b = to_sb3(policy_kwargs(text, "k")), to_sb3(policy_kwargs(mapping, "k"))
    assert a == b and a["activation_fn"] is nn.Tanh
    for bad, why in (({"activation_fn": "os.system"}, "activation by name"), ({"net_arch": [64, "x"]}, "layer widths"),
                     ({"optimizer_class": "x"}, "unknown key"), ({"net_arch": [10**6]}, "layer widths")):
        with pytest.raises(AgentError, match=why):
            policy_kwargs(bad, "k")


def test_every_shipped_config_loads_to_the_typed_schema() -> None:
    from softsoil_env import config

    paths = [*sorted(config.preset_dir("agents").glob("*.yaml")), config.preset_dir("zoo") / "ppo.yaml"]
    assert len(paths) > 5
    from agents.training.train_generalist import settings_from_dict

    for path in paths:
        data = yaml.safe_load(path.read_text())
        if "spec" in data and "mix" in data:  # a generalist's config: its own typed schema
            settings_from_dict(data)
            continue
        for env_id in [k for k in data if k != "softsoil"]:
            cfg = config_from_dict(data, env_id=env_id, source=path, check_init_from=False)
            pk = algo_kwargs(cfg).get("policy_kwargs", {})
            assert pk.get("activation_fn", nn.Tanh) in (nn.Tanh, nn.ReLU), (path, pk)
    assert load_config("ppo_dry_sand").normalize


def _policy_copy(tmp_path: Path, name: str = "ppo_dry_sand") -> Path:
    d = tmp_path / name
    d.mkdir()
    for f in (FIXTURES / name).iterdir():
        (d / f.name).write_bytes(f.read_bytes())
    return d


def test_a_statistics_pickle_with_a_payload_is_refused_before_it_runs(tmp_path: Path) -> None:
    from agents import policy_files as pf

    marker = tmp_path / "ran"
    d = _policy_copy(tmp_path)
    (d / "vecnormalize.json").unlink()
    (d / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    env = gym.make(SAND)
    with pytest.raises(pf.UntrustedPickle, match=r"refers to posix\.system.*would run code.*policy_files trust"):
        ev.load_trained(d, env)
    assert not marker.exists()
    with pytest.raises(AgentError, match=r"refers to posix\.system"):  # training from it: refused the same way
        tr._normalized_env(load_config("ppo_dry_sand"), None, d, "init_from")
    assert not marker.exists()


def _pickle_into_model(folder: Path, type_name: str, value: Any) -> None:
    """Rewrite ``folder/model.zip`` with ``value`` pickled into its ``data`` entry's ``_last_obs``, as SB3
    writes a value it cannot put in JSON (``type_name``: the class the entry says it holds)."""
    src = folder / "model.zip"
    with zipfile.ZipFile(src) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    data = json.loads(entries["data"])
    data["_last_obs"] = {":type:": f"<class '{type_name}'>",
                         ":serialized:": base64.b64encode(pickle.dumps(value)).decode()}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(src, "w") as z:
        for n, b in entries.items():
            z.writestr(n, b)


def test_a_model_file_with_a_payload_in_its_data_is_refused_before_it_runs(tmp_path: Path) -> None:
    from agents import policy_files as pf

    marker = tmp_path / "ran"
    d = _policy_copy(tmp_path)
    _pickle_into_model(d, "numpy.ndarray", _Payload(marker))
    with pytest.raises(pf.UntrustedPickle, match=r"entry '_last_obs': refers to posix\.system"):
        ev.load_trained(d, gym.make(SAND))
    assert not marker.exists()


def test_shipped_policies_hold_no_pickle_files_and_load_as_the_trusted_load_does() -> None:
    """The statistics are JSON (exact to the bit); the model's values are read by the allow-list
    unpickler; the actions are those of SB3's own (trusted) load, bit for bit."""
    assert not list(POLICIES_DIR.glob("*/*.pkl")) and not list(FIXTURES.glob("*/*.pkl"))
    for agent in POLICIES_DIR.glob("*/agent.pt"):  # the learned controllers: tensors and plain data
        torch.load(agent, map_location="cpu", weights_only=True)
    env = gym.make(SAND)
    obs = np.random.default_rng(0).uniform(-1, 1, (16, *env.observation_space.shape)).astype(np.float32)
    d = FIXTURES / "ppo_dry_sand"
    safe, trusted = ev.load_trained(d, env), ev.load_trained(d, env, trusted=True)
    assert np.array_equal([safe.act(o, {}) for o in obs], [trusted.act(o, {}) for o in obs])


def test_statistics_round_trip_through_json_bit_for_bit(tmp_path: Path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents import policy_files as pf

    env = gym.make(SAND)
    venv = DummyVecEnv([lambda: ev.SpacesOnly(env.observation_space, env.action_space)])
    vn = pf.read_vecnormalize(FIXTURES / "ppo_dry_sand", venv)
    pf.write_vecnormalize(vn, tmp_path / pf.VECNORM_JSON)
    back = pf.read_vecnormalize(tmp_path, DummyVecEnv([lambda: ev.SpacesOnly(env.observation_space,
                                                                             env.action_space)]))
    for name in ("obs_rms", "ret_rms"):
        for k in ("mean", "var", "count"):
            assert np.array_equal(getattr(getattr(vn, name), k), getattr(getattr(back, name), k))


def test_an_older_directory_loads_its_statistics_pickle_and_the_trust_step_converts_it(tmp_path: Path) -> None:
    """A vecnormalize.pkl of statistics only is data (read without trust); a resume_state.pkl (a pickled
    tensor) needs the trust step, which writes the pickle-free files."""
    import random

    import torch

    from agents import policy_files as pf

    d = _policy_copy(tmp_path)
    env = gym.make(SAND)
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: ev.SpacesOnly(env.observation_space, env.action_space)])
    vn = pf.read_vecnormalize(d, venv)
    vn.venv = None
    (d / "vecnormalize.json").unlink()
    (d / "vecnormalize.pkl").write_bytes(pickle.dumps(vn))
    state = {"timesteps": 5, "torch": torch.get_rng_state(), "numpy": np.random.get_state(),  # noqa: NPY002
             "python": random.getstate(), "action_space": None, "envs": None, "n_updates": 1, "episode_num": 2}
    (d / "resume_state.pkl").write_bytes(pickle.dumps(state))
    a = ev.load_trained(d, env)
    with pytest.raises(pf.UntrustedPickle, match=r"resume_state\.pkl"):
        pf.read_resume_state(d)
    written = pf.main(["trust", str(d)])
    assert written == 0 and (d / "vecnormalize.json").is_file() and (d / "resume_state.json").is_file()
    back = pf.read_resume_state(d)
    assert back is not None and torch.equal(back["torch"], state["torch"]) and back["python"] == state["python"]
    assert np.array_equal(back["numpy"][1], state["numpy"][1])
    obs = env.observation_space.sample()
    assert np.array_equal(a.act(obs, {}), ev.load_trained(d, env).act(obs, {}))


def test_the_trust_step_rewrites_a_model_file_whose_values_need_more_than_data(tmp_path: Path) -> None:
    """A model.zip holding a value of a class outside the allow-list (here a harmless Fraction) is refused;
    after the trust step its values read without trust and it acts as before."""
    from fractions import Fraction

    from agents import policy_files as pf

    d = _policy_copy(tmp_path)
    _pickle_into_model(d, "fractions.Fraction", Fraction(1, 3))
    env = gym.make(SAND)
    with pytest.raises(pf.UntrustedPickle, match=r"refers to fractions\.Fraction"):
        ev.load_trained(d, env)
    assert pf.main(["trust", str(d)]) == 0
    obs = env.observation_space.sample()
    assert np.array_equal(ev.load_trained(d, env).act(obs, {}), ev.load_trained(FIXTURES / "ppo_dry_sand",
                                                                                env).act(obs, {}))
