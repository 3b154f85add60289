"""Long-run robustness check: ``python -m softsoil_env.studies.robustness``.

Steps batched envs (``gym.make_vec``) over every shipped terrain and the extremes of
the documented argument ranges, with random and adversarial actions, and counts:

* env steps taken (all sub-envs counted) and episodes ended;
* steps whose observation or reward is not finite (NaN or inf);
* exceptions raised by ``reset`` or ``step`` (the env is rebuilt and the case goes on);
* steps whose state is outside physical bounds, checked here independently of the
  env's own guard: every body's state finite, every body's speed at most
  :data:`MAX_SPEED` m/s, no hull or wheel centre more than the tire radius below the
  original surface (the y = 0 line of the course frame, gravity being rotated for a
  grade);
* the env's own runtime guard firing (``info["out_of_bounds"]``, where present).

Action kinds: ``random`` (uniform in [-1, 1] per wheel and step), ``bang`` (+-1 drawn
per wheel and step), ``full`` (+1 throughout), ``reverse`` (-1 throughout),
``flip`` (all wheels +1 and -1 on alternate steps), ``split`` (front axles +1, rear
axles -1). Every (case, action kind) pair gets an equal share of ``--steps``.

Prints one row per case and the totals; exits 1 if any count but the steps and
episodes is not zero, so it can gate a release.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

import softsoil_env  # noqa: F401  (registers the ids)
from softsoil_env import config
from softsoil_env.layout import B_OMEGA, B_VX, B_VY, B_X, B_Y
from softsoil_env.physics.contact import MAX_BODY_SPEED

#: Speed bound [m/s] of any body: the runtime guard's (the LAV's road top speed is 27.8 m/s).
MAX_SPEED = MAX_BODY_SPEED

ENV_ID = "SoftSoil/LAV8x8-v1"
ACTION_KINDS = ("random", "bang", "full", "reverse", "flip", "split")


def cases() -> list[tuple[str, dict[str, Any]]]:
    """The (name, env kwargs) cases: every shipped terrain, then the range extremes on dry sand."""
    out: list[tuple[str, dict[str, Any]]] = [(f"terrain {t}", {"terrain": t})
                                             for t in config.list_presets("terrains")]
    out += [
        ("mixed course", {"mixed_terrains": list(config.list_presets("terrains")), "segment_length": (5.0, 20.0)}),
        ("gvw 16 klb", {"gvw_klb": 16.0}),
        ("gvw 40 klb", {"gvw_klb": 40.0}),
        ("gvw range 16-40 klb", {"gvw_klb": (16.0, 40.0)}),
        ("inflation 60 kPa", {"inflation_kpa": 60.0}),
        ("inflation 400 kPa", {"inflation_kpa": 400.0}),
        ("grade +15 deg", {"grade_deg": 15.0}),
        ("grade -15 deg", {"grade_deg": -15.0}),
        ("initial speed +25 m/s", {"initial_speed": 25.0}),
        ("initial speed -25 m/s", {"initial_speed": -25.0}),
        ("max torque 20000 N m", {"max_torque": 20000.0}),
        ("control 100 Hz", {"control_hz": 100.0}),
        ("control 2 Hz", {"control_hz": 2.0}),
        ("physics dt 1 ms", {"physics_dt": 0.001}),
        ("physics dt 10 ms", {"physics_dt": 0.01}),
        ("paper model", {"model": "paper"}),
        ("task: hill start +15 deg", {"slope_deg": 15.0, "run_up": -20.0, "slope_length": 80.0}),
        ("task: slope -15 deg", {"slope_deg": -15.0, "run_up": 5.0, "slope_length": 100.0}),
        ("task: tow 60 kN + 10 kN s/m", {"tow_force_kn": 60.0, "tow_rate_kn_s_per_m": 10.0}),
        ("task: tow 60 kN, hitch 5 m behind, 1 m below", {"tow_force_kn": 60.0, "tow_hitch_m": (5.0, 1.0)}),
        ("task: tow 60 kN, hitch 5 m behind, 1 m above", {"tow_force_kn": 60.0, "tow_hitch_m": (5.0, -1.0)}),
        ("task: inflation 60-400 kPa", {"inflation_control": True, "inflation_range_kpa": (60.0, 400.0),
                                        "inflation_rate_kpa_s": 50.0, "inflation_kpa": 60.0}),
        ("task: inflation, vehicle", {"inflation_control": True, "inflation_mode": "vehicle",
                                      "terrain": "lean_clay", "inflation_rate_kpa_s": 50.0}),
        ("task: randomised", {"randomisation": "default"}),
    ]
    return out


def _actions(kind: str, rng: np.random.Generator, n: int, dim: int, step: int) -> npt.NDArray[np.float32]:
    if kind == "random":
        a = rng.uniform(-1.0, 1.0, (n, dim))
    elif kind == "bang":
        a = rng.choice(np.array([-1.0, 1.0]), (n, dim))
    elif kind == "full":
        a = np.ones((n, dim))
    elif kind == "reverse":
        a = -np.ones((n, dim))
    elif kind == "flip":
        a = np.full((n, dim), 1.0 if step % 2 == 0 else -1.0)
    elif kind == "split":
        a = np.ones((n, dim))
        a[:, dim // 2:] = -1.0
    else:
        raise ValueError(f"action kind {kind!r}: expected one of {ACTION_KINDS}")
    return a.astype(np.float32)


def _out_of_bounds(venv: Any) -> npt.NDArray[np.bool_]:
    """Per sub-env: whether its bodies' state is outside physical bounds (see the module doc)."""
    base = venv.unwrapped
    radius = np.array([sim.vehicle_params.tire.radius for sim in base.sims])
    return states_out_of_bounds(base.batch.storage.state, radius)


