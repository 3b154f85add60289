"""Task mixtures (``softsoil.mixture``): training envs of several tasks side by side."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.common import AgentError, make_env
from agents.training import train as tr
from agents.training import train_config as tc

SAND, CLAY, SLOPE = "SoftSoil/LAV8x8-DrySand-v1", "SoftSoil/LAV8x8-LeanClay-v1", "SoftSoil/LAV8x8-SandSlope-v1"


def _data(mixture: Any, n_envs: int = 3, **softsoil: Any) -> dict[str, Any]:
    return {
        SAND: {"n_envs": n_envs, "n_timesteps": 192, "policy": "MlpPolicy", "normalize": True, "n_steps": 32,
               "batch_size": 48, "n_epochs": 1, "policy_kwargs": "dict(net_arch=dict(pi=[8], vf=[8]))",
               "env_kwargs": {"time_limit": 1.0, "slip_weight": 2.0}},
        "softsoil": {"seed": 5, "eval_freq": 96, "eval_episodes": 2, "checkpoint_freq": 0, "mixture": mixture,
                     **softsoil},
    }


MIX = [{"env_id": SAND, "n_envs": 1}, {"env_id": CLAY, "n_envs": 1, "env_kwargs": {"slip_weight": 5.0}},
       {"env_id": SLOPE, "n_envs": 1, "env_kwargs": {"slope_deg": 9.0}}]


def test_a_mixture_config_merges_each_parts_kwargs_over_the_blocks() -> None:
    cfg = tc.config_from_dict(_data(MIX))
    assert [(p.env_id, p.n_envs) for p in cfg.mixture] == [(SAND, 1), (CLAY, 1), (SLOPE, 1)]
    assert cfg.mixture[0].env_kwargs == {"time_limit": 1.0, "slip_weight": 2.0}
    assert cfg.mixture[1].env_kwargs == {"time_limit": 1.0, "slip_weight": 5.0}
    assert cfg.mixture[2].env_kwargs == {"time_limit": 1.0, "slip_weight": 2.0, "slope_deg": 9.0}
    assert tc.config_from_dict(_data(None)).mixture == ()


@pytest.mark.parametrize(("mixture", "match"), [
    ([], r"mixture = \[\]: expected a non-empty list"),
    ({"env_id": SAND}, r"mixture = .*expected a non-empty list"),
    (["DrySand"], r"mixture\[0\] = 'DrySand': expected a mapping"),
    ([{"env_id": "SoftSoil/Nowhere-v1", "n_envs": 3}], r"mixture\[0\]\.env_id = 'SoftSoil/Nowhere-v1'"),
    ([{"env_id": SAND}], r"mixture\[0\]\.n_envs missing"),
    ([{"env_id": SAND, "n_envs": 0}, {"env_id": CLAY, "n_envs": 3}], r"mixture\[0\]\.n_envs = 0"),
    ([{"env_id": SAND, "n_envs": 3, "weight": 2}], r"mixture\[0\]\.weight \(value 2\): unknown key"),
    ([{"env_id": SAND, "n_envs": 3, "env_kwargs": [1]}], r"mixture\[0\]\.env_kwargs = \[1\]: expected a mapping"),
    ([{"env_id": SAND, "n_envs": 3, "env_kwargs": []}], r"mixture\[0\]\.env_kwargs = \[\]: expected a mapping"),
    ([{"env_id": SAND, "n_envs": 2}, {"env_id": CLAY, "n_envs": 2}], r"n_envs sum to 4, expected .*n_envs = 3"),
])
def test_a_bad_mixture_is_a_named_error(mixture: Any, match: str) -> None:
    with pytest.raises(AgentError, match=match):
        tc.config_from_dict(_data(mixture))


def test_a_mixture_with_behaviour_cloning_is_refused() -> None:
    with pytest.raises(AgentError, match=r"mixture with softsoil\.pretrain"):
        tc.config_from_dict(_data([{"env_id": SAND, "n_envs": 3}], pretrain={"steps": 10}))


def test_a_part_whose_spaces_differ_is_refused_by_name() -> None:
    cfg = tc.config_from_dict(_data([{"env_id": SAND, "n_envs": 2},
                                     {"env_id": CLAY, "n_envs": 1, "env_kwargs": {"inflation_control": True}}]))
    with pytest.raises(AgentError, match=r"mixture part SoftSoil/LAV8x8-LeanClay-v1 .*inflation_control.*spaces"):
        tr.make_training_env(cfg.env_id, cfg.n_envs, cfg.seed, cfg.env_kwargs, mixture=cfg.mixture)


def test_each_env_of_a_mixture_is_its_parts_task_seeded_by_rank() -> None:
    """Env i runs the task its rank falls in, with the part's kwargs, and replays the single env
    seeded ``seed + i`` bit for bit (observations, rewards, ends)."""
    cfg = tc.config_from_dict(_data(MIX))
    venv = tr.make_training_env(cfg.env_id, cfg.n_envs, cfg.seed, cfg.env_kwargs, mixture=cfg.mixture)
    try:
        assert [s.id for s in venv.get_attr("spec")] == [SAND, CLAY, SLOPE]
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1, 1, size=(30, 3, 8)).astype(np.float32)
        got = [venv.reset()]
        rewards = []
        for a in actions:
            obs, rew, _done, _infos = venv.step(a)
            got.append(obs)
            rewards.append(rew)
    finally:
        venv.close()
    for i, part in enumerate(cfg.mixture):
        env = make_env(part.env_id, part.env_kwargs)
        obs, _ = env.reset(seed=cfg.seed + i)
        want, want_r = [obs], []
        for a in actions:
            obs, r, term, trunc, _ = env.step(a[i])
            if term or trunc:  # the vec env resets at once and returns the new episode's first observation
                obs, _ = env.reset()
            want.append(obs)
            want_r.append(r)
        env.close()
        assert np.array_equal(np.array([g[i] for g in got]), np.array(want, dtype=np.float32)), part.env_id
        assert np.array_equal(np.array([r[i] for r in rewards]), np.array(want_r, dtype=np.float32)), part.env_id
    # The part's own kwargs matter: the slope made with the block's kwargs alone (its grade drawn from
    # 6-10 deg, not 9) gives other observations.
    env = make_env(SLOPE, cfg.env_kwargs)
    obs, _ = env.reset(seed=cfg.seed + 2)
    plain = [obs] + [env.step(a[2])[0] for a in actions[:5]]
    env.close()
    assert not np.array_equal(np.array([g[2] for g in got[:6]]), np.array(plain, dtype=np.float32))


def test_training_on_a_mixture_records_it_and_evaluates_on_every_part(tmp_path: Path) -> None:
    cfg = tc.config_from_dict(_data(MIX))
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        result = tr.train(cfg, tmp_path / "run", progress_bar=False)
    assert not result.interrupted
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["mixture"] == [{"env_id": p.env_id, "n_envs": p.n_envs, "env_kwargs": p.env_kwargs}
                               for p in cfg.mixture]
    headers = sorted(json.loads(f.read_text().splitlines()[0][1:])["env_id"]
                     for f in (tmp_path / "run" / "monitor").glob("*.monitor.csv"))
    assert headers == sorted([SAND, CLAY, SLOPE])
    evaluations = np.load(tmp_path / "run" / "eval" / "evaluations.npz")
    assert evaluations["results"].shape[1] == 2  # eval_episodes, shared among the parts' envs


def test_a_mixture_training_is_reproducible_bit_for_bit(tmp_path: Path) -> None:
    """Two trainings of one mixture config give the same weights and statistics; a reordered
    mixture (other tasks on the same ranks) does not."""
    from agents.evaluation import compare_runs

    reordered = [MIX[1], MIX[0], MIX[2]]
    for mixture, out in ((MIX, "a"), (MIX, "b"), (reordered, "c")):
        cfg = tc.config_from_dict(_data(mixture, eval_freq=0))
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            tr.train(cfg, tmp_path / out, progress_bar=False)
    assert compare_runs.differences(tmp_path / "a", tmp_path / "b") == []
    assert compare_runs.differences(tmp_path / "a", tmp_path / "c") != []
