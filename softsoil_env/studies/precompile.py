"""Compile the physics kernels ahead of their first use: ``python -m softsoil_env.studies.precompile``.

numba compiles the compiled kernels (the soil-tire model, the substep, the task) for the
machine it runs on, the first time they are used after an install or an upgrade (about
30 s), and caches them: beside the package's sources, or where those are not writable
under the user's cache directory (``~/.cache/numba``), or under ``NUMBA_CACHE_DIR``.
This runs every kernel the envs use (a single env, a threaded batched env and the
single-wheel rig of every registered id, a few steps each), so that the first env a user
builds loads them at once; it prints where the cache is and how long it took.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from softsoil_env import ENV_IDS, SINGLE_WHEEL_ID
from softsoil_env.physics.backend import kernels_cache_path, kernels_cached

from ..cli import ToolParser

#: Sub-envs of the batched env run here: enough for its threaded path (``batch.PARALLEL_MIN_SLOTS``).
BATCH = 8


def _run(env: gym.Env | gym.vector.VectorEnv, steps: int) -> None:
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(steps):
        env.step(env.action_space.sample())
    env.close()


def precompile(steps: int = 3) -> float:
    """Run every registered env, single and batched, and the single-wheel rig for ``steps`` steps;
    returns the wall time it took [s]."""
    t0 = time.perf_counter()
    for env_id in ENV_IDS:
        _run(gym.make(env_id), steps)
        _run(gym.make_vec(env_id, num_envs=BATCH, threads=2), steps)
    _run(gym.make(SINGLE_WHEEL_ID), steps)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = ToolParser(prog="python -m softsoil_env.studies.precompile", description=__doc__,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3, choices=range(1, 101), metavar="N",
                    help="steps of each env (1..100, default 3)")
    args = ap.parse_args(argv)
    before = kernels_cached()
    seconds = precompile(args.steps)
    state = "were cached already" if before else "compiled"
    print(f"softsoil_env: the kernels {state}: {seconds:.1f} s for {len(ENV_IDS)} ids, single and batched, and the "
          f"single-wheel rig; cache: {kernels_cache_path()}")
    return 0 if np.isfinite(seconds) else 1


if __name__ == "__main__":
    raise SystemExit(main())