def states_out_of_bounds(state: npt.NDArray[np.float64], radius: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """Per vehicle: whether ``state`` (vehicles, bodies, 7: x, y, vx, vy, angle, angular
    velocity, ...) is outside physical bounds (see the module doc); ``radius``: tire radius
    per vehicle [m]. Written apart from the env's guard, to check it."""
    radius = np.asarray(radius, dtype=np.float64)
    finite = np.isfinite(state[:, :, B_X:B_OMEGA + 1]).all(axis=(1, 2))
    speed = np.hypot(state[:, :, B_VX], state[:, :, B_VY]).max(axis=1)
    lowest = state[:, :, B_Y].min(axis=1)
    with np.errstate(invalid="ignore"):
        return ~finite | (speed > MAX_SPEED) | (lowest < -radius)


def run_case(kwargs: dict[str, Any], kind: str, steps: int, num_envs: int, seed: int,
             log: Callable[[str], None] = print) -> dict[str, int]:
    """Step ``num_envs`` batched envs with ``kind`` actions until ``steps`` env steps; return the counts."""
    counts = {"steps": 0, "episodes": 0, "nonfinite": 0, "exceptions": 0, "out_of_bounds": 0, "guard": 0}
    rng = np.random.default_rng(seed)
    venv: Any = None
    step = 0
    while counts["steps"] < steps:
        try:
            if venv is None:
                venv = gym.make_vec(ENV_ID, num_envs=num_envs, **kwargs)
                venv.reset(seed=int(rng.integers(2**31)))
            dim = venv.single_action_space.shape[0]
            obs, reward, term, trunc, info = venv.step(_actions(kind, rng, num_envs, dim, step))
        except Exception:  # counted and reported, then the case goes on
            counts["exceptions"] += 1
            log(f"  exception in {kwargs} / {kind}:\n" + traceback.format_exc(limit=3))
            if venv is not None:
                venv.close()
            venv = None
            counts["steps"] += num_envs
            continue
        step += 1
        counts["steps"] += num_envs
        bad = ~np.isfinite(obs).all(axis=1) | ~np.isfinite(reward)
        counts["nonfinite"] += int(bad.sum())
        counts["out_of_bounds"] += int(_out_of_bounds(venv).sum())
        if "out_of_bounds" in info:
            counts["guard"] += int(np.asarray(info["out_of_bounds"]).sum())
        counts["episodes"] += int((term | trunc).sum())
    if venv is not None:
        venv.close()
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=5_000_000, help="env steps in all (all sub-envs counted)")
    ap.add_argument("--num-envs", type=int, default=32, help="sub-envs per batched env")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", default=None, help="run only the cases whose name contains this text")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.num_envs < 1:
        ap.error(f"--steps {args.steps}, --num-envs {args.num_envs}: expected >= 1 each")
    todo = [c for c in cases() if args.only is None or args.only in c[0]]
    if not todo:
        ap.error(f"--only {args.only!r}: no case matches")
    share = max(args.num_envs, math.ceil(args.steps / (len(todo) * len(ACTION_KINDS))))
    keys = ("steps", "episodes", "nonfinite", "exceptions", "out_of_bounds", "guard")
    total = dict.fromkeys(keys, 0)
    print(f"{ENV_ID}: {len(todo)} cases x {len(ACTION_KINDS)} action kinds ({', '.join(ACTION_KINDS)}), "
          f"{share} env steps each, {args.num_envs} sub-envs per batch")
    print(f"{'case':28s}" + "".join(f"{k:>14s}" for k in keys))
    t0 = time.perf_counter()
    for ci, (name, kwargs) in enumerate(todo):
        row = dict.fromkeys(keys, 0)
        for ki, kind in enumerate(ACTION_KINDS):
            c = run_case(kwargs, kind, share, args.num_envs, seed=args.seed + 1000 * ci + ki)
            for k in keys:
                row[k] += c[k]
        for k in keys:
            total[k] += row[k]
        print(f"{name:28s}" + "".join(f"{row[k]:14d}" for k in keys), flush=True)
    print(f"{'total':28s}" + "".join(f"{total[k]:14d}" for k in keys))
    print(f"{time.perf_counter() - t0:.0f} s; nonfinite: steps with a NaN/inf observation or reward; "
          f"out_of_bounds: steps with a state outside physical bounds (checked here); guard: the env's "
          f"info['out_of_bounds'] firing")
    failed = total["nonfinite"] + total["exceptions"] + total["out_of_bounds"] + total["guard"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
