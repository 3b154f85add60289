"""The adaptive slip controller (agents.controllers.baselines.AdaptiveSlipPolicy): extremum seeking of the slip of
peak traction."""

from __future__ import annotations

import numpy as np
import pytest

from agents.common import AgentError, make_env
from agents.controllers.baselines import (
    BASELINES,
    HULL_SPEED_OBS,
    AdaptiveSlipParams,
    AdaptiveSlipPolicy,
    EnvSpec,
    ExtremumSeeker,
    TorqueRemap,
    make_baseline,
)
from softsoil_env.params import G

SAND = "SoftSoil/LAV8x8-DrySand-v1"
PEAK = 0.15


def _traction(slip: float) -> float:
    """A concave DP/W(slip) with its peak (0.4) at 15 % slip."""
    return 0.4 - 8.0 * (slip - PEAK) ** 2


def _seek(start: float, seconds: float = 30.0, **params: float) -> tuple[ExtremumSeeker, list[float]]:
    seeker = ExtremumSeeker(AdaptiveSlipParams(target_slip=start, phase_delay=0.0, **params), 0.05)
    out, thetas = seeker.output, []
    for _ in range(int(seconds / 0.05)):
        out = seeker.update(_traction(out))
        thetas.append(seeker.theta)
    return seeker, thetas


@pytest.mark.parametrize("start", [0.05, 0.4])
def test_extremum_seeking_finds_the_peak_of_a_static_map(start: float) -> None:
    seeker, thetas = _seek(start)
    assert seeker.theta == pytest.approx(PEAK, abs=0.01)
    assert abs(thetas[-1] - PEAK) < abs(start - PEAK) / 10
    # the estimated gradient points uphill: positive below the peak, negative above it, ~0 at it
    early = int(2.0 / 0.05)
    assert np.sign(thetas[early] - start) == np.sign(PEAK - start)
    assert abs(seeker.gradient) < 0.1


def test_extremum_seeking_holds_without_adaptation_and_is_deterministic() -> None:
    _, thetas_a = _seek(0.05, 5.0)
    _, thetas_b = _seek(0.05, 5.0)
    assert thetas_a == thetas_b
    held = ExtremumSeeker(AdaptiveSlipParams(target_slip=0.05), 0.05)
    out = held.output
    for _ in range(100):
        out = held.update(_traction(out), adapt=False)
    assert held.theta == 0.05 and held.gradient > 0.0  # filters ran, the estimate stayed
    held.reset()
    assert held.theta == 0.05 and held.gradient == 0.0 and held.step == 0


def test_output_stays_in_the_slip_range() -> None:
    for slope, end in ((-1.0, 0.03), (1.0, 0.5)):  # a map falling everywhere, then one rising everywhere
        seeker = ExtremumSeeker(AdaptiveSlipParams(target_slip=0.2, slip_min=0.03, slip_max=0.5), 0.05)
        out, outs = seeker.output, []
        for _ in range(2000):
            out = seeker.update(slope * out)
            outs.append(out)
        assert min(outs) >= 0.03 and max(outs) <= 0.5 and seeker.theta == pytest.approx(end)


def test_adaptive_slip_runs_an_episode_on_dry_sand() -> None:
    assert "adaptive_slip" in BASELINES and HULL_SPEED_OBS == 40
    env = make_env(SAND, {"time_limit": 3.0})
    remap = make_baseline("adaptive_slip", env)  # in torque fractions, mapped onto the drive-only range
    assert isinstance(remap, TorqueRemap) and isinstance(remap.inner, AdaptiveSlipPolicy)
    policy = remap.inner
    obs, info = env.reset(seed=10_000)
    policy.reset(10_000)
    targets, actions = [], []
    while True:
        a = remap.act(obs, info)
        actions.append(a)
        targets.append(policy.target_slip)
        assert a.shape == (8,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1.0) and np.all(np.isfinite(a))
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break
    assert truncated and info["position_m"] > 1.0
    p = policy.params
    assert min(targets) >= p.slip_min and max(targets) <= p.slip_max
    assert len(set(targets)) > 10  # the dither and the search move the target
    # same seed, same actions
    remap.reset(10_000)
    obs, info = env.reset(seed=10_000)
    np.testing.assert_array_equal(remap.act(obs, info), actions[0])
    env.close()


def test_traction_signals() -> None:
    spec = EnvSpec(n_actions=8, max_torque=3000.0, control_dt=0.05, slip_threshold=0.2)
    pol = AdaptiveSlipPolicy(spec)
    obs = np.zeros(43)
    obs[HULL_SPEED_OBS] = 1.0
    assert pol.traction(obs, {}) is None  # the first speed only primes the difference
    obs[HULL_SPEED_OBS] = 1.0 + 0.05 * G * 0.3
    assert pol.traction(obs, {}) == pytest.approx(0.3)  # 0.3 g
    dp = AdaptiveSlipPolicy(spec, AdaptiveSlipParams(signal="drawbar_pull"))
    info = {"drawbar_pull_N": np.full(8, 1000.0), "gvw_klb": 28.0}
    assert dp.traction(obs, info) == pytest.approx(8000.0 / 124_550.0, rel=1e-3)


@pytest.mark.parametrize(("spec", "message"), [
    ("adaptive_slip:slip_min=0.3,slip_max=0.2", r"adaptive_slip.slip_min = 0.3 >= adaptive_slip.slip_max = 0.2"),
    ("adaptive_slip:target_slip=0.6", r"adaptive_slip.target_slip = 0.6"),
    ("adaptive_slip:dither_amplitude=0", r"adaptive_slip.dither_amplitude = 0"),
    ("adaptive_slip:dither_period=0.05", r"adaptive_slip.dither_period = 0.05 s"),
    ("adaptive_slip:lowpass_hz=-1", r"adaptive_slip.lowpass_hz = -1 Hz"),
    ("adaptive_slip:gain=-0.1", r"adaptive_slip.gain = -0.1"),
    ("adaptive_slip:signal=torque", r"adaptive_slip.signal = 'torque'.*acceleration"),
    ("adaptive_slip:kp=-1", r"adaptive_slip.kp = -1"),
    ("adaptive_slip:tracking_time=0", r"adaptive_slip.tracking_time = 0"),
    ("adaptive_slip:dither=0.1", r"unknown parameter.*'dither'"),
])
def test_bad_adaptive_slip_params_are_named(spec: str, message: str) -> None:
    env = make_env(SAND)
    with pytest.raises(AgentError, match=message):
        make_baseline(spec, env)
    env.close()


def test_slip_control_errors_still_name_slip_control() -> None:
    env = make_env(SAND)
    with pytest.raises(AgentError, match=r"^slip_control.kp = -1"):
        make_baseline("slip_control:kp=-1", env)
    env.close()
