"""``privileged=True``: the episode's hidden parameters in ``info``, exactly the episode's own values, on the
single and the batched env, and nothing added without it."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env  # noqa: F401  (registers the ids)
from softsoil_env.envs import privileged as pv
from softsoil_env.params import G


def _expected(env: gym.Env, info: dict) -> np.ndarray:
    """The vector from the episode's own objects: each wheel's segment found from its contact's x on the course,
    the vehicle's mass, the slope's grade where the first axle is on it, the sled and the tire rows."""
    base = env.unwrapped
    sim = base.sim
    course = sim.course
    out = np.empty(pv.SIZE)
    state = base._batch.storage.state[0]
    for w in range(8):
        x = state[1 + w, 0]
        seg = course.segments[course.segment_at(x)]
        out[w * pv.N_SOIL:(w + 1) * pv.N_SOIL] = [getattr(seg.terrain, f) for f, _ in pv.SOIL_FIELDS]
    out[pv.GROSS_WEIGHT] = sim.vehicle_params.gross_mass * G
    grade = base.sim_params.grade
    slope = course.slope
    if slope is not None and slope.start <= info["position_m"] <= slope.end:
        grade += slope.grade
    out[pv.GRADE] = grade
    tow = base.episode_spec.tow
    out[pv.TOW_FORCE:pv.TOW_BELOW + 1] = [tow.force, tow.rate, tow.hitch_behind, tow.hitch_below]
    out[pv.INFLATION] = np.asarray(info.get("inflation_Pa", np.full(8, sim.inflation_pressure)))[0::2]
    return out


@pytest.mark.parametrize("env_id, kwargs", [
    ("SoftSoil/LAV8x8-Randomised-v1", {}),
    ("SoftSoil/LAV8x8-SandSlope-v1", {"gvw_klb": (20.0, 36.0)}),
    ("SoftSoil/LAV8x8-Tow-v1", {"tow_hitch_m": (2.1, 0.3), "terrain": "sandy_loam"}),
    ("SoftSoil/LAV8x8-v1", {"course": [("dry_sand", 3.0), ("lean_clay", 4.0), ("clayey_soil", 500.0)],
                            "grade_deg": -3.0, "inflation_control": True}),
])
def test_privileged_values_are_the_episodes_own(env_id: str, kwargs: dict) -> None:
    """Per step, the vector equals the values read from the episode's course, vehicle, sled and tires (soil under
    every wheel as it crosses segments, the slope's grade once on it, the pressures as they change)."""
    env = gym.make(env_id, privileged=True, **kwargs)
    _, info = env.reset(seed=5)
    rng = np.random.default_rng(1)
    seen_segments = set()
    for _step in range(240):
        got = info[pv.INFO_KEY]
        assert got.shape == (pv.SIZE,) and got.dtype == np.float64
        np.testing.assert_allclose(got, _expected(env, info), rtol=1e-12, atol=1e-12)
        seen_segments.add(tuple(got[:pv.VEHICLE_START:pv.N_SOIL]))
        action = np.clip(0.6 + 0.2 * rng.standard_normal(env.action_space.shape), -1, 1).astype(np.float32)
        _obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    if "course" in kwargs:  # the wheels crossed from dry sand onto the clays: the soil constants changed
        assert len(seen_segments) > 1
    assert got[pv.GROSS_WEIGHT] == pytest.approx(info["gvw_klb"] * 4448.2216152605, rel=1e-9)


def test_batched_privileged_rows_are_the_single_envs() -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-Randomised-v1", num_envs=3, privileged=True)
    _, vinfo = venv.reset(seed=40)
    singles = [gym.make("SoftSoil/LAV8x8-Randomised-v1", privileged=True) for _ in range(3)]
    infos = [e.reset(seed=40 + i)[1] for i, e in enumerate(singles)]
    a = np.full((3, 8), 0.4, np.float32)
    for _ in range(30):
        for i in range(3):
            np.testing.assert_array_equal(vinfo[pv.INFO_KEY][i], infos[i][pv.INFO_KEY])
        _, _, _, _, vinfo = venv.step(a)
        infos = [e.step(a[i])[4] for i, e in enumerate(singles)]


def test_off_by_default_and_refused_if_not_a_bool() -> None:
    env = gym.make("SoftSoil/LAV8x8-v1")
    _, info = env.reset(seed=0)
    assert pv.INFO_KEY not in info
    with pytest.raises(ValueError, match="privileged = 1"):
        gym.make("SoftSoil/LAV8x8-v1", privileged=1)
    assert len(pv.NAMES) == len(pv.UNITS) == pv.SIZE and math.isclose(pv.SIZE, 8 * 11 + 10)
