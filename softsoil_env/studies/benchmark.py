"""Environment throughput benchmark: ``python -m softsoil_env.studies.benchmark``.

Prints environment steps per second with random actions, resets included, full
physics (soil-tire model, terrain memory, multi-pass), for

* the single env (``gym.make``, its wrappers included),
* the native batched env (``gym.make_vec``) at several batch sizes,
* Gymnasium's ``BipedalWalker-v3`` in the same run, the peer, with the ratio,

each measured in a fresh subprocess, with its peak resident memory above that of a
process that only imported the packages (per env for a batch), and the marginal
memory of one more env (between the smallest and the largest batch). The single env
and the peer run on one thread; the batched env shares its wheel kernel among
``--threads`` numba threads (default: all cores) from 8 envs up.
``--scaling`` adds the cost-with-course-length check: per-step time on a 100 m and a
1 km course, and at step 10 and step 10,000 of one long episode.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np

import softsoil_env  # noqa: F401  (registers the ids)
from softsoil_env import config
from softsoil_env.envs.env import SoftSoilEnv
from softsoil_env.envs.spec import MAX_TIME_LIMIT
from softsoil_env.params import ParameterError

PEER = "BipedalWalker-v3"
SCALING_START_SPEED = 5.0
"""Initial speed of the ``--scaling`` runs [m/s] (a 100 m course holds 210 steps at it)."""
SCALING_TORQUE = 0.3
"""Constant action of the ``--scaling`` runs (a fraction of full torque): enough to keep the
vehicle rolling on dry sand against its motion resistance (about 0.09 of its weight)."""


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def single_rate(env_id: str, seconds: float, seed: int = 0, **kwargs: Any) -> float:
    """Random-action env steps per second over ``seconds`` of wall time, resets included."""
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    for _ in range(50):  # warm-up (numba cache load, first reset)
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        n += 1
        if term or trunc:
            env.reset()
    rate = n / (time.perf_counter() - t0)
    env.close()
    return rate


def batched_rate(env_id: str, num_envs: int, seconds: float, seed: int = 0, **kwargs: Any) -> float:
    """Random-action env steps per second (all sub-envs counted) of ``gym.make_vec``, autoreset included."""
    env = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    for _ in range(20):
        env.step(env.action_space.sample())
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(env.action_space.sample())
        n += 1
    rate = n * num_envs / (time.perf_counter() - t0)
    env.close()
    return rate


def step_cost_us(course_length: float, first: int, count: int, seed: int = 0,
                 initial_speed: float = 0.0) -> tuple[float, float]:
    """Mean wall time [us] of control steps ``first .. first + count`` of one episode, and
    the mean speed [m/s] over them.

    A constant :data:`SCALING_TORQUE` on dry sand, on a course of ``course_length`` m, the
    longest time limit (:data:`~softsoil_env.envs.spec.MAX_TIME_LIMIT`, 600 s: step 12,000 at 20 Hz),
    so that step 10,000 is still mid-course; ``initial_speed`` [m/s]
    gives the vehicle a running start (it still speeds up slowly at this torque: the
    late steps run faster, which, if anything, costs more cell writes per substep).
    """
    env = SoftSoilEnv(course_length=course_length, time_limit=MAX_TIME_LIMIT, stuck_min_time=1e3,
                      initial_speed=initial_speed)
    env.reset(seed=seed)
    a = np.full(env.action_space.shape or (1,), SCALING_TORQUE, dtype=np.float32)
    for _ in range(first):
        env.step(a)
    speed = 0.0
    t0 = time.perf_counter()
    for _ in range(count):
        _, _, term, trunc, info = env.step(a)
        speed += info["speed_mps"]
        if term or trunc:
            raise RuntimeError(f"episode ended at {info['position_m']:.1f} m: lengthen the course")
    return (time.perf_counter() - t0) / count * 1e6, speed / count


def _worker(spec: dict[str, Any]) -> dict[str, Any]:
    kind = spec["kind"]
    rss0 = _peak_rss_mb()
    if kind == "baseline":
        rate = 0.0
    elif kind == "peer":
        rate = single_rate(PEER, spec["seconds"])
    elif kind == "single":
        rate = single_rate(spec["env"], spec["seconds"], **spec.get("env_kwargs", {}))
    elif kind == "batched":
        rate = batched_rate(spec["env"], spec["num_envs"], spec["seconds"], **spec.get("env_kwargs", {}))
    elif kind == "scaling":
        return {"start_speed": SCALING_START_SPEED,
                "cost": {f"{L:g}:{s}": step_cost_us(L, s, spec["count"], initial_speed=SCALING_START_SPEED)
                         for L, s in ((100.0, 10), (1000.0, 10), (20000.0, 10), (20000.0, 10_000))}}
    else:
        raise ValueError(f"unknown worker kind {kind!r}")
    return {"rate": rate, "rss_mb": _peak_rss_mb(), "rss_import_mb": rss0}


def _run(spec: dict[str, Any], threads: int = 1) -> dict[str, Any]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": str(threads)}
    out = subprocess.run([sys.executable, "-m", "softsoil_env.studies.benchmark", "--worker", json.dumps(spec)],
                         capture_output=True, text=True, env=env, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"benchmark worker {spec} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _env_rows(env_id: str, args: argparse.Namespace, env_kwargs: dict[str, Any]
              ) -> list[tuple[str, int, dict[str, Any]]]:
    """The single env's and each batch size's measurement of ``env_id``, one process each."""
    rows: list[tuple[str, int, dict[str, Any]]] = [("single (gym.make)", 1,
                                                     _run({"kind": "single", "env": env_id,
                                                           "seconds": args.seconds, "env_kwargs": env_kwargs}))]
    for n in args.batch:
        rows.append((f"batched (gym.make_vec), {n} envs", n,
                     _run({"kind": "batched", "env": env_id, "num_envs": n, "seconds": args.seconds,
                           "env_kwargs": env_kwargs}, threads=args.threads)))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="wall time per measurement [s]")
    ap.add_argument("--env", nargs="+", default=["SoftSoil/LAV8x8-v0"],
                    help="env id(s); several ids are measured in the same run, beside the same peer "
                         "(e.g. --env SoftSoil/LAV8x8-SandSlope-v0 SoftSoil/LAV8x8-Tow-v0)")
    ap.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE",
                    help="keyword arguments of the env, values read as YAML (e.g. model=paper stuck_min_time=10)")
    ap.add_argument("--batch", type=int, nargs="+", default=[1, 8, 64], help="batch sizes of the batched env")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                    help="numba threads of the batched env (default: all cores)")
    ap.add_argument("--scaling", action="store_true", help="also check the per-step cost against course length "
                                                           "and step number")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(json.loads(args.worker))))
        return 0
    try:
        env_kwargs = config.parse_key_values(args.env_kwargs, "--env-kwargs")
    except ParameterError as err:
        raise SystemExit(f"benchmark: error: {err}") from None
    base = _run({"kind": "baseline"})["rss_mb"]
    try:
        peer: dict[str, Any] | None = _run({"kind": "peer", "seconds": args.seconds})
    except RuntimeError as err:
        if "box2d" not in str(err).lower() and "DependencyNotInstalled" not in str(err):
            raise
        peer = None
    for env_id in args.env:
        rows = _env_rows(env_id, args, env_kwargs)
        kw = f" {env_kwargs}" if env_kwargs else ""
        print(f"{env_id}{kw}: random actions, resets included, {args.seconds:g} s per row, one process per row "
              f"(batched: {args.threads} numba threads)")
        print(f"{'environment':<34} {'steps/s':>10} {'x peer':>8} {'MB/env':>8}")
        for label, n, r in rows:
            ratio = f"{r['rate'] / peer['rate']:.2f}" if peer else "-"
            print(f"{label:<34} {r['rate']:>10.0f} {ratio:>8} {(r['rss_mb'] - base) / n:>8.1f}")
    if peer:
        print(f"{PEER + ' (peer)':<34} {peer['rate']:>10.0f} {'1.00':>8} {peer['rss_mb'] - base:>8.1f}")
    else:
        print(f"{PEER}: box2d not installed (pip install 'gymnasium[box2d]')")
    print(f"MB/env: peak resident memory above a process that imported the packages ({base:.0f} MB), per env; "
          "at one env it is mostly the compiled kernels' runtime, loaded once per process")
    batched = [(n, r) for label, n, r in rows[1:]]
    if len(batched) >= 2 and batched[-1][0] > batched[0][0]:
        (n0, r0), (n1, r1) = batched[0], batched[-1]
        print(f"marginal memory of one more env: {(r1['rss_mb'] - r0['rss_mb']) / (n1 - n0):.2f} MB "
              f"(batch of {n1} vs {n0})")
    if args.scaling:
        sc = _run({"kind": "scaling", "count": 200})
        cost = sc["cost"]
        print(f"\nper-step cost [us] (constant {100 * SCALING_TORQUE:g} % torque on dry sand from "
              f"{sc['start_speed']:g} m/s; "
              "200 steps each; mean speed over them):")
        for key, label in (("100:10", "100 m course, steps 10-210"), ("1000:10", "1 km course, steps 10-210"),
                           ("20000:10", "20 km course, steps 10-210"),
                           ("20000:10000", "20 km course, steps 10000-10200")):
            us, v = cost[key]
            print(f"  {label:<34} {us:8.1f}   ({v:.2f} m/s)")
    print(f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
