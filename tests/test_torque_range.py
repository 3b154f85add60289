"""``torque_range``: the torques that the actions -1 and 1 ask for (drive-only actions with (0, 1)).

The default is the identity of before, bit for bit (the golden test pins it); a narrower range maps
the actions linearly onto it, on every id, in the batch as in the single env, and the baselines,
which think in torque fractions, drive the same episode through it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import softsoil_env
from agents.controllers.baselines import make_baseline
from softsoil_env.envs.single_wheel_env import SingleWheelEnv
from softsoil_env.params import ParameterError


@pytest.mark.parametrize(("action", "fraction"), [(-1.0, 0.0), (0.0, 0.5), (0.5, 0.75), (1.0, 1.0), (-3.0, 0.0)])
def test_drive_only_actions_ask_for_the_torque_fractions_of_the_range(action: float, fraction: float) -> None:
    """From rest (no power cap yet) the applied torque is the range's fraction of max_torque."""
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", torque_range=(0.0, 1.0), max_torque=2000.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(8, action, np.float32))
    assert np.allclose(info["torque_Nm"], fraction * 2000.0, rtol=0, atol=1e-9)


def test_an_asymmetric_range_is_linear_between_its_ends() -> None:
    env = gym.make("SoftSoil/LAV8x8-DrySand-v1", torque_range=(-0.2, 0.6), action_mode="shared")
    env.reset(seed=0)
    torques = []
    for a in (-1.0, 0.0, 1.0):
        torques.append(env.step(np.array([a], np.float32))[4]["torque_Nm"][0])
    assert torques == pytest.approx([-0.2 * 3000.0, 0.2 * 3000.0, 0.6 * 3000.0], abs=1e-9)


@pytest.mark.parametrize("env_id", [i for i in softsoil_env.ENV_IDS if "SingleWheel" not in i])
def test_every_lav_id_takes_a_torque_range_and_passes_the_checker(env_id: str) -> None:
    env = gym.make(env_id, torque_range=(0.0, 1.0))
    assert env.unwrapped.torque_range == (0.0, 1.0)
    check_env(env.unwrapped, skip_render_check=True)


def test_the_batch_replays_the_single_env_with_a_torque_range() -> None:
    from helpers import assert_batch_replays_single

    rng = np.random.default_rng(5)
    acts = rng.uniform(-1, 1, (30, 2, 8)).astype(np.float32)
    venv = gym.make_vec("SoftSoil/LAV8x8-Mixed-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        torque_range=(0.0, 1.0))
    assert venv.unwrapped.torque_range == (0.0, 1.0)
    assert_batch_replays_single("SoftSoil/LAV8x8-Mixed-v1", {"torque_range": (0.0, 1.0)}, acts, seed=4)


def test_drive_only_differs_from_the_default_where_it_must() -> None:
    """The same actions ask for other torques: a zero action drives at half torque, not none."""
    out = []
    for tr in ((-1.0, 1.0), (0.0, 1.0)):
        env = gym.make("SoftSoil/LAV8x8-DrySand-v1", torque_range=tr)
        env.reset(seed=1)
        for _ in range(40):
            _, _, _, _, info = env.step(np.zeros(8, np.float32))
        out.append(info["position_m"])
    assert abs(out[0]) < 0.05 < out[1]


@pytest.mark.parametrize("baseline", ["constant:fraction=0.7", "slip_control", "adaptive_slip",
                                      "constant:fraction=0"])
def test_the_baselines_drive_the_same_episode_through_any_torque_range(baseline: str) -> None:
    """They act in torque fractions; TorqueRemap turns them into the env's actions."""
    ends = []
    for tr in ((-1.0, 1.0), (0.0, 1.0), (-0.5, 1.0)):
        env = gym.make("SoftSoil/LAV8x8-SandSlope-v1", torque_range=tr)
        pol = make_baseline(baseline, env)
        obs, info = env.reset(seed=10000)
        pol.reset(10000)
        for _ in range(200):
            obs, _, term, trunc, info = env.step(pol.act(obs, info))
            if term or trunc:
                break
        ends.append((info["position_m"], info["time_s"]))
    for pos, t in ends[1:]:
        assert t == ends[0][1]
        assert pos == pytest.approx(ends[0][0], abs=1e-3)


@pytest.mark.parametrize("bad", [(1.0, 0.0), (0.5, 0.5), (-2.0, 1.0), (0.0, 1.5), (0.0, float("nan")), "drive",
                                 (0.0,), (True, 1.0), None])
def test_a_bad_torque_range_is_a_clear_error_naming_it(bad: object) -> None:
    with pytest.raises(ParameterError, match=r"torque_range = .*expected a \(low, high\) pair of numbers with "
                                             r"-1 <= low < high <= 1"):
        gym.make("SoftSoil/LAV8x8-v1", torque_range=bad)
    with pytest.raises(ParameterError, match=r"torque_range = "):
        SingleWheelEnv(torque_range=bad)


def test_the_single_wheel_rig_takes_a_torque_range() -> None:
    env = SingleWheelEnv(torque_range=(0.0, 1.0))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0], np.float32))
    assert info["torque_Nm"] == pytest.approx(0.5 * env.max_torque)
    check_env(SingleWheelEnv(torque_range=(0.0, 1.0)), skip_render_check=True)


class _Fixed:
    name = "fixed"

    def __init__(self, action: list[float]) -> None:
        self.action = np.array(action, np.float32)

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: object, info: object) -> np.ndarray:
        return self.action.copy()


def test_a_trained_policy_asks_for_its_torques_on_an_env_of_another_range() -> None:
    """TorqueRemap: trained drive-only, on the default range the same fractions (-1 -> 0, 0 -> 0.5);
    the inflation actions after the torques pass unchanged; what the env cannot give is clipped."""
    from agents.controllers.baselines import TorqueRemap

    p = TorqueRemap(_Fixed([-1.0, 0.0, 1.0, 0.3]), (0.0, 1.0), (-1.0, 1.0), n_torque=3)
    assert p.act(None, {}) == pytest.approx([0.0, 0.5, 1.0, 0.3])
    back = TorqueRemap(_Fixed([-1.0, 0.0, 1.0]), (-1.0, 1.0), (0.0, 1.0), n_torque=3)
    assert back.act(None, {}) == pytest.approx([-1.0, -1.0, 1.0])  # a brake clipped to no torque


def test_a_bad_torque_range_in_a_policys_meta_is_a_clear_error(tmp_path) -> None:
    """load_trained reads the training range from meta.json: a reversed one names the file's value."""
    import json
    import shutil
    from pathlib import Path

    from agents.common import AgentError
    from agents.evaluation.evaluate import load_trained

    d = tmp_path / "policy"
    shutil.copytree(Path(__file__).resolve().parent / "fixtures" / "policies" / "ppo_generalist_drive", d)
    meta = json.loads((d / "meta.json").read_text())
    meta["env_kwargs"]["torque_range"] = [1.0, 0.3]
    (d / "meta.json").write_text(json.dumps(meta))
    env = gym.make("SoftSoil/LAV8x8-Randomised-v1")
    with pytest.raises(AgentError, match=r"meta.json env_kwargs: torque_range = \[1.0, 0.3\]"):
        load_trained(d, env)
