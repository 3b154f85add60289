"""The single-wheel env (``softsoil_env.envs.single_wheel_env``): the loads, soils and arguments it refuses.

(Its Gymnasium contract, determinism, reward terms and guard are checked with the other ids in
``test_env.py`` and ``test_guards.py``; the rig CLI of ``agents.studies.single_wheel`` in ``test_single_wheel.py``.)
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env
from softsoil_env.params import ParameterError


@pytest.mark.parametrize("load", [0.0, -1.0, float("nan"), (5.0, 2.0)])
def test_single_wheel_bad_load_raises(load):
    """A non-positive, non-finite or inverted load range is refused with the value named."""
    with pytest.raises(ParameterError, match=r"load_kn = .*expected (1\.\.20 kN|a \(low, high\) pair of numbers "
                                                      r"with 1 <= low <= high <= 20 kN)"):
        gym.make(softsoil_env.SINGLE_WHEEL_ID, load_kn=load)


def test_single_wheel_env_refuses_loads_and_soils_it_cannot_simulate() -> None:
    """Loads above the shown range are refused at construction; a soil that lets the wheel fall
    through while settling (snow under 20 kN) is refused at reset, not run below the ground."""
    with pytest.raises(ParameterError, match=r"load_kn = 30\.0: expected 1\.\.20 kN"):
        gym.make(softsoil_env.SINGLE_WHEEL_ID, load_kn=30.0)
    with pytest.raises(ParameterError, match=r"inflation_kpa = 20\.0: expected 60\.\.400 kPa \(or None"):
        gym.make(softsoil_env.SINGLE_WHEEL_ID, inflation_kpa=20.0)
    env = gym.make(softsoil_env.SINGLE_WHEEL_ID, terrain="snow", load_kn=20.0)
    with pytest.raises(ParameterError, match=r"load 20 kN on 'snow'.*left physical bounds"):
        env.reset(seed=0)
    ok = gym.make(softsoil_env.SINGLE_WHEEL_ID, terrain="dry_sand", load_kn=20.0)
    _, info = ok.reset(seed=0)
    assert not info["out_of_bounds"]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"control_hz": 0}, r"control_hz = 0: expected 5\.\.100 Hz"),
    ({"physics_dt": 0.05}, r"physics_dt = 0\.05: expected 0\.001\.\.0\.005 s"),
    ({"max_torque": 1e9}, r"max_torque = 1000000000\.0: expected > 0 and <= 6000 N m"),
])
def test_single_wheel_env_bad_arguments_are_refused_with_their_names(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        gym.make(softsoil_env.SINGLE_WHEEL_ID, **kwargs)



def _held_still(**kwargs: float) -> tuple[list[float], list[dict]]:
    """An episode of the rig with no torque (the wheel stays where it settled) and a short
    immobilisation test: its rewards and infos."""
    env = gym.make(softsoil_env.SINGLE_WHEEL_ID, stuck_time=0.5, stuck_min_time=1.0, **kwargs)
    env.reset(seed=3)
    rewards, infos = [], []
    for _ in range(200):
        _, r, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
        rewards.append(r)
        infos.append(info)
        if terminated or truncated:
            break
    return rewards, infos


def test_single_wheel_env_takes_the_immobilisation_test_and_its_penalty() -> None:
    """The rig takes the vehicle env's ``stuck_*`` arguments: with no torque it is immobilised once
    ``stuck_min_time`` has passed, and ``stuck_penalty`` is paid on that step only (``reward_stuck``),
    every other reward bit for bit the same as without it."""
    plain, plain_infos = _held_still()
    paid, paid_infos = _held_still(stuck_penalty=7.5)
    assert plain_infos[-1]["immobilised"] and paid_infos[-1]["immobilised"]
    assert 1.0 <= 0.05 * len(plain) <= 1.6  # 20-Hz steps: stuck_min_time 1 s, then the 0.5-s window
    assert len(plain) == len(paid)
    assert paid[:-1] == plain[:-1]
    assert [i["reward_stuck"] for i in paid_infos] == [0.0] * (len(paid) - 1) + [-7.5]
    assert paid[-1] == pytest.approx(plain[-1] - 7.5, abs=1e-12)
    assert plain_infos[-1]["reward_stuck"] == 0.0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"stuck_penalty": -1.0}, r"stuck_penalty = -1\.0"),
    ({"stuck_time": 0.0}, r"stuck_time = 0\.0"),
    ({"stuck_depth": float("nan")}, r"stuck_depth = nan"),
])
def test_single_wheel_env_bad_immobilisation_arguments_name_the_value(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        gym.make(softsoil_env.SINGLE_WHEEL_ID, **kwargs)
