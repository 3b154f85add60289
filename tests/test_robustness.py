"""The long-run robustness script (``python -m softsoil_env.studies.robustness``): its counts and its bounds check."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import softsoil_env  # noqa: F401
from softsoil_env.studies import robustness


def test_short_run_counts_steps_and_finds_nothing_wrong(capsys: pytest.CaptureFixture[str]) -> None:
    rc = robustness.main(["--steps", "600", "--num-envs", "4", "--only", "LAV8x8-DrySand-v1 defaults"])
    out = capsys.readouterr().out
    assert rc == 0, out
    total = next(line for line in out.splitlines() if line.startswith("total")).split()[1:]
    counts = dict(zip(robustness.COUNTS, (int(v) for v in total)))
    assert counts["steps"] >= 600 and all(counts[k] == 0 for k in robustness.FAILURES), counts


def test_bounds_check_flags_a_body_below_the_surface_and_a_runaway_speed() -> None:
    venv = gym.make_vec("SoftSoil/LAV8x8-v1", num_envs=3, time_limit=1.0)
    venv.reset(seed=0)
    venv.step(np.zeros((3, 8), np.float32))
    state = venv.unwrapped.batch.storage.state.copy()
    r = venv.unwrapped.sims[0].vehicle_params.tire.radius
    radius = np.full(3, r)
    assert not robustness.states_out_of_bounds(state, radius).any()
    state[1, 0, 1] = -1.01 * r          # hull centre more than a tire radius below the surface
    state[2, 3, 2] = 1.5 * robustness.MAX_SPEED   # a wheel far faster than any reachable speed
    assert robustness.states_out_of_bounds(state, radius).tolist() == [False, True, True]
    state[2, 3, 2] = np.nan
    assert robustness.states_out_of_bounds(state, radius).tolist() == [False, True, True]
    venv.close()


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(SystemExit):
        robustness.main(["--steps", "0"])
    with pytest.raises(SystemExit):
        robustness.main(["--only", "no such case"])
